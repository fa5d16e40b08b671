"""Plots of a run: tracking, force, estimates, torques, constraint residual; the paper's figures.

Every figure is a :class:`matplotlib.figure.Figure` drawn on the Agg canvas (no display, no
pyplot state), saved as PNG atomically (a temporary file in the same folder, then
``os.replace``). matplotlib is imported by the first figure drawn, not with this module: a
run's process that only writes its report, or hands the figures to its pool, never imports it.
The signals are the paper's (docs/theory.md#errors):

* motion: q1 against q1d and q̇1 against q̇1d for each independent joint (e_m = q1d − q1),
* force: λ against λd and λ̃ = λd − λ for each constraint,
* estimates θ̂ of the update law (10)–(11), with the bound the projection enforces dashed
  (±(M_i + ε) for (11), ±M_i for Remark 2's simplified projection),
* torques τ of the control law (9), and the residual |φ(q, t)| of the true constraint.

:func:`paper_figures` draws Figs. 2–6 of Chiu, Lian & Wu (2004), Section 4.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..atomic import atomic_open
from ..exceptions import LogError
from ..simulation.records import RunRecords
from .settings import DEFAULT_DPI, FORMATS

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: Arrays every log has (RFC 0001, "Simulation → outputs").
REQUIRED_SIGNALS = ("t", "q", "dq", "lam", "lam_d", "q1d", "dq1d", "tau", "theta_hat", "phi")

#: File names of :func:`plot_run`, in order.
RUN_PLOTS = ("tracking", "force", "estimates", "torques", "residual")

#: File names of :func:`paper_figures` (the paper's Figs. 2–6), in order.
PAPER_FIGURES = (
    "fig2_position",
    "fig3_velocity",
    "fig4_force_error",
    "fig5_estimates",
    "fig6_torques",
)

#: Smallest |φ| drawn on the log-scale residual plot (exact zeros would vanish).
RESIDUAL_FLOOR = 1e-16

_DESIRED_STYLE = {"color": "tab:red", "linestyle": "--", "linewidth": 1.2}


# --- the signals of a run ------------------------------------------------------------------


@dataclass(frozen=True)
class RunSeries:
    """The arrays of a log, checked for shape and consistency, as (T, k) float arrays.

    Build it with :meth:`from_log`; every plot reads only this.
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    lam: np.ndarray
    lam_d: np.ndarray
    q1d: np.ndarray
    dq1d: np.ndarray
    tau: np.ndarray
    theta_hat: np.ndarray
    phi: np.ndarray
    q1_index: np.ndarray  #: indices of the independent joints q1 in q
    joint_names: tuple[str, ...]
    joint_units: tuple[str, ...]  #: "rad" (revolute) or "m" (prismatic), per joint
    theta_bounds: np.ndarray | None  #: the projection bounds M_i of (10), if logged
    title: str
    contact: np.ndarray | None = None  #: (T,) True in contact (MuJoCo engine), else None
    parameter_names: tuple[str, ...] = ()  #: the parameterisation's names of θ, if logged
    max_residual: float | None = None  #: the run's tolerance on |φ| (simulation.max_residual)
    projection: str = "pomet_praly"  #: controller.options.projection ("simplified", "none")
    epsilon: float = 0.0  #: the projection's ε of (11)

    @property
    def enforced_bounds(self) -> np.ndarray | None:
        """The bound on |θ̂_i| the projection enforces: M_i + ε for (11), M_i for Remark 2's
        simplified projection, ``None`` without a projection or without logged M_i."""
        if self.theta_bounds is None or self.projection == "none":
            return None
        return self.theta_bounds + (self.epsilon if self.projection == "pomet_praly" else 0.0)

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.q.shape[1]

    @property
    def m(self) -> int:
        """Number of scalar constraints."""
        return self.lam.shape[1]

    @property
    def q1(self) -> np.ndarray:
        """The independent joints q1 (T, n − m)."""
        return self.q[:, self.q1_index]

    @property
    def dq1(self) -> np.ndarray:
        """q̇1 (T, n − m)."""
        return self.dq[:, self.q1_index]

    @property
    def lam_tilde(self) -> np.ndarray:
        """λ̃ = λd − λ (T, m)."""
        return self.lam_d - self.lam

    @classmethod
    def from_log(cls, log, robot=None) -> RunSeries:
        """Check a log (a :class:`~holoforce.simulation.log.Log` or any object/mapping with
        the same arrays and ``meta``) and return its signals.

        Args:
            log: the log.
            robot: the :class:`~holoforce.robot.Robot` of the run, if at hand; it gives the
                joint names and units (else they come from ``meta``, else "joint i" in rad).

        Raises:
            LogError: a signal is missing, has the wrong number of samples or columns, the
                time is not finite and increasing, or ``robot`` has another number of joints.
        """
        arrays = {name: _signal(log, name) for name in REQUIRED_SIGNALS}
        t = arrays.pop("t").reshape(-1)
        if t.size < 2:
            raise LogError(f"log has {t.size} time sample(s); at least 2 are needed to plot")
        if not np.isfinite(t).all() or np.any(np.diff(t) <= 0):
            raise LogError("log time 't' must be finite and strictly increasing")
        for name, arr in arrays.items():
            if arr.shape[0] != t.size:
                raise LogError(
                    f"log signal {name!r} has {arr.shape[0]} samples but 't' has {t.size} "
                    "(truncated or inconsistent log)"
                )
        n = arrays["q"].shape[1]
        m = arrays["lam"].shape[1]
        expected = {"dq": n, "tau": n, "lam_d": m, "phi": m, "q1d": n - m, "dq1d": n - m}
        for name, width in expected.items():
            if arrays[name].shape[1] != width:
                raise LogError(
                    f"log signal {name!r} has {arrays[name].shape[1]} columns, expected {width} "
                    f"for n = {n} joints and m = {m} constraints"
                )
        meta = log_meta(log)
        q1_index = _q1_index(meta, n, m)
        if robot is not None:
            if robot.nq != n:
                raise LogError(
                    f"log has q of width {n} but robot {robot.name!r} has nq = {robot.nq}: "
                    "the log comes from another robot"
                )
            names = tuple(robot.joint_names)
            units = tuple(
                "m" if _is_prismatic(j.shortname()) else "rad" for j in robot.model.joints[1:]
            )
        else:
            names, units = _joint_names(meta, n), _joint_units(meta, n)
        contact = getattr(log, "extra", {}).get("contact")
        if contact is not None:
            contact = np.asarray(contact, dtype=float).reshape(t.size, -1).min(axis=1) > 0.5
        records = _from_records(RunRecords.from_meta(meta), arrays["theta_hat"].shape[1])
        return cls(
            t=t,
            q1_index=q1_index,
            joint_names=names,
            joint_units=units,
            contact=contact,
            **records,
            **arrays,
        )


