"""The expression kind: the user writes φ only, holoforce derives A, ∂φ/∂t, Ȧ and the drift.

φ(q, t) = f(y(q), q, t; θ) with y = (p, p_b, ...) the world positions of the contact frame
(plus an optional offset o in it) and of other named frames, f given as text (TOML) or as
SymPy expressions (Python), θ the named parameters. With z = (y, q, t), its rate
ż = (J_y q̇, q̇, 1) and the exact symbolic derivatives g = ∂f/∂z and h = (∂²f/∂z²) ż
(:mod:`holoforce.constraints.codegen`), the chain rule on the frame Jacobians J_f and their
time variations J̇_f (Pinocchio, docs/theory.md#constrained-dynamics) gives

    A      = Σ_f g_f J_f + g_q,               ∂φ/∂t = g_t,
    Ȧ      = Σ_f (h_f J_f + g_f J̇_f) + h_q,    (= ∂A/∂q·q̇ + ∂A/∂t)
    drift  = φ̈ − A q̈ = hᵀ ż + Σ_f g_f J̇_f q̇,

then ψ, J, J̇ and v as for every kind (:class:`~holoforce.constraints.constraint.Constraint`).

A definition table (a constraint TOML, or a scenario's ``[constraint]``)::

    kind = "expression"
    frame = "tool0"                   # p = its position (and the view's, the friction's frame)
    local_point = [0, 0, 0.1]         # optional: the contact point in that frame
    partition = ["shoulder_lift_joint"]
    reference_q = [...]
    phi = ["sqrt((p[0] - cx)**2 + (p[1] - cy)**2 + (p[2] - cz)**2) - r"]   # m rows
    [frames]                          # optional: other frames' positions as symbols
    b = "wrist_3_link"
    [nominal]                         # the parameters θ the controller knows
    cx = 0.48717
    r = 0.25
    [true]                            # the plant's values that differ (the rest as nominal)
    r = 0.255
    [uncertainty.robot]               # optional: the plant robot's own errors

The true constraint is the same rows with the [true] values, evaluated on the plant's robot.

SymPy, the parser and the code generator are imported where a method needs them (the class is
registered as a kind of every run; only a run of this kind pays for SymPy's import).
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable, Mapping, Sequence
from typing import ClassVar

import numpy as np
import pinocchio as pin

from ..exceptions import ConstraintDefinitionError, ConstraintError
from ..robot import Configuration, Robot
from .constraint import ConstraintValues
from .definition import ROBOT_TABLE, TableDefined, check_robot_errors, true_robot_of
from .frame_point import FrameConstraint
from .geometry import SurfaceGeometry, finite_vector, point_transform
from .level_mesh import level_set_mesh
from .table import TableReader, is_number
from .uncertainty import UncertainConstraint

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

#: What ``phi`` expects (in messages).
PHI = "a non-empty list of expression strings, one per row of φ (e.g. ['p[2] - 0.3'])"


class ExpressionConstraint(FrameConstraint):
    """φ(q, t) = f(p, p_b, ..., q, t; θ) from expressions; every derivative exact (module doc).

    Args:
        robot: the robot.
        frame: the contact frame; ``p`` is the world position of its point ``local_point``.
        phi: the m rows: strings (parsed without ``eval``, see
            :mod:`~holoforce.constraints.expression_parser`), SymPy expressions in the symbols
            of :meth:`symbols`, or a callable taking those symbols by keyword (``p``, ``q``,
            ``t``, each frame symbol, each parameter) and returning the rows.
        frames: ``{symbol: frame name}``: other frames whose positions φ uses.
        params: ``{name: value}``: the parameters θ (inputs of the compiled code).
        local_point: the contact point in ``frame`` (default: its origin).
        **kwargs: ``partition``, ``reference_q``, ``name``, ... of :class:`Constraint`.

    Attributes:
        functions: the generated derivative functions (:class:`DerivativeFunctions`; its
            ``backend`` says compiled or Python, ``reason`` why Python).
    """

    kind = "expression"
    #: The kind's record for the compiled core (with its generated functions' addresses,
    #: constraints/compiled.py).
    RECORD_FIELDS: ClassVar[tuple[str, ...]] = ("m", "frame_ids", "uses_q", "theta")
    TABLE_KEYS: ClassVar[dict[str, str]] = {
        **FrameConstraint.TABLE_KEYS,
        "partition": "a list of joint names (the m dependent joints q2)",
        "reference_q": "a list of n numbers (joint values)",
        "phi": PHI,
        "frames": "a table {symbol = frame name}: more frame positions as 3-vector symbols",
        "nominal": "a table {parameter = number}: the parameters the controller knows",
        "true": "a table {parameter = number}: the plant's values that differ from [nominal]",
        "uncertainty": "a table with only [uncertainty.robot] (the plant robot's errors)",
    }

    def __init__(
        self,
        robot: Robot,
        frame: str,
        phi,
        *,
        frames: Mapping[str, str] | None = None,
        params: Mapping[str, float] | None = None,
        local_point=None,
        source: str = "<python>",
        **kwargs,
    ) -> None:
        from .codegen import DerivativeFunctions
        from .expression_parser import scalar_symbol, vector_symbol

        name = kwargs.get("name") or "expression"
        self.params = _check_params(params or {}, name)
        self.frames = _check_frames(frames or {}, name)
        rows = _rows(phi, robot.nv, self.frames, self.params, source, name)
        self.rows = tuple(rows)
        super().__init__(robot, frame, len(rows), local_point=local_point, **kwargs)
        self.curvature_bound = None  # no bound for a general f: Newton evaluates φ again
        self._frame_ids = tuple(robot.frame_id(f) for f in self.frames.values())
        self._theta_names = sorted(self.params)
        n, k = robot.nv, len(self.frames)
        self._qz = 3 + 3 * k  # where q starts in z
        z = [vector_symbol("p", i) for i in range(3)]
        for b in self.frames:
            z += [vector_symbol(b, i) for i in range(3)]
        z += [vector_symbol("q", i) for i in range(n)] + [scalar_symbol("t")]
        theta = [scalar_symbol(s) for s in self._theta_names]
        free = set().union(*(r.free_symbols for r in rows))
        self._uses_q = any(vector_symbol("q", i) in free for i in range(n))
        self._uses_t = scalar_symbol("t") in free
        self.functions = DerivativeFunctions(rows, z, theta, name=_library_name(rows, self.name))
        self._buf = self.functions.buffers()
        self._buf["th"][: len(theta)] = [self.params[s] for s in self._theta_names]
        self._buf["dz"][-1] = 1.0
        self._vectorised = None  # h(P) for the view's mesh (surface_mesh), made on first use
        self.value(self.reference_q, 0.0)  # a NaN or a wrong row fails at construction

    # --- symbols ---------------------------------------------------------------------------

    @staticmethod
    def symbols(n: int, frames: Sequence[str] = (), params: Sequence[str] = ()) -> dict:
        """The SymPy symbols an expression may use: ``p``, ``q`` (lists), ``t``, frames, θ."""
        from .expression_parser import scalar_symbol, vector_symbol

        out = {
            "p": [vector_symbol("p", i) for i in range(3)],
            "q": [vector_symbol("q", i) for i in range(n)],
            "t": scalar_symbol("t"),
        }
        out.update({b: [vector_symbol(b, i) for i in range(3)] for b in frames})
        out.update({s: scalar_symbol(s) for s in params})
        return out

    @property
    def frame_ids(self) -> tuple[int, ...]:
        """The other frames' ids (``[frames]``), in the order their positions follow p in z."""
        return self._frame_ids

    @property
    def uses_q(self) -> bool:
        """Whether f depends on q (its g_q columns are added to A)."""
        return self._uses_q

    @property
    def theta(self) -> np.ndarray:
        """The parameter values θ, in the order of the generated functions' input (a copy)."""
        return self._buf["th"].copy()

    @property
    def depends_on_p_only(self) -> bool:
        """φ = h(p, t): a surface in the contact point's space (no q, no other frame)."""
        return not self._uses_q and not self.frames

    # --- evaluation ------------------------------------------------------------------------

    def _fill(self, p, others, q, t: float) -> None:
        z = self._buf["z"]
        z[0:3] = p
        for j, pb in enumerate(others):
            z[3 + 3 * j : 6 + 3 * j] = pb
        z[self._qz : self._qz + self.n] = q
        z[-1] = t

    def _chain(self, G: np.ndarray, Jp: np.ndarray, Jb: list) -> np.ndarray:
        """Σ_f G_f J_f + G_q (the A of the module docstring, or Ȧ's h-part)."""
        A = G[:, 0:3].dot(Jp)
        for j, J in enumerate(Jb):
            A += G[:, 3 + 3 * j : 6 + 3 * j].dot(J)
        if self._uses_q:
            A += G[:, self._qz : self._qz + self.n]
        return A

    def evaluate(self, config: Configuration, t: float, need_rates: bool = True):
        """φ, A, ∂φ/∂t, Ȧ and the drift from one configuration (module docstring)."""
        dq = config.dq
        rates = need_rates and dq is not None
        p, Jp, Jdp = self._point(config, rates)
        Jb = [config.frame_jacobian(f)[:3] for f in self._frame_ids]
        self._fill(p, [config.frame_position(f) for f in self._frame_ids], config.q, t)
        m, N = self.m, self.functions.size
        if not rates:
            out = self.functions.values(self._buf)
            G = out[m:].reshape(m, N)
            return ConstraintValues(
                out[:m].copy(), self._chain(G, Jp, Jb), G[:, -1].copy(), None, None
            )
        dz = self._buf["dz"]
        dz[0:3] = Jp.dot(dq)
        for j, J in enumerate(Jb):
            dz[3 + 3 * j : 6 + 3 * j] = J.dot(dq)
        dz[self._qz : self._qz + self.n] = dq
        out = self.functions.rates(self._buf)
        G = out[m : m + m * N].reshape(m, N)
        H = out[m + m * N :].reshape(m, N)
        A = self._chain(G, Jp, Jb)
        A_dot = self._chain(H, Jp, Jb) + G[:, 0:3].dot(Jdp)
        a = G[:, 0:3].dot(Jdp.dot(dq))
        for j, f in enumerate(self._frame_ids):
            Jdb = config.frame_jacobian_dot(f)[:3]
            Gb = G[:, 3 + 3 * j : 6 + 3 * j]
            A_dot += Gb.dot(Jdb)
            a += Gb.dot(Jdb.dot(dq))
        drift = H.dot(dz) + a
        return ConstraintValues(out[:m].copy(), A, G[:, -1].copy(), A_dot, drift)

    def residual(self, q: np.ndarray, t: float):
        """(φ, A, ∂φ/∂t); one ``computeFrameJacobian`` when φ uses no other frame."""
        if self.frames:
            v = self.evaluate(Configuration(self.robot, q, None, check=False), t, False)
            return v.phi, v.A, v.phi_t
        robot = self.robot
        Jf = pin.computeFrameJacobian(robot.model, robot.data, q, self.frame_id, _LWA)
        translation, rotation = robot._frame_views(self.frame_id)
        if self._has_offset:
            r = rotation.dot(self.local_point)
            p, Jp = translation + r, point_transform(r).dot(Jf)
        else:
            p, Jp = translation.copy(), Jf[:3]
        self._fill(p, (), q, t)
        m, N = self.m, self.functions.size
        out = self.functions.values(self._buf)
        G = out[m:].reshape(m, N)
        return out[:m].copy(), self._chain(G, Jp, []), G[:, -1].copy()

    def _residual(self, p, t: float):
        """(h, ∂h/∂p, ∂h/∂t) at a point p: a surface h(p, t) = 0 (only for φ = h(p, t))."""
        if not self.depends_on_p_only:
            raise ConstraintError(
                f"{self.name}: φ depends on q or on other frames, not only on the contact "
                "point p: it is no surface in p"
            )
        self._fill(finite_vector(p, 3, "p"), (), np.zeros(self.n), float(t))
        m, N = self.m, self.functions.size
        out = self.functions.values(self._buf)
        G = out[m:].reshape(m, N)
        return out[:m].copy(), G[:, 0:3].copy(), G[:, -1].copy()

    def surface_mesh(self, points: np.ndarray, t: float) -> SurfaceGeometry | None:
        """A mesh of h(p, t) = 0 near ``points`` (the view's surface), for m = 1 and φ = h(p, t).

        ``None`` for other constraints (the view then samples points of φ = 0).
        """
        if self.m != 1 or not self.depends_on_p_only:
            return None
        if self._vectorised is None:
            import sympy

            from .expression_parser import scalar_symbol, vector_symbol

            p = [vector_symbol("p", i) for i in range(3)]
            theta = [scalar_symbol(s) for s in self._theta_names]
            self._vectorised = sympy.lambdify([*p, scalar_symbol("t"), *theta], self.rows[0])
        theta = [self.params[s] for s in self._theta_names]
        fn = self._vectorised

        def h(P):
            return np.broadcast_to(fn(P[:, 0], P[:, 1], P[:, 2], float(t), *theta), len(P))

        return level_set_mesh(h, points)

    def value(self, q, t: float) -> np.ndarray:
        phi = self.residual(self.robot.check_q(q), float(t))[0]
        if not np.isfinite(phi).all():
            raise ConstraintError(
                f"{self.name}: φ is not finite at q = {np.round(q, 6).tolist()}, t = {t}: "
                f"{phi.tolist()} (rows {[str(r) for r in self.rows]})"
            )
        return phi

    # --- uncertainty -----------------------------------------------------------------------

    def perturbed(
        self, *, robot: Robot | None = None, name: str | None = None, **params
    ) -> ExpressionConstraint:
        """The same rows with other parameter values (and/or on another robot): the true φ.

        Args:
            robot: the robot it lives on (the plant's, e.g. with link-length errors).
            name: a name (default ``"<name> (true)"``).
            **params: parameter values replacing the nominal ones (not deltas).
        """
        unknown = sorted(set(params) - set(self.params))
        if unknown:
            raise ConstraintDefinitionError(
                f"{self.name}: no parameter(s) {unknown}; the parameters are {sorted(self.params)}"
            )
        return ExpressionConstraint(
            self.robot if robot is None else robot,
            self.frame,
            list(self.rows),
            frames=dict(self.frames),
            params={**self.params, **params},
            name=name or f"{self.name} (true)",
            **self._common_kwargs(),
        )

    # --- the table protocol (a kind of the registry; check_table and normalised: TableKind's) --

    @classmethod
    def top_keys(cls) -> dict[str, str]:
        """The common keys and TABLE_KEYS: TableKind's, past TableDefined's parametric ones."""
        return super(TableDefined, cls).top_keys()

    @classmethod
    def from_table(
        cls,
        reader: TableReader,
        data: Mapping,
        *,
        name: str,
        true_robot: Robot | None = None,
        base_dir=None,
    ) -> UncertainConstraint:
        """The nominal constraint on ``reader.robot`` and the true one on the plant's robot."""
        reader.frame(data)
        args, true, uncertainty = cls._read(reader, data)
        nominal = reader.guard(lambda: cls(reader.robot, **args, name=name), "phi")
        plant = true_robot if true_robot is not None else true_robot_of(reader, uncertainty)
        return cls._pair(reader, nominal, args.get("partition"), plant, true, "true", name)

    @classmethod
    def _read(cls, reader: TableReader, data: Mapping):
        """(constructor arguments, [true], [uncertainty]) of a checked table."""
        from .expression_parser import RESERVED, ExpressionParser

        cls._read_top(reader, data)
        frame = reader.frame(data)
        frames = reader.table(data, "frames") or {}
        for symbol, fname in frames.items():
            if not symbol.isidentifier() or symbol in RESERVED:
                reader.fail(f"frames.{symbol}", f"a symbol name not in {sorted(RESERVED)}", symbol)
            if not isinstance(fname, str):
                reader.fail(f"frames.{symbol}", "a frame name (string)", fname)
            if reader.robot is not None:
                reader.frame({"frame": fname})
        nominal = _number_table(reader, data, "nominal")
        for key in nominal:
            if key in RESERVED or key in frames:
                reader.fail(f"nominal.{key}", f"a parameter name not in {sorted(RESERVED)}", key)
        true = _number_table(reader, data, "true")
        for key in true:
            if key not in nominal:
                reader.fail(
                    f"true.{key}",
                    f"a parameter of [nominal] ({', '.join(sorted(nominal)) or 'none'})",
                    key,
                )
        uncertainty = reader.table(data, "uncertainty") or {}
        reader.keys(uncertainty, {"robot": ROBOT_TABLE}, "uncertainty")
        if reader.robot is None:
            check_robot_errors(reader, uncertainty)
        rows = data.get("phi")
        if not isinstance(rows, list) or not rows:
            if "phi" not in data:
                reader.missing("phi", "", PHI)
            reader.fail("phi", PHI, rows)
        parser = ExpressionParser(
            {"p": 3, "q": reader.nv, **dict.fromkeys(frames, 3)},
            {"t", *nominal},
            reader.source,
        )
        for i, row in enumerate(rows):
            parser.parse(row, f"phi[{i}]")
        args = {
            "frame": frame,
            "phi": list(rows),
            "frames": dict(frames),
            "params": nominal,
            "local_point": reader.vector(data, "local_point", 3),
            "reference_q": reader.reference_q(data),
            "source": reader.source,
        }
        partition = reader.partition(data)
        if partition is not None:
            args["partition"] = partition
        return args, true, uncertainty


