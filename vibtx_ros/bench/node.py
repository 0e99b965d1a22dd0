# SPDX-License-Identifier: Apache-2.0
"""
Benchmark: the seat_predictor node's lossless input rate, CPU and latency, against an echo node.

Real processes over Fast DDS on loopback, each node (and the probe talking
to it) in a ``ROS_DOMAIN_ID`` no other live node holds (201..232, outside the
1..200 the test suite draws from; leased with a lock file, so concurrent
benchmark runs do not meet either) with
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``:

* **ours**: the seat_predictor node exactly as shipped (``python -m
  vibtx_ros.bench.ros.predictor``, ``VIBTX_EXECUTOR=events``: the node's
  own :func:`~vibtx_ros.nodes.rclpy_helpers.spin_node` with the ``EventsExecutor``;
  raw CDR in, pre-serialized out), ``fs`` equal to the per-input
  rate, so it publishes one prediction per input stamp;
* **peer**: the same node with rclpy message objects in and out
  (``VIBTX_CALLBACK=messages``,
  :class:`~vibtx_ros.bench.ros.predictor.MessagePathSeatPredictorNode`), as
  a straightforward rclpy node is written;
* **limit**: :mod:`vibtx_ros.bench.ros.echo` on the same input topics and types,
  republishing every message (deserialize + serialize, nothing else): what a
  trivial rclpy node sustains here;
* reported beside (``params``, full mode): the shipped node under
  ``SingleThreadedExecutor`` (``VIBTX_EXECUTOR=single``).

The load comes from :mod:`vibtx_ros.bench.ros.probe` (a separate process:
only ``vibtx_ros.nodes`` imports rclpy): every input topic at the same rate,
current stamps, constant field values (:data:`VALUES`). A step is
*lossless* when the probe kept up, at least :data:`LOSSLESS` of the window's
stamps came out, and (predictor) the node's own ``received`` counters show at
least :data:`LOSSLESS` of the inputs: its output count alone hides input loss,
because short gaps are interpolated. The max lossless rate is found on a
ladder (x1.5 for the echo node, one process; x2 for the predictor, one
process per rate since ``fs`` cannot change at run time), then
bisected (full mode); each rate is tried up to ``repeat`` times (best of N).
Predictor processes are started in parallel, one batch per variant, and
measured one at a time (the rest of the batch idles), since start-up (imports
and model, CPU seconds) dominates.

Checks: at 500 Hz (DC blocker off, ``dc_window_s:=0``: the inputs are constants,
which it would remove; ``include_gravity:=false``: the dynamic acceleration) the
predicted values are compared with the analytic step response of the node's own FIR
to the constant inputs, ``y[j] = sum_c v_c
sum_{i<=j} h[i, c]`` (``j`` rows since the stream start; every trial starts
from rest after the pause), to 1e-9 of its maximum; the echo's values must
equal the inputs; no stamp may come twice. Times in the records: s per
input message (``1 / (rate * n_inputs)``) for rates, so ``ratio = peer_s /
ours_s > 1`` still means ours is faster; CPU s per 1000 input messages
(``/proc/<pid>/stat``, all threads, at 500 Hz per input); latency = receive
wall time - output stamp, s, at 500 Hz per input. On a shared machine the
node gets only part of a core (``cpu_fraction``); ``loadavg`` is recorded.
"""

from __future__ import annotations

import fcntl
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ['BASE_HZ', 'LOSSLESS', 'VALUES', 'Settings', 'expected_step_response', 'lossless',
           'run', 'run_settings', 'settings']

LOSSLESS = 0.995
"""Least fraction of expected outputs (and of inputs received) in a lossless step."""

VALUES = {'linear_acceleration.z': 0.5, 'wrench.force.z': 200.0, 'wrench.force.x': -50.0,
          'wrench.torque.y': 30.0}
"""Constant input field values the probe sends: m/s^2 (Imu), N and N m (WrenchStamped)."""

BASE_HZ = 500.0
"""Per-input rate of the CPU, latency and value measurements, Hz."""

PRED_MAX_HZ = 10000.0
"""Highest fs the node accepts, Hz."""