def log_meta(log) -> dict:
    """The ``meta`` dictionary of a log ({} if it has none)."""
    meta = log.get("meta") if isinstance(log, Mapping) else getattr(log, "meta", None)
    if meta is None:
        return {}
    if not isinstance(meta, Mapping):
        raise LogError(f"log meta must be a dictionary, got {type(meta).__name__}")
    return dict(meta)


def _signal(log, name: str) -> np.ndarray:
    value = log.get(name) if isinstance(log, Mapping) else getattr(log, name, None)
    if value is None:
        raise LogError(f"log has no signal {name!r} (a log needs {', '.join(REQUIRED_SIGNALS)})")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise LogError(f"log signal {name!r} is not numeric: {exc}") from None
    if arr.ndim == 1:
        arr = arr.reshape(-1, 1) if name != "t" else arr
    if arr.ndim != (1 if name == "t" else 2):
        raise LogError(f"log signal {name!r} has shape {arr.shape}; expected (samples, width)")
    return arr


def _q1_index(meta: dict, n: int, m: int) -> np.ndarray:
    part = meta.get("partition")
    if isinstance(part, Mapping) and "q1" in part:
        idx = part["q1"]
    elif isinstance(part, Mapping) and "q2" in part:
        idx = [i for i in range(n) if i not in {int(j) for j in part["q2"]}]
    elif part is None and m == 0:
        idx = list(range(n))
    else:
        raise LogError(
            "log meta has no 'partition' with the indices 'q1' of the independent joints; "
            f"got {part!r}"
        )
    try:
        arr = np.asarray(idx, dtype=int).reshape(-1)
    except (TypeError, ValueError):
        raise LogError(f"log meta partition q1 must be joint indices, got {idx!r}") from None
    if arr.size != n - m or np.any(arr < 0) or np.any(arr >= n):
        raise LogError(
            f"log meta partition q1 = {arr.tolist()} does not name n − m = {n - m} of the "
            f"{n} joints"
        )
    return arr


