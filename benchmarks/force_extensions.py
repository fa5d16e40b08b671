"""What each force extension buys: the paper's example and every showcase, per option.

For each scenario and each ``controller.force_extension`` ("none", "integral", "composite",
"normal_adaptive") one run of ``--duration`` seconds (default 4; the scenarios' own 10 s cost
≈ 90 CPU-s per Panda run), and its metrics after the 1 s transient: RMS and max of ‖e_m‖ and
|λ̃|, peak |τ|, the largest |θ̂_i|/(M_i + ε) over θ̂ and θ̂_n (≤ 1 is the projection's
guarantee) and max |η| (the integral's, or the normal_adaptive feedforward's).
Writes ``OUT/force_extensions.json`` and ``OUT/force_extensions.md`` (a markdown table)::

    PYTHONPATH=. python benchmarks/force_extensions.py --duration 4 --workers 2 --out runs/fx
"""

from __future__ import annotations

import argparse
import json
import warnings
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from holoforce import atomic
from holoforce.control.force_extension import FORCE_EXTENSIONS
from holoforce.exceptions import DivergenceError
from holoforce.outputs.summary import summarize
from holoforce.simulation import build_simulation

SCENARIOS = (
    "examples/paper_two_link.toml",
    "examples/panda_plane.toml",
    "examples/panda_wipe_plane.toml",
    "examples/panda_slot_line.toml",
    "examples/ur5_sphere.toml",
)


def measure(scenario: str, extension: str, duration: float) -> dict:
    """One run's row of the table."""
    overrides = {"simulation.duration": duration, "controller.force_extension": extension}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sim = build_simulation(scenario, overrides=overrides)
    diverged = None
    try:
        log = sim.run()
    except DivergenceError as exc:
        diverged, log = f"t = {exc.time:.3g} s: {exc}", exc.log
    s = summarize(log)
    g = sim.controller.gains
    theta = np.asarray(log.theta_hat)
    if "theta_hat_normal" in log.extra:
        theta = np.vstack([theta, log.extra["theta_hat_normal"]])
    ratio = float(np.max(np.max(np.abs(theta), axis=0) / (g.M + g.epsilon))) if theta.size else None
    eta = log.extra.get("force_integral", log.extra.get("normal_feedforward"))
    return {
        "scenario": Path(scenario).stem,
        "extension": extension,
        "duration": duration,
        "rms_e_m_after": s["rms_e_m_after"],
        "max_e_m_after": s["max_e_m_after"],
        "rms_lam_err_after": s["rms_lam_err_after"],
        "max_lam_err_after": s["max_lam_err_after"],
        "peak_tau": s["peak_tau"],
        "theta_bound_ratio": ratio,
        "max_eta": None if eta is None else float(np.max(np.abs(eta))),
        "diverged": diverged,
    }


COLUMNS = (
    ("rms_e_m_after", "RMS ‖e_m‖ (rad)"),
    ("max_e_m_after", "max |e_m| (rad)"),
    ("rms_lam_err_after", "RMS λ̃ (N)"),
    ("max_lam_err_after", "max |λ̃| (N)"),
    ("peak_tau", "peak |τ| (N·m)"),
    ("theta_bound_ratio", "max |θ̂_i|/(M_i+ε)"),
    ("max_eta", "max |η| (N)"),
)


def table(rows: list[dict]) -> str:
    """The rows as a markdown table (metrics after the 1 s transient)."""
    def cell(v):
        return "—" if v is None else f"{v:.4g}"

    lines = [
        "| scenario | extension | " + " | ".join(label for _, label in COLUMNS) + " |",
        "|---|---|" + "---|" * len(COLUMNS),
    ]
    for r in rows:
        name = r["extension"] + (" (diverged)" if r["diverged"] else "")
        lines.append(
            f"| {r['scenario']} | {name} | " + " | ".join(cell(r[k]) for k, _ in COLUMNS) + " |"
        )
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=4.0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", default="runs/force_extensions")
    parser.add_argument("--scenario", action="append", help="only these scenarios")
    parser.add_argument(
        "--extension", action="append", choices=FORCE_EXTENSIONS, help="only these options"
    )
    args = parser.parse_args(argv)
    extensions = args.extension or FORCE_EXTENSIONS
    jobs = [(s, e) for s in (args.scenario or SCENARIOS) for e in extensions]
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        futures = [pool.submit(measure, s, e, args.duration) for s, e in jobs]
        rows = [f.result() for f in futures]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    atomic.write_text(out / "force_extensions.json", json.dumps(rows, indent=2) + "\n")
    atomic.write_text(out / "force_extensions.md", table(rows))
    print(table(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
