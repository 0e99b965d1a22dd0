"""
Shared test fixtures: DDS isolation and real child processes.

Every pytest process picks its own ``ROS_DOMAIN_ID`` and restricts discovery
to localhost, so suites (and xdist workers, and other checkouts on the same
machine) never hear each other. Processes started through :func:`procs` are
always stopped, even when the test fails.
"""

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent


def _domain_id() -> int:
    worker = os.environ.get('PYTEST_XDIST_WORKER', 'gw0')
    n = int(''.join(c for c in worker if c.isdigit()) or 0)
    return 1 + (os.getpid() * 7 + n * 31) % 200  # 1..200, valid for Fast DDS (<= 232)


os.environ['ROS_DOMAIN_ID'] = str(_domain_id())
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('RCUTILS_LOGGING_BUFFERED_STREAM', '0')
os.environ.setdefault('MPLBACKEND', 'Agg')
os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')  # tiny matrices; 2 cores


def executable(name: str) -> str:
    """Return the path of an installed console script, next to this Python if possible."""
    cand = Path(sys.executable).parent / name
    if cand.exists():
        return str(cand)
    found = shutil.which(name)
    if not found:
        pytest.fail(f'executable {name!r} not installed: run `pip install -e .[ros,test]`')
    return found


class ProcessGroup:
    """Start child processes that are stopped (SIGINT, then SIGKILL) on close."""

    def __init__(self):
        self.procs: list[subprocess.Popen] = []

    def start(self, args, **kw) -> subprocess.Popen:
        kw.setdefault('stdout', subprocess.PIPE)
        kw.setdefault('stderr', subprocess.STDOUT)
        kw.setdefault('text', True)
        kw.setdefault('env', dict(os.environ))
        p = subprocess.Popen([str(a) for a in args], start_new_session=True, **kw)
        self.procs.append(p)
        return p

    def stop(self, p: subprocess.Popen, timeout: float = 10.0) -> str:
        """Stop ``p`` with SIGINT (as Ctrl-C) and return what it printed."""
        if p.poll() is None:
            try:
                os.killpg(p.pid, signal.SIGINT)
            except ProcessLookupError:
                pass
        try:
            out, _ = p.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            out, _ = p.communicate()
        return out or ''

    def close(self):
        for p in self.procs:
            if p.poll() is None:
                self.stop(p, timeout=5.0)


@pytest.fixture
def procs():
    """Yield a :class:`ProcessGroup` whose processes are stopped after the test."""
    group = ProcessGroup()
    try:
        yield group
    finally:
        group.close()


def wait_for(pred, timeout: float, interval: float = 0.05) -> bool:
    """Poll ``pred()`` until true or ``timeout`` seconds pass; return the last value."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(interval)
    return bool(pred())


def _no_constant(name: str):
    raise ValueError(f'{name} is not JSON (RFC 8259): write null')


def loads_strict(text: str):
    """Parse JSON as a strict parser does: ``NaN``, ``Infinity`` and ``-Infinity`` are errors."""
    import json  # noqa: PLC0415

    return json.loads(text, parse_constant=_no_constant)
