# SPDX-License-Identifier: Apache-2.0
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
import tempfile
import time
import zlib
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent

pytest_plugins = ['budget_plugin']   # the time budget CI enforces (off unless asked)


def _domain_id() -> int:
    worker = os.environ.get('PYTEST_XDIST_WORKER')
    if worker is None:
        return 1 + (os.getpid() * 7) % 200  # 1..200, valid for Fast DDS (<= 232)
    # xdist: one run's workers take consecutive domains, so never each other's
    n = int(''.join(c for c in worker if c.isdigit()) or 0)
    run = zlib.crc32(os.environ.get('PYTEST_XDIST_TESTRUNUID', str(os.getppid())).encode())
    return 1 + (run + n) % 200


os.environ['ROS_DOMAIN_ID'] = str(_domain_id())
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('RCUTILS_LOGGING_BUFFERED_STREAM', '0')
os.environ.setdefault('MPLBACKEND', 'Agg')
os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')  # tiny matrices; 2 cores
# Prepared substructures (vibtx_ros.dynamics.prepared_cache) shared by the workers and the
# processes they start, never the user's own ~/.cache; its key holds the code's digest.
os.environ.setdefault('VIBTX_CACHE_DIR', str(Path(tempfile.gettempdir())
                                             / f'vibtx-test-cache-{os.getuid()}'))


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
        """Stop every process still running: all signalled first, then each waited for."""
        alive = [p for p in self.procs if p.poll() is None]
        for p in alive:   # SIGINT to all at once: their shutdowns overlap
            try:
                os.killpg(p.pid, signal.SIGINT)
            except ProcessLookupError:
                pass
        for p in alive:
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


_EXCERPT_SLACK_NS = 10_000_000_000  # 10 s: far more than a chunk of the sample bags spans


def bag_excerpt(src: Path, dst: Path, seconds: float) -> Path:
    """
    Write the first ``seconds`` of bag ``src`` (by receive time) as the new bag ``dst``.

    The messages are copied as stored (raw CDR, in file order) by the project's writer
    (:class:`vibtx_ros.bagio.BagWriter`, same storage, its default compression), each
    connection with its type, definition, type hash and offered QoS, and the bag's
    ``custom_data`` plus a ``vibtx.test_excerpt`` entry saying what was cut. A sample bag
    is long (120 s, for the analyses' 8 Welch averages); tests that stream a bag through
    DDS in real time need only its first seconds.

    Parameters
    ----------
    src : pathlib.Path
        A complete bag (folder or file).
    dst : pathlib.Path
        New bag folder (must not exist).
    seconds : float
        Keep the messages received before the first receive time plus this, s.

    Returns
    -------
    pathlib.Path
        ``dst``.
    """
    from vibtx_ros import bagio  # noqa: PLC0415

    meta = bagio.bag_summary(src)
    custom = {**meta.custom, 'vibtx.test_excerpt': f'first {seconds:g} s of {src.name}'}
    ids: dict = {}
    end = None
    with bagio.BagWriter(dst, storage=meta.storage, custom_data=custom) as w:
        for rec in bagio.records(src):
            if isinstance(rec, bagio.Connection):
                if rec not in ids:
                    ids[rec] = w.add_connection(rec.topic, rec.msgtype, qos=rec.qos,
                                                definition=(rec.encoding, rec.definition),
                                                type_hash=rec.type_hash)
                continue
            conn, log_ns, raw = rec
            end = log_ns + round(seconds * 1e9) if end is None else end
            if log_ns < end:
                w.write(ids[conn], log_ns, raw)
            elif log_ns > end + _EXCERPT_SLACK_NS:
                break  # file order is receive order to within a chunk: nothing earlier follows
    return dst


#: the README's main job and the bag it runs on by default (``vibtx report``)
MAIN_JOB_BAG = 'rear_mounted_worn'


@pytest.fixture(scope='session')
def main_job(tmp_path_factory):
    """
    ``vibtx report --bag rear_mounted_worn --out DIR``, once: exit code, console, folder.

    The README's main job on its default bag takes about a minute: its folder is shared,
    read only, by the tests that look at it (test_report_main_job.py, and
    test_cli_safety.py, which copies it before writing over it). They carry the same
    ``xdist_group`` (:func:`pytest_collection_modifyitems`), so the job runs once per run.
    """
    import contextlib  # noqa: PLC0415
    import io  # noqa: PLC0415

    from vibtx_ros.cli import main  # noqa: PLC0415

    out = tmp_path_factory.mktemp('main') / 'report'
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(['report', '--bag', MAIN_JOB_BAG, '--out', str(out)])
    return code, buf.getvalue(), out


def _no_constant(name: str):
    raise ValueError(f'{name} is not JSON (RFC 8259): write null')


def loads_strict(text: str):
    """Parse JSON as a strict parser does: ``NaN``, ``Infinity`` and ``-Infinity`` are errors."""
    import json  # noqa: PLC0415

    return json.loads(text, parse_constant=_no_constant)


def pytest_collection_modifyitems(config, items):
    """
    Keep a module's tests on one xdist worker when they share a module-scoped fixture.

    Under ``--dist loadgroup`` tests are spread one by one, so a module fixture that runs
    the main job (20-60 s) was computed once per worker. Tests that use a fixture of
    module scope defined in their own module get ``xdist_group(<module>)`` (an explicit
    group, such as ``realtime``, is kept): the fixture then runs once per run. Tests
    that use the session's :func:`main_job` share the group ``main_job`` likewise.
    """
    for item in items:
        if item.get_closest_marker('xdist_group') is not None:
            continue
        if 'main_job' in getattr(item, 'fixturenames', ()):
            item.add_marker(pytest.mark.xdist_group('main_job'))
            continue
        info = getattr(item, '_fixtureinfo', None)
        if info is None:
            continue
        mod = item.module.__name__ if getattr(item, 'module', None) else None
        shared = any(d.scope == 'module' and getattr(d.func, '__module__', None) == mod
                     for defs in info.name2fixturedefs.values() for d in defs)
        if shared:
            item.add_marker(pytest.mark.xdist_group(item.nodeid.split('::', 1)[0]))
