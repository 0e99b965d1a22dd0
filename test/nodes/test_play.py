# SPDX-License-Identifier: Apache-2.0
"""
``vibtx play`` over DDS: real processes, a listener in this process, no mocks.

The installed ``vibtx`` and ``seat_predictor`` executables run as processes.

* A sample bag (its first 6 s) played into a running seat_predictor gives the
  predictions ``vibtx predict`` writes for the same bag, every output (the seat's
  vertical and fore-aft, the floor under the seat), bit for bit (tolerance 0): the
  node's output depends only on the messages it hears (not on their interleaving or the
  wall clock) as long as none is lost and none is later than ``max_latency_s``, and the
  player waits until the node has matched its publishers before the first message. A
  lost message would show as fewer predictions (the test names the count) or a reset.
* Any type plays: a bag written by Foxglove's writer (``mcap`` + ``mcap-ros2-support``, not
  ours) with a ``std_msgs/String`` topic arrives byte for byte at a raw subscriber (Fast
  DDS pads a payload to a multiple of 4 bytes with zeros; ros2 bag play's too), with the
  recorded QoS offered; a topic whose type is not installed is skipped.
* ``--clock`` publishes the bag time on ``/clock``; ``--loop`` repeats until SIGINT/SIGTERM.
* Bad input: a missing or truncated bag, a topic not in the bag, no rclpy: one line, exit 2.
"""

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
from mcap.reader import make_reader
from mcap.writer import Writer
from mcap_ros2._dynamic import serialize_dynamic
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String

from conftest import REPO, bag_excerpt, executable
from rosutil import Probe, start_predictor
from vibtx_ros import bagio

# arrival jitter and clock-rate bounds on the wall clock: one such test at a time
pytestmark = [pytest.mark.ros, pytest.mark.xdist_group('realtime')]

BAG = REPO / 'bags' / 'rear_mounted'
INPUTS = ['front_wheel/accel', 'rear_wheel/accel', 'hitch/wrench']
EXCERPT_S = 6.0    # of the 120 s sample bag: played in real time, the whole would take minutes
QOS_YAML = """- history: keep_last
  depth: 7
  reliability: reliable
  durability: transient_local
  deadline: {sec: 0, nsec: 0}
  lifespan: {sec: 0, nsec: 0}
  liveliness: automatic
  liveliness_lease_duration: {sec: 0, nsec: 0}
  avoid_ros_namespace_conventions: false
"""


def _play(procs, *args, **kw):
    return procs.start([executable('vibtx'), 'play', *map(str, args)],
                       stderr=subprocess.PIPE, **kw)


def _finish(p, timeout=60.0):
    out, err = p.communicate(timeout=timeout)
    return p.returncode, out, err


def _lateness_ms(out: str) -> float:
    return float(out.split('lateness max ')[1].split(' ms')[0])


