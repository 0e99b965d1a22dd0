# SPDX-License-Identifier: Apache-2.0
"""
seat_predictor as a real process: parameters, bad input, bounded memory.

The tests start the installed executable (what ``ros2 run vibtx_ros seat_predictor``
runs) and talk to it over DDS from a probe node: one node per group of checks (a module
node for the params file and the memory smoke test, one node through every bad input),
processes that only start and fail started at once.
"""

import math
import os
import signal
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from std_msgs.msg import String

from conftest import ProcessGroup, REPO
from rosutil import Imu, Probe, start_predictor

pytestmark = pytest.mark.ros

TRACTOR = ['-p', 'model_config:=tractor.yaml', '-p', 'fs:=200.0']
TOPICS = [('front_wheel/accel', Imu), ('rear_wheel/accel', Imu)]
FLOOD_S = 4.0   # the memory smoke test's flood, s (the bound itself: on the engine)


@pytest.fixture
def probe():
    p = Probe()
    try:
        yield p
    finally:
        p.close()


def _call(probe, srv, name, request, timeout=60.0, node='seat_predictor'):
    cli = probe.node.create_client(srv, f'/{node}/{name}')
    assert cli.wait_for_service(timeout_sec=timeout), f'/{node}/{name} not up'
    fut = cli.call_async(request)
    probe.spin_until(fut.done, timeout)
    return fut.result()


def _get(probe, *names, node='seat_predictor'):
    res = _call(probe, GetParameters, 'get_parameters', GetParameters.Request(names=names),
                node=node)
    return [v for v in res.values]


def _set(probe, name, value):
    if isinstance(value, float):
        pv = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
    elif isinstance(value, int):
        pv = ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=value)
    else:
        pv = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value)
    res = _call(probe, SetParameters, 'set_parameters',
                SetParameters.Request(parameters=[Parameter(name=name, value=pv)]))
    return res.results[0]


@pytest.fixture(scope='module')
def params_node():
    """
    Start a seat_predictor from the shipped params file with -p overrides, for the module.

    Shared by the params-file test and the memory smoke test (a flood of inputs, then its
    RSS read): in either order each finds what it asserts (the memory test changes no
    parameter; the latency change of the other bounds nothing it measures).
    """
    group = ProcessGroup()
    try:
        yield start_predictor(group, '--params-file', REPO / 'config' / 'seat_predictor.yaml',
                              '-p', 'model_config:=tractor.yaml', '-p', 'block:=16',
                              '-p', 'fs:=200.0')
    finally:
        group.close()


def test_params_file_and_ros_args_then_runtime_changes_validated(params_node, probe):
    """--params-file values apply; -p given after it overrides; run-time changes checked."""
    p = params_node
    model, block, latency, fs = _get(probe, 'model_config', 'block', 'max_latency_s', 'fs')
    assert model.string_value == 'tractor.yaml'
    assert block.integer_value == 16
    assert fs.double_value == 200.0   # the file says 500
    assert latency.double_value == 0.25  # from the file
    assert p.poll() is None, p.communicate()[0]
    # run-time changes on the same node (was test_runtime_changes_validated, own node)
    bad = _set(probe, 'max_gap_s', 5.0)  # larger than max_latency_s
    assert not bad.successful and 'parameter max_gap_s=5.0: exceeds max_latency_s' in bad.reason
    structural = _set(probe, 'block', 64)  # shapes the FIRs: read-only
    assert not structural.successful and 'read-only parameter: block' in structural.reason
    mode = _set(probe, 'publish', 'block')  # a deployment's choice, made at start
    assert not mode.successful and 'read-only parameter: publish' in mode.reason
    rng = _set(probe, 'max_latency_s', -1.0)
    assert not rng.successful
    ok = _set(probe, 'max_latency_s', 0.5)
    assert ok.successful, ok.reason
    assert _get(probe, 'max_latency_s')[0].double_value == 0.5
    assert p.poll() is None, p.communicate()[0]


def test_signal_stops_the_node_cleanly(procs, probe):
    """Ctrl-C or SIGTERM ends the spin within its 0.5 s slice: exit 0, no traceback."""
    nodes = {sig: start_predictor(procs, *TRACTOR, '-r', f'__node:=seat_predictor_{sig.name}')
             for sig in (signal.SIGINT, signal.SIGTERM)}   # both start at once (fast)
    for sig, p in nodes.items():
        _get(probe, 'model_config', node=f'seat_predictor_{sig.name}')  # up and spinning
        t0 = time.monotonic()
        os.killpg(p.pid, sig)
        out = p.communicate(timeout=10)[0]
        assert p.returncode == 0, (sig, out)
        assert time.monotonic() - t0 < 5.0, sig
        assert 'Traceback' not in out, (sig, out)


