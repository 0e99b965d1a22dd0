# SPDX-License-Identifier: Apache-2.0
"""
vibtx_ros.bagio reading: what was written is what is read, in every storage.

The independent truth for every value is rosbags' own deserializer
(``typestore.deserialize_cdr``) applied to the raw bytes in the bag, read back
by rosbags' ``AnyReader``; raw messages are written with rosbags' ``Writer``.
"""

import shutil
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from vibtx_ros import bagio
from vibtx_ros.bagio import storage as storage_mod
from vibtx_ros.bagio.codec import float64_layout
from vibtx_ros.errors import BagError

IMU = 'sensor_msgs/msg/Imu'
WRENCH = 'geometry_msgs/msg/WrenchStamped'


@pytest.fixture(scope='module')
def ts():
    return get_typestore(Stores.ROS2_JAZZY)


def _series(n=1200, rate=500.0, seed=1):
    rng = np.random.default_rng(seed)
    t = 12.0 + np.arange(n) / rate
    S = bagio.StampedSeries
    return {
        'front_wheel/accel': S('front_wheel/accel', IMU, ['linear_acceleration.z'], t,
                               rng.standard_normal((n, 1)), frame_id='front_axle'),
        'hitch/wrench': S('hitch/wrench', WRENCH,
                          ['wrench.force.z', 'wrench.force.x', 'wrench.torque.y'], t + 0.0003,
                          rng.standard_normal((n, 3)) * 1e3, frame_id='hitch'),
        'seat/accel': S('seat/accel', IMU, ['linear_acceleration.z', 'angular_velocity.y'], t,
                        rng.standard_normal((n, 2)), frame_id='seat_x'),
    }


def _raw_messages(path, ts):
    """(topic, msgtype, log time ns, raw) of every message, straight from rosbags."""
    out = []
    with AnyReader([Path(path)], default_typestore=ts) as reader:
        for conn, stamp, raw in reader.messages():
            out.append((conn.topic, conn.msgtype, stamp, bytes(raw)))
    return out


def _truth(raws, msgtype, fields, ts):
    """Values, stamps and bad count by full deserialization."""
    rows, stamps, bad = [], [], 0
    for raw in raws:
        try:
            msg = ts.deserialize_cdr(raw, msgtype)
        except Exception:  # noqa: BLE001 - what rosbags rejects is a bad message
            bad += 1
            continue
        row = []
        for f in fields:
            obj = msg
            for part in f.split('.'):
                name, _, idx = part.partition('[')
                obj = getattr(obj, name)
                if idx:
                    obj = obj[int(idx[:-1])]
            row.append(float(obj))
        rows.append(row)
        stamps.append(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)
    return np.array(rows).reshape(-1, len(fields)), np.array(stamps), bad


@pytest.mark.parametrize('storage,compression', [
    ('mcap', 'none'), ('mcap', 'lz4'), ('mcap', 'zstd'), ('sqlite3', 'none'),
    ('sqlite3', 'zstd')])
def test_round_trip(tmp_path, ts, storage, compression):
    series = _series()
    bag = bagio.write_topics(tmp_path / 'bag', series, storage=storage,
                             compression=compression, typestore=ts)
    req = {topic: list(s.fields) for topic, s in series.items()}
    data = bagio.read_fields(bag, req, typestore=ts)
    assert data.missing == () and data.skipped == {}
    for topic, s in series.items():
        got = data[topic]
        assert got.topic == '/' + topic and got.msg_type == s.msg_type and got.fast
        assert got.counts == {'read': len(s), 'decoded': len(s), 'bad': 0}
        assert got.frame_id == s.frame_id
        np.testing.assert_array_equal(got.values, s.values)  # float64 bits survive
        np.testing.assert_allclose(got.stamps, s.stamps, rtol=0, atol=1e-9)
        np.testing.assert_allclose(got.receive_times, s.stamps, rtol=0, atol=1e-9)
        np.testing.assert_array_equal(got.column(s.fields[0]), s.values[:, 0])
    assert data.available['/hitch/wrench'] == (WRENCH, 1200)
    summary = bagio.bag_summary(bag)
    assert summary.storage == storage and summary.version == 9
    assert summary.n_messages == 3 * 1200
    assert summary.topics['/hitch/wrench'] == (WRENCH, 1200)
    assert summary.compression == {'none': '', 'lz4': 'storage:lz4', 'zstd': (
        'storage:zstd' if storage == 'mcap' else 'message:zstd')}[compression]
    assert summary.duration == pytest.approx(1199 / 500 + 0.0003, abs=1e-6)
    assert '/seat/accel' in summary.format()


