# SPDX-License-Identifier: Apache-2.0
"""
seat_predictor health that tells the truth, and stops that leave nothing behind (issue 16).

Real processes over DDS: the installed node, a probe in this process. Each test is one
attack of the issue re-run: NaN-only and 100 s old inputs (were "silent"), levels that
never cleared, a stamp jump that stalled the stream with an OK diagnostic, the wrong-type
ERROR that stayed after its publisher left, a misspelled ``-p``, runtime changes that did
nothing, a NaN crest factor, a message starting with "; ", SIGINT/SIGTERM under a flood.
"""

import os
import signal
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from std_msgs.msg import String

from rosutil import Imu, Probe, start_predictor

pytestmark = pytest.mark.ros

FS = 200.0
TRACTOR = ['-p', 'model_config:=tractor.yaml', '-p', f'fs:={FS}',
           '-p', 'diagnostics_period:=0.25']
TOPICS = [('front_wheel/accel', Imu), ('rear_wheel/accel', Imu)]
ERROR, WARN, OK = DiagnosticStatus.ERROR, DiagnosticStatus.WARN, DiagnosticStatus.OK
STALE = DiagnosticStatus.STALE


@pytest.fixture
def probe():
    with Probe() as p:
        yield p


def _mark() -> float:
    """Return a phase's start: the node's diagnostics carry its system-clock stamp."""
    return time.time()


def _stamp(arr) -> float:
    """Return a DiagnosticArray's stamp (the node's system clock), s."""
    return arr.header.stamp.sec + 1e-9 * arr.header.stamp.nanosec


def _statuses(probe, since: float = -np.inf, until: float = np.inf):
    """
    Return the statuses the node stamped at or after ``since`` (a :func:`_mark`), before ``until``.

    By the node's stamp, not by arrival: a loaded probe takes them late, and the last
    windows of a phase must not count as the next one's (seen once under a load of 6:
    four OK windows first among the NaN phase's statuses).
    """
    return [st for arr in probe.diagnostics if since <= _stamp(arr) < until
            for st in arr.status]


def _play(probe, t0: float, seconds: float, *, front=None, rear=None):
    """Publish both wheels at FS in real time from stamp ``t0``; ``front``/``rear`` edit."""
    t = t0 + np.arange(int(seconds * FS)) / FS
    series = {}
    for (topic, cls), edit in zip(TOPICS, (front, rear), strict=True):
        stamps, vals = t.copy(), np.sin(2 * np.pi * 1.3 * t)
        if edit is not None:
            stamps, vals = edit(stamps, vals)
        series[topic] = (cls, stamps, vals)
    # paced by the true clock t: one topic's edited stamps must not reorder the sending
    events = sorted((t[i], topic, cls, s[i], v[i]) for topic, (cls, s, v) in series.items()
                    for i in range(len(s)))
    start = time.monotonic()
    for k, (tt, topic, cls, st, v) in enumerate(events):
        probe.send(topic, float(st), float(v), cls)
        if k % 20 == 19:
            ahead = start + (tt - t0) - time.monotonic()
            if ahead > 0:
                probe.spin(ahead)
            else:   # behind the clock: still take what came (one callback kept it behind)
                probe.spin_ready(0.02)
    return float(t[-1]) + 1.0 / FS


def _wait_status(probe, name: str, pred, timeout: float = 5.0):
    since = _mark()

    def ok():
        st = next((s for s in reversed(_statuses(probe, since)) if name in s.name), None)
        return st is not None and pred(st)
    assert probe.spin_until(ok, timeout), [(s.level, s.message) for s in _statuses(
        probe, since) if name in s.name][-6:]
    return probe.diag_status(name)


def _during(probe, since: float, name: str, until: float = np.inf) -> list:
    """(level, message) of the statuses called ``name`` stamped from ``since`` to ``until``."""
    return [(s.level, s.message) for s in _statuses(probe, since, until) if name in s.name]


