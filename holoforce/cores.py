"""The cores this process may use: the one count that sweeps and figure rendering size by.

A module of its own below every layer (standard library only), so that ``outputs`` (the
figures rendered in parallel) and ``sweep`` (its engines' default workers) ask the same
question the same way.
"""

from __future__ import annotations

import os


def available_cores() -> int:
    """The cores this process may run on (its CPU affinity on Linux, else every core; ≥ 1)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)