def test_written_messages_are_real_imu_and_wrench(tmp_path, ts):
    bag = bagio.write_topics(tmp_path / 'bag', _series(n=5), typestore=ts)
    seen = set()
    for topic, msgtype, stamp, raw in _raw_messages(bag, ts):
        msg = ts.deserialize_cdr(raw, msgtype)
        assert stamp == msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        if topic == '/seat/accel':
            assert msg.header.frame_id == 'seat_x'
            assert msg.orientation_covariance[0] == -1.0  # REP 145: no orientation
            assert msg.orientation.w == 1.0 and msg.orientation.x == 0.0
            assert msg.angular_velocity_covariance[0] == 0.0  # given: covariance unknown
            assert msg.linear_acceleration_covariance[0] == 0.0
        elif topic == '/front_wheel/accel':
            assert msg.angular_velocity_covariance[0] == -1.0
            assert msg.orientation_covariance[0] == -1.0
            assert not msg.linear_acceleration_covariance.any()
        else:
            assert msgtype == WRENCH and msg.header.frame_id == 'hitch'
        seen.add(topic)
    assert seen == {'/seat/accel', '/front_wheel/accel', '/hitch/wrench'}


@pytest.mark.parametrize('msgtype', [IMU, WRENCH])
def test_fast_path_equals_deserialize_cdr_for_every_leaf(tmp_path, ts, msgtype):
    layout = float64_layout(ts, msgtype)
    assert len(layout) == (37 if msgtype == IMU else 6)
    fields = list(layout)
    n = 400
    rng = np.random.default_rng(7)
    values = rng.standard_normal((n, len(fields))) * 10.0 ** rng.integers(-300, 300, (n, 1))
    values[3, 0] = np.nan
    values[4, 1] = -np.inf
    bag = bagio.write_topics(tmp_path / 'bag', [bagio.StampedSeries(
        'x', msgtype, fields, np.arange(n) * 1e-3, values, frame_id='f')], typestore=ts)
    raws = [r[3] for r in _raw_messages(bag, ts)]
    want, stamps, bad = _truth(raws, msgtype, fields, ts)
    got = bagio.read_fields(bag, {'x': fields}, typestore=ts)['x']
    assert got.fast and bad == 0
    np.testing.assert_array_equal(got.values, want)
    np.testing.assert_array_equal(got.stamps, stamps)
    np.testing.assert_array_equal(got.values, values)


def _write_raw(path, topic, msgtype, raws, ts, storage=StoragePlugin.MCAP):
    with Writer(path, version=9, storage_plugin=storage) as w:
        conn = w.add_connection(topic, msgtype, typestore=ts)
        for i, raw in enumerate(raws):
            w.write(conn, 1000 + i, raw)


def _imu(ts, i, frame_id):
    t = ts.types
    cov = np.arange(9.0) + i
    return t[IMU](t['std_msgs/msg/Header'](t['builtin_interfaces/msg/Time'](i, 1000 * i + 7),
                                           frame_id),
                  t['geometry_msgs/msg/Quaternion'](0.1 * i, 0.2, 0.3, 0.4), cov,
                  t['geometry_msgs/msg/Vector3'](1.0 * i, 2.0, 3.0), -cov,
                  t['geometry_msgs/msg/Vector3'](-1.5, 2.5e-3, 9.81 + i), cov * 2)


