"""``holoforce examples``: the example scenarios and scripts, one line each.

Lists what the installed package carries in its ``examples/`` folder
(:func:`holoforce.resources.data_dir`: the wheel's copy, or a checkout's): each scenario by
the name ``holoforce run NAME`` takes, with its one-line description, then the Python
scripts and notebooks with theirs. The description is the scenario's
``[scenario] description`` when it has one, else the first sentence of the file's header
comment (``# name: what it is.``). Nothing is imported or simulated.
"""

from __future__ import annotations

import argparse
import ast
import json
import re
import tomllib
from pathlib import Path

from ..resources import data_dir


def _first_sentence(text: str) -> str:
    text = " ".join(text.split())
    match = re.match(r"(.+?[.!?])(?:\s|$)", text)
    return (match.group(1) if match else text).rstrip(".")


def scenario_description(path: Path) -> str:
    """One line for a scenario file: ``[scenario] description``, else its header's first
    sentence without the leading ``name:``."""
    text = path.read_text(encoding="utf-8")
    try:
        described = (tomllib.loads(text).get("scenario") or {}).get("description")
    except tomllib.TOMLDecodeError:
        described = None
    if isinstance(described, str) and described.strip():
        return _first_sentence(described)
    header = []
    for line in text.splitlines():
        if not line.startswith("#"):
            break
        body = line.lstrip("#").strip()
        if not body:
            if header:
                break
            continue
        header.append(body)
    words = " ".join(header)
    words = re.sub(rf"^{re.escape(path.stem)}\s*:\s*", "", words)
    return _first_sentence(words) if words else ""


def script_description(path: Path) -> str:
    """One line for a script (its docstring's first sentence) or a notebook (its first heading
    and sentence)."""
    if path.suffix == ".py":
        try:
            doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))) or ""
        except SyntaxError:
            doc = ""
        return _first_sentence(doc.split("\n\n")[0]) if doc else ""
    cells = json.loads(path.read_text(encoding="utf-8")).get("cells", [])
    for cell in cells:
        if cell.get("cell_type") == "markdown":
            lines = [ln.strip() for ln in "".join(cell.get("source", "")).splitlines()]
            lines = [ln.lstrip("#").strip() for ln in lines if ln.strip()]
            return lines[0] if lines else ""
    return ""


def listing(folder: Path | None = None) -> str:
    """The text ``holoforce examples`` prints."""
    folder = Path(folder) if folder is not None else data_dir("examples")
    scenarios = sorted(folder.glob("*.toml"))
    scripts = sorted([*folder.glob("*.py"), *folder.glob("*.ipynb")])
    width = max([len(p.stem) for p in scenarios] + [len(p.name) for p in scripts] + [8]) + 2
    lines = [f"scenarios (holoforce run NAME; the files are in {folder}):"]
    lines += [f"  {p.stem:{width}s}{scenario_description(p)}" for p in scenarios]
    if scripts:
        lines += ["", "scripts and notebooks (copy one, or run it with python PATH):"]
        lines += [f"  {p.name:{width}s}{script_description(p)}" for p in scripts]
    return "\n".join(lines)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """No arguments: the listing is all there is."""


def run(args: argparse.Namespace) -> int:
    print(listing())
    return 0