RTOL = 1e-9
PROBE = 'vibtx_ros.bench.ros.probe'
IMU = 'sensor_msgs/msg/Imu'
PEER = 'seat_predictor with rclpy message objects in and out'
DOMAINS = range(201, 233)
"""ROS_DOMAIN_IDs for the benchmark (Fast DDS allows <= 232; the tests use 1..200)."""


@dataclass(frozen=True)
class Settings:
    """
    Sizes of one benchmark run.

    Parameters
    ----------
    configs : tuple of str
        Model configs measured.
    warmup_s, duration_s, tail_s : float
        Inputs before, in and after each measurement window, s.
    repeat : int
        Tries per rate (best of N).
    trials : int
        Windows at ``base_hz`` for CPU and latency (all kept).
    echo_ladder : tuple of float
        Per-input rates for the echo node, Hz.
    pred_ladder : tuple of float
        Per-input rates for the predictor, Hz.
    bisect : int
        Bisection steps after the ladder.
    variants : tuple of str
        Predictor variants searched beyond ``events``.
    base_only : tuple of str
        Predictor variants measured at ``base_hz`` only.
    ready_timeout_s : float
        Longest start-up allowed ("fast enough to start"), s.
    base_hz : float
        Per-input rate of the CPU, latency and value measurements, Hz (the
        first ladder rung).
    """

    configs: tuple[str, ...]
    warmup_s: float
    duration_s: float
    tail_s: float
    repeat: int
    trials: int
    echo_ladder: tuple[float, ...]
    pred_ladder: tuple[float, ...]
    bisect: int
    variants: tuple[str, ...]
    base_only: tuple[str, ...]
    ready_timeout_s: float = 120.0
    base_hz: float = BASE_HZ


def settings(quick: bool) -> Settings:
    """Return the quick (< 60 s) or full settings."""
    if quick:
        return Settings(configs=('tractor.yaml',), warmup_s=0.4, duration_s=1.5, tail_s=0.2,
                        repeat=2, trials=1,
                        echo_ladder=tuple(500.0 * 2 ** i for i in range(5)),   # .. 8000
                        pred_ladder=(500.0, 2000.0), bisect=0, variants=(),
                        base_only=('messages',), ready_timeout_s=60.0)
    return Settings(configs=('tractor.yaml', 'rear_mounted.yaml'), warmup_s=1.0,
                    duration_s=3.0, tail_s=0.5, repeat=2, trials=3,
                    echo_ladder=tuple(float(round(500 * 1.5 ** i)) for i in range(9)),
                    pred_ladder=(500.0, 1000.0, 2000.0, 4000.0, 8000.0), bisect=2,
                    variants=('messages', 'single'), base_only=())


def lossless(step: dict, n_inputs_reported: int = 0, threshold: float = LOSSLESS) -> bool:
    """
    Whether a probe step was lossless (the probe's ``ok`` uses the same rule).

    Parameters
    ----------
    step : dict
        One step of the probe's result.
    n_inputs_reported : int
        Inputs whose node-side ``received`` counters must be present (0 for the echo).
    threshold : float
        Least fraction of the expected outputs and of the inputs received.

    Returns
    -------
    bool
        The probe kept up, ``fraction >= threshold`` and every reported input
        was received to at least ``threshold``.
    """
    if not step.get('probe_ok') or step.get('fraction', 0.0) < threshold:
        return False
    rec = step.get('received') or {}
    if len(rec) < n_inputs_reported:
        return False
    return all(v >= threshold * step['sent_per_input'] for v in rec.values())


def expected_step_response(h: np.ndarray, values: np.ndarray) -> np.ndarray:
    """
    Response of a FIR to constant inputs switched on at row 0 (analytic truth).

    Parameters
    ----------
    h : numpy.ndarray
        ``(n_taps, n_channels)`` impulse responses.
    values : numpy.ndarray
        ``(n_channels,)`` constant input per channel.

    Returns
    -------
    numpy.ndarray
        ``(n_taps,)`` ``y[j] = sum_c values[c] sum_{i<=j} h[i, c]``; it stays at
        its last value for ``j >= n_taps``.
    """
    return np.cumsum(np.asarray(h, float), axis=0) @ np.asarray(values, float)


