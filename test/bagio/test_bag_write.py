# SPDX-License-Identifier: Apache-2.0
"""
Bags we write are bags other tools keep: read back by rosbags and Foxglove's reader.

The truths: rosbags' ``AnyReader`` (QoS, custom data, definitions, values),
Foxglove's ``StreamReader`` with CRC validation and ``make_reader`` summary
(chunk compression, CRCs, statistics), and rosbag2's ``metadata.yaml`` parser
rules (rosbag2_storage ``yaml.hpp``: the keys each version requires).
"""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap.records import Chunk
from mcap.stream_reader import StreamReader
from rosbags.highlevel import AnyReader
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability
from rosbags.interfaces import QosTime
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as RosbagsWriter
from rosbags.rosbag2.metadata import dump_qos_v9
from rosbags.typesys import Stores, get_typestore

from conftest import bag_excerpt
from vibtx_ros import bagio
from vibtx_ros.cli import main
from vibtx_ros.dynamics.config import load_model
from vibtx_ros.errors import BagError
from vibtx_ros.engine.predictor import PredictorParams, replay, replay_outputs
from vibtx_ros.engine.rep145 import prediction_template, prediction_topics
from vibtx_ros.resources import bag_path

IMU = 'sensor_msgs/msg/Imu'
# rosbag2_storage yaml.hpp: keys read unconditionally, and from which version the others.
REQUIRED = {'version': 1, 'storage_identifier': 1, 'duration': 1, 'starting_time': 1,
            'message_count': 1, 'topics_with_message_count': 1, 'relative_file_paths': 1,
            'compression_format': 3, 'compression_mode': 3, 'files': 5, 'custom_data': 6,
            'ros_distro': 8}
TOPIC_REQUIRED = {'name': 1, 'type': 1, 'serialization_format': 1, 'offered_qos_profiles': 4,
                  'type_description_hash': 7}
LATCHED = Qos(QosHistory.KEEP_LAST, 1, QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL,
              QosTime(0, 0), QosTime(0, 0), QosLiveliness.AUTOMATIC, QosTime(0, 0), False)
SENSOR = Qos(QosHistory.KEEP_LAST, 5, QosReliability.BEST_EFFORT, QosDurability.VOLATILE,
             QosTime(0, 0), QosTime(0, 0), QosLiveliness.AUTOMATIC, QosTime(0, 0), False)


@pytest.fixture(scope='module')
def ts():
    return get_typestore(Stores.ROS2_JAZZY)


def _check_metadata(bag: Path) -> dict:
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    v = info['version']
    assert v == 9
    assert [k for k, since in REQUIRED.items() if v >= since and k not in info] == []
    for t in info['topics_with_message_count']:
        assert isinstance(t['message_count'], int)
        assert [k for k, since in TOPIC_REQUIRED.items()
                if v >= since and k not in t['topic_metadata']] == []
        assert isinstance(t['topic_metadata']['offered_qos_profiles'], list)  # v9: a list
    assert isinstance(info['custom_data'], dict)
    assert info['duration']['nanoseconds'] >= 0
    assert [f['path'] for f in info['files']] == info['relative_file_paths']
    return info


def _series(n=3000):
    rng = np.random.default_rng(4)
    t = 100.0 + np.arange(n) / 500.0
    return {'seat/accel': bagio.StampedSeries('seat/accel', IMU, ['linear_acceleration.z'], t,
                                              rng.standard_normal(n), frame_id='seat'),
            'hitch/wrench': bagio.StampedSeries(
                'hitch/wrench', 'geometry_msgs/msg/WrenchStamped',
                ['wrench.force.z', 'wrench.torque.y'], t, rng.standard_normal((n, 2)))}


@pytest.mark.parametrize('compression', ['none', 'lz4', 'zstd'])
def test_mcap_output_kept_by_rosbags_and_foxglove(tmp_path, ts, compression):
    series = _series()
    qos = {'seat/accel': dump_qos_v9([LATCHED, SENSOR])}
    bag = bagio.write_topics(tmp_path / 'out', series, compression=compression, typestore=ts,
                             custom_data={'vibtx.test': 'yes'}, qos=qos)
    info = _check_metadata(bag)
    assert info['custom_data'] == {'vibtx.test': 'yes'} and info['message_count'] == 6000
    (file,) = bag.glob('*.mcap')
    with file.open('rb') as fh:  # every chunk CRC present and right (validated)
        chunks = [r for r in StreamReader(fh, emit_chunks=True, validate_crcs=True).records
                  if isinstance(r, Chunk)]
    assert chunks and all(c.uncompressed_crc != 0 for c in chunks)
    assert {c.compression for c in chunks} == {'' if compression == 'none' else compression}
    with file.open('rb') as fh:
        summary = make_reader(fh).get_summary()
    assert summary.statistics.message_count == 6000
    assert all(s.data for s in summary.schemas.values())  # definitions stored
    with AnyReader([bag], default_typestore=get_typestore(Stores.EMPTY)) as reader:
        conns = {c.topic: c for c in reader.connections}
        assert conns['/seat/accel'].ext.offered_qos_profiles == [LATCHED, SENSOR]
        assert conns['/hitch/wrench'].ext.offered_qos_profiles == []
        assert conns['/seat/accel'].digest == ts.hash_rihs01(IMU)
        got = [reader.deserialize(raw, c.msgtype).linear_acceleration.z
               for c, _, raw in reader.messages() if c.topic == '/seat/accel']
    np.testing.assert_array_equal(got, series['seat/accel'].values[:, 0])