# --- helpers ---------------------------------------------------------------------------------


def _number_table(reader: TableReader, data: Mapping, key: str) -> dict[str, float]:
    table = reader.table(data, key) or {}
    out = {}
    for name in table:
        if not name.isidentifier():
            reader.fail(f"{key}.{name}", "a parameter name (an identifier)", name)
        out[name] = reader.number(table, name, key)
    return out


def _check_params(params: Mapping, name: str) -> dict[str, float]:
    if not isinstance(params, Mapping):
        raise ConstraintDefinitionError(f"{name}: params must be a mapping, got {params!r}")
    from .expression_parser import RESERVED

    out = {}
    for key, value in params.items():
        if not isinstance(key, str) or not key.isidentifier() or key in RESERVED:
            raise ConstraintDefinitionError(
                f"{name}: parameter name {key!r} must be an identifier not in {sorted(RESERVED)}"
            )
        if not is_number(value) or not math.isfinite(value):
            raise ConstraintDefinitionError(
                f"{name}: parameter {key!r} must be a finite number, got {value!r}"
            )
        out[key] = float(value)
    return out


def _check_frames(frames: Mapping, name: str) -> dict[str, str]:
    if not isinstance(frames, Mapping):
        raise ConstraintDefinitionError(f"{name}: frames must be a mapping, got {frames!r}")
    from .expression_parser import RESERVED

    for key, value in frames.items():
        if not isinstance(key, str) or not key.isidentifier() or key in RESERVED:
            raise ConstraintDefinitionError(
                f"{name}: frame symbol {key!r} must be an identifier not in {sorted(RESERVED)}"
            )
        if not isinstance(value, str):
            raise ConstraintDefinitionError(f"{name}: frames[{key!r}] must be a frame name")
    return dict(frames)