@pytest.mark.slow(reason='streams a 6 s excerpt over DDS at twice its recorded rate (wall clock)')
def test_played_bag_gives_the_predictions_of_vibtx_predict(procs, tmp_path):
    from vibtx_ros.cli import main
    # the node starts up while this process cuts the excerpt and runs vibtx predict
    node = start_predictor(procs, '-p', 'model_config:=rear_mounted.yaml',
                           '-p', 'input_qos:=reliable', '-p', 'max_latency_s:=2.0')
    bag = bag_excerpt(BAG, tmp_path / 'rear_mounted', EXCERPT_S)
    n_inputs = sum(c.topic.lstrip('/') in INPUTS for c, _, _ in bagio.messages(bag))
    # max_latency_s 2 (stamp time; 1 s of wall time at rate 2), node and vibtx predict
    # alike: DDS may deliver one topic's messages up to that much behind another's on a
    # loaded machine without a silent input and a restart (at the default 0.25 s: 10 resets
    # once in CI); the equality below holds for every interleaving within it
    assert main(['predict', str(bag), '--config', 'rear_mounted.yaml', '--out',
                 str(tmp_path / 'pred'), '--max-latency-s', '2']) == 0
    both = bagio.read_fields(tmp_path / 'pred', {
        'seat/accel_predicted': ['linear_acceleration.z', 'linear_acceleration.x'],
        'floor/accel_predicted': ['linear_acceleration.z']})
    ref, floor = both['seat/accel_predicted'], both['floor/accel_predicted']
    probe = Probe()
    try:
        assert probe.spin_until(
            lambda: probe.node.count_publishers('seat/accel_predicted') > 0, 60), \
            procs.stop(node)
        t0 = time.monotonic()
        # rate 2: 3 s, 1500 messages/s (3 topics at 250 Hz); the node, this listener and the
        # player share two cores with the other tests (at rate 4 a loaded CI machine made
        # the node fall behind its 4096-deep reader queues: lost messages, 5-10 resets)
        p = _play(procs, bag, '--topics', *INPUTS, '--rate', 2, '--wait-s', 10)
        while p.poll() is None:
            probe.spin(0.2)
        code, out, err = _finish(p)
        assert code == 0, err
        assert 'subscribers: /front_wheel/accel 1, /rear_wheel/accel 1, /hitch/wrench 1' in err
        last = None
        # until the predictions stop coming on both topics (under coverage and load the
        # floor's came 89 short when only the seat's were waited for)
        while (len(probe.seat), len(probe.floor)) != last:
            last = (len(probe.seat), len(probe.floor))
            probe.spin(1.0)
        wall = time.monotonic() - t0
        stream = probe.diag_status('seat_predictor: stream')
        log = procs.stop(node)
    finally:
        probe.close()
    print(f'play: {out.strip()}; {len(probe.seat)} predictions heard, {wall:.1f} s')
    assert f'played {n_inputs} messages on 3 topics' in out, out
    # no stall: on the shared 2-core test machine the node and this listener compete with
    # the player (max 17 ms, mean 0.16 ms without them); timing truth: test_playback.py
    assert _lateness_ms(out) < 500.0, out
    kv = {k.key: k.value for k in stream.values} if stream else {}
    assert kv.get('resets') == '0', (kv, log[-2000:])
    stamps = np.array([s for s, _ in probe.seat])
    values = np.array([v for _, v in probe.seat])
    assert len(stamps) == len(ref.stamps) > 0, (len(stamps), len(ref.stamps), kv)
    np.testing.assert_array_equal(stamps, ref.stamps)
    np.testing.assert_array_equal(values, ref.values[:, 0])   # bit for bit
    # every output (issue 26): the seat's fore-aft on x, the floor under the seat
    np.testing.assert_array_equal(np.array(probe.seat_x), ref.values[:, 1])
    assert len(probe.floor) == len(floor.stamps)
    np.testing.assert_array_equal(np.array([s for s, _ in probe.floor]), floor.stamps)
    np.testing.assert_array_equal(np.array([v for _, v in probe.floor]), floor.values[:, 0])


def _foxglove_bag(path: Path) -> tuple[Path, list[bytes]]:
    """Write a bare .mcap by Foxglove's writer: /chatter (String, recorded QoS), /thing."""
    path.mkdir()
    file = path / 'chatter.mcap'
    raws = []
    with file.open('wb') as fh:
        w = Writer(fh)
        w.start('ros2', 'vibtx test')
        sid = w.register_schema('std_msgs/msg/String', 'ros2msg', b'string data')
        cid = w.register_channel('/chatter', 'cdr', sid, {'offered_qos_profiles': QOS_YAML})
        tid = w.register_schema('acme_msgs/msg/Thing', 'ros2msg', b'float64 x')
        thing = w.register_channel('/thing', 'cdr', tid, {'offered_qos_profiles': ''})
        encode = serialize_dynamic('std_msgs/msg/String', 'string data')['std_msgs/msg/String']
        encode_thing = serialize_dynamic('acme_msgs/msg/Thing', 'float64 x')[
            'acme_msgs/msg/Thing']
        t0 = 1_700_000_000 * 10**9
        for k in range(50):   # 50 messages 20 ms apart: 0.98 s; lengths 1..50 + 'msg '
            raw = encode({'data': 'msg ' + 'x' * k})
            raws.append(raw)
            w.add_message(cid, t0 + k * 20_000_000, raw, t0 + k * 20_000_000)
            w.add_message(thing, t0 + k * 20_000_000 + 1, encode_thing({'x': k}),
                          t0 + k * 20_000_000 + 1)
        w.finish()
    return file, raws