@pytest.mark.slow(reason='two nodes fed 2.5 s of inputs in real time (the block timing)')
def test_publish_block_sends_the_same_messages_a_block_at_a_time(procs):
    """
    publish:=block: the messages of publish:=row (stamps, every field, bit for bit), later.

    Both nodes hear the same inputs (one probe, reliable). A block's rows leave together:
    the node's publish times (DDS source timestamps) of the 32 rows of a block lie
    within a few ms, where 'row' spreads them over the inputs' arrival (155 ms of stamps
    at 200 Hz, sent in bursts of 50 messages every 125 ms). The rear input stops mid-block
    while the front one keeps coming (the stream stops: on_silent=stop): the held rows
    leave max_latency_s + block/fs after the last publish, while inputs still arrive.
    """
    # a namespace of their own: the module's params node hears /front_wheel/accel too
    common = [*TRACTOR, '-p', 'input_qos:=reliable', '-p', 'max_latency_s:=2.0',
              '-r', '__ns:=/pubmode']
    limit = 2.0 + 32 / 200.0   # max_latency_s + block/fs, s
    start_predictor(procs, *common)
    start_predictor(procs, *common, '-p', 'publish:=block', '-r', '__node:=predictor_block',
                    '-r', 'seat/accel_predicted:=block/seat/accel_predicted',
                    '-r', 'floor/accel_predicted:=block/floor/accel_predicted')
    probe = Probe('pubmode_probe', reliable=True, namespace='/pubmode')
    got = {}
    deep = QoSProfile(depth=100000, reliability=ReliabilityPolicy.RELIABLE)
    for topic in ('seat/accel_predicted', 'block/seat/accel_predicted',
                  'floor/accel_predicted', 'block/floor/accel_predicted'):
        rows = got[topic] = []
        probe.node.create_subscription(Imu, topic, lambda m, info, rows=rows: rows.append((
            m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec, m.linear_acceleration.z,
            m.linear_acceleration.x, 1e-9 * info['source_timestamp'])), deep)
    try:
        pubs = [probe.publisher(t, c) for t, c in TOPICS]
        assert probe.spin_until(lambda: all(p.get_subscription_count() == 2 for p in pubs)
                                and all(probe.node.count_publishers(t) == 1 for t in got),
                                60), procs.close()
        n, cut = 300, 284   # 1.5 s at 200 Hz; the rear input stops mid-block (284 % 32 = 28)
        rng = np.random.default_rng(27)
        t = 100.0 + np.arange(n + 30) / 200.0
        front, rear = rng.normal(0.0, 0.5, n + 30), rng.normal(0.0, 0.5, cut)
        probe.stream({'front_wheel/accel': (Imu, t[:n], front[:n]),
                      'rear_wheel/accel': (Imu, t[:cut], rear)}, rate_msgs_per_s=400.0)
        for i in range(n, n + 30):   # the front input keeps coming, 10 per s: not quiet
            probe.send('front_wheel/accel', t[i], front[i])
            probe.spin(0.1)
        flowing_until = time.time()
        last = None
        while last != (sizes := tuple(len(v) for v in got.values())):
            last = sizes
            probe.spin(0.5)
    finally:
        probe.close()
    row, block = (np.array(got[k]) for k in ('seat/accel_predicted',
                                               'block/seat/accel_predicted'))
    assert len(row) == len(block) > 250, (len(row), len(block))
    np.testing.assert_array_equal(block[:, :3], row[:, :3])   # stamps, z, x: bit for bit
    np.testing.assert_array_equal(np.array(got['block/floor/accel_predicted'])[:, :2],
                                  np.array(got['floor/accel_predicted'])[:, :2])
    assert row[-1, 0] <= t[cut - 1] + 1e-6, (row[-1, 0], t[cut - 1])  # the stream stopped
    held = len(block) % 32   # the rows after the last whole block (one stream: no reset)
    assert held > 0, len(block)
    waited = block[-1, 3] - block[-held - 1, 3]   # held rows' send - the block before's
    assert limit - 0.06 < waited < limit + 0.8, waited   # margin: the 50 ms tick, load
    assert block[-1, 3] < flowing_until, (block[-1, 3], flowing_until)  # not 'inputs stopped'

    def spans(sent):   # per block of 32 rows (from the first): last send - first send, s
        k = len(sent) // 32 * 32
        return np.ptp(sent[:k].reshape(-1, 32), axis=1)
    assert np.median(spans(block[:, 3])) < 0.03 < np.median(spans(row[:, 3])), (
        np.median(spans(block[:, 3])), np.median(spans(row[:, 3])))