@pytest.mark.parametrize('compression', ['none', 'zstd'])
def test_sqlite_output_kept_by_rosbags(tmp_path, ts, compression):
    series = _series(500)
    bag = bagio.write_topics(tmp_path / 'out', series, storage='sqlite3',
                             compression=compression, typestore=ts,
                             qos={'seat/accel': dump_qos_v9([LATCHED])}, custom_data={'a': 'b'})
    info = _check_metadata(bag)
    assert info['compression_mode'] == ('message' if compression == 'zstd' else '')
    assert info['custom_data'] == {'a': 'b'}
    with AnyReader([bag], default_typestore=get_typestore(Stores.EMPTY)) as reader:
        conns = {c.topic: c for c in reader.connections}
        assert conns['/seat/accel'].ext.offered_qos_profiles == [LATCHED]
        got = [reader.deserialize(raw, c.msgtype).wrench.torque.y
               for c, _, raw in reader.messages() if c.topic == '/hitch/wrench']
    np.testing.assert_array_equal(got, series['hitch/wrench'].values[:, 1])


def test_writer_refuses_an_existing_bag_and_cleans_up_on_failure(tmp_path, ts):
    bag = bagio.write_topics(tmp_path / 'b', _series(10), typestore=ts)
    with pytest.raises(BagError, match='exists'):
        bagio.BagWriter(bag)
    with pytest.raises(RuntimeError), bagio.BagWriter(tmp_path / 'c') as w:
        w.add_connection('/x', IMU, typestore=ts)
        raise RuntimeError('stop')
    assert not (tmp_path / 'c').exists()  # ours, half written: removed


def _reader_conns(bag):
    with AnyReader([Path(bag)], default_typestore=get_typestore(Stores.EMPTY)) as reader:
        return {c.topic: c for c in reader.connections}, [
            (c.topic, t, bytes(raw)) for c, t, raw in reader.messages()]