@pytest.mark.slow(reason='a node through NaN, stale, jump and recovery phases (wall clock)')
def test_nan_stale_jump_and_recovery_over_dds(procs, probe):
    """NaN-only and stale inputs get their own words; a stamp jump recovers; levels clear."""
    p = start_predictor(procs, *TRACTOR)
    assert probe.wait_matched(TOPICS), procs.stop(p)
    t = _play(probe, 100.0, 2.0)
    assert probe.spin_until(lambda: len(probe.seat) > 100, 5), 'no predictions at all'

    # The phases run back to back; each one's statuses are judged at the end, by the
    # node's stamps between the phase's marks: a loaded probe takes them late (judged at
    # each phase's end, a late status fell into the wrong phase or into none).
    marks = {}
    # rear wheel silent for 1.5 s, then back
    marks['silent'] = _mark()
    t = _play(probe, t, 1.5, rear=lambda s, v: (s[:0], v[:0]))
    marks['back'] = _mark()
    t = _play(probe, t, 1.5)

    # rear wheel sends only NaN: was reported "silent" (statuses taken while it sends)
    marks['nan'] = _mark()
    t = _play(probe, t, 1.5, rear=lambda s, v: (s, np.full_like(v, np.nan)))

    # rear wheel stamps 100 s old: was "silent"; the stream says why nothing comes out
    n_before = len(probe.seat)
    marks['stale'] = _mark()
    t = _play(probe, t, 1.5, rear=lambda s, v: (s - 100.0, v))

    # the stall: front wheel 100 s ahead for 0.7 s, then correct stamps again
    marks['jump'] = _mark()
    t = _play(probe, t, 0.7, front=lambda s, v: (s + 100.0, v))
    n_jump = len(probe.seat)
    # then every input stops for a window while rear_wheel's stale-stamps ERROR is open,
    # and it is OK once they resume: the path of a flake seen once (a loaded machine
    # stalled here; the log said ERROR and never that it cleared), taken every time now
    assert probe.spin_until(lambda: (st := probe.diag_status('input rear_wheel')) is not None
                            and st.level == STALE and 'inputs stopped' in st.message, 10), \
        _during(probe, marks['jump'], 'input rear_wheel')[-4:]
    t = _play(probe, t, 3.0)
    # a loaded node runs behind the wall clock: wait for it to reach the end (or stay stuck)
    probe.spin_until(lambda: probe.seat and probe.seat[-1][0] >= t - 0.25, 10.0)
    fresh = np.array([s for s, _ in probe.seat[n_jump:] if s >= t - 3.0])
    # predicting again within a second of the stall's end, and on to the end: a node stuck
    # on the jumped stamps publishes nothing here. Not a count of the 600 rows: the inputs
    # are best effort (sensor data QoS, depth 5), so a loaded machine drops some (335 and
    # 414 of 600 were heard under a load of 5 on 2 cores, the main branch the same).
    holes = np.diff(fresh) if fresh.size > 1 else np.array([np.inf])
    assert fresh.size > 0.25 * 3.0 * FS, (fresh.size, n_before, n_jump)
    assert fresh[0] <= t - 2.0 and fresh[-1] >= t - 0.5, (fresh[:3], fresh[-3:], t)
    assert holes.max() < 1.0, (float(holes.max()), fresh.size)

    # recovered: every level back to OK within a window or two (counters stay cumulative)
    marks['recovered'] = _mark()
    t = _play(probe, t, 1.5)
    marks['end'] = _mark()
    # every status stamped before the end taken: one stamped after it came (reliable, in
    # order from the node's one writer)
    assert probe.spin_until(lambda: _statuses(probe, marks['end']), 10), 'no status after'

    def during(phase, nxt, name):
        return _during(probe, marks[phase], name, until=marks[nxt])
    seen = during('silent', 'back', 'input rear_wheel')[1:]
    assert any(lvl == ERROR and 'is silent' in m for lvl, m in seen), seen
    seen = during('nan', 'stale', 'input rear_wheel')[1:]
    # a window that straddles the change holds finite and NaN messages: the part dropped
    # as nonfinite (WARN), said for at most the first two windows on a loaded machine
    for _ in range(2):
        if seen[:1] and seen[0][0] == WARN and 'nonfinite' in seen[0][1]:
            seen = seen[1:]
    assert seen and all(lvl == ERROR and 'sends only NaN' in m for lvl, m in seen), seen
    seen = during('stale', 'jump', 'input rear_wheel')[1:]
    assert seen and all(lvl == ERROR and 'stale stamps' in m and 'front_wheel' in m
                        for lvl, m in seen), seen
    stream = during('stale', 'jump', 'stream')
    assert any(lvl == ERROR and 'no prediction published' in m for lvl, m in stream), stream
    for name in ('input front_wheel', 'input rear_wheel', 'stream'):
        seen = during('recovered', 'end', name)
        # a window that closes after the play's end says so (STALE, 'inputs stopped'): the
        # end of this test's stream, not its recovery
        while seen and seen[-1][0] == STALE and 'inputs stopped' in seen[-1][1]:
            seen = seen[:-1]
        assert seen[-2:] and all(lvl == OK for lvl, _ in seen[-2:]), (name, seen)
    values = {kv.key: kv.value for kv in probe.diag_status('input rear_wheel').values}
    assert int(values['nonfinite']) >= 1.5 * FS * 0.9   # the NaN burst is still counted
    assert not any(s.message.startswith(';') for s in _statuses(probe))
    assert p.poll() is None, procs.stop(p)
    out = procs.stop(p)
    assert 'Traceback' not in out, out
    # The log says each problem once, not every 0.25 s window, then its recovery; the
    # stream events of the stale-stamp phase (a restart every window) come as one burst.
    log = out.splitlines()
    rear = [ln for ln in log if 'input rear_wheel' in ln and 'recovered' not in ln] + \
        [ln for ln in log if 'input rear_wheel recovered' in ln]
    rear.sort(key=log.index)
    for words in ("input rear_wheel is silent: no messages on '/rear_wheel/accel'",
                  'input rear_wheel sends only NaN/inf values',
                  'input rear_wheel has stale stamps'):
        k = next(i for i, ln in enumerate(rear) if words in ln and 'recovered' not in ln)
        assert '[ERROR]' in rear[k], rear[k]
        # a recovery or the next problem, never the same line again (seen missing once in
        # a fresh clone: say what the log holds if it happens again)
        assert k + 1 < len(rear), (words, rear, log[-40:])
        nxt = rear[k + 1]
        assert words not in nxt or 'recovered' in nxt, (words, rear[k:k + 4])
        if 'silent' in words:     # 1.5 s silent (six windows), then sending again
            assert 'input rear_wheel recovered after' in nxt, rear[k:k + 4]
    assert any('input rear_wheel recovered after' in ln for ln in rear[1:]), rear
    # the stop named the open problem; the recovery after it says it was seen on the return
    stop = next(ln for ln in log if 'inputs stopped' in ln and 'still open' in ln)
    assert 'still open, not seen to clear: rear_wheel (ERROR for' in stop, stop
    assert any('seen clear when the inputs resumed after a stop' in ln for ln in rear
               if 'input rear_wheel recovered after' in ln), rear
    restarts = [ln for ln in log if 'stream restarted' in ln]
    assert 1 <= len(restarts) <= 3, restarts
    assert any('more like this' in ln for ln in log), log
    # the impulse-response line says what bounds the length, no bare tolerance comparison
    ir_line = next(ln for ln in log if 'impulse responses' in ln)
    assert 'causal tail below ir_tolerance=1.0e-04 on every channel' in ir_line, ir_line
    assert 'truncation error bound' not in out


