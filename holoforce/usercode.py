"""User code kept out of the tool's control flow: what a user's φ, factory or controller may do.

holoforce runs code that the user names (a ``kind = "python"`` constraint's factory and φ, a
controller, a signal): see rfc/0014, "Trust boundaries". Such code can end the process, change
the working folder or recurse without end; none of it may take the tool's control flow:

* :data:`USER_ERRORS`, ``(Exception, SystemExit)``: what a call into user code catches, so that
  a ``sys.exit()`` in a factory is that factory's failure (named), not a silent exit 0;
* :func:`guard`: while it is active, ``os.chdir`` (and ``os.fchdir``) raises
  :class:`ChdirRefusedError` at the call, inside the user's function, which the caller then
  reports as that function's failure (the outputs stay where they were checked); and a
  ``KeyboardInterrupt`` that no SIGINT delivered (user code raised it) is told apart from
  Ctrl-C by :func:`from_signal`;
* :func:`user_function`: ``name() at file:line`` of the user's frame that raised.

The ``os.chdir`` check is an audit hook (:func:`sys.addaudithook`), added once per process
the first time a guard is entered; it does nothing outside a guard.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
import traceback
from collections.abc import Iterator

#: What a call into user code catches: every error, and ``sys.exit()`` (never a Ctrl-C).
USER_ERRORS = (Exception, SystemExit)

_STATE = threading.local()  # per thread: depth of active guards, SIGINT seen
_HOOKED = False
_HOOK_LOCK = threading.Lock()


class ChdirRefusedError(RuntimeError):
    """User code called ``os.chdir`` while holoforce ran it (refused at the call)."""


def _audit(event: str, args: tuple) -> None:
    if event == "os.chdir" and getattr(_STATE, "depth", 0) > 0:
        raise ChdirRefusedError(
            f"os.chdir({args[0]!r}) is refused while holoforce runs user code: the run's "
            f"outputs are written relative to the working folder {os.getcwd()}"
        )


def _install_hook() -> None:
    global _HOOKED  # one audit hook per process: a hook cannot be removed
    with _HOOK_LOCK:
        if not _HOOKED:
            sys.addaudithook(_audit)
            _HOOKED = True


@contextlib.contextmanager
def guard() -> Iterator[None]:
    """Run user code: ``os.chdir`` refused, and SIGINT recorded (main thread, default handler)
    so that :func:`from_signal` tells a Ctrl-C from a user's ``raise KeyboardInterrupt``."""
    _install_hook()
    depth = getattr(_STATE, "depth", 0)
    _STATE.depth = depth + 1
    previous = None
    if depth == 0:
        _STATE.sigint = False
        _STATE.ignored = False
        if threading.current_thread() is threading.main_thread():
            current = signal.getsignal(signal.SIGINT)
            if current is signal.default_int_handler:
                previous = current
                signal.signal(signal.SIGINT, _on_sigint)
            _STATE.ignored = current is signal.SIG_IGN  # a pool worker: no Ctrl-C arrives
    try:
        yield
    finally:
        _STATE.depth = depth
        if previous is not None:
            signal.signal(signal.SIGINT, previous)


def _on_sigint(signum, frame) -> None:
    _STATE.sigint = True
    raise KeyboardInterrupt


def from_signal(exc: BaseException) -> bool:
    """True when a KeyboardInterrupt came from SIGINT (Ctrl-C), or when that cannot be told
    (no guard recorded signals: another handler); False when user code raised it, which is
    always the case outside the main thread (Python delivers signals to the main thread only:
    a sweep's thread pool)."""
    if not isinstance(exc, KeyboardInterrupt):
        return False
    if threading.current_thread() is not threading.main_thread():
        return False
    if getattr(_STATE, "ignored", False) and getattr(_STATE, "depth", 0) > 0:
        return False  # SIGINT is ignored here (a sweep's worker): user code raised it
    if getattr(_STATE, "sigint", None) is None or not _recording():
        return True
    return bool(_STATE.sigint)


def _recording() -> bool:
    return (
        threading.current_thread() is threading.main_thread()
        and signal.getsignal(signal.SIGINT) is _on_sigint
    )


def user_function(exc: BaseException) -> str:
    """``name() at file:line`` of the innermost frame of ``exc`` outside holoforce and the
    Python installation (the user's function that raised), or ``""``."""
    package = os.path.dirname(os.path.abspath(__file__))
    installed = tuple({os.path.abspath(p) for p in (sys.prefix, sys.base_prefix)})
    for frame in reversed(traceback.extract_tb(exc.__traceback__)):
        path = os.path.abspath(frame.filename)
        if not path.startswith(package + os.sep) and not path.startswith(installed):
            return f"{frame.name}() at {frame.filename}:{frame.lineno}"
    return ""


def describe(exc: BaseException) -> str:
    """``SystemExit: sys.exit(3)``, ``RecursionError: ...``: what user code did, in words."""
    if isinstance(exc, SystemExit):
        return f"SystemExit: it called sys.exit({exc.code!r})"
    if isinstance(exc, KeyboardInterrupt):
        return "KeyboardInterrupt: it raised KeyboardInterrupt (not a Ctrl-C)"
    return f"{type(exc).__name__}: {exc}"