@pytest.mark.slow(reason='vibtx predict on a 20 s excerpt, then the same replay to compare')
def test_predict_output_is_small_and_keeps_qos_custom_data_and_definitions(tmp_path, capsys):
    # the sample bag's first 20 s, copied as stored (its QoS, definitions, custom_data)
    src = bag_excerpt(bag_path('rear_mounted'), tmp_path / 'src', 20.0)
    out = tmp_path / 'pred'
    # predictions on the bag's own 250 Hz grid: a copy of the bag and one Imu topic per
    # prediction topic (seat/accel_predicted, floor/accel_predicted), each about the size of
    # one of its Imu topics
    assert main(['predict', str(src), '--config', 'rear_mounted', '--out', str(out),
                 '--fs', '250']) == 0
    size_in = sum(f.stat().st_size for f in src.iterdir())
    size_out = sum(f.stat().st_size for f in out.iterdir())
    n_in = len(yaml.safe_load((src / 'metadata.yaml').read_text())
               ['rosbag2_bagfile_information']['topics_with_message_count'])
    n_pred = len(prediction_topics(load_model('rear_mounted')))
    assert size_out <= 1.1 * size_in * (n_in + n_pred) / n_in, (size_out, size_in, n_pred)
    info = _check_metadata(out)
    meta_in = yaml.safe_load((src / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    custom = dict(info['custom_data'])
    provenance = json.loads(custom.pop('vibtx.predict'))
    assert custom == meta_in['custom_data'] and provenance['model'] == 'rear_mounted'
    assert provenance['include_gravity'] is True    # REP 145, the default
    conns_in, msgs_in = _reader_conns(src)
    conns_out, msgs_out = _reader_conns(out)
    for topic, c in conns_in.items():
        assert conns_out[topic].ext.offered_qos_profiles == c.ext.offered_qos_profiles
        assert conns_out[topic].msgdef == c.msgdef and conns_out[topic].digest == c.digest
    model = load_model('rear_mounted')
    topics = prediction_topics(model)
    names = ['/' + pt.topic for pt in topics]
    assert names == ['/seat/accel_predicted', '/floor/accel_predicted']
    assert [m for m in msgs_out if m[0] not in names] == sorted(
        msgs_in, key=lambda m: m[1])  # every message copied, bytes and times
    for name in names:
        assert [q.durability for q in conns_out[name].ext.offered_qos_profiles
                ] == [QosDurability.VOLATILE]
    # The predictions: replay of the input, serialized as the node publishes them, each
    # topic with its outputs' columns (the seat: z vertical, x fore-aft; the floor: z),
    # standard gravity added to the z fields (REP 145, the default include_gravity)
    req = {i.topic: [ch.field for ch in i.channels] for i in model.inputs}
    data = bagio.read_fields(src, req)
    t, Y, _ = replay_outputs(model, {k: data[k] for k in req}, PredictorParams(fs=250.0))
    t1, y1, _ = replay(model, {k: data[k] for k in req}, PredictorParams(fs=250.0))
    np.testing.assert_array_equal(Y[:, 0], y1)  # the first output: the seat, as before
    store = get_typestore(Stores.ROS2_JAZZY)
    for name, pt in zip(names, topics, strict=True):
        y = Y[:, list(pt.columns)].copy()
        for i, f in enumerate(pt.fields):
            if f.endswith('.z'):
                y[:, i] += 9.80665
        want = list(prediction_template(model, store, 'seat', topic=pt.topic).messages(
            t.tolist(), y.tolist()))
        assert [m[2] for m in msgs_out if m[0] == name] == want, name


def test_predict_keeps_qos_of_an_independent_input(tmp_path, ts, capsys):
    """An input recorded with latched and sensor QoS by rosbags' writer keeps them."""
    src = tmp_path / 'in'
    model = load_model('tractor')
    rng = np.random.default_rng(1)
    w = RosbagsWriter(src, version=9, storage_plugin=StoragePlugin.SQLITE3)
    w.set_custom_data('driver', 'A. Tester')
    with w:
        conns = {}
        for k, inp in enumerate(model.inputs):
            conns[inp.topic] = w.add_connection('/' + inp.topic, IMU, typestore=ts,
                                                offered_qos_profiles=[SENSOR, LATCHED][:k + 1])
        template = bagio.Template(ts, IMU, ['linear_acceleration.z'], 'imu')
        for inp in model.inputs:
            t = 10.0 + np.arange(2000) / 200.0
            for ti, raw in zip(t, template.messages(t.tolist(), rng.standard_normal(2000)),
                               strict=True):
                w.write(conns[inp.topic], int(round(ti * 1e9)), raw)
    out = tmp_path / 'out'
    assert main(['predict', str(src), '--config', 'tractor', '--out', str(out),
                 '--sample-rate', '200']) == 0
    info = _check_metadata(out)
    assert info['custom_data']['driver'] == 'A. Tester'
    conns_out, _ = _reader_conns(out)
    for k, inp in enumerate(model.inputs):
        assert conns_out['/' + inp.topic].ext.offered_qos_profiles == [SENSOR, LATCHED][:k + 1]
    capsys.readouterr()
    # --out equal to the input, or any existing path: refused, nothing touched.
    before = sorted((p.name, p.stat().st_size) for p in src.iterdir())
    for target, why in ((src, 'is the input'), (out, 'exists')):
        assert main(['predict', str(src), '--config', 'tractor', '--out', str(target)]) == 2
        assert why in capsys.readouterr().err
    assert sorted((p.name, p.stat().st_size) for p in src.iterdir()) == before


def test_predict_refuses_to_write_zero_predictions(tmp_path, ts, capsys):
    model = load_model('tractor')
    # The inputs never overlap (the first 2 s before the others): no row can be predicted.
    # (Two overlapping rows do give two predictions: the last block is no longer dropped.)
    series = {inp.topic: bagio.StampedSeries(inp.topic, IMU, ['linear_acceleration.z'],
                                             [1.0, 1.002] if i == 0 else [3.0, 3.002],
                                             [0.0, 0.0])
              for i, inp in enumerate(model.inputs)}
    src = bagio.write_topics(tmp_path / 'tiny', series, typestore=ts)
    rc = main(['predict', str(src), '--config', 'tractor', '--out', str(tmp_path / 'o')])
    err = capsys.readouterr().err
    assert rc == 2 and '0 predictions' in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / 'o').exists()
    shutil.rmtree(src)
