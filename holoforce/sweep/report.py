"""What a finished sweep shows: metrics over the swept parameters, and its worst cases.

``DIR/plots/<parameter>.png`` plots the chosen metrics against each numeric varied parameter
(finished runs as dots, diverged and failed runs as red crosses along the top of each panel);
``DIR/report.md`` gives the counts, the range of each metric over the finished runs, and the
worst cases, each with the ``holoforce run`` command that reruns it alone (the same scenario,
overrides and seed, so the same run).
"""

from __future__ import annotations

import math
import shlex
import warnings
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

from .results import HEAD, STATUS, TAIL, atomic_write
from .runner import OK
from .spec import Case, format_value

PLOTS_DIR = "plots"
REPORT_FILE = "report.md"

#: Metrics ranked and plotted by default, when the summary has them (first one present ranks).
PREFERRED_METRICS = (
    "max_e_m_after",
    "rms_e_m_after",
    "max_lam_err_after",
    "rms_lam_err_after",
    "peak_tau",
    "max_phi",
    "l2_margin",
)
MAX_PLOTTED = 6


def metric_columns(rows: Sequence[Mapping], params: Iterable[str]) -> list[str]:
    """Numeric metric columns of the table, in table order."""
    skip = {*HEAD, *params, *STATUS, *TAIL}
    names: dict[str, None] = {}
    for row in rows:
        for name, value in row.items():
            if name not in skip and _is_number(value):
                names.setdefault(name)
    return list(names)


def _is_number(value) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def choose_metrics(available: Sequence[str], wanted: Sequence[str] | None = None) -> list[str]:
    """The metrics to plot: those asked for, else the preferred ones present, else the first few.

    A preferred name matches a column of that name or its vector entries (``peak_tau.0``, ...).
    A wanted metric that the results lack is left out with a warning (the sweep has run by then;
    its report should not fail).
    """
    if wanted:
        missing = [m for m in wanted if m not in available]
        if missing:
            warnings.warn(
                f"no metric {', '.join(map(repr, missing))} in the results; they have "
                f"{', '.join(available) or 'none'}",
                stacklevel=2,
            )
        present = [m for m in wanted if m in available]
        if present:
            return present
    chosen = [
        name
        for pref in PREFERRED_METRICS
        for name in available
        if name == pref or name.startswith(f"{pref}.")
    ]
    return (chosen or list(available))[:MAX_PLOTTED]


def rank_metric(available: Sequence[str], rank_by: str | None = None) -> str | None:
    """The metric that orders the worst cases (largest first)."""
    if rank_by is not None:
        if rank_by in available:
            return rank_by
        warnings.warn(
            f"no metric {rank_by!r} to rank by; the results have {', '.join(available) or 'none'}",
            stacklevel=2,
        )
    chosen = choose_metrics(available)
    return chosen[0] if chosen else None


def worst_rows(rows: Sequence[Mapping], metric: str | None, count: int) -> list[Mapping]:
    """Diverged and failed runs first (by case), then the largest values of ``metric``."""
    bad = [r for r in rows if r.get("status") != OK]
    good = [r for r in rows if r.get("status") == OK]
    if metric is not None:
        good.sort(key=lambda r: _sort_key(r.get(metric)), reverse=True)
    else:
        good = []
    return (bad + good)[:count]


def _sort_key(value) -> float:
    if not _is_number(value) or math.isnan(value):
        return -math.inf
    return float(value)


def rerun_command(scenario: str | Path, case: Case, out: str | None = None) -> str:
    """The shell command that reruns one case alone with ``holoforce run``."""
    words = ["holoforce", "run", str(scenario)]
    for key, value in case.overrides.items():
        words += ["--set", f"{key}={format_value(value)}"]
    if out is not None:
        words += ["--out", out]
    return shlex.join(words)


# --- plots --------------------------------------------------------------------------------


#: Most curves drawn in one panel (one per combination of the other parameters' values).
MAX_CURVES = 8


