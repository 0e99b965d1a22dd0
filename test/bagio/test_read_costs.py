# SPDX-License-Identifier: Apache-2.0
"""
The parts of a bag read made cheaper (issue 27) give what the plain ways give.

* :class:`~vibtx_ros.bagio.lean_store.LeanStore` (deserializers only) decodes as rosbags'
  full Jazzy store, in both byte orders, and refuses a conflicting definition as rosbags;
* :func:`~vibtx_ros.bagio.mcap.chunk_crc32` is :func:`zlib.crc32`;
* the channel split of a block (strided slices for a fixed cycle) selects what one mask
  per channel selects;
* MessageIndex records read in one piece (many channels, records longer than the first
  read) give every message as Foxglove's reader.
"""

import zlib

import numpy as np
import pytest
from mcap.writer import CompressionType, IndexType, Writer
from rosbags.typesys import Stores, TypesysError, get_types_from_msg, get_typestore

from helpers.mcap_truth import foxglove_messages
from vibtx_ros.bagio.lean_store import empty_store
from vibtx_ros.bagio.mcap import Batch, Walker, chunk_crc32
from vibtx_ros.bagio.topic_arrays import _channel_groups

TYPES = ('sensor_msgs/msg/Imu', 'geometry_msgs/msg/WrenchStamped', 'sensor_msgs/msg/JointState',
         'diagnostic_msgs/msg/DiagnosticArray')


@pytest.fixture(scope='module')
def jazzy():
    return get_typestore(Stores.ROS2_JAZZY)


def _plain(msg):
    """Return a message as nested lists and tuples (dataclasses, arrays by value)."""
    if isinstance(msg, np.ndarray):
        return ('array', msg.dtype.str, msg.tolist())
    if isinstance(msg, list | tuple):
        return [_plain(m) for m in msg]
    if hasattr(msg, '__dataclass_fields__'):
        return (type(msg).__name__, [(k, _plain(getattr(msg, k)))
                                     for k in msg.__dataclass_fields__])
    return msg


def _example(jazzy, name):
    """Return a message of ``name`` with values in every field (Jazzy's own classes)."""
    t = jazzy.types
    stamp = t['builtin_interfaces/msg/Time'](sec=1_700_000_123, nanosec=456_789_012)
    header = t['std_msgs/msg/Header'](stamp=stamp, frame_id='seat_link')
    if name == 'sensor_msgs/msg/Imu':
        v = t['geometry_msgs/msg/Vector3']
        return t[name](header=header,
                       orientation=t['geometry_msgs/msg/Quaternion'](x=0.1, y=-0.2, z=0.3, w=0.9),
                       orientation_covariance=np.arange(9.0),
                       angular_velocity=v(x=1.5, y=-2.5, z=1e-300),
                       angular_velocity_covariance=np.full(9, -1.0),
                       linear_acceleration=v(x=9.81, y=np.pi, z=-0.0),
                       linear_acceleration_covariance=np.linspace(0, 1, 9))
    if name == 'geometry_msgs/msg/WrenchStamped':
        v = t['geometry_msgs/msg/Vector3']
        return t[name](header=header, wrench=t['geometry_msgs/msg/Wrench'](
            force=v(x=1.0, y=2.0, z=-3.0), torque=v(x=4.5, y=5.5, z=6.5)))
    if name == 'sensor_msgs/msg/JointState':
        return t[name](header=header, name=['hitch', 'seat'],
                       position=np.array([0.25, -1.0]), velocity=np.array([3.0]),
                       effort=np.array([], dtype=np.float64))
    status = t['diagnostic_msgs/msg/DiagnosticStatus']
    kv = t['diagnostic_msgs/msg/KeyValue']
    return t[name](header=header, status=[
        status(level=b'\x01'[0], name='seat', message='ok', hardware_id='imu0',
               values=[kv(key='rms', value='0.42'), kv(key='n', value='3')])])


@pytest.mark.parametrize('little_endian', [True, False], ids=['le', 'be'])
def test_lean_store_decodes_as_the_full_jazzy_store(jazzy, little_endian):
    lean = empty_store()
    for name in TYPES:  # each from the .msg text a bag carries (with its dependencies)
        lean.register(get_types_from_msg(jazzy.generate_msgdef(name)[0], name))
    for name in TYPES:
        raw = bytes(jazzy.serialize_cdr(_example(jazzy, name), name,
                                        little_endian=little_endian))
        assert _plain(lean.deserialize_cdr(raw, name)) == \
            _plain(jazzy.deserialize_cdr(raw, name)), name
    with pytest.raises(TypesysError, match='only deserializes'):
        lean.serialize_cdr(_example(jazzy, TYPES[0]), TYPES[0])