def test_invalid_start_parameter_is_named(procs):
    """Each run exits non-zero naming the culprit, no traceback; all started at once (fast)."""
    cases = [('on_silent:=banana', 'on_silent'),
             ('fs:=5.0', 'parameter fs=5.0: is outside 100..10000'),
             ('sample_rate:=5.0', 'parameter fs=5.0'),  # alias
             ('model_config:=no_such_model.yaml', 'no_such_model')]
    runs = [(arg, name, start_predictor(procs, '-p', arg)) for arg, name in cases]
    for arg, name, p in runs:
        out = p.communicate(timeout=60)[0]
        assert p.returncode != 0, (arg, out)
        assert name in out, (arg, out)
        assert 'Traceback' not in out, (arg, out)


def _sine_inputs(t):
    return {'front_wheel/accel': (Imu, t, np.sin(2 * np.pi * 1.5 * t)),
            'rear_wheel/accel': (Imu, t, np.sin(2 * np.pi * 1.5 * (t - 0.5)))}


def _front_counts(probe, node='/seat_predictor'):
    st = probe.diag_status(f'{node}: input front_wheel')
    return {kv.key: kv.value for kv in st.values} if st else {}


def _resets(probe, node='/seat_predictor'):
    stream = probe.diag_status(f'{node}: stream')
    return int({k.key: k.value for k in stream.values}['resets'])


def test_bad_inputs_one_node_silent_wrong_type_undecodable_nan_reorder_jump(procs):
    """
    One node through the bad inputs, each phase on stamps of its own, in this order.

    1. Rear wheel silent, a String publisher on it: ERROR naming the topic and the type,
       no prediction. 2. Truncated CDR bytes on the front wheel: dropped, counted, an
       ERROR in the log; good data still flows. 3. NaN dropped and counted, reordering
       within the window, then a backwards jump (a bag loop): a reset, predictions after it.

    The node and the probes live in a namespace of their own: the module's ``params_node``
    (a ``/seat_predictor`` on the same topics) may be running, and its subscriptions,
    statuses and predictions must not stand in for this node's.
    """
    ns = '/bad_inputs'
    node = f'{ns}/seat_predictor'
    probe = Probe(namespace=ns)
    try:
        _bad_inputs(procs, probe, ns, node)
    finally:
        probe.close()


