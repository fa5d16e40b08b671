"""Regressors (Property 4): Y θ = M u̇ + C u + g + f for the standard, base and custom forms."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from holoforce.exceptions import (
    DimensionError,
    NonFiniteError,
    ParameterizationError,
)
from holoforce.models import PaperTwoLinkParameterization, paper_theta
from holoforce.robot import Configuration, Robot
from holoforce.robot.parameters import (
    INERTIAL_NAMES,
    BaseParameterization,
    CustomParameterization,
    StandardParameterization,
    check_coulomb_band,
    coulomb_column,
    coulomb_columns,
)

ROBOTS = ("panda", "ur5", "paper_two_link")


@pytest.fixture(scope="module")
def bases(robots) -> dict[str, BaseParameterization]:
    return {name: BaseParameterization(robots[name].parameterization) for name in ROBOTS}


def random_states(robot: Robot, n: int, seed: int):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        q = robot.random_configuration(rng)
        dq, u, du = rng.normal(0.0, 1.5, (3, robot.nv))
        out.append((q, dq, u, du))
    return out


def reference_torque(robot: Robot, q, dq, u, du, friction: bool = True) -> np.ndarray:
    """M(q) u̇ + C(q, q̇) u + g(q) (+ F_v q̇ + F_c sign q̇) from Pinocchio's separate algorithms."""
    tau = robot.mass_matrix(q) @ du + robot.coriolis_matrix(q, dq) @ u + robot.gravity(q)
    if friction:
        tau += robot.model.damping * dq + robot.model.friction * np.sign(dq)
    return tau


def pinocchio_polarisation(robot: Robot, q, dq, u, du) -> np.ndarray:
    """¼[R(q, q̇+u, 2u̇) − R(q, q̇−u, −2u̇)] + R(q, 0, 0) with Pinocchio's RNEA regressor."""
    m, d = robot.model, robot.model.createData()
    R = pin.computeJointTorqueRegressor
    z = np.zeros(robot.nv)
    first = R(m, d, q, dq + u, 2 * du).copy()
    second = R(m, d, q, dq - u, -2 * du).copy()
    return 0.25 * (first - second) + R(m, d, q, z, z).copy()


# --- standard parameters -------------------------------------------------------------------


@pytest.mark.parametrize("name", ROBOTS)
def test_standard_regressor_reproduces_the_dynamics(robots, name):
    robot = robots[name]
    theta = robot.parameters()
    for state in random_states(robot, 25, seed=1):
        np.testing.assert_allclose(
            robot.regressor(*state) @ theta, reference_torque(robot, *state), rtol=0, atol=1e-10
        )


@pytest.mark.parametrize("name", ROBOTS)
def test_standard_regressor_equals_the_three_call_polarisation(robots, name):
    robot = robots[name]
    p = StandardParameterization(robot, friction="none")
    for state in random_states(robot, 10, seed=2):
        np.testing.assert_allclose(
            p.regressor(*state), pinocchio_polarisation(robot, *state), rtol=0, atol=1e-10
        )


@pytest.mark.parametrize("name", ROBOTS)
def test_inertial_columns_are_symmetric_in_velocity_and_u(robots, name):
    """C(q, a) b = C(q, b) a column by column: the Coriolis part is the symmetric bilinear form."""
    robot = robots[name]
    p = StandardParameterization(robot, friction="none")
    for q, a, b, du in random_states(robot, 10, seed=3):
        np.testing.assert_allclose(p.regressor(q, a, b, du), p.regressor(q, b, a, du), atol=1e-10)


