# SPDX-License-Identifier: Apache-2.0
"""
Valid bags from independent writers, read whole: nothing dropped, nothing silent.

Writers: Foxglove's ``mcap`` (with ``mcap-ros2-support``'s CDR encoder),
rosbags' ``Writer`` (rosbag2 v8, per-message and per-file compression) and
SQLite bags built by hand with :mod:`sqlite3` (a QoS text in the database that
differs from ``metadata.yaml``, like rosbag2's own ``sqlite3/talker`` test bag;
a service-event channel as ``ros2 bag record --include-service-events`` writes).
Each test asserts that the numbers read equal the numbers written, and that
what cannot be used gives a one-line error (exit 2) naming the topic and what
the bag has.
"""

import json
import shutil
import sqlite3
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer
from mcap_ros2._dynamic import serialize_dynamic
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin
from rosbags.rosbag2 import Writer as RosbagsWriter
from rosbags.typesys import Stores, get_typestore

from conftest import bag_excerpt
from vibtx_ros import bagio
from vibtx_ros.cli import main
from vibtx_ros.errors import BagError
from vibtx_ros.resources import bag_path

IMU = 'sensor_msgs/msg/Imu'
REPO = Path(__file__).resolve().parents[2]
QOS_V8 = ('- history: 1\n  depth: 10\n  reliability: 1\n  durability: 1\n  deadline:\n'
          '    sec: 2147483647\n    nsec: 4294967295\n  lifespan:\n    sec: 2147483647\n'
          '    nsec: 4294967295\n  liveliness: 1\n  liveliness_lease_duration:\n'
          '    sec: 2147483647\n    nsec: 4294967295\n  avoid_ros_namespace_conventions: false')
SERVICE_EVENT = 'example_interfaces/srv/AddTwoInts_Event'
SERVICE_DEF = '# request\nint64 a\nint64 b\n---\n# response\nint64 sum\n'


@pytest.fixture(scope='module')
def ts():
    return get_typestore(Stores.ROS2_JAZZY)


def _imu_dict(sec, nsec, z, frame='imu'):
    vec = {'x': 0.0, 'y': 0.0, 'z': 0.0}
    return {'header': {'stamp': {'sec': sec, 'nanosec': nsec}, 'frame_id': frame},
            'orientation': {'x': 0.0, 'y': 0.0, 'z': 0.0, 'w': 1.0},
            'orientation_covariance': [0.0] * 9, 'angular_velocity': vec,
            'angular_velocity_covariance': [0.0] * 9,
            'linear_acceleration': dict(vec, z=float(z)),
            'linear_acceleration_covariance': [0.0] * 9}


def _foxglove(path, topics, ts, *, qos=None, **options):
    """
    Write ``{topic: (msgtype, [message dicts], [log ns])}`` with Foxglove's writer and encoder.

    Messages are interleaved by log time as a recorder writes them.
    """
    with Path(path).open('wb') as fh:
        w = Writer(fh, **options)
        w.start('ros2', 'foxglove test')
        items = []
        for topic, (msgtype, msgs, times) in topics.items():
            text, _ = ts.generate_msgdef(msgtype, ros_version=2)
            encode = serialize_dynamic(msgtype, text)[msgtype]
            sid = w.register_schema(msgtype, 'ros2msg', text.encode())
            cid = w.register_channel(topic, 'cdr', sid,
                                     {'offered_qos_profiles': (qos or {}).get(topic, '')})
            items += [(t, cid, encode(m)) for m, t in zip(msgs, times, strict=True)]
        for t, cid, data in sorted(items, key=lambda x: (x[0], x[1])):
            w.add_message(cid, t, data, t)
        w.finish()
    return Path(path)