def plot_parameter(
    path: Path,
    rows: Sequence[Mapping],
    param: str,
    metrics: Sequence[str],
    others: Sequence[str] = (),
) -> None:
    """One figure: each metric against one parameter, diverged runs marked.

    When the rows form a grid whose other parameters (``others``) take at most
    :data:`MAX_CURVES` combinations of values, each combination is one curve; otherwise (random
    samples) the points are scattered.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ncols = min(3, len(metrics))
    nrows = math.ceil(len(metrics) / ncols)
    fig, axes = plt.subplots(
        nrows, ncols, figsize=(4.2 * ncols, 3.2 * nrows), squeeze=False, constrained_layout=True
    )
    ok = [r for r in rows if r.get("status") == OK and _is_number(r.get(param))]
    bad = [r for r in rows if r.get("status") != OK and _is_number(r.get(param))]
    groups: dict[tuple, list] = {}
    for r in ok:
        groups.setdefault(tuple(_hashable(r.get(o)) for o in others), []).append(r)
    curves = len(groups) <= MAX_CURVES
    if not curves:
        groups = {(): ok}
    for ax, metric in zip(axes.flat, metrics, strict=False):
        finite = []
        for i, (key, members) in enumerate(sorted(groups.items(), key=lambda kv: str(kv[0]))):
            pts = sorted((r[param], r[metric]) for r in members if _is_number(r.get(metric)))
            if not pts:
                continue
            xs, ys = zip(*pts, strict=True)
            finite += [y for y in ys if math.isfinite(y)]
            label = ", ".join(f"{o}={_cell(v)}" for o, v in zip(others, key, strict=False))
            style = "o-" if curves and len(pts) > 1 else "o"
            ax.plot(xs, ys, style, ms=4, lw=1, color=f"C{i % 10}", label=label or "finished")
        if bad:
            top = max(finite, default=1.0)
            ax.plot(
                [r[param] for r in bad],
                [top] * len(bad),
                "x",
                color="red",
                ms=7,
                label="diverged / failed",
            )
        ax.set_xlabel(axis_label(param))
        ax.set_ylabel(axis_label(metric))
        ax.grid(True, alpha=0.3)
    for ax in list(axes.flat)[len(metrics) :]:
        ax.set_visible(False)
    if axes.flat[0].get_legend_handles_labels()[0]:
        axes.flat[0].legend(fontsize="small")
    fig.suptitle(f"sweep over {param} ({len(rows)} runs)")
    tmp = path.with_name(f".{path.stem}.tmp.png")
    try:
        fig.savefig(tmp, dpi=110)
    finally:
        plt.close(fig)
    tmp.replace(path)


def axis_label(name: str) -> str:
    """A sweep axis's label: the key and, where it is known, its unit (``max_phi [m]``)."""
    unit = unit_of(name)
    return f"{name} [{unit}]" if unit else name


def unit_of(name: str) -> str | None:
    """The unit of a summary metric (``rms_lam_err_after``: N) or of a scenario key whose
    documentation gives one in parentheses (``simulation.step``: s); ``None`` when unknown."""
    import re

    from ..outputs.report import RUN_METRICS
    from ..scenario import SECTIONS
    from ..scenario.fields import field_docs

    metrics = {key: unit for key, _, unit in RUN_METRICS}
    base = re.sub(r"\.\d+$", "", name)  # peak_tau_per_joint.0
    if base in metrics:
        return metrics[base].split(" ")[0]
    section, _, rest = name.partition(".")
    part = SECTIONS.get(section)
    docs = field_docs(part) if part is not None and rest else {}
    doc = docs.get(rest) or docs.get(rest.rpartition(".")[0], "")  # a table's entry: its table
    found = re.search(r"\((m|s|N|rad|Hz|kg|N·m|rad/s|N·m·s/rad|N·s/m|1/s|1/s²)\)", doc)
    return found.group(1) if found else None


# --- report -------------------------------------------------------------------------------


