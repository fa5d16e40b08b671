"""Y θ by two RNEA passes (holoforce.robot.regressor_product) against the explicit regressor."""

from __future__ import annotations

import numpy as np
import pytest

from holoforce.exceptions import ParameterizationError
from holoforce.robot import Robot
from holoforce.robot.parameters import StandardParameterization
from holoforce.robot.regressor_product import regressor_product


@pytest.mark.parametrize(
    ("name", "options"),
    [("panda", {}), ("panda", {"friction": "shared", "armature": True, "coulomb_band": 0.05}),
     ("ur5", {"friction": "none"})],
)  # fmt: skip
def test_the_product_is_the_regressor_times_theta(name, options):
    robot = Robot.load(name)
    param = StandardParameterization(robot, **options)
    rng = np.random.default_rng(1)
    r = len(param.names)
    for _ in range(5):
        q = rng.uniform(-1.5, 1.5, robot.nq)
        dq, u, du = (rng.normal(size=robot.nv) for _ in range(3))
        theta = rng.normal(size=r)  # any θ, not a physical one (a body's mass must be ≠ 0)
        theta[0 : param.n_inertial : 10] = rng.uniform(0.2, 3.0, param.n_inertial // 10)
        explicit = param.regressor(q, dq, u, du) @ theta
        product = regressor_product(param, theta, q, dq, u, du)
        scale = max(1.0, np.abs(explicit).max())
        assert np.abs(product - explicit).max() <= 1e-12 * scale


def test_a_massless_body_or_a_wrong_size_is_refused():
    param = StandardParameterization(Robot.load("panda"))
    theta = param.parameters()
    z = np.zeros(param.nv)
    with pytest.raises(ParameterizationError, match="entries"):
        regressor_product(param, theta[:-1], np.zeros(param.nq), z, z, z)
    theta = theta.copy()
    theta[10] = 0.0
    with pytest.raises(ParameterizationError, match="mass 0"):
        regressor_product(param, theta, np.zeros(param.nq), z, z, z)
