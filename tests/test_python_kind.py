"""kind = "python": a user's factory function, every bad-factory error, and the ellipse example."""

import shutil
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from ellipse_example import EXAMPLE, PARAMS, ellipse_table

from holoforce.constraints import (
    CustomConstraint,
    UncertainConstraint,
    build_constraint,
    check_definition,
    load_constraint,
)
from holoforce.exceptions import ConstraintDefinitionError


@pytest.fixture
def folder(tmp_path):
    shutil.copy(EXAMPLE, tmp_path / "ell.py")
    return tmp_path


def _toml(folder, factory="ell.py:ellipse", extra=""):
    lines = [f'kind = "python"\nfactory = "{factory}"\n{extra}\n[params]']
    lines += [f"{k} = {v}" for k, v in PARAMS.items()]
    path = folder / "c.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


def test_a_factory_file_relative_to_the_toml_builds_and_rebuilds_anywhere(
    paper, folder, monkeypatch
):
    modules, path_before = set(sys.modules), list(sys.path)
    uc = load_constraint(_toml(folder), paper)
    assert isinstance(uc, UncertainConstraint) and uc.meta["kind"] == "python"
    assert set(sys.modules) == modules and sys.path == path_before  # nothing kept
    factory = uc.meta["definition"]["factory"]
    assert factory == f"{(folder / 'ell.py').resolve()}:ellipse"
    monkeypatch.chdir(folder.parent)  # the normalised copy needs no folder
    again = build_constraint(uc.meta["definition"], paper)
    q = np.array([0.7, 1.6])
    np.testing.assert_array_equal(again.true.value(q, 0.0), uc.true.value(q, 0.0))
    assert check_definition(uc.meta["definition"]) == uc.meta["definition"]
    # nominal and true differ by the ellipses' centre and semi-axes
    assert abs(uc.delta_phi(q, 0.0)[0]) > 1e-3
    assert uc.nominal.frame == "ee" and uc.nominal.surface(0.0) is None


def test_inline_definition_with_base_dir_and_the_true_robot(paper, folder):
    table = {"kind": "python", "factory": "ell.py:ellipse", "params": PARAMS,
             "uncertainty": {"robot": {"link_lengths": {"joint2": 0.95}}}}  # fmt: skip
    checked = check_definition(table, base_dir=folder)
    assert Path(checked["factory"].rsplit(":", 1)[0]).is_absolute()
    uc = build_constraint(table, paper, base_dir=folder)
    assert uc.nominal.robot is paper and uc.true.robot is not paper  # true_robot passed on
    q = np.array([0.7, 1.6])
    p_true = uc.true.robot.frame_position(q, "ee")
    assert p_true[0] == pytest.approx(0.95 * np.cos(0.7) + np.cos(2.3))


def test_a_constraint_without_uncertainty_lives_on_the_true_robot(paper, tmp_path):
    (tmp_path / "wall.py").write_text(
        "import numpy as np\n"
        "from holoforce.constraints import CustomConstraint\n"
        "def wall(robot, x=1.0):\n"
        "    return CustomConstraint(robot, 1,\n"
        "        lambda q, t: np.array([robot.frame_position(q, 'ee')[0] - x]),\n"
        "        time_invariant=True, frame='ee', reference_q=[0.524, 0.913])\n"
    )
    table = {"kind": "python", "factory": "wall.py:wall", "params": {"x": 1.0}}
    exact = build_constraint(table, paper, base_dir=tmp_path)
    assert exact.true is exact.nominal  # no uncertainty: true = nominal
    short = paper.perturbed(link_lengths={"joint2": 0.95})
    uc = build_constraint(table, paper, true_robot=short, base_dir=tmp_path)
    assert uc.true.robot is short and isinstance(uc.true, CustomConstraint)
    q = np.array([0.6, 0.7])
    assert uc.delta_phi(q, 0.0)[0] == pytest.approx(-0.05 * np.cos(0.6), abs=1e-9)