def _per_joint(meta: dict, key: str, n: int) -> Sequence | None:
    """The list ``key`` of the log's meta (or of its ``robot``), if it has one entry a joint."""
    values = meta.get(key)
    robot = meta.get("robot")
    if values is None and isinstance(robot, Mapping):
        values = robot.get(key)
    if isinstance(values, Sequence) and not isinstance(values, str) and len(values) == n:
        return values
    return None


def _joint_names(meta: dict, n: int) -> tuple[str, ...]:
    names = _per_joint(meta, "joint_names", n)
    if names is not None:
        return tuple(str(x) for x in names)
    return tuple(f"joint {i + 1}" for i in range(n))


def _joint_units(meta: dict, n: int) -> tuple[str, ...]:
    kinds = _per_joint(meta, "joint_types", n)
    if kinds is not None:
        return tuple("m" if _is_prismatic(str(k)) else "rad" for k in kinds)
    return ("rad",) * n


def _is_prismatic(kind: str) -> bool:
    """True for "prismatic" or a Pinocchio prismatic joint (``JointModelPX``, ...Prismatic...)."""
    short = kind.removeprefix("JointModel")
    return "prismatic" in kind.lower() or (len(short) == 2 and short[0] == "P")


def _from_records(records: RunRecords, r: int) -> dict:
    """What the plots take from the run's records: its name, the θ bounds M_i and names (if
    there are r of them), the residual tolerance, the projection variant and its ε of (11)."""
    bounds = records.theta_bounds
    out = {
        "title": records.name,
        "theta_bounds": bounds if bounds is not None and len(bounds) == r else None,
        "parameter_names": records.parameter_names if len(records.parameter_names) == r else (),
        "max_residual": records.max_residual,
    }
    if records.law is not None:
        kind = records.law.options.projection
        out["projection"] = str(getattr(kind, "value", kind))
        out["epsilon"] = float(records.law.gains.epsilon)
    return out


def run_title(meta: dict) -> str:
    """A short name of the run for titles: its records' scenario name ("" without one)."""
    return RunRecords.from_meta(meta).name


# --- figure helpers ------------------------------------------------------------------------

#: Heights (inches) of the figure's header: the title line and one row of figure legend.
_TITLE_IN, _LEGEND_IN = 0.45, 0.3
#: Width (inches) left of a panel for its y label and tick labels (0.785005 fits).
_LEFT_IN = 1.05
#: Height (inches) of a panel's own title.
_PANEL_TITLE_IN = 0.3


def _figure(
    rows: int,
    cols: int,
    title: str,
    *,
    height: float = 2.2,
    width: float = 4.2,
    right: float = 0.15,
    legend: bool = False,
    panel_titles: bool = True,
) -> tuple[Figure, np.ndarray]:
    """A grid of axes with fixed margins in inches (much faster than a layout engine).

    The header holds the title and, with ``legend``, a row for a figure legend (drawn by
    :func:`_header_legend`), so that neither touches a panel; ``right`` leaves room for
    legends beside the panels (:func:`_side_legend`); each panel gets room for a title.
    """
    vgap = 0.55 + (_PANEL_TITLE_IN if panel_titles else 0.0)
    hgap = _LEFT_IN + right  # the next panel's y labels, and this panel's side legend
    header = _TITLE_IN + (_LEGEND_IN if legend else 0.0) + (_PANEL_TITLE_IN if panel_titles else 0)
    axes_w = width - 0.9
    fig_w = _LEFT_IN + cols * axes_w + (cols - 1) * hgap + right + 0.15
    fig_h = height * rows + vgap * (rows - 1) + header + 0.55
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(fig_w, fig_h), dpi=DEFAULT_DPI)
    FigureCanvasAgg(fig)
    fig.subplots_adjust(
        left=_LEFT_IN / fig_w,
        right=1 - (right + 0.15) / fig_w,
        bottom=0.55 / fig_h,
        top=1 - header / fig_h,
        wspace=hgap / axes_w,
        hspace=vgap / height,
    )
    axes = np.atleast_2d(fig.subplots(rows, cols, sharex=True, squeeze=False))
    if title:
        fig.suptitle(title, y=1 - 0.12 / fig_h, va="top")
    for ax in axes[-1]:
        ax.set_xlabel("time t (s)")
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
        ax.ticklabel_format(axis="y", useOffset=False)
    return fig, axes