def _wrong_type_error_clears_when_its_publisher_leaves(probe, p, t):
    """Publish a String on an Imu input: an ERROR naming it, cleared when it leaves."""
    assert probe.wait_matched(TOPICS), p.poll()
    other = Probe('wrong_type')   # its own participant: one may not hold both types
    wrong = other.node.create_publisher(String, 'rear_wheel/accel', 10)
    end = time.monotonic() + 15.0
    named = "topic '/rear_wheel/accel' has a publisher of std_msgs/msg/String"
    # the statuses since the publisher came, however late the probe takes them
    since = _mark()
    while time.monotonic() < end:   # until discovery has told the node about it
        t = _play(probe, t, 0.6)
        seen = _during(probe, since, 'input rear_wheel')
        if any(lvl == ERROR and m.startswith(named) for lvl, m in seen):
            break
    # seen 6 times in 12 runs under a load of 5-6 (none in 11 at a load of 3-4): no status
    # stamped after `since` came in 15 s. The node published every 0.25 s all along (an
    # independent listener had them); the probe's predictions listener starved its
    # /diagnostics one (rosutil.Probe._spin_once). Say whether the node lives and how far
    # behind `since` the newest status taken is
    assert any(lvl == ERROR and m.startswith(named) for lvl, m in seen), (
        seen[-6:], p.poll(), len(probe.diagnostics), since - _stamp(probe.diagnostics[-1]))
    other.node.destroy_publisher(wrong)
    other.close()
    end = time.monotonic() + 15.0
    since = _mark()
    while time.monotonic() < end:
        t = _play(probe, t, 0.6)
        seen = _during(probe, since, 'input rear_wheel')
        if seen and seen[-1][0] == OK:
            break
    assert seen and seen[-1][0] == OK, seen[-6:]
    assert p.poll() is None, p.communicate()[0]
    return t


def _set(probe, name, value):
    kind = {float: (ParameterType.PARAMETER_DOUBLE, 'double_value'),
            str: (ParameterType.PARAMETER_STRING, 'string_value')}[type(value)]
    pv = ParameterValue(type=kind[0], **{kind[1]: value})
    cli = probe.node.create_client(SetParameters, '/seat_predictor/set_parameters')
    assert cli.wait_for_service(timeout_sec=20)
    fut = cli.call_async(SetParameters.Request(parameters=[Parameter(name=name, value=pv)]))
    probe.spin_until(fut.done, 20)
    return fut.result().results[0]


@pytest.mark.slow(reason='a node process through runtime parameter changes, a wrong-type '
                  'publisher and a flood (wall clock)')