def test_lean_store_refuses_a_conflicting_definition_as_rosbags():
    text = 'float64 x\nfloat64 y\n'
    other = 'float64 x\nint32 y\n'
    for store in (empty_store(), get_typestore(Stores.EMPTY)):
        store.register(get_types_from_msg(text, 'pkg/msg/P'))
        store.register(get_types_from_msg(text, 'pkg/msg/P'))  # the same again: fine
        with pytest.raises(TypesysError, match='different definition'):
            store.register(get_types_from_msg(other, 'pkg/msg/P'))
        assert store.fielddefs['pkg/msg/P'][1][1][1][1][0] == 'float64'


@pytest.mark.parametrize('size', [0, 1, 7, 4096, 1_000_003])
def test_chunk_crc32_is_zlib_crc32(size):
    data = np.random.default_rng(size).integers(0, 256, size, dtype=np.uint8)
    assert chunk_crc32()(data) == zlib.crc32(data.tobytes())
    assert chunk_crc32()(data.tobytes()) == zlib.crc32(data.tobytes())


def _masks(cids):
    return {int(c): np.flatnonzero(cids == c).tolist() for c in np.unique(cids)}


@pytest.mark.parametrize('cids', [
    [3, 1, 2, 3, 1, 2, 3, 1],          # a cycle of three, ending mid-cycle
    [5] * 9,                           # one channel
    [1, 2],                            # shorter than a cycle
    [1, 2, 1, 2, 2, 1],                # breaks the cycle: masks
    [1, 2, 2, 1, 2, 2, 1, 2, 2],      # repeats an id within the cycle: masks
    list(range(70)) * 2,               # a cycle longer than the head looked at: masks
    [7],
], ids=['cycle', 'one', 'short', 'broken', 'repeat', 'long', 'single'])
def test_channel_groups_select_what_masks_select(cids):
    cids = np.array(cids, dtype=np.int64)
    got = {cid: np.arange(cids.size)[sel].tolist() for cid, sel in _channel_groups(cids)}
    assert got == _masks(cids)
    rnd = np.random.default_rng(0).integers(0, 5, 1000)
    got = {cid: np.arange(rnd.size)[sel].tolist() for cid, sel in _channel_groups(rnd)}
    assert got == _masks(rnd)


def test_many_channels_long_message_indexes_read_as_foxglove(tmp_path):
    # 200 channels, two chunks of 20-byte messages: the first chunk's MessageIndex records
    # (16 bytes an entry, 78 KB) run past the first read after it (64 KiB), the second's
    # are shorter than the read sized from the first (the file is put back after them)
    path = tmp_path / 'many.mcap'
    rng = np.random.default_rng(4)
    data = rng.bytes(20 * 8000)
    with path.open('wb') as fh:
        w = Writer(fh, chunk_size=250_000, compression=CompressionType.ZSTD,
                   index_types=IndexType.ALL)
        w.start('ros2', 'test')
        sid = w.register_schema('std_msgs/msg/Float64', 'ros2msg', b'float64 data\n')
        chans = [w.register_channel(f'/c{k}', 'cdr', sid) for k in range(200)]
        for i, c in enumerate(rng.integers(0, 200, 8000).tolist()):
            w.add_message(chans[c], i, data[20 * i:20 * i + 20], i, sequence=i)
        w.finish()
    want = foxglove_messages(path)
    walker = Walker(path)
    got = [m for b in walker if isinstance(b, Batch) for m in b.messages()]
    assert walker.complete and not walker.skipped and not walker.error
    assert [(m.channel_id, m.sequence, m.log_time, m.publish_time, m.data) for m in got] == want


def test_a_definition_is_parsed_once_per_process(monkeypatch):
    from vibtx_ros.bagio import codec, msgdef

    calls = []
    real = msgdef.get_types_from_msg
    monkeypatch.setattr(msgdef, 'get_types_from_msg',
                        lambda text, name: calls.append(name) or real(text, name))
    text = 'float64 x\nfloat64 y_parsed_once\n'  # a text no other test parses
    stores = [empty_store(), get_typestore(Stores.EMPTY)]
    for store in stores:
        assert codec.add_definition(store, 'pkg/msg/Once', 'ros2msg', text) == ''
        assert [n for n, _ in store.fielddefs['pkg/msg/Once'][1]] == ['x', 'y_parsed_once']
    assert calls == ['pkg/msg/Once']
    # a text that does not parse says why, each time (errors are not cached as types)
    for store in stores:
        assert codec.add_definition(store, 'pkg/msg/Bad', 'ros2msg', 'float64[ x\n')
