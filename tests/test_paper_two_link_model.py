"""The paper's two-link arm: urdf/paper_two_link.urdf against docs/example.md (#geometry to
#regressor).

The closed forms below are written independently of the package, from docs/example.md#model: the
nominal
model is 4/5 of the physical one and the uncertainty ΔM = ¼M*, ΔC = ¼C*, ΔF = (1/5)(gravity),
so M* + ΔM, C* + ΔC and F* + ΔF (friction aside) are the physical M, C, g of the URDF.
"""

from __future__ import annotations

import numpy as np
import pytest

from holoforce.exceptions import DimensionError, NonFiniteError, ParameterizationError
from holoforce.models import PaperTwoLinkParameterization, paper_theta
from holoforce.robot import Robot
from holoforce.robot.parameters import StandardParameterization

G = 9.81
N_STATES = 100


def theta_inertial(l1: float = 1.0, m1: float = 2.0, m2: float = 1.0) -> np.ndarray:
    """θ1..θ4 of docs/example.md#model (l2 = 1)."""
    return np.array([(m1 + m2) * l1**2 + m2, m2 * l1, m2, (m1 + m2) * l1])


def M_star(q, th):
    c2 = np.cos(q[1])
    return 0.8 * np.array(
        [[th[0] + 2 * th[1] * c2, th[2] + th[1] * c2], [th[2] + th[1] * c2, th[2]]]
    )


def C_star(q, dq, th):
    s2 = np.sin(q[1])
    return 0.8 * np.array(
        [[-th[1] * dq[1] * s2, -th[1] * (dq[0] + dq[1]) * s2], [th[1] * dq[0] * s2, 0.0]]
    )


def gravity_part(q, th):
    c1, c12 = np.cos(q[0]), np.cos(q[0] + q[1])
    return np.array([th[3] * G * c1 + th[2] * G * c12, th[2] * G * c12])


def M_phys(q, th):
    return M_star(q, th) + 0.25 * M_star(q, th)  # M* + ΔM


def C_phys(q, dq, th):
    return C_star(q, dq, th) + 0.25 * C_star(q, dq, th)  # C* + ΔC


def g_phys(q, th):
    return 0.8 * gravity_part(q, th) + 0.2 * gravity_part(q, th)  # F* + ΔF without friction


@pytest.fixture(scope="module")
def arm() -> Robot:
    return Robot.load("paper_two_link")


@pytest.fixture(scope="module")
def states():
    rng = np.random.default_rng(20040)
    q = rng.uniform(-np.pi, np.pi, (N_STATES, 2))
    dq, u, du = (rng.normal(0.0, 2.0, (N_STATES, 2)) for _ in range(3))
    return list(zip(q, dq, u, du, strict=True))


def test_urdf_dynamics_are_the_papers_physical_arm(arm, states):
    th = theta_inertial()
    for q, dq, _, _ in states:
        np.testing.assert_allclose(arm.mass_matrix(q), M_phys(q, th), rtol=0, atol=1e-10)
        np.testing.assert_allclose(
            arm.coriolis_matrix(q, dq), C_phys(q, dq, th), rtol=0, atol=1e-10
        )
        np.testing.assert_allclose(
            arm.coriolis_matrix(q, dq) @ dq, C_phys(q, dq, th) @ dq, rtol=0, atol=1e-10
        )
        np.testing.assert_allclose(arm.gravity(q), g_phys(q, th), rtol=0, atol=1e-10)


def test_urdf_has_no_friction_and_default_gravity(arm):
    np.testing.assert_array_equal(arm.model.damping, 0.0)
    np.testing.assert_array_equal(arm.model.friction, 0.0)
    np.testing.assert_array_equal(arm.model.armature, 0.0)
    np.testing.assert_array_equal(arm.model.gravity.linear, [0.0, 0.0, -G])