@pytest.mark.parametrize("friction", ["joint", "shared", "none"])
@pytest.mark.parametrize("armature", [False, True])
def test_friction_and_armature_options(robots, friction, armature):
    robot = Robot(pin.Model(robots["panda"].model), name="panda_with_armature")
    robot.model.armature = np.linspace(0.1, 0.7, robot.nv)
    p = StandardParameterization(robot, friction=friction, armature=armature)
    extra = {"joint": 2 * robot.nv, "shared": 2, "none": 0}[friction] + armature * robot.nv
    assert p.size == 10 * robot.nv + extra == len(p.names) == len(set(p.names))
    theta = p.parameters()
    assert theta.shape == (p.size,)
    for q, dq, u, du in random_states(robot, 5, seed=4):
        Y = p.regressor(q, dq, u, du)
        assert Y.shape == (robot.nv, p.size)
        expected = reference_torque(robot, q, dq, u, du, friction=friction != "none")
        if not armature:  # Pinocchio's M includes the armature; these columns do not
            expected -= robot.model.armature * du
        np.testing.assert_allclose(Y @ theta, expected, rtol=0, atol=1e-10)
        start = 10 * robot.nv
        if friction == "joint":
            np.testing.assert_array_equal(Y[:, start : start + robot.nv], np.diag(dq))
            np.testing.assert_array_equal(
                Y[:, start + robot.nv : start + 2 * robot.nv], np.diag(np.sign(dq))
            )
        elif friction == "shared":
            np.testing.assert_array_equal(Y[:, start], dq)
            np.testing.assert_array_equal(Y[:, start + 1], np.sign(dq))
        if armature:
            np.testing.assert_array_equal(Y[:, -robot.nv :], np.diag(du))


def test_standard_parameters_are_pinocchios(robots):
    robot = robots["panda"]
    theta = robot.parameters()
    for j in range(1, robot.model.njoints):
        np.testing.assert_array_equal(
            theta[10 * (j - 1) : 10 * j], robot.model.inertias[j].toDynamicParameters()
        )
    np.testing.assert_array_equal(theta[70:77], robot.model.damping)
    np.testing.assert_array_equal(theta[77:84], robot.model.friction)
    names = robot.parameterization.names
    assert names[:10] == tuple(f"panda_joint1.{p}" for p in INERTIAL_NAMES)
    assert names[70] == "panda_joint1.fv" and names[77] == "panda_joint1.fc"


def test_robot_regressor_delegates_to_a_cached_standard_parameterization(robots):
    robot = robots["ur5"]
    assert robot.parameterization is robot.parameterization
    assert robot.parameterization.friction == "joint"
    state = random_states(robot, 1, seed=5)[0]
    explicit = StandardParameterization(robot, friction="joint")
    np.testing.assert_array_equal(robot.regressor(*state), explicit.regressor(*state))
    np.testing.assert_array_equal(robot.parameters(), explicit.parameters())


def test_regressor_returns_a_fresh_array(robots):
    robot = robots["panda"]
    s1, s2 = random_states(robot, 2, seed=6)
    Y1 = robot.regressor(*s1)
    kept = Y1.copy()
    Y2 = robot.regressor(*s2)
    np.testing.assert_array_equal(Y1, kept)
    assert not np.shares_memory(Y1, Y2)


def test_regressor_does_not_disturb_configuration_kinematics(robots):
    robot = robots["panda"]
    q, dq, u, du = random_states(robot, 1, seed=7)[0]
    conf = Configuration(robot, q)
    expected = robot.frame_position(q, "panda_hand")
    conf = Configuration(robot, q)
    robot.regressor(robot.random_configuration(np.random.default_rng(0)), dq, u, du)
    np.testing.assert_array_equal(conf.frame_position("panda_hand"), expected)


def test_regressor_accepts_lists(robots):
    robot = robots["paper_two_link"]
    np.testing.assert_array_equal(
        robot.regressor([0.1, 0.2], [0.3, -0.4], [1.0, 2.0], [0.0, 1.0]),
        robot.regressor(*(np.array(x) for x in ([0.1, 0.2], [0.3, -0.4], [1.0, 2.0], [0, 1.0]))),
    )


@pytest.mark.parametrize("position", range(4))
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_regressor_rejects_non_finite_input_naming_it(robots, position, bad):
    robot = robots["panda"]
    state = [np.array(x) for x in random_states(robot, 1, seed=8)[0]]
    state[position][3] = bad
    name = ("q", "dq", "u", "du")[position]
    with pytest.raises(NonFiniteError, match=rf"^{name} contains NaN or infinity"):
        robot.regressor(*state)


