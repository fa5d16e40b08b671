"""Y θ without forming Y: the product of the standard regressor and θ by two RNEA passes.

The law needs Y(q, q̇, u, u̇) θ̂ where only the product is used. RNEA is linear in the inertial
parameters: with the model's bodies set to the ten parameters of θ (``pin.Inertia.
FromDynamicParameters``), ``rnea(q, v, a)`` is ``R_g(q, v, a) θ``. The polarised form of
:class:`~holoforce.robot.parameters.StandardParameterization` then gives

    Y θ = rnea_2g(q, (q̇+u)/2, u̇) − rnea_g(q, (q̇−u)/2, 0) + F_v q̇ + F_c sat(q̇/ε) + armature·u̇,

two RNEA passes in place of two regressor calls and a product. This is the Python reference of
that formulation (issue #27, item 2); the law does not use it yet. It needs every body's mass
in θ to be nonzero (the parameters are mapped to a mass, a centre of mass and an inertia).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..exceptions import ParameterizationError
from .parameters import StandardParameterization, coulomb_columns


def regressor_product(
    param: StandardParameterization, theta, q, dq, u, du
) -> np.ndarray:
    """Y(q, q̇, u, u̇) θ of ``param`` (nv,) by two RNEA passes on a model holding θ.

    Raises:
        ParameterizationError: θ has the wrong size, or a body's mass in θ is zero.
    """
    theta = np.asarray(theta, dtype=float).reshape(-1)
    r = len(param.names)
    if theta.shape != (r,):
        raise ParameterizationError(f"θ has {theta.size} entries, the parameterisation {r}")
    model = pin.Model(param.model)  # the kinematics and gravity of the regressor's model
    for j in range(1, model.njoints):
        block = theta[10 * (j - 1) : 10 * j]
        if block[0] == 0.0:
            raise ParameterizationError(
                f"body of joint {model.names[j]!r} has mass 0 in θ: no RNEA model holds it"
            )
        model.inertias[j] = pin.Inertia.FromDynamicParameters(block)
    model.armature[:] = 0.0  # the regressor's inertial columns hold no armature
    data = model.createData()
    q, dq, u, du = (np.asarray(x, dtype=float) for x in (q, dq, u, du))
    w1 = 0.5 * (dq + u)
    gravity = model.gravity.vector.copy()  # a copy: model.gravity is a reference
    model.gravity = pin.Motion(2.0 * gravity)
    first = pin.rnea(model, data, q, w1, du).copy()
    model.gravity = pin.Motion(gravity)
    tau = first - pin.rnea(model, data, q, dq - w1, np.zeros(model.nv))
    extra = theta[param.n_inertial :]
    n_fric = {"joint": param.nv, "shared": 1, "none": 0}[param.friction]
    if n_fric:
        viscous, coulomb = extra[:n_fric], extra[n_fric : 2 * n_fric]
        tau += viscous * dq + coulomb * coulomb_columns(dq, param.coulomb_band)
    if param.armature:
        tau += extra[2 * n_fric :] * du
    return tau