def test_urdf_kinematics_map_paper_xy_to_world_xz(arm, states):
    for q, _, _, _ in states[:20]:
        x = np.cos(q[0]) + np.cos(q[0] + q[1])
        y = np.sin(q[0]) + np.sin(q[0] + q[1])
        np.testing.assert_allclose(arm.frame_position(q, "ee"), [x, 0.0, y], rtol=0, atol=1e-12)
        Jq = np.array(
            [
                [-np.sin(q[0]) - np.sin(q[0] + q[1]), -np.sin(q[0] + q[1])],
                [np.cos(q[0]) + np.cos(q[0] + q[1]), np.cos(q[0] + q[1])],
            ]
        )
        J = arm.frame_jacobian(q, "ee")
        np.testing.assert_allclose(J[[0, 2]], Jq, rtol=0, atol=1e-12)
        np.testing.assert_allclose(J[1], 0.0, atol=1e-12)


def test_urdf_masses_are_points_at_the_link_ends(arm):
    for jid, mass in ((1, 2.0), (2, 1.0)):
        inertia = arm.model.inertias[jid]
        assert inertia.mass == mass
        np.testing.assert_array_equal(inertia.lever, [1.0, 0.0, 0.0])
        np.testing.assert_array_equal(inertia.inertia, np.zeros((3, 3)))


def test_urdf_has_visual_geometry(arm):
    assert len(arm.visual_model.geometryObjects) >= 4


def test_paper_theta_values():
    np.testing.assert_allclose(paper_theta(), [4.0, 1.0, 1.0, 3.0, 0.2, 0.5], rtol=0, atol=1e-15)
    np.testing.assert_allclose(
        paper_theta(l1=0.95), [3.7075, 0.95, 1.0, 2.85, 0.2, 0.5], rtol=0, atol=1e-14
    )
    np.testing.assert_allclose(paper_theta(m2=1.5)[:4], theta_inertial(m2=1.5), rtol=0, atol=0)


def test_paper_regressor_at_kappa_one_equals_the_standard_one(arm, states):
    paper = PaperTwoLinkParameterization(kappa=1.0)
    standard = StandardParameterization(arm, friction="none")
    th_paper, th_std = paper_theta(viscous=0.0, coulomb=0.0), standard.parameters()
    for state in states:
        np.testing.assert_allclose(
            paper.regressor(*state) @ th_paper,
            standard.regressor(*state) @ th_std,
            rtol=0,
            atol=1e-10,
        )


def test_paper_regressor_at_kappa_08_is_08_of_the_inertial_part(arm, states):
    nominal = PaperTwoLinkParameterization()  # κ = 0.8
    assert nominal.kappa == 0.8
    standard = StandardParameterization(arm, friction="none")
    th_std = standard.parameters()
    th = paper_theta()  # with θ5 = 0.2, θ6 = 0.5
    for q, dq, u, du in states:
        Y = nominal.regressor(q, dq, u, du)
        np.testing.assert_allclose(
            Y[:, :4] @ th[:4], 0.8 * (standard.regressor(q, dq, u, du) @ th_std), rtol=0, atol=1e-10
        )
        np.testing.assert_allclose(
            Y @ th,
            M_star(q, th) @ du
            + C_star(q, dq, th) @ u
            + 0.8 * gravity_part(q, th)
            + th[4] * dq
            + th[5] * np.sign(dq),
            rtol=0,
            atol=1e-10,
        )
        np.testing.assert_array_equal(Y[:, 4], dq)
        np.testing.assert_array_equal(Y[:, 5], np.sign(dq))