@pytest.mark.parametrize('storage', [StoragePlugin.MCAP, StoragePlugin.SQLITE3])
def test_big_endian_odd_frame_ids_and_bad_messages(tmp_path, ts, storage, monkeypatch):
    """Mixed endianness and frame_id lengths 0..12; bad messages agree too (SQLite: 7 a batch)."""
    monkeypatch.setattr(storage_mod, 'BATCH', 7)
    raws = []
    for i in range(60):
        frame = 'abcdefghijkl'[:i % 13]
        raws.append(bytes(ts.serialize_cdr(_imu(ts, i, frame), IMU, little_endian=i % 3 != 0)))
    good = raws[5]
    raws[10] = good[:-9]  # truncated
    raws[11] = b'\x00\x06' + good[2:]  # XCDR2 encapsulation: unsupported
    raws[12] = good + bytes(8)  # trailing garbage beyond CDR padding
    bad_term = bytearray(raws[13])
    bad_term[16 + bad_term[12] - 1] = ord('x')  # frame_id without its NUL
    raws[13] = bytes(bad_term)
    raws[14] = good[:14]
    raws[15] = good[:4] + b'\xff\xff\xff\x7f' + good[8:12] + b'\xff\xff\xff\x0f' + good[16:]
    _write_raw(tmp_path / 'bag', '/imu', IMU, raws, ts, storage)
    fields = ['linear_acceleration.z', 'orientation.x', 'linear_acceleration_covariance[8]',
              'angular_velocity.x', 'orientation_covariance[0]']
    want, stamps, bad = _truth(raws, IMU, fields, ts)
    got = bagio.read_fields(tmp_path / 'bag', {'imu': fields}, typestore=ts)['imu']
    assert got.fast
    assert bad == 6 and got.n_bad == bad and got.n_decoded == 54 and got.n_read == 60
    np.testing.assert_array_equal(got.values, want)
    np.testing.assert_array_equal(got.stamps, stamps)
    np.testing.assert_array_equal(got.receive_times, (1000 + np.delete(
        np.arange(60), [10, 11, 12, 13, 14, 15])) * 1e-9)
    assert got.frame_id == ''  # message 0: frame_id of length 0


def test_fallback_types_without_fast_layout(tmp_path, ts):
    t = ts.types
    fix = 'sensor_msgs/msg/NavSatFix'
    assert float64_layout(ts, fix) is None  # status and covariance type are not float64
    assert float64_layout(ts, 'std_msgs/msg/Float64') is None  # no header
    raws = []
    for i in range(20):
        msg = t[fix](t['std_msgs/msg/Header'](t['builtin_interfaces/msg/Time'](i, 5), 'gps'),
                     t['sensor_msgs/msg/NavSatStatus'](status=i % 3 - 1, service=1),
                     45.0 + i, 9.0, 100.0 - i, np.arange(9.0) * i, 2)
        raws.append(bytes(ts.serialize_cdr(msg, fix)))
    _write_raw(tmp_path / 'bag', '/gps', fix, raws, ts, storage=StoragePlugin.SQLITE3)
    fields = ['latitude', 'altitude', 'status.status', 'position_covariance[4]',
              'position_covariance_type']
    got = bagio.read_fields(tmp_path / 'bag', {'/gps': fields}, typestore=ts)['/gps']
    want, stamps, _ = _truth(raws, fix, fields, ts)
    assert not got.fast and got.frame_id == 'gps'
    np.testing.assert_array_equal(got.values, want)
    np.testing.assert_array_equal(got.stamps, stamps)

    plain = [bytes(ts.serialize_cdr(t['std_msgs/msg/Float64'](0.5 * i), 'std_msgs/msg/Float64'))
             for i in range(5)]
    _write_raw(tmp_path / 'f64', '/f', 'std_msgs/msg/Float64', plain, ts)
    got = bagio.read_fields(tmp_path / 'f64', {'f': ['data']}, typestore=ts)['f']
    np.testing.assert_array_equal(got.values[:, 0], 0.5 * np.arange(5))
    assert np.isnan(got.stamps).all()