BAD_FILES = {
    "raises.py": "def f(robot, **kw):\n    raise RuntimeError('the ellipse is too flat')\n",
    "returns.py": "def f(robot):\n    return 42\n",
    "broken.py": "import numpy as np\nx = 1 / 0\ndef f(robot):\n    pass\n",
    "syntax.py": "def f(robot):\n    return (\n",
    "notcallable.py": "f = 3\n",
    "size.py": (
        "import numpy as np\nfrom holoforce.constraints import CustomConstraint\n"
        "def f(robot):\n    return CustomConstraint(robot, 1, lambda q, t: np.zeros(2))\n"
    ),
    "other.py": (
        "import numpy as np\nfrom holoforce.robot import Robot\n"
        "from holoforce.constraints import JointLinearConstraint\n"
        "def f(robot):\n"
        "    return JointLinearConstraint(Robot.load('paper_two_link'), [[1.0, 0.0]])\n"
    ),
    "shape.py": (
        "import numpy as np\nfrom holoforce.constraints import JointLinearConstraint\n"
        "class Wrong(JointLinearConstraint):\n"
        "    def value(self, q, t):\n        return np.zeros(3)\n"
        "def f(robot):\n    return Wrong(robot, [[1.0, 0.0]])\n"
    ),
    "none.py": (
        "from holoforce.constraints import JointLinearConstraint\n"
        "class Forgets(JointLinearConstraint):\n"
        "    def value(self, q, t):\n        q + 1\n"
        "def f(robot):\n    return Forgets(robot, [[1.0, 0.0]])\n"
    ),
    "phi_none.py": (
        "from holoforce.constraints import CustomConstraint\n"
        "def phi(q, t):\n    q + 1\n"
        "def f(robot):\n    return CustomConstraint(robot, 1, phi)\n"
    ),
}


@pytest.mark.parametrize(
    "factory, params, expected",
    [
        ("missing.py:f", {}, r"'factory'.*existing Python file.*missing.py: not found"),
        ("returns.py:g", {}, r"'factory'.*a function of file .*returns.py.*\['f'\].*got 'g'"),
        ("notcallable.py:f", {}, r"'factory'.*a callable FUNCTION.*f = 3"),
        ("broken.py:f", {}, r"importing .*broken.py failed: ZeroDivisionError"),
        ("syntax.py:f", {}, r"importing .*syntax.py failed: SyntaxError"),
        ("raises.py:f", {"a": 1}, r"raised RuntimeError: the ellipse is too flat.*f\(robot, a="),
        ("returns.py:f", {}, r"return a holoforce Constraint or UncertainConstraint.*int: 42"),
        ("size.py:f", {}, r"raised DimensionError.*phi"),
        ("other.py:f", {}, r"on the robot it is given"),
        ("shape.py:f", {}, r"φ of size m = 1 .*got 'φ of shape \(3,\)"),
        ("none.py:f", {}, r"Forgets\.value\(q, t\) of the nominal .*got 'None \(is a return"),
        ("phi_none.py:f", {}, r"raised DimensionError.*phi\(\) at .*phi_none.py:2 returned None"),
        ("returns.py", {}, r"'factory'.*FILE.py:FUNCTION"),
        ("no_such_pkg.mod:f", {}, r"'factory'.*importable module.*no_such_pkg"),
        ("numpy:asarray", {}, r"Constraint or UncertainConstraint.*ndarray"),
    ],
)
def test_bad_factories_fail_clearly(paper, tmp_path, factory, params, expected):
    for name, text in BAD_FILES.items():
        (tmp_path / name).write_text(text)
    table = {"kind": "python", "factory": factory, "params": params}
    with pytest.raises(ConstraintDefinitionError, match=expected) as err:
        build_constraint(table, paper, source=tmp_path / "c.toml", base_dir=tmp_path)
    assert str(tmp_path / "c.toml") in str(err.value)
    if "raised" in expected or "importing" in expected:
        assert err.value.__cause__ is not None  # the user's exception is kept


