"""The ellipse of examples/paper_ellipse_python.toml (a python-kind constraint), for the tests
of what builds and draws a constraint of one's own: the factory file and its parameters, as
the example scenario gives them."""

from __future__ import annotations

import tomllib
from pathlib import Path

_EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

#: The factory file (``ellipse(robot, **params)``).
EXAMPLE = _EXAMPLES / "paper_ellipse.py"

#: ``[constraint.params]`` of the example scenario: the nominal and the true ellipse.
PARAMS = tomllib.loads((_EXAMPLES / "paper_ellipse_python.toml").read_text(encoding="utf-8"))[
    "constraint"
]["params"]


def ellipse_table(**params) -> dict:
    """The constraint table of the example's ellipse, ``params`` replacing its parameters."""
    return {"kind": "python", "factory": f"{EXAMPLE}:ellipse", "params": params or PARAMS}