def _header_legend(fig: Figure, ax) -> None:
    """One legend for the whole figure, in the header row under the title (never on data)."""
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(
        handles, labels, loc="upper center",
        bbox_to_anchor=(0.5, 1 - _TITLE_IN / fig.get_figheight()),
        ncol=max(len(labels), 1), frameon=False, fontsize="small",
    )  # fmt: skip


def _side_legend(ax, ncol: int = 1) -> None:
    """The panel's legend to the right of it, outside the axes (never on data)."""
    ax.legend(
        loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, fontsize="small",
        ncol=ncol, frameon=False,
    )  # fmt: skip


def _panel_title(ax, text: str) -> None:
    ax.set_title(text, fontsize="medium", loc="left")


def _hide_unused(axes: np.ndarray, used: int) -> None:
    """Hide the panels past ``used``; the last visible panel of each column shows its times."""
    for i, ax in enumerate(axes.flat):
        if i >= used:
            ax.set_visible(False)
    rows, cols = axes.shape
    for c in range(cols):
        visible = [axes[r, c] for r in range(rows) if axes[r, c].get_visible()]
        if visible:
            visible[-1].xaxis.set_tick_params(labelbottom=True)
            visible[-1].set_xlabel("time t (s)")


def _titled(run: RunSeries, what: str) -> str:
    return f"{run.title} — {what}" if run.title else what


def _rate_unit(unit: str) -> str:
    return f"{unit}/s"


def _torque_unit(unit: str) -> str:
    return "N·m" if unit == "rad" else "N"


def _columns(count: int) -> int:
    """Panels per row: one column up to three panels, then two."""
    return 1 if count <= 3 else 2


def check_format(fmt: str) -> str:
    """``fmt`` if it is one of :data:`FORMATS` (else a :class:`LogError` naming them)."""
    if fmt not in FORMATS:
        raise LogError(f"unknown figure format {fmt!r}; expected one of {', '.join(FORMATS)}")
    return fmt


def save_figure(fig: Figure, path: str | Path, *, dpi: float | None = None) -> Path:
    """Write a figure atomically (a temporary file in the same folder, then os.replace), in
    the format of the path's suffix (:data:`FORMATS`), at ``dpi`` (default
    :data:`DEFAULT_DPI`).

    The file gets the usual mode of a new file (``mkstemp`` alone would make it 0600).
    """
    path = Path(path)
    fmt = check_format(path.suffix.lstrip(".").lower() or "png")
    with atomic_open(path, "wb") as fh:
        fig.savefig(fh, format=fmt, dpi=dpi or DEFAULT_DPI)
    return path


# --- the run figures -----------------------------------------------------------------------


def figure_tracking(run: RunSeries) -> Figure:
    """q1 vs q1d and q̇1 vs q̇1d for each independent joint (one row per joint)."""
    k = run.q1.shape[1]
    fig, axes = _figure(k, 2, _titled(run, "motion tracking"), legend=True)
    for row, j in enumerate(run.q1_index):
        unit, name = run.joint_units[j], run.joint_names[j]
        ax = axes[row, 0]
        ax.plot(run.t, run.q1[:, row], label="actual")
        ax.plot(run.t, run.q1d[:, row], label="desired (q1d, q̇1d)", **_DESIRED_STYLE)
        shade_lost_contact(ax, run)
        ax.set_ylabel(f"position ({unit})")
        _panel_title(ax, f"{name}: position")
        ax = axes[row, 1]
        ax.plot(run.t, run.dq1[:, row])
        ax.plot(run.t, run.dq1d[:, row], **_DESIRED_STYLE)
        ax.set_ylabel(f"velocity ({_rate_unit(unit)})")
        _panel_title(ax, f"{name}: velocity")
    _header_legend(fig, axes[0, 0])
    return fig