def _imu_topic(n, rate=100.0, t0_s=5, offset=0.0):
    ns = [t0_s * 10**9 + int(round(i * 1e9 / rate)) for i in range(n)]
    msgs = [_imu_dict(t // 10**9, t % 10**9, offset + 0.5 * i) for i, t in enumerate(ns)]
    return IMU, msgs, ns


def _check_imu(series, n, offset=0.0, rate=100.0, t0_s=5):
    assert series.counts == {'read': n, 'decoded': n, 'bad': 0}
    np.testing.assert_array_equal(series.values[:, 0], offset + 0.5 * np.arange(n))
    np.testing.assert_allclose(series.stamps, t0_s + np.arange(n) / rate, rtol=0, atol=1e-9)


@pytest.mark.parametrize('chunking', [False, True])
def test_unchunked_mcap_and_bare_files(tmp_path, ts, chunking):
    """Messages outside chunks are valid MCAP: every one is read, as file and as folder."""
    topics = {'/seat/accel': _imu_topic(1200), '/front_wheel/accel': _imu_topic(1200, offset=7)}
    f = _foxglove(tmp_path / 'x.mcap', topics, ts, use_chunking=chunking,
                  compression=CompressionType.NONE)
    req = {'seat/accel': ['linear_acceleration.z'], 'front_wheel/accel':
           ['linear_acceleration.z']}
    for path in (f, tmp_path):
        data = bagio.read_fields(path, req, typestore=ts)
        _check_imu(data['seat/accel'], 1200)
        _check_imu(data['front_wheel/accel'], 1200, offset=7)
        summary = bagio.bag_summary(path)
        assert summary.n_messages == 2400 and summary.topics['/seat/accel'] == (IMU, 1200)


@pytest.mark.parametrize('compression', [CompressionType.NONE, CompressionType.LZ4,
                                         CompressionType.ZSTD])
def test_folder_without_metadata_reads_complete(tmp_path, ts, compression):
    bag = tmp_path / 'logger'
    bag.mkdir()
    _foxglove(bag / 'run_0.mcap', {'/seat/accel': _imu_topic(5000)}, ts,
              compression=compression, chunk_size=16384)
    data = bagio.read_fields(bag, {'seat/accel': ['linear_acceleration.z']}, typestore=ts)
    _check_imu(data['seat/accel'], 5000)
    s = bagio.bag_summary(bag)
    assert s.version is None and s.n_messages == 5000
    assert s.compression == ('' if compression == CompressionType.NONE else
                             f'storage:{compression.name.lower()}')


def test_split_bag_reads_every_file_in_order(tmp_path, ts):
    """Two MCAP files and a hand-written v8 metadata.yaml listing them (rosbag2 --max-bag-size)."""
    bag = tmp_path / 'split'
    bag.mkdir()
    _, msgs, ns = _imu_topic(3000)
    _foxglove(bag / 'split_0.mcap', {'/seat/accel': (IMU, msgs[:1800], ns[:1800])}, ts)
    _foxglove(bag / 'split_1.mcap', {'/seat/accel': (IMU, msgs[1800:], ns[1800:])}, ts)
    info = {'version': 8, 'storage_identifier': 'mcap', 'relative_file_paths':
            ['split_0.mcap', 'split_1.mcap'], 'duration': {'nanoseconds': ns[-1] - ns[0]},
            'starting_time': {'nanoseconds_since_epoch': ns[0]}, 'message_count': 3000,
            'topics_with_message_count': [{'topic_metadata': {
                'name': '/seat/accel', 'type': IMU, 'serialization_format': 'cdr',
                'offered_qos_profiles': QOS_V8, 'type_description_hash': ''},
                'message_count': 3000}],
            'compression_format': '', 'compression_mode': '', 'files': [],
            'custom_data': {'vehicle': 'tractor 7'}, 'ros_distro': 'jazzy'}
    (bag / 'metadata.yaml').write_text(yaml.safe_dump({'rosbag2_bagfile_information': info}))
    data = bagio.read_fields(bag, {'seat/accel': ['linear_acceleration.z']}, typestore=ts)
    _check_imu(data['seat/accel'], 3000)
    s = bagio.bag_summary(bag)
    assert s.n_messages == 3000 and s.custom == {'vehicle': 'tractor 7'} and s.version == 8
    (conn,) = bagio.connections(bag)
    assert conn.qos[0]['durability'] == 'transient_local' and conn.qos[0]['depth'] == 10
    (bag / 'split_1.mcap').unlink()  # a part listed in metadata.yaml is gone: said
    with pytest.raises(bagio.PartialBagError, match='split_1.mcap, listed in metadata.yaml, '
                                                    'is missing') as info:
        bagio.read_fields(bag, {'seat/accel': ['linear_acceleration.z']}, typestore=ts)
    assert info.value.partial['seat/accel'].n_read == 1800


def _sqlite_bag(path: Path, topics, *, qos_db: str, qos_yaml, version=5, definitions=None):
    """
    Build a rosbag2 SQLite bag by hand (schema of rosbag2 Foxy..Humble: no definitions table).

    ``topics``: ``[(name, type, [(log ns, raw)])]``.
    """
    path.mkdir()
    con = sqlite3.connect(path / 'talker_0.db3')
    con.executescript("""
        CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL,
                            serialization_format TEXT NOT NULL,
                            offered_qos_profiles TEXT NOT NULL);
        CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL,
                              timestamp INTEGER NOT NULL, data BLOB NOT NULL);
        CREATE INDEX timestamp_idx ON messages (timestamp ASC);""")
    if definitions:
        con.execute('CREATE TABLE message_definitions(id INTEGER PRIMARY KEY, topic_type TEXT, '
                    'encoding TEXT, encoded_message_definition TEXT, type_description_hash '
                    'TEXT)')
        for typ, text in definitions.items():
            con.execute('INSERT INTO message_definitions (topic_type, encoding, '
                        "encoded_message_definition, type_description_hash) VALUES "
                        "(?, 'ros2msg', ?, '')", (typ, text))
    entries, n_all, times = [], 0, []
    for tid, (name, typ, msgs) in enumerate(topics, 1):
        con.execute('INSERT INTO topics VALUES (?, ?, ?, ?, ?)', (tid, name, typ, 'cdr', qos_db))
        for t, raw in msgs:
            con.execute('INSERT INTO messages (topic_id, timestamp, data) VALUES (?, ?, ?)',
                        (tid, t, raw))
            times.append(t)
        n_all += len(msgs)
        entries.append({'topic_metadata': {'name': name, 'type': typ,
                                           'serialization_format': 'cdr',
                                           'offered_qos_profiles': qos_yaml},
                        'message_count': len(msgs)})
    con.commit()
    con.close()
    info = {'version': version, 'storage_identifier': 'sqlite3',
            'relative_file_paths': ['talker_0.db3'],
            'duration': {'nanoseconds': max(times) - min(times)},
            'starting_time': {'nanoseconds_since_epoch': min(times)}, 'message_count': n_all,
            'topics_with_message_count': entries, 'compression_format': '',
            'compression_mode': '', 'files': []}
    (path / 'metadata.yaml').write_text(yaml.safe_dump({'rosbag2_bagfile_information': info}))
    return path


def _imu_raws(ts, n, t0_s=5, rate=100.0, offset=0.0, values=None):
    out = []
    values = offset + 0.5 * np.arange(n) if values is None else values
    for i in range(n):
        t = t0_s * 10**9 + int(round(i * 1e9 / rate))
        T = ts.types
        msg = T[IMU](T['std_msgs/msg/Header'](T['builtin_interfaces/msg/Time'](
            t // 10**9, t % 10**9), 'imu'), T['geometry_msgs/msg/Quaternion'](0., 0., 0., 1.),
            np.zeros(9), T['geometry_msgs/msg/Vector3'](0., 0., 0.), np.zeros(9),
            T['geometry_msgs/msg/Vector3'](0., 0., float(values[i])), np.zeros(9))
        out.append((t, bytes(ts.serialize_cdr(msg, IMU))))
    return out


def test_qos_in_database_differing_from_metadata_is_no_reason_to_drop(tmp_path, ts):
    """rosbag2's sqlite3/talker test bag: the topics table and metadata.yaml disagree on QoS."""
    bag = _sqlite_bag(tmp_path / 'talker', [('/seat/accel', IMU, _imu_raws(ts, 10))],
                      qos_db=QOS_V8.replace('durability: 1', 'durability: 2'),
                      qos_yaml=QOS_V8)
    data = bagio.read_fields(bag, {'seat/accel': ['linear_acceleration.z']}, typestore=ts)
    _check_imu(data['seat/accel'], 10)
    (conn,) = bagio.connections(bag)
    assert conn.qos[0]['durability'] == 'volatile'  # the storage's own profile
    assert len(list(bagio.messages(bag))) == 10


def test_service_event_channel_is_skipped_and_listed(tmp_path, ts, capsys):
    """A service-event topic whose schema rosbags cannot parse does not make the bag partial."""
    svc = [(5 * 10**9 + i, bytes(range(40))) for i in range(3)]
    rng = np.random.default_rng(5)
    x = rng.standard_normal((2, 2500))
    topics = [('/seat/accel', IMU, _imu_raws(ts, 2500, rate=250.0, values=x[0] + x[1])),
              ('/front_wheel/accel', IMU, _imu_raws(ts, 2500, rate=250.0, values=x[0])),
              ('/rear_wheel/accel', IMU, _imu_raws(ts, 2500, rate=250.0, values=x[1])),
              ('/add_two_ints/_service_event', SERVICE_EVENT, svc)]
    bag = _sqlite_bag(tmp_path / 'svc', topics, qos_db='', qos_yaml='', version=8,
                      definitions={SERVICE_EVENT: SERVICE_DEF})
    data = bagio.read_fields(bag, {'seat/accel': ['linear_acceleration.z']}, typestore=ts)
    np.testing.assert_array_equal(data['seat/accel'].values[:, 0], x[0] + x[1])
    assert data.available['/add_two_ints/_service_event'] == (SERVICE_EVENT, 3)
    assert 'cannot parse its schema' in data.skipped['/add_two_ints/_service_event']
    with pytest.raises(BagError, match=r"requested topic '/add_two_ints/_service_event' \("
                                       r"example_interfaces/srv/AddTwoInts_Event\): cannot "
                                       r"parse its schema"):
        bagio.read_fields(bag, {'add_two_ints/_service_event': ['a']}, typestore=ts)
    # The whole bag is analysed; a bag without the model's topics says "missing".
    rc = main(['analyze', str(bag), '--config', 'tractor', '--report', str(tmp_path / 'r'),
               '--segment', '1', '--no-plots'])
    assert rc == 0, capsys.readouterr().err
    only = _sqlite_bag(tmp_path / 'only_svc', topics[3:], qos_db='', qos_yaml='', version=8,
                       definitions={SERVICE_EVENT: SERVICE_DEF})
    capsys.readouterr()
    rc = main(['analyze', str(only), '--config', 'tractor', '--report', str(tmp_path / 'r2'),
               '--no-plots'])
    err = capsys.readouterr().err
    assert rc == 2 and len(err.strip().splitlines()) == 1
    # the bag/config check (analysis.provenance) names the missing input topics first
    assert 'lacks input topics' in err and "'/front_wheel/accel'" in err
    assert '_service_event' in err
    assert 'not reached' not in err


def _cli_error(capsys, *argv):
    capsys.readouterr()
    rc = main(list(argv))
    err = capsys.readouterr().err
    assert rc == 2 and err.startswith(f'vibtx {argv[0]}: error: ')
    assert len(err.strip().splitlines()) == 1 and 'Traceback' not in err
    return err


def test_zero_message_topic_and_wrong_type_give_one_line_errors(tmp_path, ts, capsys):
    topics = {'/seat/accel': _imu_topic(600), '/front_wheel/accel': _imu_topic(600),
              '/rear_wheel/accel': (IMU, [], [])}  # declared, never published
    bag = tmp_path / 'zero'
    bag.mkdir()
    _foxglove(bag / 'zero.mcap', topics, ts)
    data = bagio.read_fields(bag, {'rear_wheel/accel': ['linear_acceleration.z']},
                             typestore=ts)
    empty = data['rear_wheel/accel']
    assert len(empty) == 0 and empty.values.shape == (0, 1) and data.missing == ()
    err = _cli_error(capsys, 'analyze', str(bag), '--config', 'tractor', '--report',
                     str(tmp_path / 'r'), '--no-plots')
    assert "'rear_wheel/accel'" in err and '0 usable messages' in err and '600 msgs' in err
    err = _cli_error(capsys, 'predict', str(bag), '--config', 'tractor', '--out',
                     str(tmp_path / 'p'))
    assert "['rear_wheel/accel'] have no decodable messages" in err
    assert not (tmp_path / 'p').exists()

    ours = bagio.write_topics(tmp_path / 'ours', {  # our own writer, an empty series
        t.lstrip('/'): bagio.StampedSeries(t, IMU, ['linear_acceleration.z'],
                                           np.asarray(ns) * 1e-9, [m['linear_acceleration']['z']
                                                                   for m in msgs])
        for t, (_, msgs, ns) in topics.items()}, typestore=ts)
    assert bagio.bag_summary(ours).topics['/rear_wheel/accel'] == (IMU, 0)
    err = _cli_error(capsys, 'analyze', str(ours), '--config', 'tractor', '--report',
                     str(tmp_path / 'r'), '--no-plots')
    assert "'rear_wheel/accel'" in err and '0 usable messages' in err

    wrong = tmp_path / 'wrong'
    wrong.mkdir()
    _foxglove(wrong / 'w.mcap', {'/seat/accel': _imu_topic(600),
                                 '/front_wheel/accel': _imu_topic(600),
                                 '/rear_wheel/accel': ('std_msgs/msg/Float64',
                                                       [{'data': 1.0}] * 5, list(range(5)))},
              ts)
    for cmd in (('analyze', str(wrong), '--config', 'tractor', '--report', str(tmp_path / 'r'),
                 '--no-plots'),
                ('predict', str(wrong), '--config', 'tractor', '--out', str(tmp_path / 'p'))):
        err = _cli_error(capsys, *cmd)
        assert ("topic 'rear_wheel/accel' has message type ['std_msgs/msg/Float64'], expected "
                "'sensor_msgs/msg/Imu'") in err


def test_rosbags_v8_message_and_file_compression(tmp_path, ts):
    """Read rosbags' own writer: rosbag2 v8 metadata, per-message zstd (SQLite), per-file zstd."""
    raws = _imu_raws(ts, 500)
    cases = [('v8', 8, StoragePlugin.MCAP, None), ('msg', 9, StoragePlugin.SQLITE3,
                                                    CompressionMode.MESSAGE),
             ('file', 9, StoragePlugin.MCAP, CompressionMode.FILE),
             ('file_db', 9, StoragePlugin.SQLITE3, CompressionMode.FILE)]
    for name, version, storage, mode in cases:
        w = RosbagsWriter(tmp_path / name, version=version, storage_plugin=storage)
        if mode is not None:
            w.set_compression(mode, CompressionFormat.ZSTD)
        with w:
            c = w.add_connection('/seat/accel', IMU, typestore=ts)
            for t, raw in raws:
                w.write(c, t, raw)
        data = bagio.read_fields(tmp_path / name, {'seat/accel': ['linear_acceleration.z']},
                                 typestore=ts)
        _check_imu(data['seat/accel'], 500)


def _rewrite(src: Path, dst_file: Path, **options) -> None:
    """Copy an MCAP file record for record with Foxglove's reader and writer."""
    with src.open('rb') as fh, dst_file.open('wb') as out:
        reader = make_reader(fh)
        w = Writer(out, **options)
        w.start('ros2', 'rewritten')
        summary = reader.get_summary()
        sids = {s.id: w.register_schema(s.name, s.encoding, s.data)
                for s in summary.schemas.values()}
        cids = {c.id: w.register_channel(c.topic, c.message_encoding, sids[c.schema_id],
                                         c.metadata) for c in summary.channels.values()}
        for _s, c, m in reader.iter_messages(log_time_order=False):
            w.add_message(cids[c.id], m.log_time, m.data, m.publish_time, m.sequence)
        w.finish()


def test_sample_bag_rewritten_unchunked_and_lz4_without_metadata_analyses_the_same(
        tmp_path, capsys):
    # the sample bag's first 30 s (5 topics x 7500 messages): the storage layouts, not the
    # length, are the subject (was: the whole 120 s bag, three analyses)
    src = bag_excerpt(bag_path('rear_mounted'), tmp_path / 'original', 30.0)
    (mcap_file,) = src.glob('*.mcap')
    unchunked = tmp_path / 'unchunked.mcap'
    _rewrite(mcap_file, unchunked, use_chunking=False)
    lz4 = tmp_path / 'lz4'
    lz4.mkdir()
    _rewrite(mcap_file, lz4 / 'rear.mcap', compression=CompressionType.LZ4)
    docs = {}
    for name, path in (('original', src), ('unchunked', unchunked), ('lz4', lz4)):
        rc = main(['analyze', str(path), '--config', 'rear_mounted', '--report',
                   str(tmp_path / f'r_{name}'), '--segment', '4', '--no-plots'])
        assert rc == 0, capsys.readouterr().err
        doc = json.loads((tmp_path / f'r_{name}' / 'report.json').read_text())
        assert doc.pop('bag') == str(path) and doc['status'] == 'ok'
        docs[name] = doc
    assert docs['unchunked'] == docs['original']  # every number
    assert docs['lz4'] == docs['original']
    assert sum(c['read'] for c in docs['lz4']['topics'].values()) == 5 * 30 * 250  # + floor
    shutil.rmtree(tmp_path / 'r_original')
