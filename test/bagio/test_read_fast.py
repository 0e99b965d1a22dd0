# SPDX-License-Identifier: Apache-2.0
"""
``read_fields``' strided fast path equals rosbags' deserializer, regular chunks or not.

Bags are written with Foxglove's ``mcap`` writer (an independent writer) in the layouts
a decoder may meet: the recorder's round-robin chunks (a channel's messages at one
stride: the zero-copy views), random interleaving with frame_ids of varying length
(the gather), big-endian messages, a broken message inside a regular run, and chunks
of any size (several chunks decoded as one group, and a chunk split from its group).
The truth is rosbags' ``typestore.deserialize_cdr`` of every message written.
"""

import numpy as np
import pytest
from mcap.writer import CompressionType, Writer
from rosbags.typesys import Stores, get_typestore

from vibtx_ros import bagio
from vibtx_ros.bagio import fast_cdr

IMU, WRENCH = 'sensor_msgs/msg/Imu', 'geometry_msgs/msg/WrenchStamped'
FIELDS = {'/imu_a': ['linear_acceleration.z', 'orientation.w'],
          '/imu_b': ['linear_acceleration.z'],
          '/wrench': ['wrench.force.x', 'wrench.force.z', 'wrench.torque.y']}
TYPES = {'/imu_a': IMU, '/imu_b': IMU, '/wrench': WRENCH}


@pytest.fixture(scope='module')
def ts():
    return get_typestore(Stores.ROS2_JAZZY)


def _message(ts, topic: str, i: int, frame: str):
    t = ts.types
    head = t['std_msgs/msg/Header'](t['builtin_interfaces/msg/Time'](1_700_000_000 + i // 500,
                                                                    (i % 500) * 2_000_000 + 7),
                                    frame)
    v3 = t['geometry_msgs/msg/Vector3']
    if TYPES[topic] == WRENCH:
        return t[WRENCH](head, t['geometry_msgs/msg/Wrench'](v3(i * 0.5, -1.0, 200.0 + i),
                                                            v3(0.1, 3.0 + i, -2.0)))
    cov = np.arange(9.0) * (i + 1)
    return t[IMU](head, t['geometry_msgs/msg/Quaternion'](0.0, 0.0, np.sin(i), np.cos(i)), cov,
                  v3(1.0, 2.0, 3.0), -cov, v3(-1.5, 2.5e-3, 9.81 + np.sin(0.1 * i)), cov * 2)


def _write(path, ts, order, *, chunk_size: int, frame=lambda topic, i: 'base',
           little=lambda topic, i: True, corrupt=()):
    """Write ``order`` ((topic, i) in file order) as a bare MCAP file; return the raws."""
    raws = []
    with path.open('wb') as fh:
        w = Writer(fh, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        w.start('ros2', 'test')
        chans = {}
        for topic in FIELDS:
            sid = w.register_schema(TYPES[topic], 'ros2msg', b'')
            chans[topic] = w.register_channel(topic, 'cdr', sid)
        for k, (topic, i) in enumerate(order):
            raw = bytes(ts.serialize_cdr(_message(ts, topic, i, frame(topic, i)), TYPES[topic],
                                         little_endian=little(topic, i)))
            if k in corrupt:  # XCDR2 encapsulation, same length: bad for both decoders
                raw = b'\x00\x06' + raw[2:]
            raws.append((topic, raw))
            w.add_message(chans[topic], log_time=1000 + k, data=raw, publish_time=1000 + k)
        w.finish()
    return raws


def _truth(ts, raws):
    """Per topic: (stamps, values, receive times) of the messages rosbags deserializes."""
    out = {t: ([], [], []) for t in FIELDS}
    for k, (topic, raw) in enumerate(raws):
        try:
            msg = ts.deserialize_cdr(raw, TYPES[topic])
        except Exception:  # noqa: BLE001 - a bad message is not in the truth
            continue
        stamps, rows, recv = out[topic]
        stamps.append(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)
        row = []
        for f in FIELDS[topic]:
            v = msg
            for part in f.split('.'):
                v = getattr(v, part)
            row.append(float(v))
        rows.append(row)
        recv.append((1000 + k) * 1e-9)
    return {t: (np.array(s), np.array(r).reshape(len(r), len(FIELDS[t])), np.array(c))
            for t, (s, r, c) in out.items()}


def _check(path, ts, raws, **kw):
    want = _truth(ts, raws)
    data = bagio.read_fields(path, FIELDS, typestore=ts, **kw)
    for topic, (stamps, values, recv) in want.items():
        got = data[topic]
        assert got.fast
        np.testing.assert_array_equal(got.stamps, stamps)
        np.testing.assert_array_equal(got.values, values)
        np.testing.assert_array_equal(got.receive_times, recv)
    return data


def _round_robin(n):
    return [(topic, i) for i in range(n) for topic in FIELDS]


@pytest.fixture
def uniform_calls(monkeypatch):
    """Count the blocks the strided (zero-copy) path decoded."""
    calls = []
    real = fast_cdr._uniform

    def spy(*args):
        out = real(*args)
        calls.append(out is not None)
        return out

    monkeypatch.setattr(fast_cdr, '_uniform', spy)
    return calls


@pytest.mark.parametrize('chunk_size', [3000, 50_000, 1 << 20])
def test_recorder_layout_takes_the_strided_path(tmp_path, ts, uniform_calls, chunk_size):
    path = tmp_path / 'rr.mcap'
    raws = _write(path, ts, _round_robin(700), chunk_size=chunk_size)
    _check(path, ts, raws)
    assert uniform_calls and all(uniform_calls)
    _check(path, ts, raws, verify_crc=False)


def test_random_interleaving_and_frame_ids_take_the_gather(tmp_path, ts, uniform_calls):
    rng = np.random.default_rng(7)
    order = _round_robin(500)
    rng.shuffle(order)
    path = tmp_path / 'shuffled.mcap'
    raws = _write(path, ts, order, chunk_size=20_000,
                  frame=lambda topic, i: 'f' * int(rng.integers(0, 12)))
    _check(path, ts, raws)
    assert uniform_calls and not any(uniform_calls)


def test_big_endian_and_a_broken_message_in_a_regular_run(tmp_path, ts, uniform_calls):
    path = tmp_path / 'mixed.mcap'
    order = _round_robin(600)
    raws = _write(path, ts, order, chunk_size=40_000,
                  little=lambda topic, i: not (topic == '/wrench' and i >= 300),
                  corrupt={25, 1202})
    data = _check(path, ts, raws)
    assert (data['/imu_a'].n_bad, data['/imu_b'].n_bad, data['/wrench'].n_bad) == (0, 1, 1)
    assert any(uniform_calls) and not all(uniform_calls)  # regular runs, and the others
