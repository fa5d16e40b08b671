"""A run's figures and view drawn on a process pool (holoforce.outputs.render)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest
from processes import gone
from test_plots import synthetic_log

from holoforce.exceptions import LogError
from holoforce.outputs.plots import PAPER_FIGURES, RUN_PLOTS
from holoforce.outputs.render import VIEW, output_tasks, render_one, render_outputs


def test_the_tasks_are_the_asked_files_in_their_order():
    assert output_tasks(plots=True, paper_figures=False, view=True) == [*RUN_PLOTS, VIEW]
    assert output_tasks(plots=True, paper_figures=True, view=False) == [
        *RUN_PLOTS, *PAPER_FIGURES
    ]  # fmt: skip
    assert output_tasks(plots=False, paper_figures=True, view=True) == [VIEW]
    assert output_tasks(plots=False, paper_figures=False, view=False) == []


def test_the_pool_writes_the_same_files_as_one_process(tmp_path):
    log = synthetic_log()
    tasks = output_tasks(plots=True, paper_figures=True, view=False)
    calls = []

    def alongside():
        calls.append(os.getpid())
        path = tmp_path / "pool" / "report.md"
        path.write_text("report")
        return [path]

    (tmp_path / "pool").mkdir()
    pooled = render_outputs(log, tmp_path / "pool", tasks, workers=2, alongside=alongside)
    serial = render_outputs(log, tmp_path / "one", tasks, workers=1)
    assert calls == [os.getpid()]  # the report is written here, once
    assert [p.name for p in pooled] == [f"{t}.png" for t in tasks] + ["report.md"]
    assert [p.name for p in serial] == [f"{t}.png" for t in tasks]
    for a, b in zip(pooled, serial, strict=False):
        assert a.read_bytes() == b.read_bytes(), a.name  # Agg draws the same pixels


def test_one_task_writes_its_file(tmp_path):
    path = render_one(synthetic_log(), tmp_path, "force", format="svg")
    assert path == tmp_path / "force.svg" and path.read_text().lstrip().startswith("<?xml")


def test_a_task_error_is_raised_here(tmp_path):
    with pytest.raises(LogError, match="unknown figure 'nope'"):
        render_outputs(synthetic_log(), tmp_path, ["tracking", "nope"], workers=2)
    with pytest.raises(LogError, match="unknown figure format"):
        render_outputs(synthetic_log(), tmp_path, ["tracking"], format="gif")


def test_no_task_still_does_the_work_alongside(tmp_path):
    assert render_outputs(synthetic_log(), tmp_path, [], alongside=lambda: [tmp_path]) == [
        tmp_path
    ]


# --- a pool started before the run (#27) -------------------------------------------------------


def _loaded(name: str) -> bool:
    import sys

    return name in sys.modules


def _mathtext_ready() -> bool:
    """Whether matplotlib's mathtext parser (built at its first use, once a process) exists."""
    from matplotlib.mathtext import MathTextParser

    return MathTextParser._parser is not None


def test_a_pool_started_before_the_run_is_ready_and_draws_the_same_files(tmp_path):
    """#27: the run starts the pool before it simulates; its workers have the figures' font
    and mathtext ready, leave Ctrl-C to the run, and draw what one process draws."""
    import signal

    from holoforce.outputs.render import output_pool

    log = synthetic_log()
    tasks = output_tasks(plots=True, paper_figures=False, view=False)
    with output_pool(len(tasks), workers=2) as pool:
        assert pool is not None
        assert all(pool.submit(_mathtext_ready).result() for _ in range(4))
        assert pool.submit(signal.getsignal, signal.SIGINT).result() == signal.SIG_IGN
        pooled = render_outputs(log, tmp_path / "pool", tasks, pool=pool)
    serial = render_outputs(log, tmp_path / "one", tasks, workers=1)
    assert [p.name for p in pooled] == [p.name for p in serial] == [f"{t}.png" for t in tasks]
    for a, b in zip(pooled, serial, strict=True):
        assert a.read_bytes() == b.read_bytes(), a.name
    with pytest.raises(RuntimeError, match="shutdown"):
        pool.submit(_loaded, "os")  # shut down on leaving


def test_the_pools_workers_leave_meshcat_to_the_views_task():
    """#27: a worker imports meshcat (IPython, tornado) only for the view's task. Checked in a
    fresh interpreter: a pool forked from this one has whatever an earlier test imported here."""
    code = textwrap.dedent(
        """
        import sys
        from holoforce.outputs.render import output_pool

        def loaded(name):
            return name in sys.modules

        assert "meshcat" not in sys.modules, "the parent imported meshcat"
        with output_pool(6, workers=2) as pool:
            print(sum(pool.submit(loaded, "meshcat").result() for _ in range(4)))
        """
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "0"


def test_no_pool_for_fewer_than_two_tasks_or_one_worker_and_shut_down_on_an_error():
    from holoforce.outputs.render import output_pool

    for tasks, workers in ((1, None), (5, 1), (0, 4)):
        with output_pool(tasks, workers) as pool:
            assert pool is None, (tasks, workers)
    with pytest.raises(KeyError), output_pool(3, workers=2) as pool:
        raise KeyError("a divergence, a Ctrl-C")
    with pytest.raises(RuntimeError, match="shutdown"):
        pool.submit(_loaded, "os")


_KILLED_RUN = """
import os, time
from holoforce.outputs.render import output_pool

def pid():
    time.sleep(0.5)
    return os.getpid()

with output_pool(5, workers=2) as pool:
    print(*sorted({f.result() for f in [pool.submit(pid), pool.submit(pid)]}), flush=True)
    os.kill(os.getpid(), 9)
"""



@pytest.mark.skipif(not os.path.isdir("/proc"), reason="reads /proc")
def test_the_pools_workers_end_when_the_run_is_killed():
    """A run killed while it simulates leaves no idle drawing worker behind (rfc/0014)."""
    import subprocess
    import sys
    import time

    done = subprocess.run([sys.executable, "-c", _KILLED_RUN], capture_output=True, text=True,
                          timeout=120)  # fmt: skip
    workers = [int(p) for p in done.stdout.split()]
    assert done.returncode == -9 and len(workers) == 2
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and not all(gone(p) for p in workers):
        time.sleep(0.1)
    assert all(gone(p) for p in workers)
