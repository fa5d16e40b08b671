"""The paper's example on the MuJoCo engine over contact stiffness and contact friction.

    python examples/mujoco_contact_sweep.py [--out DIR] [--duration T] [--workers W]
        [--timeconst 0.001,0.002,0.005,0.02] [--friction 0,0.3,1]

A grid sweep of examples/paper_two_link.toml with ``plant.engine = "mujoco"``: the contact's
time constant (``plant.mujoco.solref``, critically damped; the alias ``contact.timeconst``)
times MuJoCo's Coulomb μ at the contact (``plant.mujoco.friction``; ``contact.friction``). It
writes DIR/results.csv, the sweep's report and plots (default runs/mujoco_contact_sweep), and
prints one line per case: RMS e_m and RMS λ̃ after the transient, peak τ, max |φ| (the
penetration), the lift-offs and the time without contact. The same sweep from the command line:

    holoforce sweep examples/paper_two_link.toml --set plant.engine=mujoco \\
        --set simulation.duration=4 --vary contact.timeconst=0.001,0.002,0.005,0.02 \\
        --vary contact.friction=0,0.3,1

rfc/0013 and docs/guides/mujoco.md show its results.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from holoforce.sweep import LocalEngine, build_spec, sweep_scenario

SCENARIO = Path(__file__).resolve().parent / "paper_two_link.toml"
COLUMNS = (
    ("rms_e_m_after", "RMS e_m (rad)", ".4g"),
    ("rms_lam_err_after", "RMS λ̃ (N)", ".4g"),
    ("peak_tau", "peak τ (N·m)", ".4g"),
    ("max_phi", r"max \|φ\| (m)", ".2e"),  # escaped: a cell of a Markdown table
    ("contact.lift_offs", "lift-offs", "g"),
    ("contact.time_without_contact", "time without contact (s)", ".3g"),
)


def table(rows: list[dict], keys: list[str]) -> str:
    """The sweep's rows as a Markdown table: the varied keys, then :data:`COLUMNS`."""
    head = [*keys, *(title for _, title, _ in COLUMNS)]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for row in sorted(rows, key=lambda r: [float(r[k]) for k in keys]):
        cells = [f"{float(row[k]):g}" for k in keys]
        for name, _, fmt in COLUMNS:
            value = row.get(name)
            cells.append("—" if value in (None, "") else format(float(value), fmt))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> list[dict]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="runs/mujoco_contact_sweep", help="output folder")
    parser.add_argument("--duration", type=float, default=4.0, help="simulated time (s)")
    parser.add_argument("--workers", type=int, default=None, help="processes (default: cores)")
    parser.add_argument("--timeconst", default="0.001,0.002,0.005,0.02", help="solref (s)")
    parser.add_argument("--friction", default="0,0.3,1", help="contact μ")
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)

    spec = build_spec(
        SCENARIO,
        [f"contact.timeconst={args.timeconst}", f"contact.friction={args.friction}"],
        fixed={"plant.engine": "mujoco", "simulation.duration": args.duration},
    )
    outcome = sweep_scenario(
        SCENARIO, spec, args.out, engine=LocalEngine(args.workers), force=True,
        progress=not args.no_progress,
    )  # fmt: skip
    print(outcome.summary)
    print(table(outcome.rows, spec.keys))
    return outcome.rows


if __name__ == "__main__":
    main()