class _Listener:
    """A node in this process with raw subscriptions."""

    def __init__(self, domain_id=None):
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node('play_listener', context=self.context)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.got = []

    def subscribe(self, cls, topic, qos):
        self.node.create_subscription(
            cls, topic, lambda raw: self.got.append((time.monotonic(), raw)), qos, raw=True)

    def spin_while(self, pred, timeout):
        end = time.monotonic() + timeout
        while pred() and time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.005)

    def close(self):
        self.node.destroy_node()
        self.executor.shutdown()
        rclpy.try_shutdown(context=self.context)


def test_any_type_arrives_byte_for_byte_with_the_recorded_qos(procs, tmp_path):
    file, raws = _foxglove_bag(tmp_path / 'chatter')
    with file.open('rb') as fh:   # what Foxglove's reader finds in the file: our truth
        stored = [m.data for _, ch, m in make_reader(fh).iter_messages() if
                  ch.topic == '/chatter']
    assert stored == raws
    listener = _Listener()
    try:
        listener.subscribe(String, '/chatter', QoSProfile(
            depth=1000, reliability=ReliabilityPolicy.RELIABLE))
        p = _play(procs, file, '--wait-s', 10)
        offered = []

        def playing():
            if not offered:
                offered.extend(listener.node.get_publishers_info_by_topic('/chatter'))
            return p.poll() is None
        listener.spin_while(playing, 60)
        listener.spin_while(lambda: len(listener.got) < 50, 5)
        code, out, err = _finish(p)
    finally:
        listener.close()
    assert code == 0, err
    assert "warning: skipping /thing: message type 'acme_msgs/msg/Thing' not found" in err, err
    assert 'played 50 messages on 1 topics' in out, out
    got = [bytes(raw) for _, raw in listener.got]
    assert len(got) == len(stored), err
    for raw, rec in zip(got, stored, strict=True):
        # byte for byte; Fast DDS pads a serialized payload with zeros to a multiple of 4
        # bytes (RTPS alignment): the recorded bytes, then len % 4 zeros, as ros2 bag play
        assert raw[:len(rec)] == rec and raw[len(rec):] == bytes(-len(rec) % 4), (raw, rec)
    assert sum(len(r) % 4 == 0 for r in stored) >= 12    # these arrive unchanged in length
    (pub,) = offered
    assert pub.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert pub.qos_profile.reliability == ReliabilityPolicy.RELIABLE
    # arrival times against the recorded 20 ms spacing (this listener's own delays included)
    arrival = np.array([t for t, _ in listener.got])
    jitter = (arrival - arrival[0]) - 0.02 * np.arange(50)
    print(f'play: {out.strip()}; arrival at the listener vs the recorded times: '
          f'{1e3 * (jitter.max() - jitter.min()):.2f} ms peak to peak')
    assert jitter.max() - jitter.min() < 0.2


def test_clock_publishes_the_bag_time(procs, tmp_path):
    file, _ = _foxglove_bag(tmp_path / 'chatter')
    listener = _Listener()
    try:
        listener.subscribe(Clock, '/clock', QoSProfile(
            depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT))
        chatter = []   # a subscriber of the played topic: the player waits for one
        listener.node.create_subscription(String, '/chatter', chatter.append, 10)
        p = _play(procs, file, '--topics', 'chatter', '--clock', 100, '--rate', 0.5,
                  '--wait-s', 10)
        listener.spin_while(lambda: p.poll() is None, 60)
        listener.spin_while(lambda: False, 0.2)
        code, out, err = _finish(p)
    finally:
        listener.close()
    assert code == 0, err
    ticks = int(out.split(' /clock ticks')[0].rsplit(' ', 1)[1])
    assert ticks == 197, out          # 0.98 s of bag at rate 0.5: 1.96 s at 100 Hz
    clock = []
    for wall, raw in listener.got:
        msg = deserialize_message(bytes(raw), Clock)
        clock.append((wall, msg.clock.sec - 1_700_000_000 + 1e-9 * msg.clock.nanosec))
    wall, bag_s = np.array(clock).T
    assert len(clock) > 0.9 * ticks, (len(clock), ticks)   # best effort, on loopback
    assert bag_s.min() >= 0.0 and bag_s.max() <= 0.98 + 1e-9 and np.all(np.diff(bag_s) > 0)
    slope = np.polyfit(wall - wall[0], bag_s, 1)[0]
    assert abs(slope - 0.5) < 0.02, slope                  # bag time runs at the rate