def shade_lost_contact(ax, run: RunSeries) -> None:
    """Shade the spans where the tool lost contact after touching first (a MuJoCo run; nothing
    otherwise, and no "contact lost" legend entry for a run that never lifted off)."""
    if run.contact is None or run.contact.all():
        return
    lost = ~run.contact
    if run.contact.any():  # lost only after the first contact (as the summary counts lift-offs)
        lost[: int(np.argmax(run.contact))] = False
    if not lost.any():
        return
    edges = np.flatnonzero(np.diff(np.concatenate([[0], lost.astype(int), [0]])))
    label = "contact lost"
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        ax.axvspan(run.t[a], run.t[min(b, run.t.size - 1)], color="tab:orange", alpha=0.25,
                   linewidth=0, label=label)  # fmt: skip
        label = None


def figure_force(run: RunSeries) -> Figure:
    """λ vs λd and the force error λ̃ = λd − λ for each constraint (one row per constraint)."""
    fig, axes = _figure(run.m, 2, _titled(run, "constraint force"), legend=True)
    for j in range(run.m):
        which = f"constraint {j + 1}" if run.m > 1 else "constraint"
        ax = axes[j, 0]
        ax.plot(run.t, run.lam[:, j], label="λ measured")
        ax.plot(run.t, run.lam_d[:, j], label="λd desired", **_DESIRED_STYLE)
        ax.plot([], [], color="tab:purple", label="λ̃ = λd − λ")
        shade_lost_contact(ax, run)
        ax.set_ylabel("force (N)")
        _panel_title(ax, f"{which}: force")
        ax = axes[j, 1]
        ax.plot(run.t, run.lam_tilde[:, j], color="tab:purple")
        ax.axhline(0.0, color="black", linewidth=0.6)
        shade_lost_contact(ax, run)
        ax.set_ylabel("force error (N)")
        _panel_title(ax, f"{which}: force error")
    _header_legend(fig, axes[0, 0])
    return fig


#: Units of the standard parameterisation's inertial parameters (and friction), by suffix.
PARAMETER_UNITS = {
    "m": "kg", "mcx": "kg·m", "mcy": "kg·m", "mcz": "kg·m",
    **{name: "kg·m²" for name in ("Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz", "armature")},
    "fv": "N·m·s/rad", "fc": "N·m",
}  # fmt: skip

#: Parameters per panel when their names give no body to group them by.
_PER_PANEL = 6


def parameter_groups(names: Sequence[str]) -> list[tuple[str, list[int]]]:
    """The estimates grouped for plotting: (title, parameter indices) per panel.

    Names ``body.param`` (the standard and base parameterisations: ``panda_joint2.mcx``,
    ``panda_joint2.fv``) are grouped by the body (the link moved by that joint, with the
    joint's friction); other names (``theta1`` ...) get one panel each up to 12, else
    panels of :data:`_PER_PANEL` in order.
    """
    r = len(names)
    if r and all("." in name for name in names):
        groups: dict[str, list[int]] = {}
        for i, name in enumerate(names):
            groups.setdefault(name.split(".", 1)[0], []).append(i)
        return [(f"body of {body}", idx) for body, idx in groups.items()]
    if r <= 12:
        return [(f"θ̂{i + 1}" + (f" ({names[i]})" if names[i] != f"theta{i + 1}" else ""), [i])
                for i in range(r)]  # fmt: skip
    chunks = [list(range(k, min(k + _PER_PANEL, r))) for k in range(0, r, _PER_PANEL)]
    return [(f"θ̂{idx[0] + 1}…θ̂{idx[-1] + 1}", idx) for idx in chunks]


def _parameter_label(name: str) -> str:
    """The legend entry of a grouped estimate: the parameter and its unit (``mcx (kg·m)``)."""
    short = name.split(".", 1)[1] if "." in name else name
    unit = PARAMETER_UNITS.get(short.split("[", 1)[0])
    return f"{short} ({unit})" if unit else short


