"""The uncertainty-set sweep of the force extensions on the Panda plane (rfc/0015).

Two ``holoforce sweep`` grids per force extension, each case 2 s, the metrics after the 1 s
transient:

* ``plant``: mass scale {1.0, 1.1, 1.2} × payload {0.1, 0.5, 1.0} kg on panda_link7, on the
  largest constraint error of the set (plane offset +2 cm, extra tilt +4°);
* ``corners``: the four corners of the constraint error, offset {0, 2} cm × extra tilt {0, 4}°,
  on the largest plant error of the set (mass × 1.2, 1 kg payload).

The full 3 × 3 × 2 × 2 box costs 36 cases of ≈ 40 CPU-s per option; these 13 (9 + 4, one
shared) cover its plant axes and its constraint corners at the largest error of the others.

    python examples/panda_plane_sweep.py                          # every option, both grids
    python examples/panda_plane_sweep.py integral --grid corners  # one option, one grid
    python examples/panda_plane_sweep.py --print                  # the commands only
    python examples/panda_plane_sweep.py --table                  # the worst cases, a table

Results go to ``OUT/<option>_<grid>/results.csv`` (default OUT = runs/panda_plane_sweep);
``--resume`` continues an interrupted sweep. Each sweep prints its worst cases.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import shlex
import sys
from pathlib import Path

from holoforce.cli import main as holoforce

ROOT = Path(__file__).resolve().parent.parent
OPTIONS = ("none", "integral", "composite", "normal_adaptive")


def _payloads(masses: tuple[float, ...]) -> str:
    return ",".join(f'["panda_link7",{m},[0.0,0.0,0.15]]' for m in masses)


#: The axes of each grid (--vary) and what it holds fixed (--set).
GRIDS = {
    "plant": (
        ("plant.mass_scale=1.0,1.1,1.2", f"plant.payload={_payloads((0.1, 0.5, 1.0))}"),
        (
            "constraint.overrides.uncertainty.offset=0.02",
            "constraint.overrides.uncertainty.tilt_deg=4.0",
        ),
    ),
    "corners": (
        (
            "constraint.overrides.uncertainty.offset=0.0,0.02",
            "constraint.overrides.uncertainty.tilt_deg=0.0,4.0",
        ),
        ("plant.mass_scale=1.2", 'plant.payload=["panda_link7",1.0,[0.0,0.0,0.15]]'),
    ),
}


def sweep_arguments(option: str, grid: str, out: Path, workers: int, resume: bool) -> list[str]:
    """The ``holoforce sweep`` arguments of one option's grid."""
    axes, fixed = GRIDS[grid]
    args = ["sweep", "examples/panda_plane.toml"]
    for axis in axes:
        args += ["--vary", axis]
    for value in (*fixed, "simulation.duration=2.0", f'controller.force_extension="{option}"'):
        args += ["--set", value]
    args += ["--workers", str(workers), "--out", str(out / f"{option}_{grid}"), "--no-progress"]
    args += ["--rank-by", "rms_lam_err_after", "--worst", "3"]
    return args + (["--resume"] if resume else [])


#: A case's four uncertainty values, from its row and its grid's fixed values (where unvaried).
CASE_KEYS = (
    "plant.mass_scale",
    "plant.payload",
    "constraint.overrides.uncertainty.offset",
    "constraint.overrides.uncertainty.tilt_deg",
)


def _fixed(grid: str) -> dict[str, str]:
    return dict(value.split("=", 1) for value in GRIDS[grid][1])


def cases(out: Path, option: str) -> dict[tuple, dict]:
    """One option's rows over both grids by their four uncertainty values (the case the two
    grids share counted once)."""
    rows = {}
    for grid in GRIDS:
        with open(out / f"{option}_{grid}" / "results.csv", newline="") as handle:
            for row in csv.DictReader(handle):
                values = {**_fixed(grid), **{k: row[k] for k in CASE_KEYS if k in row}}
                rows[tuple(json.loads(values[k])[1] if k == "plant.payload" else float(values[k])
                           for k in CASE_KEYS)] = row
    return rows


def _where(key: tuple) -> str:
    scale, payload, offset, tilt = key
    return f"×{scale:g}, {payload:g} kg, {100 * offset:g} cm, {tilt:g}°"


def _worst(rows: dict[tuple, dict], column: str) -> tuple[float, tuple]:
    key = max(rows, key=lambda k: float(rows[k][column]))
    return float(rows[key][column]), key


def table(out: Path) -> str:
    """The worst case per option over both grids, a markdown table (docs/force-extensions.md)."""
    lines = [
        "| option | cases: ok / diverged / failed | worst RMS ‖e_m‖ (rad), where | e_m ratio to "
        "`none`, per case | worst RMS $\\tilde{\\lambda}$ (N), where | worst max "
        "\\|$\\tilde{\\lambda}$\\| (N) | peak \\|τ\\| (N·m) | max \\|φ_true\\| (m) | "
        "smallest L2 margin |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    baseline = cases(out, "none")
    for option in OPTIONS:
        rows = cases(out, option)
        status = [row["status"] for row in rows.values()]
        counts = [status.count(s) for s in ("ok", "diverged", "failed")]
        e_m, e_m_at = _worst(rows, "rms_e_m_after")
        lam, lam_at = _worst(rows, "rms_lam_err_after")
        ratios = [float(rows[k]["rms_e_m_after"]) / float(baseline[k]["rms_e_m_after"])
                  for k in rows]
        ratio = "1" if option == "none" else f"{min(ratios):.3f}–{max(ratios):.3f}"
        lines.append(
            f"| {option} | {len(rows)}: {' / '.join(map(str, counts))} | {e_m:.4g} "
            f"({_where(e_m_at)}) | {ratio} | {lam:.4g} ({_where(lam_at)}) | "
            f"{_worst(rows, 'max_lam_err_after')[0]:.4g} | {_worst(rows, 'peak_tau')[0]:.4g} | "
            f"{_worst(rows, 'max_phi')[0]:.1e} | "
            f"{min(float(row['l2_margin']) for row in rows.values()):.4f} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("options", nargs="*", help=f"of {', '.join(OPTIONS)} (default: all)")
    parser.add_argument("--grid", choices=tuple(GRIDS), action="append", dest="grids")
    parser.add_argument("--out", type=Path, default=Path("runs/panda_plane_sweep"))
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--resume", action="store_true")
    parser.add_argument("--print", action="store_true", help="print the commands, run nothing")
    parser.add_argument("--table", action="store_true",
                        help="print the worst cases of finished sweeps as a table, run nothing")
    args = parser.parse_args(argv)
    if args.table:
        print(table(args.out.resolve()))
        return 0
    unknown = sorted(set(args.options) - set(OPTIONS))
    if unknown:
        parser.error(f"unknown option(s) {unknown}: choose from {list(OPTIONS)}")
    status = 0
    out = args.out.resolve()  # from where the script was started
    os.chdir(ROOT)  # the scenario path of the commands is relative to the repository
    for option in args.options or OPTIONS:
        for grid in args.grids or tuple(GRIDS):
            command = sweep_arguments(option, grid, out, args.workers, args.resume)
            print("holoforce " + shlex.join(command), flush=True)
            if not args.print:
                status = max(status, holoforce(command))
    return status


if __name__ == "__main__":
    sys.exit(main())