def test_missing_topic_named(tmp_path, ts):
    bag = bagio.write_topics(tmp_path / 'bag', _series(n=10), typestore=ts)
    data = bagio.read_fields(bag, {'seat/accel': ['linear_acceleration.z'],
                                   'trailer_wheel/accel': ['linear_acceleration.z']},
                             typestore=ts)
    assert data.missing == ('trailer_wheel/accel',)
    assert 'seat/accel' in data and 'trailer_wheel/accel' not in data
    with pytest.raises(BagError, match=r"trailer_wheel/accel.*not in the bag; the bag has "
                                       r".*'/hitch/wrench' \(geometry_msgs/msg/WrenchStamped, "
                                       r"10 msgs\)"):
        data['trailer_wheel/accel']
    with pytest.raises(BagError, match=r"\['trailer_wheel/accel'\] are not in the bag"):
        bagio.read_fields(bag, {'trailer_wheel/accel': ['linear_acceleration.z']},
                          typestore=ts, strict=True)


def test_wrong_type_and_wrong_field_named(tmp_path, ts):
    bag = bagio.write_topics(tmp_path / 'bag', _series(n=10), typestore=ts)
    with pytest.raises(BagError, match=r"seat/accel.*sensor_msgs/msg/Imu.*expected "
                                       r"'geometry_msgs/msg/WrenchStamped'"):
        bagio.read_fields(bag, {'seat/accel': ['wrench.force.z']}, typestore=ts,
                          types={'seat/accel': WRENCH})
    with pytest.raises(BagError, match=r"sensor_msgs/msg/Imu has no field 'wrench.force.z'"):
        bagio.read_fields(bag, {'seat/accel': ['wrench.force.z']}, typestore=ts)
    with pytest.raises(BagError, match='is an array'):
        bagio.read_fields(bag, {'seat/accel': ['orientation_covariance']}, typestore=ts)
    with pytest.raises(BagError, match='does not exist'):
        bagio.read_fields(tmp_path / 'nothing', {'a': ['b']}, typestore=ts)


@pytest.fixture(scope='module')
def big_bags(tmp_path_factory, ts):
    """Write ~6 MB bags (several MCAP chunks) per storage; return them and their contents."""
    root = tmp_path_factory.mktemp('big')
    series = _series(n=6000, seed=3)
    bags = {name: bagio.write_topics(root / name, series, storage=storage,
                                     compression=comp, typestore=ts)
            for name, storage, comp in (('mcap', 'mcap', 'none'), ('sqlite3', 'sqlite3', 'none'),
                                        ('zstd', 'mcap', 'zstd'), ('lz4', 'mcap', 'lz4'))}
    return bags, series


