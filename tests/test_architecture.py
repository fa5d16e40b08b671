"""The layers import one way:
robot ← constraints ← reference ← control ← scenario ← simulation ← outputs ← cli."""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "holoforce"

#: Each layer and the holoforce subpackages it must never import.
FORBIDDEN = {
    "robot": {"constraints", "reference", "control", "scenario", "simulation", "outputs", "cli",
              "sweep"},
    "models": {"constraints", "reference", "control", "scenario", "simulation", "outputs", "cli",
               "sweep"},
    "constraints": {"reference", "control", "scenario", "simulation", "outputs", "cli", "sweep"},
    "reference": {"control", "scenario", "simulation", "outputs", "cli", "sweep"},
    "control": {"scenario", "simulation", "outputs", "cli", "sweep"},
    "scenario": {"simulation", "outputs", "cli", "sweep"},
    "simulation": {"outputs", "cli", "sweep"},
    "outputs": {"cli", "sweep"},
    "sweep": {"cli"},
    "tuning": {"cli"},
}  # fmt: skip

#: The only upward imports, each inside one function body (never at module level), with why:
#: ``Log.plot`` forwards to the figures of outputs/plots.py (a convenience of the notebook
#: route; the log itself needs nothing of outputs).
LAZY_UPWARD = {("simulation/log.py", "Log.plot"): {"outputs"}}


def _holoforce_imports(path: Path, outside: str | None = None) -> set[str]:
    """Top-level holoforce subpackages imported by a module (absolute or relative); with
    ``outside`` (``"Class.method"``), not counting the imports inside that function."""
    tree = ast.parse(path.read_text())
    rel = path.relative_to(PACKAGE).parts
    skip = {id(n) for n in _function_imports(tree, outside)} if outside else set()
    found = set()
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.Import):
            for alias in node.names:
                parts = alias.name.split(".")
                if parts[0] == "holoforce" and len(parts) > 1:
                    found.add(parts[1])
        elif isinstance(node, ast.ImportFrom):
            if node.level == 0 and node.module and node.module.startswith("holoforce."):
                found.add(node.module.split(".")[1])
            elif node.level > 0:
                base = list(rel[:-1])[: len(rel) - node.level]
                target = [*base, *(node.module.split(".") if node.module else [])]
                if target:
                    found.add(target[0])
                else:
                    found.update(alias.name for alias in node.names)
    return found


def _function_imports(tree: ast.AST, qualname: str) -> list[ast.AST]:
    """The import statements inside the function ``Class.method`` (or ``function``)."""
    node = tree
    for part in qualname.split("."):
        node = next(
            n for n in ast.iter_child_nodes(node)
            if isinstance(n, ast.ClassDef | ast.FunctionDef) and n.name == part
        )  # fmt: skip
    return [n for n in ast.walk(node) if isinstance(n, ast.Import | ast.ImportFrom)]


MODULES = sorted(p for p in PACKAGE.rglob("*.py") if p.relative_to(PACKAGE).parts[0] in FORBIDDEN)


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_layers_import_one_way(path):
    layer = path.relative_to(PACKAGE).parts[0]
    rel = path.relative_to(PACKAGE).as_posix()
    bad = _holoforce_imports(path) & FORBIDDEN[layer]
    for (file, function), layers in LAZY_UPWARD.items():
        if file == rel:  # the allowed upward import counts everywhere but in that function
            bad = _holoforce_imports(path, outside=function) & FORBIDDEN[layer]
            assert layers & _holoforce_imports(path), f"{rel}: drop it from LAZY_UPWARD"
    assert not bad, f"{rel} ({layer}) imports {sorted(bad)}"


def test_the_checker_sees_a_violation(tmp_path):
    fake = PACKAGE / "control" / "_fake_probe.py"
    fake.write_text("from ..simulation import plant\n")
    try:
        assert "simulation" in _holoforce_imports(fake)
    finally:
        fake.unlink()


def test_an_upward_import_counts_outside_its_allowed_function():
    fake = PACKAGE / "simulation" / "_fake_probe.py"
    inside = "class Log:\n    def plot(self):\n        from ..outputs import plots\n"
    try:
        fake.write_text(inside)
        assert _holoforce_imports(fake, outside="Log.plot") == set()
        fake.write_text("from ..outputs import hooks\n" + inside)
        assert _holoforce_imports(fake, outside="Log.plot") == {"outputs"}
    finally:
        fake.unlink()