def test_runtime_changes_wrong_type_and_sigint_under_a_flood(procs, probe):
    """
    Accepted changes act on the engine; a misspelled -p is a WARN with a suggestion.

    Then, on the same node: the wrong-type ERROR clears when its publisher leaves; a flood
    and SIGINT: exit 0 (the flood comes after the node has run a while, as in the field).
    """
    exposure = []
    probe.node.create_subscription(DiagnosticArray, 'seat/exposure', exposure.append, 10)
    p = start_predictor(procs, *TRACTOR, '-p', 'max_gapp:=0.1')
    assert probe.wait_matched(TOPICS[:1]), procs.stop(p)
    stream = _wait_status(probe, 'stream', lambda s: True)
    values = {kv.key: kv.value for kv in stream.values}
    assert "'max_gapp' (did you mean 'max_gap_s'?)" in values['unknown_parameters'], values
    # no data yet: no exposure numbers (was a NaN crest factor)
    probe.spin(1.0)
    assert exposure == [] or all(np.isfinite(float(kv.value)).all() for m in exposure
                                 for kv in m.status[0].values if kv.key != 'level')

    # on_silent: with the rear wheel silent, 'hold' must start predicting (engine setting)
    t = _play(probe, 50.0, 1.0, rear=lambda s, v: (s[:0], v[:0]))
    assert len(probe.seat) == 0
    assert _set(probe, 'on_silent', 'hold').successful
    t = _play(probe, t, 1.5, rear=lambda s, v: (s[:0], v[:0]))
    assert probe.spin_until(lambda: len(probe.seat) > 50, 5), 'on_silent:=hold had no effect'

    # diagnostics_period: 0.25 s -> 0.5 s must change the rate of /diagnostics (2 s: 8 at
    # the old period, 4 at the new)
    assert _set(probe, 'diagnostics_period', 0.5).successful
    probe.spin(0.6)
    a = _mark()
    probe.spin(2.0)
    b = _mark()
    # counted by the node's stamps, once one after b came: a loaded probe takes them late
    # (8 counted once by arrival: the old period's, taken after the change)
    assert probe.spin_until(lambda: _statuses(probe, b), 5), 'no status after the 2 s'
    n = sum(a <= _stamp(arr) < b for arr in probe.diagnostics)
    assert 3 <= n <= 5, n

    for name, value in (('max_latency_s', 0.5), ('max_gap_s', 0.1), ('exposure_s', 3600.0)):
        assert _set(probe, name, value).successful
    stream = _wait_status(probe, 'stream', lambda s: True, timeout=3.0)
    values = {kv.key: kv.value for kv in stream.values}
    assert (values['max_latency_s'], values['max_gap_s'], values['exposure_s'],
            values['on_silent'], values['diagnostics_period']) == (
        '0.5', '0.1', '3600.0', 'hold', '0.5'), values
    assert p.poll() is None, procs.stop(p)

    # was test_wrong_type_error_clears_when_its_publisher_leaves (own node): statuses at
    # 0.25 s again for its 0.6 s rounds
    assert _set(probe, 'diagnostics_period', 0.25).successful
    t = _wrong_type_error_clears_when_its_publisher_leaves(probe, p, t)
    # was test_signal_under_a_flood_exits_0_without_traceback (own node)
    out = _signal_under_a_flood_exits_0_without_traceback(probe, p, signal.SIGINT)
    assert "unknown parameters ignored: 'max_gapp' (did you mean 'max_gap_s'?)" in out, out


def _signal_under_a_flood_exits_0_without_traceback(probe, p, sig):
    """Was: exit 1 with RCLError (publisher's context invalid) 1 in 4, a FATAL traceback."""
    assert probe.wait_matched(TOPICS)
    n = 6000
    t = 1000.0 + np.arange(n) / FS
    t0 = t_exit = None
    for i in range(n):            # as fast as the probe can: a flood, predictions flowing
        for topic, cls in TOPICS:
            probe.send(topic, float(t[i]), float(np.sin(t[i])), cls)
        if i % 100 == 99:
            probe.spin(0.0)
        if i == n // 2:
            t0 = time.monotonic()
            os.killpg(p.pid, sig)
        elif t0 is not None and p.poll() is not None:   # the flood goes on until it exits
            t_exit = time.monotonic()
            break
    out = p.communicate(timeout=15)[0]
    # from the signal to the exit: 3.8 s measured on an idle machine while the flood goes on
    # (the executor drains the reader queues it holds before its spin slice returns; a known
    # limit, issue 21 note); the defect this test was written for is the exit code and the
    # traceback below
    t_exit = time.monotonic() if t_exit is None else t_exit
    assert t_exit - t0 < 10.0, t_exit - t0
    assert p.returncode == 0, out
    for bad in ('Traceback', 'RCLError', 'FATAL', 'context is invalid'):
        assert bad not in out, out
    return out
