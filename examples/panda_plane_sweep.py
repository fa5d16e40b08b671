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

Results go to ``OUT/<option>_<grid>/results.csv`` (default OUT = runs/panda_plane_sweep);
``--resume`` continues an interrupted sweep. Each sweep prints its worst cases.
"""

from __future__ import annotations

import argparse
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


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("options", nargs="*", help=f"of {', '.join(OPTIONS)} (default: all)")
    parser.add_argument("--grid", choices=tuple(GRIDS), action="append", dest="grids")
    parser.add_argument("--out", type=Path, default=Path("runs/panda_plane_sweep"))
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--resume", action="store_true")
    parser.add_argument("--print", action="store_true", help="print the commands, run nothing")
    args = parser.parse_args(argv)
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