# -- processes ----------------------------------------------------------------------------
def _env(domain: int, extra: dict | None = None) -> dict:
    env = dict(os.environ)
    root = str(Path(__file__).resolve().parents[2])
    env['PYTHONPATH'] = root + (os.pathsep + env['PYTHONPATH'] if env.get('PYTHONPATH')
                                else '')
    env['ROS_DOMAIN_ID'] = str(domain)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['RCUTILS_LOGGING_BUFFERED_STREAM'] = '0'
    env.update(extra or {})
    return env


class _DomainLease:
    """
    Exclusive use of one ROS_DOMAIN_ID while a node lives (a lock file per domain).

    Two live nodes in one domain would both hear the probe and both answer it (mixed
    counters, duplicated output stamps), so every node gets a domain no live node of
    this or another benchmark process holds; the least recently used free one.
    """

    _last_used: dict[int, float] = {}

    def __init__(self, timeout_s: float = 60.0, reap=None):
        end = time.monotonic() + timeout_s
        folder = Path(tempfile.gettempdir())
        while True:
            order = sorted(DOMAINS, key=lambda d: (self._last_used.get(d, 0.0),
                                                   (d + os.getpid()) % len(DOMAINS)))
            for d in order:
                f = open(folder / f'vibtx_bench_domain_{d}.lock', 'a')
                try:
                    fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except OSError:
                    f.close()
                    continue
                self.domain, self._file = d, f
                _DomainLease._last_used[d] = time.monotonic()
                return
            if time.monotonic() > end:
                raise RuntimeError(f'no free ROS_DOMAIN_ID in {DOMAINS} within {timeout_s} s')
            if reap is not None:
                reap()
            time.sleep(0.2)

    def release(self) -> None:
        if self._file is not None:
            self._file.close()  # drops the lock
            self._file = None


