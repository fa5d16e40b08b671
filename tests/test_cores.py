"""The cores this process may use: its affinity, else every core; one count for every layer."""

import os

from holoforce import cores
from holoforce.sweep.engines import default_workers


def test_the_count_is_this_process_affinity():
    if hasattr(os, "sched_getaffinity"):
        assert cores.available_cores() == len(os.sched_getaffinity(0))
    assert cores.available_cores() >= 1


def test_without_affinity_every_core_counts(monkeypatch):
    monkeypatch.delattr(os, "sched_getaffinity", raising=False)
    monkeypatch.setattr(os, "cpu_count", lambda: None)  # unknown: still one core
    assert cores.available_cores() == 1
    monkeypatch.setattr(os, "cpu_count", lambda: 3)
    assert cores.available_cores() == 3


def test_the_sweep_engines_default_is_the_same_count(monkeypatch):
    monkeypatch.setattr(cores.os, "sched_getaffinity", lambda pid: {0, 1, 2, 3, 4}, raising=False)
    assert default_workers() == cores.available_cores() == 5
