"""Run every benchmark script and print one table: ``holoforce bench`` without the CLI.

``python benchmarks/bench_all.py [--json FILE] [--quick] [--only PATTERN]`` is
``holoforce bench`` with the same flags (see :mod:`holoforce.cli.bench`). It has no ``run()``:
``holoforce bench`` skips it.
"""

from __future__ import annotations

import argparse
import sys

from holoforce.cli import bench


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    bench.add_arguments(parser)
    return bench.run(parser.parse_args(sys.argv[1:] if argv is None else argv))


if __name__ == "__main__":
    sys.exit(main())
