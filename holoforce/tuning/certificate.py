"""The certificate of a tuning: what was assumed, what was solved, what was checked.

``certificate.json`` holds everything (:meth:`Certificate.to_dict`; read back with
:meth:`Certificate.load`); ``certificate.md`` says it in words; ``tradeoff.png`` draws the
trade-off curve with the pick, ``worst_cases.png`` the distributions over the set of each
metric for the tuned and the reference gains. Every file is written atomically (a temporary
file, then a rename): a certificate is never half written.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..atomic import atomic_path, write_text
from ..exceptions import OutputPathError
from .bounds import BOUND_NAMES, SetBounds
from .frontier import Pick, TradePoint
from .verify import GAIN_KEYS, METRICS, Verification, compare

#: What a certified gain guarantees, and what it does not (printed by design and tune).
GUARANTEE = (
    "Certified gains satisfy (14)–(16) and LMI (22) with margin for the sampled bounds k̄, d̄3, "
    "so criterion (6) holds with attenuation 1/γ for every plant within those bounds; not "
    "guaranteed: that sampling found the true suprema, plants outside the set, torque "
    "limits, or tracking better than hand-tuned gains (the bounds are conservative)."
)

SCHEMA = "holoforce.certificate/1"


@dataclass(frozen=True)
class Certificate:
    """A tuning's result (see the module docstring)."""

    scenario: str
    uncertainty_set: dict[str, Any]
    bounds: SetBounds
    givens: dict[str, Any]
    gains: dict[str, Any]
    lmi: dict[str, Any]
    curve: list[TradePoint]
    pick: Pick
    tuned: Verification
    reference: Verification
    iterations: list[dict[str, Any]] = field(default_factory=list)
    reference_label: str = "scenario"
    timings: dict[str, float] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    @property
    def passed(self) -> bool:
        """The tuned gains satisfy the conditions with margin and no case of the set failed."""
        return bool(self.lmi.get("conditions_hold")) and self.tuned.passed

    def to_dict(self) -> dict[str, Any]:
        return {
            "schema": SCHEMA,
            "passed": self.passed,
            "guarantee": GUARANTEE,
            "scenario": self.scenario,
            "uncertainty_set": self.uncertainty_set,
            "bounds": self.bounds.to_dict(),
            "givens": self.givens,
            "gains": self.gains,
            "lmi": self.lmi,
            "curve": [p.to_dict() for p in self.curve],
            "pick": {"index": self.pick.index, "rule": self.pick.rule, "reason": self.pick.reason},
            "tuned": self.tuned.to_dict(),
            "reference": self.reference.to_dict(),
            "reference_label": self.reference_label,
            "comparison": compare(self.tuned, self.reference),
            "iterations": self.iterations,
            "timings": self.timings,
            "notes": self.notes,
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Certificate:
        if d.get("schema") != SCHEMA:
            raise OutputPathError(f"not a holoforce certificate (schema {d.get('schema')!r})")
        p = d["pick"]
        return cls(
            d["scenario"],
            dict(d["uncertainty_set"]),
            SetBounds.from_dict(d["bounds"]),
            dict(d["givens"]),
            dict(d["gains"]),
            dict(d["lmi"]),
            [TradePoint.from_dict(x) for x in d["curve"]],
            Pick(p["index"], p["rule"], p["reason"]),
            Verification.from_dict(d["tuned"]),
            Verification.from_dict(d["reference"]),
            list(d.get("iterations", [])),
            d.get("reference_label", "scenario"),
            dict(d.get("timings", {})),
            list(d.get("notes", [])),
        )

    @classmethod
    def load(cls, path: str | Path) -> Certificate:
        """A certificate from its ``certificate.json`` (or the folder holding it)."""
        path = Path(path)
        path = path / "certificate.json" if path.is_dir() else path
        try:
            return cls.from_dict(json.loads(path.read_text()))
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise OutputPathError(f"cannot read the certificate {path}: {exc}") from None

    # --- writing --------------------------------------------------------------------------

    def write(self, directory: str | Path, *, plots: bool = True) -> Path:
        """Write certificate.json, certificate.md and (``plots``) the figures into ``directory``."""
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        if plots:
            self._plot_tradeoff(directory / "tradeoff.png")
            self._plot_distributions(directory / "worst_cases.png")
        write_text(
            directory / "certificate.json", json.dumps(self.to_dict(), indent=1, default=_json)
        )
        write_text(directory / "certificate.md", self.markdown(plots=plots))
        return directory

    def markdown(self, *, plots: bool = True) -> str:
        """The certificate in words (what certificate.md holds)."""
        b, lmi, ref = self.bounds, self.lmi, self.reference_label
        u = self.uncertainty_set
        verdict = "PASSED" if self.passed else "NOT PASSED"
        lines = [
            f"# Gain certificate: {Path(self.scenario).name} — {verdict}",
            "",
            f"Scenario `{self.scenario}`.",
            "",
            f"> {GUARANTEE}",
            "",
            "## Gains",
            "",
            f"| gain | tuned | {ref} |",
            "|---|---|---|",
        ]
        for k in GAIN_KEYS:
            lines.append(
                f"| {k} | {_fmt(self.gains.get(k))} | {_fmt(self.reference.gains.get(k))} |"
            )
        lines += [
            "",
            f"Givens: Λm = {_fmt(self.givens['Lambda_m'])}, kf = {_fmt(self.givens['kf'])}, "
            f"ρ4 = {_fmt(self.givens['rho4'])}, LMI margin μ = {_fmt(self.givens['margin'])}.",
            "",
            "## The uncertainty set",
            "",
            f"Rule `{u['sampling']}`, {u['size']} cases, seed {u['seed']}.",
            "",
            "| key | low | high |",
            "|---|---|---|",
        ]
        for name, (lo, hi) in u["ranges"].items():
            lines.append(f"| `{name}` | {lo:g} | {hi:g} |")
        lines += [
            "",
            "## Bounds over the set",
            "",
            "| bound | value | plain sampling | raised by the search | how |",
            "|---|---|---|---|---|",
        ]
        for name in BOUND_NAMES:
            x = b.bounds[name]
            lines.append(
                f"| {name} | {x.value:.6g} | {x.sampled:.6g} | {100 * x.raised_by:.3g} % "
                f"| {x.how} |"
            )
        lines += [""] + [f"- {n}" for n in b.notes]
        lines += [
            "",
            "## LMI (22) and the conditions (14)–(16)",
            "",
            f"λmin(P − γ²Q) = {lmi['min_eig']:.6g} (margin μ = {_fmt(self.givens['margin'])}); "
            f"certified γ = {lmi['certified_gamma']:.6g}; block margins "
            + ", ".join(f"{v:.4g}" for v in lmi["block_min_eigs"])
            + ".",
            "",
            f"| condition | tuned: lhs > rhs | {ref}: lhs > rhs |",
            "|---|---|---|",
        ]
        for c, r in zip(lmi["conditions"], lmi["reference_conditions"], strict=True):
            lines.append(
                f"| {c['name']} {c['expression']} | {c['lhs']:.6g} > {c['rhs']:.6g} "
                f"{'ok' if c['holds'] else 'VIOLATED'} | {r['lhs']:.6g} > {r['rhs']:.6g} "
                f"{'ok' if r['holds'] else 'VIOLATED'} |"
            )
        for extra in lmi.get("also_needed", []):
            lines.append(f"- also needed by Lemma 1: {extra}")
        lines += [
            "",
            "## The trade-off",
            "",
            f"Pick: rule `{self.pick.rule}` — {self.pick.reason}.",
            "",
            "| γ | ‖K‖ | tr K + tr Pm + tr Λf | Λf | peak τ (run) | RMS e_m (run) | RMS λ̃ (run) |",
            "|---|---|---|---|---|---|---|",
        ]
        for i, p in enumerate(self.curve):
            mark = " **(pick)**" if i == self.pick.index else ""
            lambda_f = _fmt(p.designed["Lambda_f"])
            lines.append(
                f"| {p.gamma:.4g}{mark} | {p.K_norm:.5g} | {p.size:.5g} | {lambda_f} | "
                f"{_fmt(p.run.get('peak_tau'))} | {_fmt(p.run.get('rms_e_m'))} | "
                f"{_fmt(p.run.get('rms_lam_err'))} |"
            )
        if plots:
            lines += ["", "![trade-off](tradeoff.png)"]
        t, r = self.tuned, self.reference
        lines += [
            "",
            "## Verification over the set",
            "",
            f"{t.cases} cases, seed {t.seed} (sweeps in `{t.directory}` and `{r.directory}`).",
            "",
            f"| worst | tuned | {ref} |",
            "|---|---|---|",
        ]
        for name, is_max in METRICS.items():
            kind = "max" if is_max else "min"
            lines.append(
                f"| {kind} {name} | {_fmt(t.worst[name]['value'])} "
                f"| {_fmt(r.worst[name]['value'])} |"
            )
        for v in (t, r):
            label = "tuned" if v is t else ref
            lines += ["", f"### {label}: {len(v.failures)} failed case(s)", ""]
            for f in v.failures[:10]:
                lines += [f"- case {f.case}: {f.reason}", "", f"  `{f.command}`", ""]
            lines += [f"Worst cases of the {label} gains, each rerun alone by:", ""]
            for name in METRICS:
                w = v.worst[name]
                if w.get("command"):
                    lines += [
                        f"- {name} = {_fmt(w['value'])} (case {w['case']}):",
                        "",
                        f"  `{w['command']}`",
                        "",
                    ]
        if plots:
            lines += ["![worst cases](worst_cases.png)", ""]
        if self.iterations:
            lines += ["## Iterations", ""]
            lines += [f"- {it['summary']}" for it in self.iterations]
        if self.timings:
            lines += ["", "## Time", ""]
            lines += [f"- {k}: {v:.1f} s" for k, v in self.timings.items()]
        lines += [""] + [f"- {n}" for n in self.notes]
        return "\n".join(lines) + "\n"

    def _plot_tradeoff(self, path: Path) -> None:
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt

        g = [p.gamma for p in self.curve]
        fig, axes = plt.subplots(1, 2, figsize=(9, 3.6))
        axes[0].plot([p.K_norm for p in self.curve], g, "o-")
        axes[0].set_xlabel("‖K‖")
        axes[0].set_ylabel("γ (attenuation 1/γ)")
        taus = [p.run.get("peak_tau", math.nan) for p in self.curve]
        axes[1].plot(taus, g, "o-")
        axes[1].set_xlabel("peak τ of the scenario's run [N·m]")
        ref_tau = self.lmi.get("reference_run", {}).get("peak_tau")
        if ref_tau is not None:
            axes[1].axvline(ref_tau, color="gray", ls="--", label=f"{self.reference_label} gains")
            axes[1].legend()
        p = self.curve[self.pick.index]
        axes[0].plot([p.K_norm], [p.gamma], "r*", ms=14)
        axes[1].plot([p.run.get("peak_tau", math.nan)], [p.gamma], "r*", ms=14)
        fig.suptitle(f"LMI (22) trade-off, pick: {self.pick.rule}")
        fig.tight_layout()
        _save(fig, path)

    def _plot_distributions(self, path: Path) -> None:
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt

        names = list(METRICS)
        fig, axes = plt.subplots(1, len(names), figsize=(3.2 * len(names), 3.2))
        for ax, name in zip(axes, names, strict=True):
            for v, label in ((self.tuned, "tuned"), (self.reference, self.reference_label)):
                vals = [x for x in v.values.get(name, []) if math.isfinite(x)]
                if vals:
                    ax.hist(vals, bins=20, alpha=0.6, label=label)
            ax.set_title(name)
        axes[0].legend()
        fig.tight_layout()
        _save(fig, path)


def _save(fig, path: Path) -> None:
    import matplotlib.pyplot as plt

    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format="png", dpi=110)
    finally:
        plt.close(fig)


def _json(x: Any) -> Any:
    import numpy as np

    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    raise TypeError(f"not JSON: {type(x).__name__}")


def _fmt(x: Any) -> str:
    if x is None:
        return "–"
    if isinstance(x, int | float):
        return f"{x:.5g}"
    return json.dumps(x)