def test_every_storage_and_compression_reads_the_same(big_bags, ts):
    """MCAP (plain, zstd, lz4 chunks, walked chunk by chunk) == SQLite (SQL) bit for bit."""
    bags, series = big_bags
    req = {topic: list(s.fields) for topic, s in series.items()}
    ref = bagio.read_fields(bags['sqlite3'], req, typestore=ts)
    for name in ('mcap', 'zstd', 'lz4'):
        got = bagio.read_fields(bags[name], req, typestore=ts)
        for topic in series:
            a, b = got[topic], ref[topic]
            assert a.counts == b.counts == {'read': 6000, 'decoded': 6000, 'bad': 0}
            for x, y in ((a.values, b.values), (a.stamps, b.stamps),
                         (a.receive_times, b.receive_times)):
                np.testing.assert_array_equal(x, y)


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3', 'zstd', 'lz4'])
@pytest.mark.parametrize('frac', [0.35, 0.8])
def test_truncated_file_gives_bag_error_with_partial_data(tmp_path, big_bags, ts, storage,
                                                          frac):
    bags, series = big_bags
    bag = tmp_path / 'cut'
    shutil.copytree(bags[storage], bag)
    (file,) = [p for p in bag.iterdir() if p.suffix in ('.mcap', '.db3')]
    size = file.stat().st_size
    with file.open('r+b') as fh:
        fh.truncate(int(size * frac))
    req = {'seat/accel': ['linear_acceleration.z', 'angular_velocity.y'],
           'hitch/wrench': ['wrench.force.x']}
    with pytest.raises(BagError, match=file.name) as info:
        bagio.read_fields(bag, req, typestore=ts)
    err = info.value
    assert isinstance(err, bagio.PartialBagError)
    assert str(bag) in str(err)
    part = err.partial
    total = 2 * 6000
    assert 0.5 * frac * total < err.n_messages < total
    assert err.n_messages == part.n_messages
    for topic, cols in (('seat/accel', [0, 1]), ('hitch/wrench', [1])):
        got = part[topic]
        k = got.n_decoded
        assert k > 0 and got.n_bad == 0
        np.testing.assert_array_equal(got.values, series[topic].values[:k, cols])
        np.testing.assert_allclose(got.stamps, series[topic].stamps[:k], rtol=0, atol=1e-9)


