"""User code kept out of the tool's control flow: os.chdir refused, a raised KeyboardInterrupt
told from Ctrl-C, sys.exit() described (holoforce/usercode.py)."""

import os
import signal

import pytest

from holoforce import usercode
from holoforce.exceptions import RunInterrupted
from holoforce.simulation import simulate


def test_chdir_is_refused_inside_a_guard_only(tmp_path):
    here = os.getcwd()
    with usercode.guard(), pytest.raises(usercode.ChdirRefusedError, match="is refused"):
        os.chdir(tmp_path)
    assert os.getcwd() == here
    os.chdir(tmp_path)  # outside a guard: the hook lets it through
    try:
        assert os.getcwd() == str(tmp_path)
    finally:
        os.chdir(here)


def test_a_raised_keyboard_interrupt_is_told_from_sigint():
    with usercode.guard():
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as exc:
            assert not usercode.from_signal(exc)  # user code raised it
        try:
            os.kill(os.getpid(), signal.SIGINT)
            for _ in range(1000):  # the handler runs between bytecodes
                pass
        except KeyboardInterrupt as exc:
            assert usercode.from_signal(exc)  # Ctrl-C
        else:
            pytest.fail("SIGINT raised no KeyboardInterrupt")
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored


def test_ctrl_c_during_a_guarded_run_is_still_an_interrupt_with_its_log():
    def progress(t, t_end):
        if t > 0.05:
            os.kill(os.getpid(), signal.SIGINT)

    with pytest.raises(RunInterrupted) as info:
        simulate(overrides={"simulation.duration": 0.5}, progress=progress)
    assert info.value.log is not None and 0.04 < info.value.log.t[-1] < 0.2


def test_what_user_code_did_is_described():
    assert usercode.describe(SystemExit(3)) == "SystemExit: it called sys.exit(3)"
    assert usercode.describe(KeyboardInterrupt()).startswith("KeyboardInterrupt: it raised")
    assert usercode.describe(ValueError("x")) == "ValueError: x"


def test_where_sigint_is_ignored_every_keyboard_interrupt_is_user_code():
    """A sweep's pool worker ignores SIGINT: a KeyboardInterrupt there was raised by code."""
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        with usercode.guard():
            try:
                raise KeyboardInterrupt
            except KeyboardInterrupt as exc:
                assert not usercode.from_signal(exc)
    finally:
        signal.signal(signal.SIGINT, previous)


def test_outside_the_main_thread_a_keyboard_interrupt_is_user_code():
    import threading

    seen = []

    def worker():
        with usercode.guard():
            try:
                raise KeyboardInterrupt
            except KeyboardInterrupt as exc:
                seen.append(usercode.from_signal(exc))

    thread = threading.Thread(target=worker)
    thread.start()
    thread.join()
    assert seen == [False]


def test_chdir_is_refused_in_the_thread_that_runs_user_code_only(tmp_path):
    import threading

    errors = []

    def worker():
        with usercode.guard():
            try:
                os.chdir(tmp_path)
            except usercode.ChdirRefusedError as exc:
                errors.append(exc)

    here = os.getcwd()
    thread = threading.Thread(target=worker)
    thread.start()
    thread.join()
    assert len(errors) == 1 and os.getcwd() == here
