"""
The README's claim "node vs ``vibtx predict``: bit for bit", through DDS with real processes.

``vibtx predict`` writes the prediction of a sample bag (its first 20 s: the whole 120 s,
streamed at four times real time, would take half a minute) into a copy of it; the installed
seat_predictor process, with the same (default) settings, hears the bag's input messages
published over Fast DDS on loopback in the bag's receive order, reliably (as ``ros2 bag
play`` publishes). Every prediction the node publishes must equal the one at the same
stamp in the bag vibtx predict wrote, to the last bit, and the node must publish all of
them.

DDS keeps the order within a topic, not across topics: published four times faster than
real time, one topic's messages can reach the node a few hundred ms of stamp time after
the other's. The node runs with ``max_latency_s:=2.0`` so that such a skew is waited for
instead of being taken for a silent input; how long the node waits changes when rows
come out, not their values (vibtx predict uses the default 0.25 s).
"""

import contextlib
import io
import struct
import time

import pytest
from conftest import REPO, bag_excerpt
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from rosutil import Imu, Probe, start_predictor
from vibtx_ros.cli import main

pytestmark = pytest.mark.ros

BAG = REPO / 'bags' / 'tractor'
TOPICS = ('front_wheel/accel', 'rear_wheel/accel')
EXCERPT_S = 20.0
SPEEDUP = 4.0   # times real time


def _bits(x: float) -> bytes:
    return struct.pack('<d', x)


def _read(bag, topics):
    """(topic, stamp_ns, linear_acceleration.z) of ``topics`` in the bag's receive order."""
    out = []
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        conns = [c for c in reader.connections if c.topic.lstrip('/') in topics]
        for conn, _ns, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            st = msg.header.stamp
            out.append((conn.topic.lstrip('/'), st.sec * 10 ** 9 + st.nanosec,
                        msg.linear_acceleration.z))
    return out


def test_node_publishes_what_vibtx_predict_writes_bit_for_bit(procs, tmp_path):
    bag = bag_excerpt(BAG, tmp_path / 'tractor', EXCERPT_S)
    out = tmp_path / 'predicted'
    with contextlib.redirect_stdout(io.StringIO()):
        assert main(['predict', str(bag), '--config', 'tractor.yaml', '--out', str(out)]) == 0
    want = {ns: z for _, ns, z in _read(out, ('seat/accel_predicted',))}
    inputs = _read(bag, TOPICS)
    assert want and inputs
    msgs_per_s = SPEEDUP * len(inputs) / EXCERPT_S
    with Probe(reliable=True) as probe:
        p = start_predictor(procs, '-p', 'model_config:=tractor.yaml',
                            '-p', 'input_qos:=reliable', '-p', 'max_latency_s:=2.0')
        assert probe.wait_matched([(t, Imu) for t in TOPICS]), procs.stop(p)
        t0 = time.monotonic()
        for i, (topic, ns, z) in enumerate(inputs):
            probe.send(topic, ns * 1e-9, z)
            if i % 50 == 49:
                probe.spin(max(0.003, t0 + (i + 1) / msgs_per_s - time.monotonic()))
        # wait until every prediction arrived, or nothing more comes: the last rows come
        # out once the inputs are silent for max_latency_s (2 s), so "nothing more" is a
        # longer wait than that, with room for a loaded machine
        last, end = -1, time.monotonic() + 60
        while len(probe.seat) < len(want) and time.monotonic() < end:
            probe.spin_until(lambda: len(probe.seat) >= len(want), 5.0)
            if len(probe.seat) == last:
                break
            last = len(probe.seat)
        heard = list(probe.seat)
    assert p.poll() is None, procs.stop(p)
    log = procs.stop(p)
    assert 'Traceback' not in log, log
    got = {int(round(s * 1e9)): v for s, v in heard}
    assert len(heard) == len(got) == len(want), (len(heard), len(got), len(want), log[-2000:])
    assert sorted(got) == sorted(want)
    differ = [ns for ns in want if _bits(got[ns]) != _bits(want[ns])]
    assert not differ, (len(differ), differ[:3], [(got[n], want[n]) for n in differ[:3]])
