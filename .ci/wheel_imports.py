"""CI: a run from the installed wheel imports only distributions the wheel declares.

The wheel stage of .ci/run installs the wheel without its dependencies into a fresh virtual
environment that sees the test environment's packages (installed from pyproject.toml by
`make test`): no second download of the same packages. What a fresh install would catch — a
module holoforce imports but does not declare — this script checks directly: it runs the paper
example in this process (all outputs, drawn here: ``--jobs 1``) with an import hook that records
each module that holoforce's own code imports, maps them to their distributions and fails naming
any outside the closure of holoforce's runtime requirements (no extras: an extra's package
imported by a default run is the bug a fresh install shows). Imports made by the dependencies
themselves are theirs (they import optional packages when present). ``pip check`` beside it
holds the versions.

Usage: python .ci/wheel_imports.py OUT_DIR
"""

from __future__ import annotations

import importlib.abc
import importlib.metadata as md
import sys

from packaging.markers import default_environment
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name


def closure(root: str) -> set[str]:
    """The canonical names of ``root``'s runtime requirements, transitively (no extras)."""
    env = {**default_environment(), "extra": ""}
    seen, todo = set(), [root]
    while todo:
        name = canonicalize_name(todo.pop())
        if name in seen:
            continue
        seen.add(name)
        try:
            requires = md.requires(name) or []
        except md.PackageNotFoundError:
            continue  # pip check reports it
        for line in requires:
            req = Requirement(line)
            if req.marker is None or req.marker.evaluate(env):
                todo.append(req.name)
    return seen


class ImportedByHoloforce(importlib.abc.MetaPathFinder):
    """Records the top-level name of each import whose nearest non-importlib caller is
    holoforce's code; finds nothing itself."""

    def __init__(self) -> None:
        self.names: set[str] = set()

    def find_spec(self, fullname, path=None, target=None):
        frame = sys._getframe(1)
        while frame is not None and frame.f_globals.get("__name__", "").startswith(
            ("importlib", "_frozen_importlib")
        ):
            frame = frame.f_back
        caller = "" if frame is None else frame.f_globals.get("__name__", "")
        if caller == "holoforce" or caller.startswith("holoforce."):
            self.names.add(fullname.split(".")[0])
        return None


def main() -> None:
    out = sys.argv[1]
    hook = ImportedByHoloforce()
    sys.meta_path.insert(0, hook)
    from holoforce.cli import main as holoforce_main

    code = holoforce_main(["run", "paper_two_link", "--no-progress", "--jobs", "1", "--force",
                           "--set", "simulation.duration=0.2", "--out", out])  # fmt: skip
    if code not in (0, None):
        raise SystemExit(f"holoforce run exited with {code}")
    declared = closure("holoforce")
    owners = md.packages_distributions()
    top = hook.names
    undeclared = {}
    for module in sorted(top - set(sys.stdlib_module_names) - {"holoforce"}):
        dists = {canonicalize_name(d) for d in owners.get(module, [])}
        if dists and not dists & declared:
            undeclared[module] = sorted(dists)
    if undeclared:
        raise SystemExit(f"the run imported undeclared distributions: {undeclared}")
    print(f"wheel imports OK: holoforce imported {len(top)} top-level modules, each of the "
          f"standard library or of the {len(declared)} distributions it declares")


if __name__ == "__main__":
    main()