@pytest.mark.parametrize("position", range(4))
def test_regressor_rejects_wrong_sizes_naming_the_argument(robots, position):
    robot = robots["panda"]
    state = list(random_states(robot, 1, seed=9)[0])
    state[position] = np.zeros(6)
    name = ("q", "dq", "u", "du")[position]
    with pytest.raises(DimensionError, match=rf"^{name} must have shape \(7,\), got shape \(6,\)"):
        robot.regressor(*state)


# --- the Coulomb band: sat(q̇/ε) in place of sign(q̇) -----------------------------------------

#: Velocities inside (|q̇| < ε), at the edge of and outside the band ε = 1e-3, at round-off
#: (a joint at rest) and exactly 0 (both signs).
BAND = 1e-3
VELOCITIES = np.array([0.0, -0.0, 1e-20, -1e-20, 3e-4, -7e-4, 1e-3, -1e-3, 2e-3, -1.5, 4.0])


def test_coulomb_columns_are_the_saturation_inside_the_band_and_the_sign_outside():
    got = coulomb_columns(VELOCITIES, BAND)
    inside = np.abs(VELOCITIES) < BAND
    np.testing.assert_array_equal(got[inside], VELOCITIES[inside] / BAND)
    np.testing.assert_array_equal(got[~inside], np.sign(VELOCITIES[~inside]))
    assert abs(got[2]) < 1e-16 and got[3] == -got[2]  # round-off stays round-off, not ±1
    assert [coulomb_column(v, BAND) for v in VELOCITIES.tolist()] == got.tolist()
    # the band 0 is sign(q̇) itself, sign(0) = 0
    np.testing.assert_array_equal(coulomb_columns(VELOCITIES, 0.0), np.sign(VELOCITIES))
    assert [coulomb_column(v, 0.0) for v in VELOCITIES.tolist()] == np.sign(VELOCITIES).tolist()


def test_coulomb_columns_are_continuous_in_the_velocity():
    """|sat(a/ε) − sat(b/ε)| ≤ |a − b|/ε (plus the two divisions' rounding): a round-off
    change of q̇ moves the column by round-off."""
    rng = np.random.default_rng(12)
    a = BAND * rng.uniform(-3.0, 3.0, 200)
    b = a + 1e-15 * rng.standard_normal(200)
    jump = np.abs(coulomb_columns(a, BAND) - coulomb_columns(b, BAND))
    assert np.all(jump <= np.abs(a - b) / BAND + 2 * np.finfo(float).eps)
    assert np.max(jump) > 0.0  # inside the band the column moves (sign would not, or by 2)


@pytest.mark.parametrize("friction", ["joint", "shared"])
def test_the_band_replaces_the_coulomb_columns_only(robots, friction):
    """Y θ = M u̇ + C u + g + F_v q̇ + F_c sat(q̇/ε); every other column is Y of ε = 0."""
    robot = robots["ur5"]
    plain = StandardParameterization(robot, friction=friction)
    banded = StandardParameterization(robot, friction=friction, coulomb_band=BAND)
    assert banded.coulomb_band == BAND and plain.coulomb_band == 0.0
    assert banded.names == plain.names
    np.testing.assert_array_equal(banded.parameters(), plain.parameters())
    theta = banded.parameters()
    start, nv = 10 * robot.nv, robot.nv
    coulomb = slice(start + nv, start + 2 * nv) if friction == "joint" else slice(start + 1, None)
    for k, (q, dq, u, du) in enumerate(random_states(robot, 4, seed=13)):
        dq[:5] = VELOCITIES[2 * k : 2 * k + 5]  # inside, at the edge, outside, at 0
        Y, Y0 = banded.regressor(q, dq, u, du), plain.regressor(q, dq, u, du)
        sat = coulomb_columns(dq, BAND)
        if friction == "joint":
            np.testing.assert_array_equal(Y[:, coulomb], np.diag(sat))
        else:
            np.testing.assert_array_equal(Y[:, coulomb][:, 0], sat)
        rest = np.ones(Y.shape[1], bool)
        rest[coulomb] = False
        np.testing.assert_array_equal(Y[:, rest], Y0[:, rest])
        expected = reference_torque(robot, q, dq, u, du, friction=False)
        expected += robot.model.damping * dq + robot.model.friction * sat
        np.testing.assert_allclose(Y @ theta, expected, rtol=0, atol=1e-10)