def test_no_metadata_is_complete_when_the_mcap_footer_says_so(tmp_path, big_bags, ts):
    bags, series = big_bags
    req = {'front_wheel/accel': ['linear_acceleration.z']}
    for name in ('mcap', 'lz4'):
        bag = tmp_path / f'nometa_{name}'
        shutil.copytree(bags[name], bag)
        (bag / 'metadata.yaml').unlink()  # how Foxglove's writer and many loggers deliver
        got = bagio.read_fields(bag, req, typestore=ts)['front_wheel/accel']
        np.testing.assert_array_equal(got.values, series['front_wheel/accel'].values)
        assert bagio.bag_summary(bag).topics['/front_wheel/accel'] == (IMU, 6000)
        (file,) = bag.glob('*.mcap')  # the same folder cut short: a recording not closed
        with file.open('r+b') as fh:
            fh.truncate(file.stat().st_size // 2)
        with pytest.raises(bagio.PartialBagError, match=file.name) as info:
            bagio.read_fields(bag, req, typestore=ts)
        assert 0 < info.value.partial['front_wheel/accel'].n_decoded < 6000


def test_sqlite_without_metadata_row_or_yaml_is_not_closed(tmp_path, big_bags, ts):
    bags, series = big_bags
    bag = tmp_path / 'open'
    shutil.copytree(bags['sqlite3'], bag)
    (bag / 'metadata.yaml').unlink()
    req = {'front_wheel/accel': ['linear_acceleration.z']}
    got = bagio.read_fields(bag, req, typestore=ts)['front_wheel/accel']  # closed: has a row
    assert got.n_read == 6000
    import sqlite3
    (db,) = bag.glob('*.db3')
    con = sqlite3.connect(db)
    con.execute('DELETE FROM metadata')
    con.commit()
    con.close()
    with pytest.raises(bagio.PartialBagError, match='not closed') as info:
        bagio.read_fields(bag, req, typestore=ts)
    np.testing.assert_array_equal(info.value.partial['front_wheel/accel'].values,
                                  series['front_wheel/accel'].values)


def test_corrupt_chunk_is_skipped_and_said(tmp_path, big_bags, ts):
    bags, series = big_bags
    req = {'front_wheel/accel': ['linear_acceleration.z']}
    for name in ('zstd', 'mcap'):  # zstd: cannot decompress; plain: the chunk CRC fails
        bag = tmp_path / f'corrupt_{name}'
        shutil.copytree(bags[name], bag)
        (file,) = bag.glob('*.mcap')
        raw = bytearray(file.read_bytes())
        chunks, pos = [], 8
        while raw[pos] != 0x0F:  # top-level MCAP records up to DataEnd
            size = int.from_bytes(raw[pos + 1:pos + 9], 'little')
            if raw[pos] == 0x06:
                chunks.append((pos + 9, size))
            pos += 9 + size
        assert len(chunks) >= 3
        start, size = chunks[1]
        mid = start + size // 2
        raw[mid:mid + 64] = bytes(64)
        file.write_bytes(bytes(raw))
        with pytest.raises(bagio.PartialBagError, match=f'{file.name}.*chunk at byte') as info:
            bagio.read_fields(bag, req, typestore=ts)
        got = info.value.partial['front_wheel/accel']
        assert 0 < got.n_decoded < 6000
        # Whatever was decoded is true data, in order (the corrupt chunk is skipped).
        want = series['front_wheel/accel']
        idx = np.searchsorted(want.stamps, got.stamps - 1e-7)
        np.testing.assert_array_equal(got.values[:, 0], want.values[idx, 0])


def test_write_errors(tmp_path, ts):
    t = np.arange(3.0)
    S = bagio.StampedSeries
    with pytest.raises(BagError, match=r"'seat/accel': values have shape \(3, 2\)"):
        S('seat/accel', IMU, ['linear_acceleration.z'], t, np.zeros((3, 2)))
    with pytest.raises(BagError, match='no float64 field'):
        bagio.write_topics(tmp_path / 'b', [S('x', IMU, ['header.frame_id'], t, np.zeros(3))])
    with pytest.raises(BagError, match='NavSatFix'):
        bagio.write_topics(tmp_path / 'c', [S('x', 'sensor_msgs/msg/NavSatFix', ['latitude'],
                                              t, np.zeros(3))])
    with pytest.raises(BagError, match='storage'):
        bagio.write_topics(tmp_path / 'd', [], storage='rosbag1')
    with pytest.raises(BagError, match='compression'):
        bagio.write_topics(tmp_path / 'd', [], compression='bz2')
    with pytest.raises(BagError, match='lz4'):
        bagio.write_topics(tmp_path / 'd', [], storage='sqlite3', compression='lz4')
    (tmp_path / 'e').mkdir()
    with pytest.raises(BagError, match='exists'):
        bagio.write_topics(tmp_path / 'e', [])
    with pytest.raises(BagError, match='finite'):
        bagio.write_topics(tmp_path / 'f', [S('x', IMU, ['linear_acceleration.z'],
                                              [0.0, np.nan], np.zeros(2))])
    assert not (tmp_path / 'f').exists() and not (tmp_path / 'd').exists()
    with pytest.raises(BagError, match="series of topic 'a' given as 'b'"):
        bagio.write_topics(tmp_path / 'g', {'b': S('a', IMU, ['linear_acceleration.z'], t, t)})


def test_same_topic_requested_twice(tmp_path, ts):
    bag = bagio.write_topics(tmp_path / 'bag', _series(n=4), typestore=ts)
    with pytest.raises(BagError, match="'/seat/accel' is requested twice"):
        bagio.read_fields(bag, {'seat/accel': ['linear_acceleration.z'],
                                '/seat/accel': ['angular_velocity.y']}, typestore=ts)


def test_damaged_metadata_yaml_is_said_and_the_storage_still_read(tmp_path, big_bags, ts):
    bags, series = big_bags
    bag = tmp_path / 'badmeta'
    shutil.copytree(bags['zstd'], bag)
    (bag / 'metadata.yaml').write_text('rosbag2_bagfile_information: [unclosed\n')
    with pytest.raises(bagio.PartialBagError, match='metadata.yaml: not rosbag2 metadata'
                       ) as info:
        bagio.read_fields(bag, {'seat/accel': ['angular_velocity.y']}, typestore=ts)
    np.testing.assert_array_equal(info.value.partial['seat/accel'].values[:, 0],
                                  series['seat/accel'].values[:, 1])