def figure_estimates(run: RunSeries) -> Figure:
    """The estimates θ̂ of (10)–(11), grouped by body with the parameterisation's names;
    dashed, the bound the projection enforces (:attr:`RunSeries.enforced_bounds`: ±(M_i + ε)
    for (11), ±M_i for the simplified one), each in its estimate's colour.

    One panel per parameter when each is alone (the paper's six), with a figure legend; a
    panel per body otherwise, its estimates in distinct colours, with its legend beside it.
    """
    r = run.theta_hat.shape[1]
    names = run.parameter_names or tuple(f"theta{i + 1}" for i in range(r))
    groups = parameter_groups(names) if r else [("no estimates", [])]
    single = all(len(idx) == 1 for _, idx in groups)
    cols = min(3, len(groups)) if single else _columns(len(groups))
    rows = math.ceil(len(groups) / cols)
    fig, axes = _figure(
        rows, cols, _titled(run, "parameter estimates"),
        width=4.2 if single else 4.6, right=0.0 if single else 1.9, legend=single,
    )  # fmt: skip
    bounds = run.enforced_bounds
    pomet = run.projection == "pomet_praly"
    words = "±(M_i + ε): the bound (11) enforces" if pomet else "±M_i: the bound"
    short = "±(M_i + ε)" if pomet else "±M_i"  # beside a panel
    for ax, (title, idx) in zip(axes.flat, groups, strict=False):
        _panel_title(ax, title)
        colors = _distinct_colors(len(idx))
        for i, color in zip(idx, colors, strict=True):
            label = "θ̂_i estimate" if single else _parameter_label(names[i])
            color = "tab:green" if single else color
            ax.plot(run.t, run.theta_hat[:, i], label=label, color=color)
            if bounds is not None:
                bound_label = words if single else None
                for sign in (1, -1):
                    ax.axhline(sign * bounds[i], color="gray" if single else color,
                               linestyle="--", linewidth=1.0,
                               label=bound_label if sign > 0 else None)  # fmt: skip
        ax.set_ylabel("θ̂" if single else "estimate (SI units)")
        if not single and idx:
            if bounds is not None:  # bounds off the data's scale would flatten it
                _fit_to_lines(ax, run.theta_hat[:, idx])
                ax.plot([], [], color="gray", linestyle="--", label=f"{short} (same colour)")
            _side_legend(ax)
    _hide_unused(axes, len(groups))
    if single:
        _header_legend(fig, axes[0, 0])
    return fig


def _distinct_colors(count: int) -> list:
    """``count`` colours no two alike (tab10 up to 10, tab20 up to 20, then a colormap)."""
    from matplotlib import colormaps

    if count <= 10:
        return [colormaps["tab10"](k) for k in range(count)]
    if count <= 20:
        return [colormaps["tab20"](k) for k in range(count)]
    return [colormaps["turbo"](k / max(count - 1, 1)) for k in range(count)]


def _fit_to_lines(ax, data: np.ndarray) -> None:
    """Y limits around ``data`` (with a margin), so that far bounds do not squash it."""
    lo, hi = float(np.min(data)), float(np.max(data))
    pad = 0.15 * (hi - lo) if hi > lo else max(0.1 * abs(hi), 1e-3)
    ax.set_ylim(lo - pad, hi + pad)


def figure_torques(run: RunSeries) -> Figure:
    """Control torque τ_j of (9) for every joint (one panel per joint, named in its title)."""
    cols = _columns(run.n)
    fig, axes = _figure(math.ceil(run.n / cols), cols, _titled(run, "control torques"))
    for j, ax in zip(range(run.n), axes.flat, strict=False):
        ax.plot(run.t, run.tau[:, j], color="tab:blue")
        ax.set_ylabel(f"torque ({_torque_unit(run.joint_units[j])})")
        _panel_title(ax, f"τ{j + 1}: {run.joint_names[j]}")
    _hide_unused(axes, run.n)
    return fig


#: Samples of the residual's running maximum drawn (the raw |φ| is a band of round-off).
RESIDUAL_BINS = 400


