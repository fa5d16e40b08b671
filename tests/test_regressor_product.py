"""Y θ and Yᵀ W by one recursion (holoforce.robot.regressor_product) against the explicit Y."""

from __future__ import annotations

import numpy as np
import pytest

from holoforce.exceptions import ParameterizationError
from holoforce.models import PaperTwoLinkParameterization
from holoforce.robot import Robot
from holoforce.robot.parameters import BaseParameterization, StandardParameterization
from holoforce.robot.regressor_product import (
    RegressorProducts,
    products_unsupported,
    regressor_product,
)

RTOL = 1e-12

#: (robot, StandardParameterization options): every friction kind, armature, a Coulomb band.
CASES = [
    ("panda", {}),
    ("panda", {"friction": "shared", "armature": True, "coulomb_band": 0.05}),
    ("panda", {"friction": "none"}),
    ("panda", {"friction": "joint", "coulomb_band": 1e-3, "armature": True}),
    ("ur5", {"friction": "none"}),
    ("ur5", {"friction": "shared"}),
    ("paper_two_link", {}),
]


def close(a, b) -> None:
    """|a − b| ≤ RTOL · max(1, max|b|): relative to the quantity's size."""
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape, (a.shape, b.shape)
    scale = max(1.0, float(np.abs(b).max(initial=0.0)))
    assert np.abs(a - b).max(initial=0.0) <= RTOL * scale, np.abs(a - b).max()


def states(param, rng, count: int = 4):
    for _ in range(count):
        q, dq, u, du = param.sample_state(rng)
        yield q, 2.0 * dq, u, du


@pytest.mark.parametrize("base", [False, True], ids=["standard", "base"])
@pytest.mark.parametrize(("name", "options"), CASES)
def test_products_are_the_explicit_regressors(name, options, base):
    """Y θ and Yᵀ W (W with 0, 1 and 3 columns) at random states, θ any vector."""
    standard = StandardParameterization(Robot.load(name), **options)
    param = BaseParameterization(standard) if base else standard
    products = RegressorProducts(param)
    rng = np.random.default_rng(7)
    for q, dq, u, du in states(param, rng):
        Y = param.regressor(q, dq, u, du)
        theta = rng.normal(size=param.size)
        for k in (0, 1, 3):
            W = rng.normal(size=(param.nv, k))
            y_theta, yt_w = products(q, dq, u, du, theta, W)
            close(y_theta, Y @ theta)
            close(yt_w, Y.T @ W)


def test_coulomb_columns_at_rest_and_in_the_band():
    """Joints exactly at rest, at round-off and inside the band: sign(0) = sat(0) = 0."""
    standard = StandardParameterization(Robot.load("panda"), coulomb_band=1e-3)
    products = RegressorProducts(standard)
    rng = np.random.default_rng(3)
    q, _, u, du = standard.sample_state(rng)
    dq = np.array([0.0, -0.0, 1e-20, -4e-4, 1e-3, -2.5, 3e-3])
    W = rng.normal(size=(7, 2))
    theta = rng.normal(size=standard.size)
    Y = standard.regressor(q, dq, u, du)
    y_theta, yt_w = products(q, dq, u, du, theta, W)
    close(y_theta, Y @ theta)
    close(yt_w, Y.T @ W)


def test_the_coriolis_term_is_symmetric():
    """C(q, q̇) u = C(q, u) q̇ (Christoffel form): swapping q̇ and u leaves Y θ unchanged."""
    standard = StandardParameterization(Robot.load("panda"), friction="none")
    products = RegressorProducts(standard)
    rng = np.random.default_rng(5)
    theta = standard.parameters()
    none = np.zeros((7, 0))
    for q, dq, u, du in states(standard, rng):
        a, _ = products(q, dq, u, du, theta, none)
        b, _ = products(q, u, dq, du, theta, none)
        close(a, b)
        assert np.abs(a - products(q, dq, -u, du, theta, none)[0]).max() > 1e-6  # C u matters


def test_body_forces_sum_to_the_torque():
    """Σ_i J_iᵀ Φ_i π_i with the model's π is M u̇ + C u + g: at u = q̇ it is RNEA(q, q̇, u̇)."""
    import pinocchio as pin

    robot = Robot.load("ur5")
    standard = StandardParameterization(robot, friction="none")
    products = RegressorProducts(standard)
    rng = np.random.default_rng(11)
    data = robot.model.createData()
    for q, dq, _, du in states(standard, rng):
        phi = products.body_regressors(q, dq, dq, du)
        jac = products.jacobians(q)
        pi = standard.parameters().reshape(-1, 10)
        tau = sum(J.T @ (P @ p) for J, P, p in zip(jac, phi, pi, strict=True))
        close(tau, pin.rnea(robot.model, data, q, dq, du))


def test_one_off_product_takes_a_massless_body():
    """regressor_product: any θ (a zero mass included: nothing is divided by it)."""
    standard = StandardParameterization(Robot.load("panda"))
    rng = np.random.default_rng(2)
    q, dq, u, du = standard.sample_state(rng)
    theta = standard.parameters().copy()
    theta[10] = 0.0
    close(regressor_product(standard, theta, q, dq, u, du),
          standard.regressor(q, dq, u, du) @ theta)  # fmt: skip
    with pytest.raises(ParameterizationError, match="entries"):
        regressor_product(standard, theta[:-1], q, dq, u, du)


def test_other_parameterisations_are_refused_by_name():
    paper = PaperTwoLinkParameterization()
    assert "PaperTwoLinkParameterization" in products_unsupported(paper)
    assert products_unsupported(StandardParameterization(Robot.load("panda"))) is None
    with pytest.raises(ParameterizationError, match="PaperTwoLinkParameterization"):
        RegressorProducts(paper)
