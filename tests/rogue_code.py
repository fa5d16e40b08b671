"""A user's constraint factory that misbehaves on purpose (tests of holoforce.usercode)."""

from pathlib import Path

ROGUE = '''
import importlib.util
import os
import sys

_spec = importlib.util.spec_from_file_location("_paper_ellipse", {example!r})
_pe = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_pe)
{module_code}

def rogue(robot, **params):
    """The paper's ellipse whose {part} phi misbehaves after {after} s (a user's bug)."""
    pair = _pe.ellipse(robot, **params)
    value = pair.{part}.value

    def deep(n):
        return deep(n + 1)

    def failing(q, t):
        if t > {after}:
            {action}
        return value(q, t)

    pair.{part}.value = failing
    return pair
'''


def rogue_scenario(tmp_path, action="pass", *, part="true", after=0.02, module_code=""):
    """A copy of examples/paper_ellipse_python.toml whose factory is ROGUE (in tmp_path)."""
    examples = Path(__file__).resolve().parents[1] / "examples"
    code = ROGUE.format(example=str(examples / "paper_ellipse.py"), action=action, part=part,
                        after=after, module_code=module_code)  # fmt: skip
    (tmp_path / "rogue.py").write_text(code)
    text = (examples / "paper_ellipse_python.toml").read_text()
    scenario = tmp_path / "rogue.toml"
    scenario.write_text(text.replace('"paper_ellipse.py:ellipse"', '"rogue.py:rogue"'))
    return scenario