def _rows(phi, n: int, frames: Mapping, params: Mapping, source: str, name: str) -> list:
    """The rows as SymPy expressions over the allowed symbols (strings parsed, callables called)."""
    import sympy

    from .expression_parser import ExpressionParser

    symbols = ExpressionConstraint.symbols(n, list(frames), list(params))
    if callable(phi) and not isinstance(phi, sympy.Basic):
        phi = _call_rows(phi, symbols, name)
    if isinstance(phi, str | sympy.Basic):
        phi = [phi]
    if not isinstance(phi, Sequence | sympy.MatrixBase) or len(phi) == 0:
        raise ConstraintDefinitionError(f"{name}: phi: expected {PHI}, got {phi!r}")
    parser = ExpressionParser({"p": 3, "q": n, **dict.fromkeys(frames, 3)}, {"t", *params}, source)
    allowed = {s for v in symbols.values() for s in (v if isinstance(v, list) else [v])}
    rows = []
    for i, row in enumerate(phi):
        if isinstance(row, str):
            rows.append(parser.parse(row, f"phi[{i}]"))
            continue
        expr = sympy.sympify(row) if is_number(row) else row
        if not isinstance(expr, sympy.Expr):
            raise ConstraintDefinitionError(
                f"{name}: phi[{i}]: expected a string or a SymPy expression, got {row!r}"
            )
        stray = sorted(str(s) for s in expr.free_symbols - allowed)
        if stray:
            raise ConstraintDefinitionError(
                f"{name}: phi[{i}] uses symbols {stray} that are not inputs; use those of "
                f"ExpressionConstraint.symbols (p, q, t, frames {list(frames)}, parameters "
                f"{sorted(params)})"
            )
        rows.append(expr)
    return rows


def _call_rows(fn: Callable, symbols: dict, name: str):
    try:
        parameters = inspect.signature(fn).parameters
    except (TypeError, ValueError):
        parameters = {}
    takes_all = any(p.kind is p.VAR_KEYWORD for p in parameters.values())
    args = symbols if takes_all else {k: v for k, v in symbols.items() if k in parameters}
    try:
        return fn(**args)
    except Exception as exc:
        raise ConstraintDefinitionError(
            f"{name}: phi {getattr(fn, '__name__', fn)!r} raised {type(exc).__name__}: {exc} "
            f"when called with the symbols {sorted(args)}"
        ) from exc


def _library_name(rows, name: str) -> str:
    """A readable prefix of the library's file name (the key follows it)."""
    return "expr_m" + str(len(rows))
