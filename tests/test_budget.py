"""Resource limits: steps, log memory and wall time estimated and refused before a run starts."""

import time
import tracemalloc
import warnings

import pytest

from holoforce.exceptions import ResourceLimitError
from holoforce.scenario import load_scenario
from holoforce.scenario.simulation import LimitsSpec
from holoforce.simulation import build_simulation, simulate
from holoforce.simulation.budget import Budget, format_bytes

PAPER = "examples/paper_two_link.toml"


@pytest.fixture(autouse=True)
def _quiet_projection():
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="initial state projected")
        yield


def _refused(overrides) -> str:
    tracemalloc.start()
    start = time.perf_counter()
    try:
        with pytest.raises(ResourceLimitError) as info:
            build_simulation(PAPER, overrides=overrides)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert time.perf_counter() - start < 30  # refused while building, not after a run
    assert peak < 200e6  # nothing of the size of the run was allocated
    return str(info.value)


def test_a_million_seconds_is_refused_with_its_numbers():
    message = _refused({"simulation.duration": 1e6})
    assert "1e+09 integration steps" in message
    assert "simulation.limits.max_steps = 1e+08" in message
    assert "GB in memory" in message and "simulation.limits.max_log_mb" in message
    assert "paper_two_link.toml" in message
    assert "simulation.log_every" in message  # decimated logging is suggested


def test_a_step_of_1e_300_is_refused_not_a_raw_value_error():
    message = _refused({"simulation.step": 1e-300})
    assert "simulation.step = 1e-300" in message and "max_steps" in message


def test_a_seventeen_hour_run_is_refused_by_its_estimated_wall_time():
    message = _refused({"simulation.duration": 1e5, "simulation.log_every": 1000})
    assert "h of wall time" in message and "simulation.limits.max_hours = 12" in message
    assert "in memory" not in message  # log_every = 1000 makes its log small


def test_log_every_divides_the_estimated_log():
    full = Budget.of(100.0, 1e-3, 1, n=2, m=1, parameters=6)
    tenth = Budget.of(100.0, 1e-3, 10, n=2, m=1, parameters=6)
    assert full.steps == tenth.steps == 100_000
    assert full.rows == 100_001 and tenth.rows == 10_001
    assert tenth.log_bytes * 9 < full.log_bytes


def test_the_estimated_row_size_is_that_of_a_real_log():
    log = simulate(PAPER, overrides={"simulation.duration": 0.02})
    real = sum(
        getattr(log, k).nbytes
        for k in (
            "t",
            "q",
            "dq",
            "lam",
            "lam_d",
            "q1d",
            "dq1d",
            "tau",
            "theta_hat",
            "e_m",
            "s",
            "e_f",
            "phi",
        )
    )
    cost = Budget.of(0.02, log.meta["simulation"]["step"], 1, n=2, m=1, parameters=6)
    assert cost.rows == len(log.t)
    assert 0.7 < cost.log_bytes / real < 1.5


def test_the_limits_are_scenario_keys_that_can_be_raised():
    scn = load_scenario(PAPER, overrides={"simulation.limits.max_steps": 10})
    assert scn.simulation.limits == LimitsSpec(max_steps=10)
    with pytest.raises(ResourceLimitError, match="max_steps = 10"):
        build_simulation(scn, overrides={"simulation.duration": 0.05})
    sim = build_simulation(
        scn, overrides={"simulation.limits.max_steps": 50, "simulation.duration": 0.05}
    )
    assert sim.options.n_steps == 50


def test_a_bad_limit_names_its_key():
    from holoforce.exceptions import ScenarioError

    with pytest.raises(ScenarioError, match=r"simulation\.limits\.max_hours"):
        load_scenario(PAPER, overrides={"simulation.limits.max_hours": -1})


def test_format_bytes():
    assert format_bytes(1.5e9) == "1.5 GB" and format_bytes(12) == "12 B"


def test_mujoco_substeps_count_in_the_estimated_time():
    """#29 (15): plant.mujoco.substeps = 1e8 was accepted (the time ignored the substeps)."""
    message = _refused({"plant.engine": "mujoco", "plant.mujoco.substeps": 100_000_000})
    assert "MuJoCo steps a step" in message and "plant.mujoco.substeps" in message
    assert "simulation.limits.max_hours = 12" in message
    ideal = Budget.of(10.0, 1e-3, 1, n=2, m=1)
    mujoco = Budget.of(10.0, 1e-3, 1, n=2, m=1, substeps=1000)
    assert mujoco.seconds > 10 * ideal.seconds


def test_the_laws_matrices_count_in_the_memory_of_a_run():
    """#29 (6): the adaptation gain Γ is r × r; a robot of many joints is refused by its memory
    against what the machine has."""
    small = Budget.of(1.0, 1e-3, 1, n=2, m=1, parameters=6)
    large = Budget.of(1.0, 1e-3, 1, n=300, m=1, parameters=3000)
    assert large.working_bytes >= 8 * 3000 * 3000 > 1000 * small.working_bytes
    assert 10e9 < large.working_bytes < 20e9  # a 300-joint chain took 12.4 GB
    found = large.problems(LimitsSpec(), available=large.log_bytes + 1)
    assert any("of the law's matrices" in p for p in found)


def test_a_huge_description_is_refused_before_the_run():
    """#29 (10): a 100 MB scenario.description made an 800 MB log that no reader takes."""
    message = _refused({"scenario.description": "x" * 20_000_000})
    assert "metadata would be" in message and "scenario.description" in message
