"""Y θ and Yᵀ W of the standard regressor without forming Y: one recursion over the bodies.

The law needs the regressor Y(q, q̇, u, u̇) of
:class:`~holoforce.robot.parameters.StandardParameterization` only through products: Y θ̂ in
the torque (9), Yᵀ J* s in the update (10) and the rows Y2ᵀ = E2ᵀ Y of (13) and of the
normal regressor, which are Yᵀ e_k. Forming Y costs the O(n²) backward sweep of Pinocchio's
joint-torque regressor twice (its polarised Coriolis term); the products need one sweep.

**The recursion.** C(q, q̇) u in Christoffel form is the symmetric bilinear form B(q̇, u) whose
diagonal is the RNEA bias C(q, v) v. RNEA is linear maps and two bilinear products (v_i × S_i q̇_i
in the accelerations, v_i ×* I_i v_i in the body forces), so B is the same recursion with each
product replaced by its symmetrisation. With v_i, w_i the spatial velocities of body i for the
joint velocities q̇ and u, and its half sums p_i = (v_i + w_i)/2, m_i = (v_i − w_i)/2 (the
velocities of (q̇ ± u)/2):

    a_i = ⁱXλ a_λ + S_i u̇_i + p_i × S_i (q̇_i + u_i)/2 − m_i × S_i (q̇_i − u_i)/2,  a_0 = −g
    f_i = I_i a_i + ½ (v_i ×* I_i w_i + w_i ×* I_i v_i) = Φ_i π_i,
    Φ_i = Φ(p_i, a_i) − Φ(m_i, 0),

Φ(v, a) Pinocchio's body regressor (Φ(v, a) π = I a + v ×* I v, ``pin.bodyRegressor``) and π_i
the ten standard parameters of body i. Body i's block of columns of Y is J_iᵀ Φ_i (J_i its
Jacobian in its own frame), so

    Y θ = Σ_i J_iᵀ Φ_i π_i     (a backward sweep: RNEA's, with the body forces Φ_i π_i)
    (Yᵀ w)_i = Φ_iᵀ σ_i,  σ_i = J_i w   (a forward sweep of the velocities of w)

plus the friction and armature columns, and Y[:, idx_1] of a
:class:`~holoforce.robot.parameters.BaseParameterization` (θ_b scattered into the standard
columns idx_1; the products' rows idx_1).

The Python path takes the sweeps from Pinocchio, whole-model calls only (a call per body from
Python costs more than the arithmetic it saves): ``rnea`` of (q̇ + u)/2 with u̇ on the model
with gravity 2g and of (q̇ − u)/2 with 0 on the model (the regressor's two sweeps, their
velocities p_i, m_i and accelerations a_i^± with the base at −2g, −g, so that a_i = a_i^+ − a_i^−
and Φ_i = Φ(p_i, a_i^+) − Φ(m_i, a_i^−): ``jointBodyRegressor``), and the bodies' Jacobians
J_i (``getJointJacobian``, LOCAL) for Σ_i J_iᵀ f_i and σ_i. The compiled core
(cpp/regressor_products.cpp) runs the recursion in one sweep. The explicit regressor stays the
reference (tests/test_regressor_product.py holds the two to 1e-12).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..exceptions import ParameterizationError
from .parameters import BaseParameterization, StandardParameterization, coulomb_columns

_RNEA = pin.rnea
_JOINT_BODY = pin.jointBodyRegressor
_JACOBIANS = pin.computeJointJacobians
_JACOBIAN = pin.getJointJacobian
_LOCAL = pin.ReferenceFrame.LOCAL
_array = np.array


def standard_of(param) -> tuple[StandardParameterization, np.ndarray | None] | None:
    """(the standard parameterisation, the base columns idx_1 or None) of a standard or base
    parameterisation; None for any other (a custom regressor, the paper's closed form)."""
    if type(param) is StandardParameterization:
        return param, None
    if type(param) is BaseParameterization and type(param.standard) is StandardParameterization:
        return param.standard, np.asarray(param.independent, dtype=int)
    return None


def products_unsupported(param) -> str | None:
    """Why :class:`RegressorProducts` cannot take ``param`` (None when it can)."""
    if standard_of(param) is None:
        return (
            f"the parameterisation {type(param).__name__} (the recursion takes a standard or "
            "a base parameterisation of Pinocchio's)"
        )
    model = standard_of(param)[0].model
    for j in range(1, model.njoints):
        if model.joints[j].idx_vExtended != model.joints[j].idx_v:
            return f"the mimic joint {model.names[j]!r}"
    return None


class RegressorProducts:
    """Y θ and Yᵀ W of a standard or base parameterisation by one recursion (module docstring).

    Args:
        param: a :class:`StandardParameterization`, or a :class:`BaseParameterization` of one.
            The recursion uses the model's kinematics and gravity as they are at construction
            (as the regressor does).

    Raises:
        ParameterizationError: another parameterisation, or a model with mimic joints.
    """

    def __init__(self, param) -> None:
        reason = products_unsupported(param)
        if reason:
            raise ParameterizationError(f"no recursive regressor products for {reason}")
        std, columns = standard_of(param)
        self.param = param
        self.standard = std
        self.columns = columns
        self.nq, self.nv = std.nq, std.nv
        self.size = len(param.names)
        model = std.model
        self._model = model
        self._nb = model.njoints - 1
        self._n_inertial = std.n_inertial
        self._model_2g = std._model_2g  # gravity 2g: a⁺_0 = −2g, a⁻_0 = −g, a_0 = −g
        self._plus, self._minus, self._w = (model.createData() for _ in range(3))
        self._bodies = range(1, model.njoints)
        self._n_standard = len(std.names)
        self._zero = np.zeros(self.nv)
        self._n_fric = {"joint": self.nv, "shared": 1, "none": 0}[std.friction]

    def body_regressors(self, q, dq, u, du) -> np.ndarray:
        """Φ_i (nb × 6 × 10): f_i = Φ_i π_i, body i's force of M u̇ + C(q, q̇) u + g in its frame."""
        plus, minus, model, jbr = self._plus, self._minus, self._model, _JOINT_BODY
        half = dq + u
        half *= 0.5  # (q̇ + u)/2
        # the velocities p_i, m_i of (q̇ ± u)/2 and the accelerations with −2g, −g at the base
        _RNEA(self._model_2g, plus, q, half, du)
        _RNEA(model, minus, q, dq - half, self._zero)
        bodies = self._bodies
        first = _array([jbr(model, plus, i) for i in bodies])  # Φ(p_i, a⁺_i)
        first -= _array([jbr(model, minus, i) for i in bodies])  # Φ(m_i, a⁻_i)
        return first

    def jacobians(self, q) -> np.ndarray:
        """J_i (nb × 6 × nv): each body's Jacobian in its own frame (σ_i = J_i w)."""
        model, data = self._model, self._w
        _JACOBIANS(model, data, q)
        return _array([_JACOBIAN(model, data, i, _LOCAL) for i in self._bodies])

    def __call__(self, q, dq, u, du, theta, W) -> tuple[np.ndarray, np.ndarray]:
        """(Y θ (nv,), Yᵀ W (r × k)) at (q, q̇, u, u̇): θ (r,) and W (nv × k), k ≥ 0.

        Float64 arrays of the right sizes only (the law's inputs): no checks here.
        """
        phi = self.body_regressors(q, dq, u, du)
        jac = self.jacobians(q)
        n_in, nb = self._n_inertial, self._nb
        full = theta
        if self.columns is not None:
            full = np.zeros(self._n_standard)
            full[self.columns] = theta
        forces = phi @ full[:n_in].reshape(nb, 10, 1)  # f_i = Φ_i π_i (nb × 6 × 1)
        y_theta = forces.reshape(-1) @ jac.reshape(-1, self.nv)  # Σ_i J_iᵀ f_i
        sigma = jac @ W  # σ_i = J_i w, per column of W (nb × 6 × k)
        yt_w = np.empty((self._n_standard, W.shape[1]))
        yt_w[:n_in] = (phi.transpose(0, 2, 1) @ sigma).reshape(n_in, -1)  # Φ_iᵀ σ_i
        self._extra(dq, du, full, W, y_theta, yt_w)
        if self.columns is not None:
            yt_w = yt_w[self.columns]
        return y_theta, yt_w

    def _extra(self, dq, du, theta, W, y_theta, yt_w) -> None:
        """The friction and armature columns' share of Y θ (added) and of Yᵀ W (their rows)."""
        std, n_fric, row = self.standard, self._n_fric, self._n_inertial
        if n_fric:
            coulomb = coulomb_columns(dq, std.coulomb_band)
            fv, fc = theta[row : row + n_fric], theta[row + n_fric : row + 2 * n_fric]
            y_theta += fv * dq + fc * coulomb
            if n_fric == self.nv:  # one column per joint: diag(q̇)ᵀ W, diag(sat)ᵀ W
                yt_w[row : row + n_fric] = dq[:, None] * W
                yt_w[row + n_fric : row + 2 * n_fric] = coulomb[:, None] * W
            else:  # shared: q̇ᵀ W, satᵀ W
                yt_w[row] = dq @ W
                yt_w[row + 1] = coulomb @ W
            row += 2 * n_fric
        if std.armature:
            y_theta += theta[row : row + self.nv] * du
            yt_w[row : row + self.nv] = du[:, None] * W


def regressor_product(param, theta, q, dq, u, du) -> np.ndarray:
    """Y(q, q̇, u, u̇) θ of a standard or base parameterisation (nv,), by the recursion.

    A one-off call (it builds a :class:`RegressorProducts`); the law keeps one.

    Raises:
        ParameterizationError: θ has the wrong size, or ``param`` is not supported.
    """
    products = RegressorProducts(param)
    theta = np.asarray(theta, dtype=float).reshape(-1)
    if theta.shape != (products.size,):
        raise ParameterizationError(
            f"θ has {theta.size} entries, the parameterisation {products.size}"
        )
    q, dq, u, du = (np.asarray(x, dtype=float) for x in (q, dq, u, du))
    return products(q, dq, u, du, theta, np.zeros((products.nv, 0)))[0]