def write_report(
    directory: str | Path,
    rows: Sequence[Mapping],
    cases: Sequence[Case],
    *,
    scenario: str | Path,
    params: Sequence[str],
    numeric_params: Sequence[str] | None = None,
    metrics: Sequence[str] | None = None,
    rank_by: str | None = None,
    worst: int = 5,
    title: str = "",
    notes: Sequence[str] = (),
) -> Path:
    """Plots and ``report.md`` for a sweep's rows; returns the report's path."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    available = metric_columns(rows, params)
    plotted = choose_metrics(available, metrics) if available else []
    ranked = rank_metric(available, rank_by) if available else None
    numeric = list(numeric_params if numeric_params is not None else params)
    figures = []
    if plotted and rows:
        (directory / PLOTS_DIR).mkdir(parents=True, exist_ok=True)
        for param in numeric:
            name = f"{_file_name(param)}.png"
            others = [p for p in params if p != param]
            plot_parameter(directory / PLOTS_DIR / name, rows, param, plotted, others)
            figures.append((param, f"{PLOTS_DIR}/{name}"))
    text = _report_text(
        rows,
        cases,
        scenario=scenario,
        params=params,
        metrics=plotted or available,
        ranked=ranked,
        worst=worst,
        figures=figures,
        title=title,
        notes=notes,
    )
    path = directory / REPORT_FILE
    atomic_write(path, lambda f: f.write(text))
    return path


def _file_name(param: str) -> str:
    return "".join(c if c.isalnum() or c in "._-" else "_" for c in param)


def _report_text(
    rows, cases, *, scenario, params, metrics, ranked, worst, figures, title, notes
) -> str:
    counts = {status: 0 for status in ("ok", "diverged", "failed")}
    for r in rows:
        counts[r.get("status", "failed")] = counts.get(r.get("status", "failed"), 0) + 1
    lines = [f"# {title or 'Sweep of ' + str(scenario)}", ""]
    lines += [f"Scenario: `{scenario}`", f"Varied: {', '.join(f'`{p}`' for p in params)}", ""]
    lines += [
        f"{len(rows)} runs: {counts['ok']} finished, {counts['diverged']} diverged, "
        f"{counts['failed']} failed.",
        "",
    ]
    lines += [f"- {note}" for note in notes] + ([""] if notes else [])
    ok = [r for r in rows if r.get("status") == OK]
    if metrics and ok:
        lines += [
            "## Metrics over the finished runs",
            "",
            "| metric | min | median | max |",
            "|---|---|---|---|",
        ]
        for m in metrics:
            vals = sorted(r[m] for r in ok if _is_number(r.get(m)))
            if vals:
                mid = (
                    vals[len(vals) // 2]
                    if len(vals) % 2
                    else 0.5 * (vals[len(vals) // 2 - 1] + vals[len(vals) // 2])
                )
                lines.append(f"| {m} | {vals[0]:.6g} | {mid:.6g} | {vals[-1]:.6g} |")
        lines.append("")
    chosen = worst_rows(rows, ranked, worst)
    if chosen:
        order = f"largest `{ranked}` first" if ranked else "no metric to rank by"
        lines += [f"## Worst cases (diverged and failed first, then {order})", ""]
        head = ["case", *params, "status", *([ranked] if ranked else []), "error"]
        lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for r in chosen:
            cells = [str(r.get("case"))] + [_cell(r.get(p)) for p in params]
            cells += [str(r.get("status"))] + ([_cell(r.get(ranked))] if ranked else [])
            cells.append(_cell(r.get("error")).replace("|", "\\|"))
            lines.append("| " + " | ".join(cells) + " |")
        lines += ["", "Rerun one alone:", "", "```bash"]
        for r in chosen:
            case = _case_at(cases, r.get("case"))
            if case is not None:
                out = f"runs/sweep_case_{case.index}"
                lines += [f"# case {case.index}", rerun_command(scenario, case, out)]
        lines += ["```", ""]
    for param, rel in figures:
        lines += [f"## Metrics over `{param}`", "", f"![{param}]({rel})", ""]
    return "\n".join(lines)


def _case_at(cases: Sequence[Case], index) -> Case | None:
    """Case ``index`` of the sweep's cases (in index order, made on demand), if it is there."""
    if not isinstance(index, int) or not 0 <= index < len(cases):
        return None
    case = cases[index]
    return case if case.index == index else None


def _hashable(value):
    """A parameter value as a dictionary key: lists (a payload [link, mass, com]) as tuples."""
    if isinstance(value, list | tuple):
        return tuple(_hashable(v) for v in value)
    return value


def _cell(value) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)