class _Procs:
    """Child processes (own session, log file, domain lease each) that are always stopped."""

    def __init__(self):
        self.items: list[tuple[subprocess.Popen, str, _DomainLease | None]] = []

    def lease(self) -> _DomainLease:
        """Lease a free domain (reaping exited children to free theirs)."""
        return _DomainLease(reap=self.reap)

    def start(self, argv: list[str], env: dict, lease: _DomainLease | None = None
              ) -> subprocess.Popen:
        fd, path = tempfile.mkstemp(prefix='vibtx_bench_', suffix='.log')
        with os.fdopen(fd, 'ab', buffering=0) as log:
            p = subprocess.Popen(argv, env=env, stdout=log, stderr=subprocess.STDOUT,
                                 stdin=subprocess.DEVNULL, start_new_session=True)
        self.items.append((p, path, lease))
        return p

    def log(self, p: subprocess.Popen) -> str:
        for q, path, _ in self.items:
            if q is p:
                try:
                    return Path(path).read_text(errors='replace')
                except OSError:
                    return ''
        return ''

    def reap(self) -> None:
        """Release the domains of children that have exited."""
        for p, _, lease in self.items:
            if lease is not None and p.poll() is not None:
                lease.release()

    @staticmethod
    def interrupt(p: subprocess.Popen) -> None:
        if p.poll() is None:
            try:
                os.killpg(p.pid, signal.SIGINT)
            except ProcessLookupError:
                pass

    def close(self, timeout: float = 10.0) -> None:
        for p, _, _ in self.items:
            self.interrupt(p)
        end = time.monotonic() + timeout
        for p, _, _ in self.items:
            try:
                p.wait(timeout=max(0.1, end - time.monotonic()))
            except subprocess.TimeoutExpired:
                try:
                    os.killpg(p.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                p.wait()
        for _, path, lease in self.items:
            Path(path).unlink(missing_ok=True)
            if lease is not None:
                lease.release()
        self.items.clear()


@dataclass
class _Node:
    """One node process under test."""

    kind: str                 # 'echo' | 'predictor'
    variant: str              # 'events' | 'messages' | 'single'
    config: str
    rate: float | None
    domain: int
    proc: subprocess.Popen
    started: float
    ready_s: float | None = None
    error: str = ''
    results: list = field(default_factory=list)


class _Bench:
    """Starts nodes, runs the probe against them, keeps every step."""

    def __init__(self, s: Settings, procs: _Procs, config: str, inputs, output_topic: str):
        self.s = s
        self.procs = procs
        self.config = config
        self.inputs = inputs          # [(topic, msg_type)]
        self.output_topic = output_topic
        self.steps: list[dict] = []   # every step, tagged with kind/variant
        self.nodes: list[_Node] = []   # every node started

    def start(self, kind: str, variant: str, rate: float | None = None) -> _Node:
        lease = self.procs.lease()
        domain = lease.domain
        if kind == 'echo':
            argv = [sys.executable, '-m', 'vibtx_ros.bench.ros.echo', '--ros-args',
                    '-p', 'input_topics:=[' + ', '.join(t for t, _ in self.inputs) + ']',
                    '-p', 'input_types:=[' + ', '.join(m for _, m in self.inputs) + ']']
            extra = {'VIBTX_EXECUTOR': 'events'}
        else:
            argv = [sys.executable, '-m', 'vibtx_ros.bench.ros.predictor', '--ros-args',
                    '-p', f'model_config:={self.config}', '-p', f'fs:={float(rate)!r}',
                    '-p', 'diagnostics_period:=0.5', '-p', 'dc_window_s:=0.0',
                    '-p', 'include_gravity:=false']
            extra = {'VIBTX_EXECUTOR': 'single' if variant == 'single' else 'events',
                     'VIBTX_CALLBACK': 'messages' if variant == 'messages' else 'node'}
        p = self.procs.start(argv, _env(domain, extra), lease)
        node = _Node(kind, variant, self.config, rate, domain, p, time.monotonic())
        self.nodes.append(node)
        return node

    def wait_ready(self, nodes: list[_Node]) -> None:
        """Wait until every node logged its start line (or died, or timed out)."""
        marks = {'echo': 'echo:', 'predictor': "model '"}
        end = time.monotonic() + self.s.ready_timeout_s
        pending = [n for n in nodes if n.ready_s is None and not n.error]
        while pending and time.monotonic() < end:
            for n in pending:
                if marks[n.kind] in self.procs.log(n.proc):
                    n.ready_s = time.monotonic() - n.started
                elif n.proc.poll() is not None:
                    n.error = (f'{n.kind} exited with {n.proc.returncode}: '
                               f'{self.procs.log(n.proc)[-400:]}')
            pending = [n for n in pending if n.ready_s is None and not n.error]
            time.sleep(0.1)
        for n in pending:
            n.error = f'not ready within {self.s.ready_timeout_s:g} s (start-up too slow)'

    def probe(self, node: _Node, rates, *, repeat: int = 1, stop_on_fail: bool = False,
              samples: int = 0) -> list[dict]:
        """Run the probe against ``node``; return its steps (tagged) or [] on an error."""
        if node.error:
            return []
        s = self.s
        if node.kind == 'echo':
            outs = [f'echo/{t.lstrip("/")}={m}' for t, m in self.inputs]
        else:
            outs = [f'{self.output_topic}={IMU}']
        argv = [sys.executable, '-m', PROBE, '--rate', ','.join(f'{r:g}' for r in rates),
                '--warmup', str(s.warmup_s), '--duration', str(s.duration_s),
                '--tail', str(s.tail_s), '--repeat', str(repeat), '--lossless', str(LOSSLESS),
                '--cpu-pid', str(node.proc.pid), '--samples', str(samples),
                '--match-timeout', '30', '--drain', '1.0', '--gap', '0.3']
        for t, m in self.inputs:
            argv += ['--input', f'{t}={m}']
        for o in outs:
            argv += ['--output', o]
        for f, v in VALUES.items():
            argv += ['--set', f'{f}={v!r}']
        if node.kind == 'predictor':
            argv += ['--diag', 'seat_predictor: input ']
        if stop_on_fail:
            argv.append('--stop-on-fail')
        p = subprocess.Popen(argv, env=_env(node.domain), stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True, start_new_session=True)
        budget = 60.0 + len(rates) * repeat * (s.warmup_s + s.duration_s + s.tail_s + 4.0)
        end = time.monotonic() + budget
        try:
            while p.poll() is None:
                if node.proc.poll() is not None:
                    node.error = (f'{node.kind} died during the probe '
                                  f'({node.proc.returncode}): {self.procs.log(node.proc)[-400:]}')
                    break
                if time.monotonic() > end:
                    node.error = f'probe exceeded {budget:.0f} s'
                    break
                time.sleep(0.05)
        finally:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
            out, err = p.communicate()
        if node.error:
            return []
        lines = [ln for ln in out.splitlines() if ln.startswith('{')]
        if not lines:
            node.error = f'probe printed no result (exit {p.returncode}): {err[-400:]}'
            return []
        res = json.loads(lines[-1])
        if 'error' in res:
            node.error = 'probe: ' + res['error']
        steps = res.get('steps', [])
        n_rep = len(self.inputs) if node.kind == 'predictor' else 0
        for st in steps:
            st.update(kind=node.kind, variant=node.variant, config=self.config,
                      n_inputs=len(self.inputs), start_s=node.ready_s,
                      lossless=lossless(st, n_rep))
        node.results.extend(steps)
        self.steps.extend(steps)
        return steps


def _passes(steps: list[dict], rate: float) -> bool | None:
    tried = [st for st in steps if st['rate_hz'] == rate]
    return any(st['lossless'] for st in tried) if tried else None


def _mid(lo: float, hi: float) -> float:
    return float(round(math.sqrt(lo * hi) / 10.0) * 10.0)


def _climb(rates, ok_at, lo: float | None = None) -> tuple[float | None, float | None]:
    """Walk up ``rates`` while ``ok_at(rate)`` is true; ``(last passed, first failed)``."""
    for r in rates:
        ok = ok_at(r)
        if ok is None:  # not measured: stop without a verdict
            return lo, None
        if not ok:
            return lo, r
        lo = r
    return lo, None


def _search_echo(b: _Bench, node: _Node) -> dict:
    """Trials at the base rate, then the ladder (one probe run), then bisection."""
    s = b.s
    base = s.base_hz
    rest = [r for r in s.echo_ladder if r > base]
    if s.trials == 1:  # one probe run for the whole ladder
        steps = b.probe(node, [base] + rest, repeat=s.repeat, stop_on_fail=True,
                        samples=20)
    else:
        steps = b.probe(node, [base] * s.trials, repeat=s.repeat, samples=20)
    if not _passes(steps, base):
        return {'lo': None, 'hi': base if steps else None}
    if s.trials != 1:
        steps = b.probe(node, rest, repeat=s.repeat, stop_on_fail=True)
    lo, hi = _climb(rest, lambda r: _passes(steps, r), base)
    for _ in range(s.bisect):
        if hi is None or _mid(lo, hi) in (lo, hi):
            break
        m = _mid(lo, hi)
        ok = _passes(b.probe(node, [m], repeat=s.repeat), m)
        if ok is None:
            break
        lo, hi = (m, hi) if ok else (lo, m)
    return {'lo': lo, 'hi': hi}


def _measure_pred(b: _Bench, node: _Node) -> bool | None:
    """Measure one predictor node at its rate (all trials at the base rate), then stop it."""
    s = b.s
    if node.rate == s.base_hz:
        steps = b.probe(node, [s.base_hz] * s.trials, repeat=s.repeat, samples=40)
    else:
        steps = b.probe(node, [node.rate], repeat=s.repeat)
    b.procs.interrupt(node.proc)
    return _passes(steps, node.rate) if steps else None


def _search_pred(b: _Bench, nodes: dict[float, _Node], variant: str) -> dict:
    """Ladder over the pre-started nodes, then bisection (next candidates pre-started)."""
    s = b.s
    lo, hi = _climb(sorted(nodes), lambda r: _measure_pred(b, nodes[r]))
    for n in nodes.values():
        b.procs.interrupt(n.proc)
    pool: dict[float, _Node] = {}
    for i in range(s.bisect):
        if lo is None or hi is None or _mid(lo, hi) in (lo, hi):
            break
        m = _mid(lo, hi)
        want = [m] + ([_mid(lo, m), _mid(m, hi)] if i + 1 < s.bisect else [])
        for r in want:
            if r not in pool and r not in (lo, hi):
                pool[r] = b.start('predictor', variant, r)
        b.wait_ready(list(pool.values()))
        ok = _measure_pred(b, pool.pop(m))
        if ok is None:
            break
        lo, hi = (m, hi) if ok else (lo, m)
    for n in pool.values():
        b.procs.interrupt(n.proc)
    return {'lo': lo, 'hi': hi}


# -- checks and records ------------------------------------------------------------------
def _check_values(steps: list[dict], S: np.ndarray, kind: str,
                  base: float) -> tuple[bool | None, str]:
    """Compare the lossless 500 Hz windows' values with the truth: ok, wrong or unchecked."""
    worst, n_checked = 0.0, 0
    scale = float(np.max(np.abs(S))) if S.size else 1.0
    dups = sum(sum((st.get('duplicates') or {}).values()) for st in steps)
    for st in steps:
        # A lossy window may hold a stream reset (restart from rest): only lossless ones
        # have the analytic answer.
        if st['rate_hz'] != base or not st['lossless'] or not st.get('samples'):
            continue
        ns = np.array([int(a) for a, _ in st['samples']], dtype=np.int64)
        y = np.array([float(v) for _, v in st['samples']])
        if kind == 'echo':
            exp = np.full(y.size, VALUES['linear_acceleration.z'])
        else:
            j = np.rint((ns - int(st['first_stamp_ns'])) * base * 1e-9).astype(int)
            exp = S[np.minimum(j, S.size - 1)]
        worst = max(worst, float(np.max(np.abs(y - exp))) / scale)
        n_checked += y.size
    if dups:
        return False, f'{dups} duplicated output stamps'
    if worst > RTOL:
        return False, f'values off the analytic step response by {worst:.1e} of max'
    if not n_checked:
        return None, 'values not checked (no lossless 500 Hz window)'
    return True, f'{n_checked} values within {worst:.1e} of max'


def _base_stats(steps: list[dict], kind: str, variant: str, base: float) -> dict:
    st = [x for x in steps if x['kind'] == kind and x['variant'] == variant
          and x['rate_hz'] == base and x['lossless']]
    if not st:
        return {}
    n_msgs = [x['expected'] * x['n_inputs'] for x in st]
    cpu = [1000.0 * x['cpu_s'] / m for x, m in zip(st, n_msgs, strict=True)]
    med = [x['latency_median_s'] for x in st]
    p99 = [x['latency_p99_s'] for x in st]
    return {'cpu_per_1000': min(cpu), 'cpu_per_1000_all': cpu,
            'cpu_fraction': [x['cpu_fraction'] for x in st],
            'lat_median': min(med), 'lat_median_all': med,
            'lat_p99': min(p99), 'lat_p99_all': p99,
            'lat_max': [x['latency_max_s'] for x in st], 'n': len(st)}


def _compact(steps: list[dict]) -> list[list]:
    out = []
    for x in steps:
        rec = x.get('received') or {}
        rf = min(rec.values()) / x['sent_per_input'] if rec else None
        out.append([x['kind'], x['variant'], x['rate_hz'], bool(x['lossless']),
                    round(x.get('fraction', 0.0), 4), None if rf is None else round(rf, 4),
                    bool(x.get('probe_ok')), None if x.get('cpu_fraction') is None
                    else round(x['cpu_fraction'], 2)])
    return out


def _per_msg(rate: float | None, n: int) -> float | None:
    return None if rate is None else 1.0 / (rate * n)


def _ratio(a, b):
    return None if a is None or b is None else a / b


def _config_records(b: _Bench, found: dict, errors: list[str], checks: list[str],
                    quick: bool) -> list[dict]:
    n_in = len(b.inputs)
    tag = f'{b.config}, {n_in} inputs'
    ours = found.get('events', {})
    peer = found.get('messages', {})
    if peer.get('base_only'):
        peer = {}
    echo = found.get('echo', {})
    ok = not errors and not any(c.startswith('FAIL') for c in checks)
    check = ('ok: ' if ok else 'FAIL: ') + '; '.join(errors + checks)
    ours_s = _per_msg(ours.get('lo'), n_in)
    peer_s = _per_msg(peer.get('lo'), n_in)
    limit_s = _per_msg(echo.get('lo'), n_in)
    if ours.get('lo') is None and ok:
        check = 'FAIL: no lossless rate for the node (not even 500 Hz per input); ' + check
    vs = _ratio(limit_s, ours_s)
    common = {'config': b.config, 'n_inputs': n_in, 'lossless': LOSSLESS,
              'n': 'best of N: tries per rate (rates) or windows at 500 Hz (CPU, latency)',
              'repeat': b.s.repeat, 'window_s': b.s.duration_s, 'loadavg': os.getloadavg(),
              'quick': quick}
    rate_params = dict(common)
    rate_params.update({
        'times': 's per input message = 1 / (per-input rate * n_inputs)',
        'ours_per_input_hz': ours.get('lo'), 'ours_first_fail_hz': ours.get('hi'),
        'peer_per_input_hz': peer.get('lo'), 'peer_first_fail_hz': peer.get('hi'),
        'echo_per_input_hz': echo.get('lo'), 'echo_first_fail_hz': echo.get('hi'),
        'variants': {v: found[v] for v in found if v not in ('events', 'messages', 'echo')
                     and not found[v].get('base_only')},
        'upper_bound_found': ours.get('hi') is not None,
        'vs_limit': vs, 'vs_limit_is': _bound(ours.get('hi'), echo.get('hi')),
        'goal': '>= 0.8x the echo node (max lossless input rate)',
        'goal_met': None if vs is None else vs >= 0.8,
        'steps [kind, variant, Hz, lossless, out frac, recv frac, probe_ok, cpu frac]':
            _compact(b.steps),
        'start_s': sorted({round(x['start_s'], 1) for x in b.steps if x.get('start_s')}),
        'check': check})
    if peer.get('lo') is None:
        rate_params['peer_note'] = ('the message-object path is measured at 500 Hz only in '
                                    'quick mode' if quick else 'no lossless rate found')
    recs = [{'name': f'node max lossless input rate ({tag})', 'ours_s': ours_s,
             'peer': PEER, 'peer_s': peer_s,
             'ratio': _ratio(peer_s, ours_s), 'limit': 'echo node (rclpy, EventsExecutor)',
             'limit_s': limit_s, 'n': b.s.repeat, 'params': rate_params}]
    base = b.s.base_hz
    st = {v: _base_stats(b.steps, 'predictor', v, base)
          for v in ('events', 'messages', 'single')}
    st['echo'] = _base_stats(b.steps, 'echo', 'events', base)
    n_msgs = int(round(base * b.s.duration_s)) * n_in
    for key, name, unit in (('cpu_per_1000', 'CPU s per 1000 input messages', 'CPU s'),
                            ('lat_median', 'median stamp-to-output latency', 's'),
                            ('lat_p99', 'p99 stamp-to-output latency', 's')):
        o, pr, li = (st['events'].get(key), st['messages'].get(key), st['echo'].get(key))
        params = dict(common)
        params.update({
            'unit': unit, 'per_input_hz': base, 'best_of': b.s.trials,
            'window_messages': n_msgs,
            'ours_all': st['events'].get(key + '_all'),
            'peer_all': st['messages'].get(key + '_all'),
            'limit_all': st['echo'].get(key + '_all'),
            'ours_median': _median(st['events'].get(key + '_all')),
            'ours_spread': _spread(st['events'].get(key + '_all')),
            'single_executor': st['single'].get(key),
            'vs_limit': _ratio(li, o),
            'cpu_fraction': {k: v.get('cpu_fraction') for k, v in st.items() if v},
            'check': check})
        if key.startswith('lat'):
            params['latency_max_s'] = {k: v.get('lat_max') for k, v in st.items() if v}
            params['note'] = ('the predictor emits in blocks of block=32 rows (64 ms at '
                              '500 Hz): rows wait up to 31/500 s for their block')
        recs.append({'name': f'node {name} at {base:g} Hz x {n_in} ({b.config})', 'ours_s': o,
                     'peer': PEER, 'peer_s': pr,
                     'ratio': _ratio(pr, o), 'limit': 'echo node (rclpy, EventsExecutor)',
                     'limit_s': li, 'n': b.s.trials, 'params': params})
    return recs


def _bound(ours_hi, limit_hi) -> str:
    """Say what ``vs_limit`` is when a search did not reach a failing rate."""
    if ours_hi is None and limit_hi is None:
        return 'indeterminate (neither search found a failing rate)'
    if ours_hi is None:
        return 'a lower bound (every rate tried passed for ours)'
    if limit_hi is None:
        return 'an upper bound (every rate tried passed for the echo node)'
    return 'bracketed (both searches found a failing rate)'


def _median(x):
    return None if not x else float(np.median(x))


def _spread(x):
    return None if not x else [float(min(x)), float(max(x))]


def _config_run(s: Settings, procs: _Procs, config: str, quick: bool) -> list[dict]:
    """Measure one config: echo and ``events`` first, then one batch per other variant."""
    # Start the first batch at once (start-up dominates), then load the model here while
    # they start (the echo node needs its topics, the check its FIR).
    b = _Bench(s, procs, config, [], '')
    batches = [('events',) + tuple(s.base_only)] + [(v,) for v in s.variants]

    def ladder(v):
        rates = (s.base_hz,) if v in s.base_only else s.pred_ladder
        return {r: b.start('predictor', v, r) for r in rates if r <= PRED_MAX_HZ}

    ladders = {v: ladder(v) for v in batches[0]}
    from vibtx_ros.engine.predictor import (  # noqa: PLC0415 -- start-up: engine.predictor
        PredictorParams, SeatPredictor, load_predictor_model)
    model = load_predictor_model(config)
    b.inputs = [(inp.topic, inp.msg_type) for inp in model.inputs]
    b.output_topic = model.output.topic
    echo = b.start('echo', 'events')
    pred = SeatPredictor(model, PredictorParams(fs=s.base_hz))
    chan_values = np.array([VALUES[ch.field] for ch in pred.channels])
    S = expected_step_response(pred.ir.h, chan_values)
    b.wait_ready([n for lad in ladders.values() for n in lad.values()] + [echo])
    slow = [n for n in ladders['events'].values() if n.error.startswith('not ready')]
    if slow and len(slow) == len(ladders['events']):
        return [{'name': f'node max lossless input rate ({config}, {len(b.inputs)} inputs)',
                 'ours_s': None, 'peer': None, 'peer_s': None, 'ratio': None, 'limit': None,
                 'limit_s': None, 'n': 0, 'params': {
                     'check': f'not available: {config} did not start within '
                              f'{s.ready_timeout_s:g} s', 'loadavg': os.getloadavg()}}]
    found: dict = {'echo': _search_echo(b, echo)}
    procs.interrupt(echo.proc)
    for i, batch in enumerate(batches):
        if i:
            ladders = {v: ladder(v) for v in batch}
            b.wait_ready([n for lad in ladders.values() for n in lad.values()])
        for v in batch:
            found[v] = _search_pred(b, ladders[v], v)
            if v in s.base_only:
                found[v]['base_only'] = True
    errors = sorted({f'{n.kind}/{n.variant}@{n.rate}: {n.error}' for n in b.nodes
                     if n.error})
    checks = []
    for kind, v in [('echo', 'events')] + [('predictor', v) for batch in batches
                                           for v in batch]:
        steps = [x for x in b.steps if x['kind'] == kind and x['variant'] == v]
        ok, msg = _check_values(steps, S, kind, s.base_hz)
        if ok is None and (kind, v) == ('predictor', 'events'):
            ok = False  # ours must answer at the nominal rate
        checks.append({True: 'ok ', False: 'FAIL ', None: 'unchecked '}[ok] + f'{kind}/{v}: {msg}')
    return _config_records(b, found, errors, checks, quick)


def run_settings(s: Settings) -> list[dict]:
    """
    Run the node benchmark with explicit settings (:func:`run` uses :func:`settings`).

    Parameters
    ----------
    s : Settings
        Sizes.

    Returns
    -------
    list of dict
        The records of every config in ``s.configs``.
    """
    records: list[dict] = []
    for config in s.configs:
        procs = _Procs()
        try:
            records += _config_run(s, procs, config, s.repeat < 2 or s.bisect == 0)
        finally:
            procs.close()
    return records


def run(quick: bool = False) -> list[dict]:
    """
    Measure the node's max lossless input rate, CPU and latency against the echo node.

    Parameters
    ----------
    quick : bool, optional
        tractor.yaml only, short windows, the message-object peer at 500 Hz
        only (< 60 s).

    Returns
    -------
    list of dict
        Per config: max lossless input rate, CPU per 1000 input messages, median
        and p99 latency.
    """
    return run_settings(settings(quick))
