"""Gain synthesis by the LMI of Lemma 2, docs/theory.md#eq-22, eq. (22), with cvxpy.

Given Λm > 0, γ > 0, ρ4 > 0, kf > 0, Q ⪰ 0 and the bounds k̄ (14), d̄3 (15), find K, Pm, Λf
(symmetric, > 0) such that

    P − γ² Q ⪰ 0,                                                                    (22)
    P = blockdiag{ K − k̄ I,  ΛmᵀPm + PmΛm − d̄3 I,  Λf − ¼ kf I,  Λf − ρ4 I },

which makes V̇ ≤ −γ² eᵀQe + (1/kθ)‖θ̃‖² + d² (23) for e = [s; e_m; e_f; γ e_f].

(22) alone is always feasible (the gains are free), so the design needs an objective. The
default, ``"min_trace"``, minimises tr K + tr Pm + tr Λf subject to P − γ²Q ⪰ μ I with a margin
μ (default 1): the smallest gains that certify γ with a cushion μ against underestimated k̄,
d̄3 (large gains amplify noise and chatter, and the bounds are estimates). For the paper's
inputs and a unit margin this gives Λf = kf/4 + γ² + 1 = 10, the paper's value.
``"max_margin"`` instead maximises μ within caps on the gains. With caps (``K_max``,
``Pm_max``, ``Lambda_f_max``: λmax bounds) the LMI can be infeasible: then the problem is
solved again with one slack per block of P and :class:`~holoforce.exceptions.
InfeasibleDesignError` names each block that falls short and by how much.

The solver works in the shifted variables K − k̄ I and Pm − Pm0 (ΛmᵀPm0 + Pm0Λm = d̄3 I), so
that the bounds, however large, do not enter its data. A solver that cannot decide the problem
(an inaccurate status, an error) is a :class:`~holoforce.exceptions.NumericalDesignError`, as is
an "infeasible" without caps (then (22) always has a solution): never an infeasibility.
The solver's status is always checked, and (22) and (14)–(16) are checked again afterwards
with eigenvalues (:func:`check_conditions`). :func:`certified_gamma` gives the largest γ that
given gains certify (√5 for the paper's gains, docs/example.md#lmi).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg

from ...exceptions import (
    ControlError,
    GainError,
    InfeasibleDesignError,
    NumericalDesignError,
    format_choices,
)
from ..gains import Gains
from .analysis import (
    BLOCK_NAMES,
    DESIGNED,
    PD_FLOOR,
    Condition,
    _block_slices,
    _mat,
    _sizes_of,
    certified_gamma,
    check_conditions,
    criterion_weight,
    lmi_blocks,
)
from .tables import compact, design_table

#: Design objectives.
OBJECTIVES = ("min_trace", "max_margin")

#: Solvers tried, in order, when none is named.
SOLVERS = ("CLARABEL", "SCS")

#: Smallest margin asked from the solver (relative to the problem's scale), so that the
#: returned gains satisfy (22) strictly despite the solver's feasibility tolerance; a returned
#: solution is accepted if λmin(P − γ²Q) ≥ max(margin, buffer) − buffer/2 > 0.
SOLVER_BUFFER = 1e-7


@dataclass(frozen=True)
class DesignResult:
    """The solution of LMI (22), checked.

    Attributes:
        K, Pm, Lambda_f: the designed gains.
        P: the matrix P of (22) at the solution; ``min_eig`` = λmin(P − γ²Q) (≥ margin).
        block_min_eigs: λmin of each block of P − γ²Q when Q is block-diagonal (else of P's).
        conditions: (14)–(16) evaluated with eigenvalues.
        certified_gamma: the largest γ the designed gains certify.
        status, solver: the solver's report.
    """

    K: np.ndarray
    Pm: np.ndarray
    Lambda_f: np.ndarray
    P: np.ndarray
    Q: np.ndarray
    min_eig: float
    block_min_eigs: tuple[float, ...]
    conditions: tuple[Condition, ...]
    certified_gamma: float
    status: str
    solver: str
    objective: str
    margin: float
    inputs: dict[str, Any]

    def designed(self) -> dict[str, np.ndarray]:
        """The designed gains by name (:data:`~.analysis.DESIGNED`)."""
        return {name: getattr(self, name) for name in DESIGNED}

    def gains(self, base: Gains | None = None) -> Gains:
        """``base`` (default: the paper's defaults with the design inputs) with K, Pm, Λf set."""
        inp = self.inputs
        if base is None:
            base = Gains(
                Lambda_m=inp["Lambda_m"], gamma=inp["gamma"], rho4=inp["rho4"], kf=inp["kf"]
            )
        designed = {name: compact(value) for name, value in self.designed().items()}
        return base.replace(**designed, k_bar=inp["k_bar"], d3_bar=inp["d3_bar"])

    def table(self, reference: Gains | None = None, reference_label: str = "given") -> str:
        """A text table of the designed gains beside ``reference`` (e.g. the paper's)."""
        return design_table(self, reference, reference_label)


def _solve(problem, solver: str | None) -> str:
    """Solve with the first solver that decides the problem (optimal or infeasible).

    Raises:
        NumericalDesignError: every solver failed or returned an undecided status
            (``infeasible_inaccurate``, ``unbounded_inaccurate``, ...): a numerical failure,
            which says nothing about the feasibility of (22).
    """
    import cvxpy as cp

    names = [solver] if solver else [s for s in SOLVERS if s in cp.installed_solvers()]
    if not names:
        raise ControlError(f"no LMI solver installed; need one of {format_choices(SOLVERS)}")
    decided = (cp.OPTIMAL, cp.OPTIMAL_INACCURATE, cp.INFEASIBLE)
    failures = []
    for name in names:
        try:
            problem.solve(solver=name)
        except cp.error.SolverError as exc:
            failures.append(f"{name}: {exc}")
            continue
        if problem.status in decided:
            return name
        failures.append(f"{name}: status {problem.status!r}")
    raise NumericalDesignError(
        f"the LMI solver failed numerically ({'; '.join(failures)}); this is not a proof that "
        "(22) is infeasible. Bring the inputs (γ, kf, ρ4, Λm, Q, the caps) to moderate sizes "
        "or try another solver"
    )


def design_gains(
    Lambda_m: Any,
    gamma: float,
    rho4: float,
    kf: float,
    Q: Any = None,
    k_bar: float | None = None,
    d3_bar: float | None = None,
    *,
    n1: int | None = None,
    m: int | None = None,
    objective: str = "min_trace",
    margin: float = 1.0,
    K_max: float | None = None,
    Pm_max: float | None = None,
    Lambda_f_max: float | None = None,
    solver: str | None = None,
) -> DesignResult:
    """Solve LMI (22) for K, Pm, Λf (Lemma 2).

    Args:
        Lambda_m: Λm (scalar = λ·I, vector = diagonal, or matrix), SPD.
        gamma: γ > 0 (1/γ is the attenuation level of criterion (6)).
        rho4: ρ4 > 0 of the 4th block of P.
        kf: force-feedback gain kf > 0.
        Q: criterion weight Q ⪰ 0, (2(n−m)+2m)² (default I).
        k_bar, d3_bar: the bounds k̄ of (14) and d̄3 of (15) (see
            :func:`holoforce.control.bounds.estimate_bounds`).
        n1, m: n − m and m when every input is a scalar (default 1 each: the scalar solution
            s·I is then the solution for any size, since the problem decouples).
        objective: ``"min_trace"`` (default) or ``"max_margin"`` (needs all three caps).
        margin: μ ≥ 0 in P − γ²Q ⪰ μ I for ``"min_trace"``.
        K_max, Pm_max, Lambda_f_max: optional caps λmax(·) ≤ cap.
        solver: a cvxpy solver name (default: CLARABEL, then SCS).

    Raises:
        InfeasibleDesignError: no gains within the caps satisfy (22); the message names each
            block of P that falls short and by how much.
        GainError: inputs of the wrong size or sign.
        ControlError: unknown objective, missing bounds, a solver failure.
    """
    import cvxpy as cp

    if objective not in OBJECTIVES:
        raise ControlError(f"unknown objective {objective!r}; valid: {format_choices(OBJECTIVES)}")
    if k_bar is None or d3_bar is None:
        raise ControlError(
            "design_gains needs the bounds k_bar (14) and d3_bar (15); estimate them with "
            "holoforce.control.estimate_bounds(...) or give them"
        )
    probe = Gains(
        Lambda_m=Lambda_m, gamma=gamma, rho4=rho4, kf=kf, Q=Q, k_bar=k_bar, d3_bar=d3_bar
    )  # validates signs and SPD
    if not (np.isfinite(margin) and margin >= 0):
        raise GainError(f"margin must be finite and ≥ 0, got {margin}")
    if n1 is None and np.ndim(probe.Lambda_m):
        n1 = np.shape(probe.Lambda_m)[0]
    n1, m = _sizes_of(probe.replace(K=1.0, Pm=1.0, Lambda_f=1.0), n1, m)
    Lm = _mat(probe.Lambda_m, n1, "Lambda_m")
    Qm = criterion_weight(probe.Q, n1, m)
    g2 = float(gamma) ** 2
    caps = {"K": K_max, "Pm": Pm_max, "Lambda_f": Lambda_f_max}
    for name, cap in caps.items():
        if cap is not None and not (np.isfinite(cap) and cap > 0):
            raise GainError(f"{name}_max must be finite and > 0, got {cap}")
    if objective == "max_margin" and any(c is None for c in caps.values()):
        raise ControlError("objective 'max_margin' needs K_max, Pm_max and Lambda_f_max")

    # k̄ and d̄3 only shift blocks 1 and 2 of P. The solver works in the shifted variables
    # K̃ = K − k̄ I and P̃ = Pm − Pm0 with ΛmᵀPm0 + Pm0Λm = d̄3 I, so that no bound, however
    # large, enters its data: blocks 1 and 2 are K̃ and ΛmᵀP̃ + P̃Λm, and the objective differs
    # by a constant. The floors K, Pm ⪰ PD_FLOOR·I follow from (22) (K ⪰ k̄I, and P̃ ≻ 0 by
    # Lyapunov, Pm0 ⪰ 0 as Λm ≻ 0) except for tiny bounds, where they are kept explicitly.
    k_bar, d3_bar = float(k_bar), float(d3_bar)
    Pm0 = _lyapunov(Lm, d3_bar)
    scale = max(1.0, g2 * float(np.max(np.abs(Qm))), float(kf), float(rho4), float(margin))
    buffer = SOLVER_BUFFER * scale

    Kv = cp.Variable((n1, n1), symmetric=True)  # K̃ = K − k̄ I
    Pv = cp.Variable((n1, n1), symmetric=True)  # P̃ = Pm − Pm0
    Fv = cp.Variable((m, m), symmetric=True)
    I1, Im = np.eye(n1), np.eye(m)
    blocks = [
        Kv,
        Lm.T @ Pv + Pv @ Lm,
        Fv - 0.25 * float(kf) * Im,
        Fv - float(rho4) * Im,
    ]
    floors = [Fv >> PD_FLOOR * Im]
    if k_bar < PD_FLOOR:
        floors.append(Kv >> (PD_FLOOR - k_bar) * I1)
    if float(np.linalg.eigvalsh(Pm0)[0]) < PD_FLOOR:
        floors.append(Pv + Pm0 >> PD_FLOOR * I1)
    upper = ((Kv + k_bar * I1, K_max), (Pv + Pm0, Pm_max), (Fv, Lambda_f_max))

    def lmi(slacks=None, mu=None):
        blks = (
            blocks
            if slacks is None
            else [b + slacks[j] * np.eye(b.shape[0]) for j, b in enumerate(blocks)]
        )
        size = 2 * n1 + 2 * m
        z = lambda a, b: np.zeros((a, b))  # noqa: E731
        sizes = [n1, n1, m, m]
        rows = [[blks[i] if i == j else z(sizes[i], sizes[j]) for j in range(4)] for i in range(4)]
        Pexpr = cp.bmat(rows)
        lhs = Pexpr - g2 * Qm
        lhs = 0.5 * (lhs + lhs.T)
        if mu is None:
            mu = max(margin, buffer)
        cons = [lhs >> mu * np.eye(size), *floors]
        for expr, cap in upper:
            if cap is not None:
                cons.append(expr << float(cap) * np.eye(expr.shape[0]))
        return cons

    if objective == "min_trace":
        prob = cp.Problem(cp.Minimize(cp.trace(Kv) + cp.trace(Pv) + cp.trace(Fv)), lmi())
    else:
        mu_v = cp.Variable()
        prob = cp.Problem(cp.Maximize(mu_v), [*lmi(mu=mu_v), mu_v >= buffer])
    used = _solve(prob, solver)
    status = prob.status
    if status == cp.INFEASIBLE:
        if all(cap is None for cap in caps.values()):
            raise NumericalDesignError(
                f"the LMI solver {used} reported (22) infeasible, but with no caps on the gains "
                "(22) always has a solution (large enough K, Pm, Λf): the failure is numerical. "
                f"Inputs: γ = {gamma:g}, kf = {kf:g}, ρ4 = {rho4:g}, margin = {margin:g}, "
                f"λ(Λm) in [{_eig_range(Lm)}], λ(Q) in [{_eig_range(Qm)}]"
            )
        _raise_infeasible(lmi, used, n1, m, g2, margin)
    K = k_bar * I1 + 0.5 * (Kv.value + Kv.value.T)
    Pm = Pm0 + 0.5 * (Pv.value + Pv.value.T)
    Lf = 0.5 * (Fv.value + Fv.value.T)
    # the stored K, Pm round K̃ + k̄I, P̃ + Pm0: (22) holds to a few ulps of the bounds
    buffer += 64 * np.finfo(float).eps * max(k_bar, d3_bar)
    target = max(margin, buffer) if objective == "min_trace" else buffer
    given = _Givens(Lm, Qm, float(gamma), float(rho4), float(kf), k_bar, d3_bar)
    K, Pm, Lf = _polish(K, Pm, Lf, given, target - 0.5 * buffer)
    return _result(K, Pm, Lf, given, Q, used, status, objective, margin, buffer, n1, m)


def design_for_gains(
    gains: Gains,
    k_bar: float | None,
    d3_bar: float | None,
    *,
    gamma: float | None = None,
    n1: int | None = None,
    m: int | None = None,
    margin: float = 1.0,
) -> DesignResult:
    """:func:`design_gains` with the givens of ``gains`` (Λm, ρ4, kf, Q and, unless ``gamma``
    is given, γ): what ``holoforce design`` and the tuner's trade-off curve solve."""
    return design_gains(
        gains.Lambda_m,
        gains.gamma if gamma is None else gamma,
        gains.rho4,
        gains.kf,
        gains.Q,
        k_bar=k_bar,
        d3_bar=d3_bar,
        n1=n1,
        m=m,
        margin=margin,
    )


def _lyapunov(Lm: np.ndarray, d3_bar: float) -> np.ndarray:
    """Pm0 with ΛmᵀPm0 + Pm0Λm = d̄3 I (block 2 of P at zero), symmetric."""
    X = scipy.linalg.solve_continuous_lyapunov(Lm.T, d3_bar * np.eye(Lm.shape[0]))
    return 0.5 * (X + X.T)


def _eig_range(A: np.ndarray) -> str:
    w = np.linalg.eigvalsh(0.5 * (A + A.T))
    return f"{w[0]:.3g}, {w[-1]:.3g}"


@dataclass(frozen=True)
class _Givens:
    """The inputs of LMI (22) besides K, Pm, Λf: Λm, Q (matrices), γ, ρ4, kf, k̄, d̄3."""

    Lm: np.ndarray
    Qm: np.ndarray
    gamma: float
    rho4: float
    kf: float
    k_bar: float
    d3_bar: float

    def residual(self, K, Pm, Lf) -> tuple[np.ndarray, np.ndarray]:
        """(P, P − γ²Q) of (22) for the gains K, Pm, Λf."""
        blocks = lmi_blocks(K, Pm, Lf, self.Lm, self.kf, self.rho4, self.k_bar, self.d3_bar)
        P = scipy.linalg.block_diag(*blocks)
        return P, P - self.gamma**2 * self.Qm


def _round_significant(A: np.ndarray, digits: int) -> np.ndarray:
    return np.array([float(f"{v:.{digits}g}") for v in np.ravel(A)]).reshape(np.shape(A))


def _polish(K, Pm, Lf, given: _Givens, floor: float):
    """The solver's gains, each rounded to 6 (else 9) significant digits if they still satisfy
    λmin(P − γ²Q) ≥ ``floor`` (so 19.99999997 prints and writes as 20). Each gain is rounded
    on its own: K = k̄ + 5 with k̄ = 10¹² keeps its digits without keeping Λf's."""
    gains = [K, Pm, Lf]
    for i in range(3):
        for digits in (6, 9):
            trial = [*gains[:i], _round_significant(gains[i], digits), *gains[i + 1 :]]
            _, R = given.residual(*trial)
            pd = np.linalg.eigvalsh(trial[i])[0] >= PD_FLOOR
            if pd and float(np.linalg.eigvalsh(0.5 * (R + R.T))[0]) >= floor:
                gains = trial
                break
    return tuple(gains)


def _result(
    K, Pm, Lf, given: _Givens, Q, solver, status, objective, margin, buffer, n1, m
) -> DesignResult:
    P, R = given.residual(K, Pm, Lf)
    min_eig = float(np.linalg.eigvalsh(0.5 * (R + R.T))[0])
    slices = _block_slices(n1, m)
    block_eigs = tuple(float(np.linalg.eigvalsh(R[s, s])[0]) for s in slices)
    target = max(margin, buffer) if objective == "min_trace" else buffer
    if min_eig < target - 0.5 * buffer:
        raise NumericalDesignError(
            f"the solver {solver} reported {status!r} but λmin(P − γ²Q) = {min_eig:.6g} < "
            f"{target:g}: the solution does not satisfy (22)"
        )
    g = given
    inputs = {
        "Lambda_m": compact(g.Lm),
        "gamma": g.gamma,
        "rho4": g.rho4,
        "kf": g.kf,
        "k_bar": g.k_bar,
        "d3_bar": g.d3_bar,
        "Q": Q,
        "n1": n1,
        "m": m,
    }
    designed = Gains(
        Lambda_m=g.Lm, K=K, Pm=Pm, Lambda_f=Lf, kf=g.kf, rho4=g.rho4, gamma=g.gamma, Q=g.Qm
    )
    conds = tuple(check_conditions(designed, g.k_bar, g.d3_bar, n1, m))
    cert = certified_gamma(designed, g.k_bar, g.d3_bar, g.Qm, n1, m)
    return DesignResult(
        K,
        Pm,
        Lf,
        P,
        g.Qm,
        min_eig,
        block_eigs,
        conds,
        cert,
        str(status),
        solver,
        objective,
        float(margin if objective == "min_trace" else min_eig),
        inputs,
    )


def _raise_infeasible(lmi, solver: str, n1: int, m: int, g2: float, margin: float) -> None:
    """Solve with one slack per block of P and raise InfeasibleDesignError naming the gaps."""
    import cvxpy as cp

    t = cp.Variable(4, nonneg=True)
    prob = cp.Problem(cp.Minimize(cp.sum(t)), lmi(slacks=[t[j] for j in range(4)]))
    _solve(prob, solver)
    if prob.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):  # slacks make it feasible
        raise NumericalDesignError(
            f"the LMI solver {solver} reported (22) infeasible within the caps, but the "
            f"diagnostic problem with one slack per block of P (always feasible) returned "
            f"{prob.status!r}: the failure is numerical"
        )
    gaps = np.asarray(t.value, dtype=float)
    tol = 1e-5 * max(1.0, float(np.max(np.abs(gaps))))
    failing = [(BLOCK_NAMES[j], gaps[j]) for j in range(4) if gaps[j] > tol]
    if not failing:  # should not happen: report the largest
        j = int(np.argmax(gaps))
        failing = [(BLOCK_NAMES[j], gaps[j])]
    parts = ", ".join(
        f"block {BLOCK_NAMES.index(n) + 1} ({n}) short by {g:.4g}" for n, g in failing
    )
    raise InfeasibleDesignError(
        f"LMI (22) P − γ²Q ⪰ {margin:g}·I has no solution within the gain caps: {parts} "
        f"(γ² = {g2:g}; the smallest total shortfall, found with one slack per block of P). "
        "Lower γ or the bounds, or raise the caps."
    )