def test_the_band_zero_is_the_sign_regressor_bit_for_bit(robots):
    robot = robots["panda"]
    default = StandardParameterization(robot)
    zero = StandardParameterization(robot, coulomb_band=0)
    for q, dq, u, du in random_states(robot, 3, seed=14):
        dq[:4] = [0.0, 1e-20, -1e-20, 5e-4]
        np.testing.assert_array_equal(zero.regressor(q, dq, u, du), default.regressor(q, dq, u, du))


def test_the_base_columns_of_a_banded_regressor(robots):
    """The base parameterisation keeps the Coulomb columns (sat(q̇/ε) is no combination of
    the others) and reproduces the full banded Y θ."""
    robot = robots["ur5"]
    banded = StandardParameterization(robot, coulomb_band=BAND)
    base = BaseParameterization(banded)
    fc = [banded.names.index(f"{d}.fc") for d in ("shoulder_pan_joint", "wrist_3_joint")]
    assert set(fc) <= set(base.independent.tolist())
    theta = banded.parameters()
    for q, dq, u, du in random_states(robot, 3, seed=15):
        dq[0] = 2e-4
        np.testing.assert_allclose(
            base.regressor(q, dq, u, du) @ base.parameters(),
            banded.regressor(q, dq, u, du) @ theta,
            rtol=0,
            atol=1e-10,
        )


@pytest.mark.parametrize(
    ("band", "words"),
    [
        (-1e-3, "a finite number >= 0"),
        (np.nan, "a finite number >= 0"),
        (np.inf, "a finite number >= 0"),
        ("0.001", "a number >= 0"),
        (True, "a number >= 0"),
        (None, "a number >= 0"),
    ],
)
def test_the_band_is_checked_at_construction(robots, band, words):
    with pytest.raises(ParameterizationError, match=rf"^coulomb_band must be {words}"):
        StandardParameterization(robots["paper_two_link"], coulomb_band=band)
    with pytest.raises(ParameterizationError, match=rf"^coulomb_band must be {words}"):
        check_coulomb_band(band)


def test_the_band_accepts_integers_and_numpy_floats():
    assert check_coulomb_band(0) == 0.0 and type(check_coulomb_band(0)) is float
    assert check_coulomb_band(np.float32(0.5)) == 0.5


def test_unknown_friction_model_lists_the_valid_ones(robots):
    with pytest.raises(ParameterizationError, match="'joint', 'none', 'shared'"):
        StandardParameterization(robots["paper_two_link"], friction="coulomb")


def test_shared_friction_needs_equal_joint_values(robots):
    robot = Robot(pin.Model(robots["paper_two_link"].model), name="unequal")
    robot.model.damping = np.array([0.1, 0.2])
    p = StandardParameterization(robot, friction="shared")
    with pytest.raises(ParameterizationError, match=r"equal joint damping.*friction='joint'"):
        p.parameters()


# --- base parameters -----------------------------------------------------------------------


@pytest.mark.parametrize("name", ROBOTS)
def test_base_regressor_reproduces_the_full_one(robots, bases, name):
    robot, base = robots[name], bases[name]
    theta = robot.parameters()
    theta_b = base.parameters()
    arbitrary = np.random.default_rng(10).normal(size=robot.parameterization.size)
    arbitrary_b = base.to_base(arbitrary)
    for state in random_states(robot, 10, seed=11):  # not the states the QR saw
        Y = robot.regressor(*state)
        Yb = base.regressor(*state)
        np.testing.assert_array_equal(Yb, Y[:, base.independent])
        np.testing.assert_allclose(Yb @ theta_b, Y @ theta, rtol=0, atol=1e-10)
        np.testing.assert_allclose(Yb @ arbitrary_b, Y @ arbitrary, rtol=0, atol=1e-9)