def residual_envelope(t: np.ndarray, phi: np.ndarray, bins: int = RESIDUAL_BINS):
    """(times, max |φ| per bin): the largest |φ| in each of ``bins`` equal runs of samples,
    at the bin's last time, floored at :data:`RESIDUAL_FLOOR` (exact zeros would vanish)."""
    a = np.abs(np.asarray(phi, dtype=float))
    edges = np.unique(np.linspace(0, len(t), min(bins, len(t)) + 1).astype(int))
    peaks = np.maximum.reduceat(a, edges[:-1])
    return t[edges[1:] - 1], np.maximum(peaks, RESIDUAL_FLOOR)


def figure_residual(run: RunSeries) -> Figure:
    """max |φ_j(q, t)| of the true constraint over short windows, on a log scale, against
    the run's tolerance ``simulation.max_residual`` (the run stops as diverged above it)."""
    fig, axes = _figure(1, 1, _titled(run, "constraint residual"), height=3.0, width=5.5,
                        legend=True, panel_titles=False)  # fmt: skip
    ax = axes[0, 0]
    for j in range(run.m):
        t, peak = residual_envelope(run.t, run.phi[:, j])
        window = f"{(run.t[-1] - run.t[0]) / len(t):.2g} s"
        ax.semilogy(t, peak, label=f"max |φ{j + 1 if run.m > 1 else ''}| per {window}")
    if run.max_residual is not None:
        ax.axhline(run.max_residual, color="tab:red", linestyle="--",
                   label=f"tolerance {run.max_residual:g} (simulation.max_residual)")  # fmt: skip
    ax.set_ylabel("residual |φ| (m or rad)")
    _header_legend(fig, ax)
    return fig


_RUN_FIGURES = {
    "tracking": figure_tracking,
    "force": figure_force,
    "estimates": figure_estimates,
    "torques": figure_torques,
    "residual": figure_residual,
}


def run_figures(log, which: Sequence[str] | None = None) -> dict[str, Figure]:
    """The figures of a log by name: the run's (:data:`RUN_PLOTS`, the default) and the
    paper's (:data:`PAPER_FIGURES`).

    Raises:
        LogError: an unknown name (the message lists the names), or a bad log.
    """
    names = list(RUN_PLOTS if which is None else which)
    known = (*RUN_PLOTS, *PAPER_FIGURES)
    unknown = [name for name in names if name not in known]
    if unknown:
        raise LogError(f"unknown figure {unknown[0]!r}; expected one of {', '.join(known)}")
    run = log if isinstance(log, RunSeries) else RunSeries.from_log(log)
    return {name: {**_RUN_FIGURES, **_PAPER_FIGURE_OF}[name](run) for name in names}


def plot_run(
    log, out_dir: str | Path, *, format: str = "png", dpi: float | None = None
) -> list[Path]:
    """Draw every run figure of a log into ``out_dir`` (tracking.png ... residual.png, or
    ``.svg``/``.pdf`` by ``format``, at ``dpi``).

    Returns the written paths, in the order of :data:`RUN_PLOTS`.
    """
    return _save_all(run_figures(log), out_dir, format, dpi)


def _save_all(figures: Mapping[str, Figure], out_dir, fmt: str, dpi) -> list[Path]:
    out = Path(out_dir)
    check_format(fmt)
    return [save_figure(fig, out / f"{name}.{fmt}", dpi=dpi) for name, fig in figures.items()]


# --- the paper's figures -------------------------------------------------------------------


def _single(title: str, ylabel: str) -> tuple[Figure, object]:
    fig, axes = _figure(1, 1, title, height=3.0, legend=True, panel_titles=False)
    axes[0, 0].set_ylabel(ylabel)
    return fig, axes[0, 0]


#: Lines drawn one by one on the paper's Figs. 5 and 6 (more get a side legend in columns).
_MAX_HEADER_ENTRIES = 6


def _paper_legend(fig: Figure, ax) -> None:
    """The header legend for a few lines; beside the axes, in columns, for many."""
    if len(ax.get_legend_handles_labels()[1]) <= _MAX_HEADER_ENTRIES:
        _header_legend(fig, ax)
        return
    count = len(ax.get_legend_handles_labels()[1])
    ncol = math.ceil(count / 20)
    width, height = fig.get_size_inches()
    extra = 1.3 * ncol
    fig.set_size_inches(width + extra, height)
    fig.subplots_adjust(right=1 - (extra + 0.15) / (width + extra),
                        left=_LEFT_IN / (width + extra))  # fmt: skip
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0,
              fontsize="x-small", ncol=ncol, frameon=False)  # fmt: skip


