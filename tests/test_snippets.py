"""The documentation's snippets run as pasted: every fenced Python block of the README and guides.

Each file's blocks run in order, in one namespace (as a reader pastes them into one session),
in a fresh temporary folder, so a snippet that relies on a name it never defines, on a file of
the repository's working copy, or on a previous run's folder fails here.

* A ```` ```python ```` block is executed.
* A block (Python or TOML) whose first line is a comment naming a file, ``# my_plane.toml``,
  is the content of that file: it is written into the folder (a Python one is also compiled),
  so the snippets after it can load it, as the reader would have saved it.
* A block that needs an optional extra that is not installed skips, naming the extra.

The blocks run whole simulations (the tour's paper run, the guides' sweeps), so the module is
marked ``validation``.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

#: The files whose snippets run, relative to the repository.
FILES = ["README.md", "docs/index.md", *sorted(
    p.relative_to(ROOT).as_posix() for p in (ROOT / "docs" / "guides").glob("*.md")
)]  # fmt: skip

#: A fenced block: its language, its body, and where it starts.
FENCE = re.compile(r"^```(?P<lang>[\w+-]*)[^\n]*\n(?P<body>.*?)^```[ \t]*$", re.M | re.S)

#: The first line of a block that is a file's content: ``# NAME.py`` or ``# NAME.toml``.
FILE_LINE = re.compile(r"#\s*(?P<name>[\w.-]+\.(?:py|toml))\s*$")

#: Modules of the optional extras, and the extra that installs each.
EXTRAS = {"mujoco": "mujoco", "dask": "dask", "distributed": "dask", "pyarrow": "dask",
          "pandas": "test (pandas)"}  # fmt: skip

pytestmark = pytest.mark.validation


def blocks(text: str) -> list[tuple[str, str, int]]:
    """(language, body, line number of the opening fence) of each fenced block, in order."""
    return [
        (m.group("lang"), m.group("body"), text.count("\n", 0, m.start()) + 1)
        for m in FENCE.finditer(text)
    ]


def test_blocks_are_found():
    """The parser sees the README's tour (four Python blocks) and a file block of a guide."""
    readme = blocks((ROOT / "README.md").read_text(encoding="utf-8"))
    assert sum(lang == "python" for lang, _, _ in readme) >= 4
    urdf = blocks((ROOT / "docs/guides/urdf.md").read_text(encoding="utf-8"))
    assert any(FILE_LINE.match(body.splitlines()[0]) for _, body, _ in urdf)


def run_blocks(rel: str, folder: Path) -> int:
    """Run the Python blocks of ``rel`` in order, in one namespace, in ``folder`` (the working
    folder); write (and compile) its file blocks there. Returns how many Python blocks ran or
    compiled."""
    import matplotlib.pyplot as plt

    text = (ROOT / rel).read_text(encoding="utf-8")
    namespace: dict = {"__name__": "__snippet__"}
    ran = 0
    try:
        for lang, body, line in blocks(text):
            first = body.splitlines()[0] if body.strip() else ""
            named = FILE_LINE.match(first)
            if named and lang in ("python", "toml"):
                (folder / named.group("name")).write_text(body, encoding="utf-8")
                if lang == "python":
                    compile(body, f"{rel}:{line}", "exec")
                    ran += 1
                continue
            if lang != "python":
                continue
            code = compile(body, f"{rel}:{line}", "exec")
            try:
                exec(code, namespace)
            except ModuleNotFoundError as err:
                extra = EXTRAS.get((err.name or "").split(".")[0])
                if extra is None:
                    raise
                pytest.skip(
                    f"{rel}:{line} needs the {extra} extra: pip install 'holoforce[{extra}]'"
                )
            ran += 1
    finally:
        plt.close("all")
    return ran


@pytest.mark.parametrize("rel", FILES)
def test_snippets_run_as_pasted(rel, tmp_path, monkeypatch):
    """Every block runs, and runs again in the same folder (a reader who pastes the tour twice
    meets the first paste's runs/ folder)."""
    import matplotlib

    matplotlib.use("Agg")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    ran = run_blocks(rel, tmp_path)
    if "```python" in (ROOT / rel).read_text(encoding="utf-8"):
        assert ran, f"{rel}: no Python block ran"
    assert run_blocks(rel, tmp_path) == ran