def test_paper_regressor_columns_match_section_3_3():
    q, dq, u, du = np.array([0.3, -1.1]), np.array([0.7, 0.0]), np.array([-0.4, 1.3]), [2.0, 0.5]
    k, g = 0.8, 9.81
    c1, c2, s2, c12 = np.cos(q[0]), np.cos(q[1]), np.sin(q[1]), np.cos(q.sum())
    expected = np.array(
        [
            [
                k * du[0],
                k * (2 * c2 * du[0] + c2 * du[1] - s2 * dq[1] * u[0] - s2 * (dq[0] + dq[1]) * u[1]),
                k * (du[1] + g * c12),
                k * g * c1,
                dq[0],
                1.0,
            ],
            [
                0.0,
                k * (c2 * du[0] + s2 * dq[0] * u[0]),
                k * (du[0] + du[1] + g * c12),
                0.0,
                0.0,
                0.0,
            ],
        ]
    )
    Y = PaperTwoLinkParameterization(kappa=k, g=g).regressor(q, dq, u, du)
    np.testing.assert_allclose(Y, expected, rtol=0, atol=1e-14)  # sign(0) = 0 in the last column


def test_paper_parameterization_metadata():
    p = PaperTwoLinkParameterization(theta=paper_theta(l1=0.95))
    assert p.size == 6
    assert p.names == ("theta1", "theta2", "theta3", "theta4", "theta5", "theta6")
    np.testing.assert_allclose(p.parameters(), paper_theta(l1=0.95))
    np.testing.assert_allclose(PaperTwoLinkParameterization().parameters(), paper_theta())


@pytest.mark.parametrize(
    ("args", "error", "word"),
    [
        (([0.1], [0, 0], [0, 0], [0, 0]), DimensionError, "q"),
        (([0.1, 0.2], [0, 0, 0], [0, 0], [0, 0]), DimensionError, "dq"),
        (([0.1, 0.2], [0, 0], [np.nan, 0], [0, 0]), NonFiniteError, "u"),
        (([0.1, 0.2], [0, 0], [0, 0], [0, np.inf]), NonFiniteError, "du"),
    ],
)
def test_paper_regressor_rejects_bad_input(args, error, word):
    with pytest.raises(error, match=rf"^{word} "):
        PaperTwoLinkParameterization().regressor(*args)


def test_paper_parameterization_rejects_bad_arguments():
    with pytest.raises(NonFiniteError):
        PaperTwoLinkParameterization(kappa=np.nan)
    with pytest.raises(DimensionError, match="theta"):
        PaperTwoLinkParameterization(theta=[1.0, 2.0])


def test_paper_regressor_with_a_coulomb_band():
    """ε > 0: Y[:, 6] = sat(q̇/ε) = clip(q̇/ε, −1, 1); every other column and θ as at ε = 0."""
    band = 1e-3
    plain, banded = PaperTwoLinkParameterization(), PaperTwoLinkParameterization(coulomb_band=band)
    assert plain.coulomb_band == 0.0 and banded.coulomb_band == band
    np.testing.assert_array_equal(banded.parameters(), plain.parameters())
    q, u, du = np.array([0.3, -1.1]), np.array([0.4, 0.2]), np.array([-0.5, 1.3])
    for dq in ([0.0, -0.0], [1e-20, -1e-20], [4e-4, -9e-4], [1e-3, -2e-3], [0.7, -3.0]):
        dq = np.array(dq)
        Y, Y0 = banded.regressor(q, dq, u, du), plain.regressor(q, dq, u, du)
        np.testing.assert_array_equal(Y[:, :5], Y0[:, :5])
        np.testing.assert_array_equal(Y0[:, 5], np.sign(dq))
        np.testing.assert_array_equal(Y[:, 5], np.clip(dq / band, -1.0, 1.0))
    assert PaperTwoLinkParameterization(coulomb_band=0).regressor(q, [1e-20, 0], u, du)[0, 5] == 1


@pytest.mark.parametrize("band", [-1.0, np.nan, "1e-3"])
def test_paper_parameterization_rejects_a_bad_band(band):
    with pytest.raises(ParameterizationError, match=r"^coulomb_band must be"):
        PaperTwoLinkParameterization(coulomb_band=band)