def _fig2_position(run: RunSeries) -> Figure:
    unit = run.joint_units[int(run.q1_index[0])]
    return _joint1_figure(run, "Fig. 2 — joint 1 position", "q1", unit, run.q1, run.q1d)


def _fig3_velocity(run: RunSeries) -> Figure:
    unit = _rate_unit(run.joint_units[int(run.q1_index[0])])
    return _joint1_figure(run, "Fig. 3 — joint 1 velocity", "q̇1", unit, run.dq1, run.dq1d)


def _joint1_figure(run: RunSeries, title: str, symbol: str, unit: str, value, desired) -> Figure:
    """``symbol`` of the first independent joint against its desired value (Figs. 2, 3)."""
    fig, ax = _single(title, f"{symbol} ({unit})")
    ax.plot(run.t, value[:, 0], label=symbol)
    ax.plot(run.t, desired[:, 0], label=f"{symbol}d", **_DESIRED_STYLE)
    _header_legend(fig, ax)
    return fig


def _fig4_force_error(run: RunSeries) -> Figure:
    fig, ax = _single("Fig. 4 — force error", "λ̃ = λd − λ (N)")
    for k in range(run.m):
        ax.plot(run.t, run.lam_tilde[:, k], label=f"λ̃{k + 1}" if run.m > 1 else "λ̃")
    ax.axhline(0.0, color="black", linewidth=0.6)
    _header_legend(fig, ax)
    return fig


def _fig5_estimates(run: RunSeries) -> Figure:
    fig, ax = _single("Fig. 5 — estimated parameters", "θ̂ (model units)")
    names = run.parameter_names or ()
    for i in range(run.theta_hat.shape[1]):
        named = i < len(names) and names[i] != f"theta{i + 1}"
        ax.plot(run.t, run.theta_hat[:, i], label=names[i] if named else f"θ̂{i + 1}")
    _paper_legend(fig, ax)
    return fig


def _fig6_torques(run: RunSeries) -> Figure:
    unit = run.joint_units[int(run.q1_index[0])]
    fig, ax = _single("Fig. 6 — control torques", f"τ ({_torque_unit(unit)})")
    for k in range(run.n):
        ax.plot(run.t, run.tau[:, k], label=f"τ{k + 1}")
    _paper_legend(fig, ax)
    return fig


#: The paper's Figs. 2–6 by name (:data:`PAPER_FIGURES`), each drawn on its own.
_PAPER_FIGURE_OF = dict(
    zip(
        PAPER_FIGURES,
        (_fig2_position, _fig3_velocity, _fig4_force_error, _fig5_estimates, _fig6_torques),
        strict=True,
    )
)


def _paper_figures(run: RunSeries) -> dict[str, Figure]:
    """Figs. 2–6 of Section 4 as figures, by name (:data:`PAPER_FIGURES`)."""
    return {name: draw(run) for name, draw in _PAPER_FIGURE_OF.items()}


def paper_figures(
    log, out_dir: str | Path, *, format: str = "png", dpi: float | None = None
) -> list[Path]:
    """The paper's Figs. 2–6 for a run of Section 4 (any run with at least one q1 joint).

    * Fig. 2 ``fig2_position.png``: joint-1 position q1 and its desired value q1d (rad),
    * Fig. 3 ``fig3_velocity.png``: joint-1 velocity q̇1 and q̇1d (rad/s),
    * Fig. 4 ``fig4_force_error.png``: the force error λ̃ = λd − λ (N),
    * Fig. 5 ``fig5_estimates.png``: the estimated parameters θ̂,
    * Fig. 6 ``fig6_torques.png``: the control torques of all joints (N·m).

    ``format`` (:data:`FORMATS`) and ``dpi`` as :func:`plot_run`.
    """
    run = log if isinstance(log, RunSeries) else RunSeries.from_log(log)
    return _save_all(_paper_figures(run), out_dir, format, dpi)
