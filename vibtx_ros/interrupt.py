# SPDX-License-Identifier: Apache-2.0
"""
SIGINT and SIGTERM: stop promptly, and never finish an output after being asked to stop.

The ``vibtx`` commands and both nodes install :func:`handle_signals`. A signal

* raises :class:`KeyboardInterrupt` where the program is (``raise_now``: the commands,
  a node's start-up work such as the analyzer's bag analysis), so the run stops within
  one bounded step (Python acts on signals between bytecodes; a long numpy call ends
  first), and
* is remembered (:func:`requested`), because a ``KeyboardInterrupt`` raised inside a
  finalizer or weakref callback is printed and swallowed by Python: long work checks
  :func:`check` between its steps, and :class:`vibtx_ros.files.outputs.SafeOutput` checks it
  before renaming an output into place, so an interrupted run never leaves a complete
  looking output.

While a node spins, ``raise_now`` is off: the handler only records the request and the
spin loop ends at its next slice (an exception inside a callback would kill it with a
traceback).
"""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ['check', 'handle_signals', 'requested', 'set_raise']

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class _State:
    requested = False
    raise_now = True


def _on_signal(signum, frame) -> None:
    _State.requested = True
    if _State.raise_now:
        raise KeyboardInterrupt


@contextmanager
def handle_signals(*, raise_now: bool = True, ignore_after: bool = False) -> Iterator[None]:
    """
    Install the SIGINT/SIGTERM handlers for the duration of the block.

    Parameters
    ----------
    raise_now : bool
        Raise :class:`KeyboardInterrupt` on a signal (else only record it).
    ignore_after : bool
        At the end, ignore SIGINT/SIGTERM instead of restoring the earlier handlers: for
        a program whose exit code is decided when the block ends. The interpreter's exit
        after it (a second or more with numpy, scipy and matplotlib loaded) would
        otherwise meet a signal with the default action: killed by SIGTERM (exit -15)
        after a run that completed its output.
    """
    if threading.current_thread() is not threading.main_thread():
        yield   # embedded in a thread: the host owns the signals
        return
    _State.requested, _State.raise_now = False, raise_now
    old = {s: signal.signal(s, _on_signal) for s in SIGNALS}
    hook = sys.unraisablehook

    def unraisable(info):
        # Our KeyboardInterrupt raised in a finalizer is swallowed by Python, which would
        # print a traceback for it; the request is recorded, so say nothing.
        if not isinstance(info.exc_value, KeyboardInterrupt):
            hook(info)
    sys.unraisablehook = unraisable
    try:
        yield
    finally:
        _State.raise_now = False    # from here on a signal is only recorded
        sys.unraisablehook = hook
        for s, h in old.items():
            signal.signal(s, signal.SIG_IGN if ignore_after else h)
        _State.requested, _State.raise_now = False, True


def set_raise(flag: bool) -> None:
    """Raise on a signal (True) or only record it (False)."""
    _State.raise_now = bool(flag)


def requested() -> bool:
    """Whether SIGINT or SIGTERM asked this process to stop."""
    return _State.requested


def check() -> None:
    """Raise :class:`KeyboardInterrupt` if a stop was requested (call between steps)."""
    if _State.requested:
        raise KeyboardInterrupt