def test_load_time_checks_before_any_robot(tmp_path):
    (tmp_path / "ok.py").write_text("def f(robot):\n    pass\n")
    ok = {"kind": "python", "factory": "ok.py:f"}
    check_definition(ok, base_dir=tmp_path)  # the function exists: fine without a robot
    for bad, expected in [
        ({**ok, "factory": "gone.py:f"}, "not found"),
        ({**ok, "params": 3}, r"'params'.*a table"),
        ({**ok, "frame": "ee"}, r"unknown key 'frame'"),
        ({**ok, "uncertainty": {"offset": 0.1}}, r"unknown key 'uncertainty.offset'"),
        ({**ok, "params": {"true_robot": 1}}, r"'params.true_robot'"),
        ({"kind": "python"}, r"missing key 'factory'"),
    ]:
        with pytest.raises(ConstraintDefinitionError, match=expected):
            check_definition(bad, base_dir=tmp_path)


# --- the example's φ, A, Ȧ and drift ----------------------------------------------------------


@pytest.fixture(scope="module")
def ellipse(paper):
    return build_constraint(
        ellipse_table(), paper
    )


def test_the_ellipse_derivatives_match_finite_differences(ellipse):
    rng = np.random.default_rng(3)
    h = 1e-6
    for c in (ellipse.nominal, ellipse.true):
        for _ in range(5):
            q, dq = rng.uniform([0.2, 1.0], [1.3, 1.9]), rng.normal(size=2)
            A = c.jacobian(q, 0.0)
            fd = np.array([(c.value(q + h * e, 0.0) - c.value(q - h * e, 0.0)) / (2 * h)
                           for e in np.eye(2)]).T  # fmt: skip
            np.testing.assert_allclose(A, fd, atol=1e-8)
            A_dot = (c.jacobian(q + h * dq, 0.0) - c.jacobian(q - h * dq, 0.0)) / (2 * h)
            np.testing.assert_allclose(c.jacobian_dot(q, dq, 0.0), A_dot, atol=1e-7)
            hh = 1e-4  # φ̈ along q(s) = q + s q̇ with q̈ = 0 is the drift
            second = (c.value(q + hh * dq, 0.0) - 2 * c.value(q, 0.0)
                      + c.value(q - hh * dq, 0.0)) / hh**2  # fmt: skip
            np.testing.assert_allclose(c.drift(q, dq, 0.0), second, atol=1e-6)


def test_the_ellipse_velocity_map_is_tangent(ellipse):
    rng = np.random.default_rng(4)
    for c in (ellipse.nominal, ellipse.true):
        for q1 in rng.uniform(0.3, 1.2, size=6):
            q = c.on_manifold([q1], 0.0)
            st = c.state(q, np.zeros(2), 0.0)
            assert abs(c.value(q, 0.0)[0]) < 1e-10
            np.testing.assert_allclose(st.A @ st.J, 0.0, atol=1e-12)
            p = c.contact_point(q)  # the tip is on its ellipse
            cx, cz = (0.3, 0.2) if c is ellipse.nominal else (0.33, 0.18)
            a, b = (1.5, 1.2) if c is ellipse.nominal else (1.53, 1.17)
            assert ((p[0] - cx) / a) ** 2 + ((p[2] - cz) / b) ** 2 == pytest.approx(1.0)


def test_the_ellipse_closed_loop_converges(tmp_path):
    """1 s of the paper's controller on the ellipse: the example scenario's inline python kind."""
    from holoforce.scenario import load_scenario
    from holoforce.simulation import build_simulation

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the note that q(0) is projected onto the true ellipse
        sim = build_simulation(load_scenario("paper_ellipse_python", {"simulation.duration": 1.0}))
    assert sim.scenario.constraint.definition["kind"] == "python"
    log = sim.run()
    assert np.isfinite(log.q).all() and np.abs(log.phi).max() < 1e-8
    late = log.t >= 0.5
    assert np.abs(log.e_m[late]).max() < 0.02  # rad: the motion error has settled
    assert np.abs(log.lam[late] - log.lam_d[late]).max() < 5.0  # N, λd = 5 + sin t
    assert np.abs(log.e_m[late]).max() < 0.5 * np.abs(log.e_m[log.t < 0.1]).max()