@pytest.mark.parametrize("name", ROBOTS)
def test_base_columns_are_independent(robots, bases, name):
    robot, base = robots[name], bases[name]
    W = np.vstack([base.regressor(*s) for s in random_states(robot, 40, seed=12)])
    assert np.linalg.matrix_rank(W) == base.size
    assert base.size < robot.parameterization.size
    assert len(base.names) == base.size
    assert sorted([*base.independent, *base.dependent]) == list(range(robot.parameterization.size))


def test_base_parameters_of_the_paper_arm(robots, bases):
    """Planar 2R arm with gravity in its plane: ZZ1R, MX1R, MY1R, ZZ2, MX2, MY2 + 4 friction."""
    base = bases["paper_two_link"]
    assert base.size == 10
    assert sum(".f" in n for n in base.names) == 4
    expressions = base.expressions()
    assert len(expressions) == 10 and all(isinstance(e, str) for e in expressions)


def test_base_parameterization_is_reproducible(robots):
    p = robots["paper_two_link"].parameterization
    a, b = BaseParameterization(p, seed=3), BaseParameterization(p, rng=np.random.default_rng(3))
    np.testing.assert_array_equal(a.independent, b.independent)
    np.testing.assert_array_equal(a.beta, b.beta)


def test_base_of_the_paper_regressor():
    """The six paper parameters are already independent (at l1 = 1)."""
    paper = PaperTwoLinkParameterization()
    base = BaseParameterization(paper)
    assert base.size == 6
    np.testing.assert_allclose(base.parameters(), paper_theta(), rtol=0, atol=1e-12)


def test_to_base_checks_its_argument(bases):
    with pytest.raises(DimensionError, match="theta"):
        bases["paper_two_link"].to_base(np.zeros(3))


def test_base_rejects_zero_samples(robots):
    with pytest.raises(ParameterizationError, match="n_samples"):
        BaseParameterization(robots["paper_two_link"].parameterization, n_samples=0)


# --- custom parameterisation ---------------------------------------------------------------


def test_custom_parameterization_wraps_a_function_and_calls_it_once():
    paper = PaperTwoLinkParameterization(kappa=1.0)
    calls = []

    def fn(q, dq, u, du):
        calls.append(1)
        return paper.regressor(q, dq, u, du)

    custom = CustomParameterization(fn, paper_theta(), nv=2)
    assert len(calls) == 1
    assert custom.names == tuple(f"theta{k}" for k in range(1, 7))
    np.testing.assert_array_equal(custom.parameters(), paper_theta())
    state = (np.array([0.1, 0.2]), np.array([0.3, 0.4]), np.array([0.5, 0.6]), np.ones(2))
    np.testing.assert_array_equal(custom.regressor(*state), paper.regressor(*state))
    with pytest.raises(DimensionError, match="dq"):
        custom.regressor(state[0], np.zeros(3), state[2], state[3])


def test_custom_parameterization_validates_at_construction():
    def fn(q, dq, u, du):
        return np.zeros((2, 3))

    with pytest.raises(DimensionError, match=r"returned shape \(2, 3\), expected .* \(2, 4\)"):
        CustomParameterization(fn, np.ones(4), nv=2)
    with pytest.raises(DimensionError, match="2 names for 3 parameters"):
        CustomParameterization(fn, np.ones(3), names=["a", "b"], nv=2)
    with pytest.raises(ParameterizationError, match="not unique"):
        CustomParameterization(fn, np.ones(3), names=["a", "b", "a"], nv=2)
    with pytest.raises(NonFiniteError, match="theta"):
        CustomParameterization(fn, [1.0, np.nan, 0.0], nv=2)
    with pytest.raises(ParameterizationError, match="callable"):
        CustomParameterization("not a function", np.ones(3), nv=2)
    with pytest.raises(NonFiniteError, match="NaN"):
        CustomParameterization(lambda *a: np.full((2, 3), np.nan), np.ones(3), nv=2)