def test_loop_until_sigint_or_sigterm(procs, tmp_path):
    """Both players run at once, each on a ROS domain of its own with its listener."""
    file, _ = _foxglove_bag(tmp_path / 'chatter')
    base = int(os.environ['ROS_DOMAIN_ID'])
    runs = {}
    try:
        for k, sig in enumerate((signal.SIGINT, signal.SIGTERM)):
            domain = 1 + (base + 100 + k) % 200   # never this run's or the other's domain
            listener = _Listener(domain_id=domain)
            listener.subscribe(String, '/chatter', QoSProfile(
                depth=1000, reliability=ReliabilityPolicy.RELIABLE))
            p = _play(procs, file, '--topics', 'chatter', '--loop', '--rate', 4,
                      '--wait-s', 30, env=dict(os.environ, ROS_DOMAIN_ID=str(domain)))
            runs[sig] = (listener, p)
        for sig, (listener, p) in runs.items():
            got = listener.got
            listener.spin_while(lambda got=got: len(got) < 120, 60)  # over two laps
            p.send_signal(sig)
            t = time.monotonic()
            code, out, err = _finish(p, timeout=20)
            stopped = time.monotonic() - t
            assert code == 130, (sig, code, err)
            assert 'Traceback' not in err and 'interrupted' in err, err
            assert stopped < 5.0, stopped
            n = int(out.split('played ')[1].split(' ')[0])
            laps = int(out.split(' laps')[0].rsplit(' ', 1)[1])
            assert n >= 120 and laps == -(-n // 50), out   # laps begun, of 50 messages each
            got = [bytes(raw) for _, raw in listener.got]
            assert got[50:100] == got[:50]           # the second lap repeats the first
    finally:
        for listener, _ in runs.values():
            listener.close()


def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys):
    from vibtx_ros.cli import main
    bag = tmp_path / 'cut'
    shutil.copytree(BAG, bag)
    (mcap,) = bag.glob('*.mcap')
    mcap.write_bytes(mcap.read_bytes()[:400_000])
    file, _ = _foxglove_bag(tmp_path / 'chatter')
    cases = [([str(tmp_path / 'nope')], 'does not exist'),
             ([str(bag)], 'truncated'),
             ([str(BAG), '--topics', 'hitch/wrench', 'seat/acel'],
              "'seat/acel' is not in the bag; did you mean '/seat/accel'?"),
             ([str(BAG), '--rate', '0'], '--rate=0.0: is outside'),
             ([str(file), '--topics', 'thing'],
              "cannot play /thing: message type 'acme_msgs/msg/Thing' not found")]
    for args, words in cases:   # refused before any publisher exists: in this process
        code = main(['play', *args])
        out, err = capsys.readouterr()
        lines = err.strip().splitlines()
        assert code == 2 and len(lines) == 1 and words in lines[0], (args, err)
        assert lines[0].startswith('vibtx play: error: ') and out == ''


NO_ROS = r"""
import importlib.abc, sys
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        if name.split('.')[0] in {'rclpy', 'rosgraph_msgs', 'std_msgs'}:
            raise ImportError(f'No module named {name!r}')
sys.meta_path.insert(0, Block())
from vibtx_ros.cli import main
sys.exit(main(['play', sys.argv[1]]))
"""


def test_without_rclpy_play_says_so(tmp_path):
    r = subprocess.run([sys.executable, '-c', NO_ROS, str(BAG)], capture_output=True,
                       text=True, timeout=60, cwd=tmp_path)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1, r.stderr
    assert 'needs ROS 2 (rclpy)' in lines[0] and "pip install 'vibtx_ros[ros]'" in lines[0]


def test_help_is_plain_text(capsys):
    from vibtx_ros.cli import main
    with pytest.raises(SystemExit):
        main(['play', '--help'])
    text = capsys.readouterr().out
    for mark in ('``', ':mod:', ':func:', '`'):
        assert mark not in text, mark
    for word in ('--rate', '--loop', '--topics', '--clock', '--wait-s', 'raw serialized'):
        assert word in text