def _bad_inputs(procs, probe, ns, node):
    p = start_predictor(procs, '-r', f'__ns:={ns}', *TRACTOR, '-p', 'diagnostics_period:=0.2')
    fs = 200.0
    # 1. silent input and wrong type (was test_silent_input_and_wrong_type_are_diagnosed)
    other = Probe('wrong_type', namespace=ns)   # its own participant: one may not hold both
    try:
        wrong = other.node.create_publisher(String, 'rear_wheel/accel', 10)  # wrong type
        assert probe.wait_matched(TOPICS[:1]), procs.stop(p)
        t = 10.0 + np.arange(int(2 * fs)) / fs
        front = {'front_wheel/accel': (Imu, t, np.sin(t))}
        probe.stream(front, rate_msgs_per_s=fs)  # real time, rear wheel silent
        wrong.publish(String(data='not an Imu'))

        def rear_error():   # silent, and the String publisher named once discovered
            st = probe.diag_status(f'{node}: input rear_wheel')
            return (st is not None and st.level == DiagnosticStatus.ERROR
                    and 'rear_wheel/accel' in st.message
                    and 'std_msgs/msg/String' in st.message)
        assert probe.spin_until(rear_error, 20), probe.diag_status(f'{node}: input rear_wheel')
        st = probe.diag_status(f'{node}: input rear_wheel')
        assert 'std_msgs/msg/String' in st.message
        assert len(probe.seat) == 0, 'a prediction ignored the silent rear wheel'
        assert p.poll() is None, procs.stop(p)
    finally:
        other.close()

    # 2. undecodable bytes (was test_undecodable_message_is_counted_and_the_node_runs_on)
    assert probe.wait_matched(TOPICS), procs.stop(p)
    raw_pub = probe.publisher('front_wheel/accel')
    good = Imu()
    good.header.frame_id = 'front_axle'
    bad = serialize_message(good)[:18]   # cut inside the frame_id
    t = 20.0 + np.arange(int(2 * fs)) / fs
    probe.stream({topic: (cls, t, np.sin(t)) for topic, cls in TOPICS}, rate_msgs_per_s=1000)

    def counted():
        raw_pub.publish(bad)  # best effort: keep sending until one is counted
        return int(_front_counts(probe, node).get('undecodable', 0)) >= 1
    assert probe.spin_until(counted, 10), probe.diag_status(f'{node}: input front_wheel')
    assert probe.spin_until(lambda: len(probe.seat) > 0, 10), 'no prediction after bad bytes'
    assert p.poll() is None, procs.stop(p)

    # 3. NaN, reordering, backwards jump (was test_bad_inputs_counted_and_never_published)
    t = 100.0 + np.arange(int(3 * fs)) / fs   # the NaN at 1.5 s, the swapped pair at 2 s
    series = _sine_inputs(t)
    _, tf, vf = series['front_wheel/accel']
    vf = vf.copy()
    vf[300:305] = np.nan  # five NaN samples on the front wheel
    order = np.arange(len(t))
    order[400], order[401] = order[401], order[400]  # one swapped pair (within latency)
    series['front_wheel/accel'] = (Imu, tf[order], vf[order])
    n0 = len(probe.seat)
    probe.stream(series, rate_msgs_per_s=1000)
    assert probe.spin_until(lambda: len(probe.seat) - n0 > 0.8 * len(t), 30), procs.stop(p)
    values = np.array([v for _, v in probe.seat])
    assert np.all(np.isfinite(values))
    assert probe.spin_until(lambda: _front_counts(probe, node).get('nonfinite') == '5', 10), \
        _front_counts(probe, node)
    since = len(probe.diagnostics)   # the resets before the jump: from a later status
    assert probe.spin_until(lambda: len(probe.diagnostics) >= since + 2, 10)
    resets0 = _resets(probe, node)
    # a backwards jump (bag loop): stamps restart 50 s earlier
    n_jump = len(probe.seat)
    t2 = 50.0 + np.arange(int(1.5 * fs)) / fs
    probe.stream(_sine_inputs(t2), rate_msgs_per_s=1000)
    assert probe.spin_until(lambda: _resets(probe, node) >= resets0 + 1, 10), (
        resets0, _resets(probe, node))
    def after_reset():   # the node may still be working through the earlier stamps
        return any(s < 60.0 for s, _ in probe.seat[n_jump:])
    assert probe.spin_until(after_reset, 15), 'no predictions after the reset'
    assert p.poll() is None, procs.stop(p)
    out = procs.stop(p)
    assert 'rear_wheel/accel' in out and 'String' in out, out
    assert 'undecodable' in out and 'Traceback' not in out, out


def _rss_mb(pid):
    with open(f'/proc/{pid}/status') as f:
        for line in f:
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) / 1024.0
    return math.nan


def test_memory_bounded_at_ten_times_rate(params_node, probe):
    """
    Inputs at 10x the nominal 200 Hz for 4 s: the node keeps up, predicts, RSS grows < 20 MB.

    A smoke test of the bound over DDS; the engine's memory at that rate is measured
    directly: test/test_predictor.py::test_engine_memory_is_bounded_at_ten_times_the_rate.
    """
    p = params_node
    assert probe.wait_matched(TOPICS), p.poll()
    fs_in = 2000.0
    dt = 1.0 / fs_in
    t0 = 1000.0
    sent = 0
    rss0 = None
    start = time.monotonic()
    msg = {topic: Imu() for topic, _ in TOPICS}
    pubs = {topic: probe.publisher(topic) for topic, _ in TOPICS}
    while time.monotonic() - start < FLOOD_S:
        target = int((time.monotonic() - start) * fs_in)
        while sent < target:
            ts = t0 + sent * dt
            for topic in pubs:
                m = msg[topic]
                m.header.stamp.sec, m.header.stamp.nanosec = divmod(int(ts * 1e9), 10 ** 9)
                m.linear_acceleration.z = math.sin(ts)
                pubs[topic].publish(m)
            sent += 1
        probe.spin(0.002)
        if rss0 is None and time.monotonic() - start > 1.5:
            rss0 = _rss_mb(p.pid)  # after start-up allocations
    rss1 = _rss_mb(p.pid)
    assert p.poll() is None, p.communicate()[0]
    assert sent > 0.8 * FLOOD_S * fs_in, f'probe sent only {sent} samples per input'
    assert rss1 - rss0 < 20.0, f'RSS grew {rss1 - rss0:.1f} MB ({rss0:.1f} -> {rss1:.1f})'
    assert len(probe.seat) > 0
