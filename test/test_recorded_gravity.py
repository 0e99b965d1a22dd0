# SPDX-License-Identifier: Apache-2.0
"""
A recorded prediction with gravity (REP 145, ``include_gravity``) is read back without it.

Truths: the offline prediction computed by the analysis from the same inputs (the
recorded one, read back, compares with the measured seat as it does); the same bag
written with ``--no-include-gravity`` (the dynamic acceleration, read as recorded); and
rosbags' own reader for the recorded z and x (``vibtx predict``'s default adds exactly
standard gravity to z, never to x, and says so in ``custom_data``).
"""

import json

import numpy as np
import pytest
from conftest import REPO, bag_excerpt
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from vibtx_ros import bagio
from vibtx_ros.analysis.inputs import requests
from vibtx_ros.analysis.params import AnalysisParams
from vibtx_ros.analysis.pipeline import analyze_bag, analyze_streams
from vibtx_ros.analysis.recorded_gravity import recorded_gravity
from vibtx_ros.cli import main
from vibtx_ros.dynamics.config import load_model

G = 9.80665
STORE = get_typestore(Stores.ROS2_JAZZY)
#: 20 s of the sample bag, its DC blocker 2 s (predicted and analysed alike: the recorded
#: prediction settles in 2 x 2 s), in 2 s Welch segments
DC = 2.0
PARAMS = {'segment_s': 2.0, 'dc_window_s': DC}
PRED = 'seat/accel_predicted'


@pytest.fixture(scope='module')
def bags(tmp_path_factory):
    """Return an excerpt of the sample bag predicted by ``vibtx predict`` with and without g."""
    tmp = tmp_path_factory.mktemp('gravity')
    src = bag_excerpt(REPO / 'bags' / 'rear_mounted', tmp / 'src', 20.0)
    common = ['predict', str(src), '--config', 'rear_mounted', '--dc-window-s', f'{DC:g}']
    assert main([*common, '--out', str(tmp / 'rep145')]) == 0      # the default: REP 145
    assert main([*common, '--out', str(tmp / 'dyn'), '--no-include-gravity']) == 0
    return tmp


def _imu(bag):
    """Per stamp (ns) of the seat's prediction: (x, y, z), read with rosbags."""
    out = {}
    with AnyReader([bag], default_typestore=STORE) as r:
        for conn, _, raw in r.messages(connections=[c for c in r.connections
                                                    if c.topic.lstrip('/') == PRED]):
            m = r.deserialize(raw, conn.msgtype)
            a = m.linear_acceleration
            out[m.header.stamp.sec * 10 ** 9 + m.header.stamp.nanosec] = (a.x, a.y, a.z)
    return out


def test_vibtx_predict_adds_g_to_z_only_and_records_it(bags):
    rep, dyn = _imu(bags / 'rep145'), _imu(bags / 'dyn')
    assert rep.keys() == dyn.keys() and len(rep) > 5000
    a, b = np.array(list(rep.values())), np.array(list(dyn.values()))
    np.testing.assert_array_equal(a[:, 2], b[:, 2] + G)       # z: + g, to the bit
    np.testing.assert_array_equal(a[:, :2], b[:, :2])         # x (fore-aft), y: never
    settled = slice(len(a) // 2, None)                        # after the DC blocker's start
    assert abs(np.mean(a[settled, 2]) - G) < 0.05             # on average: +g on z
    assert abs(np.mean(a[settled, 0])) < 0.05                 # and none on x
    for name, want in (('rep145', True), ('dyn', False)):
        custom = bagio.bag_summary(bags / name).custom
        assert json.loads(custom['vibtx.predict'])['include_gravity'] is want
        assert recorded_gravity(custom) is want


def _numbers(res):
    return (res.time.rms_error, res.time.rel_rms_error, res.grid.compared_s,
            [ch.H for ch in res.channels])


def test_recorded_with_gravity_reads_as_the_offline_prediction(bags):
    model = load_model('rear_mounted')
    rec = analyze_bag(bags / 'rep145', model, params=AnalysisParams(prediction='recorded',
                                                                    **PARAMS))
    dyn = analyze_bag(bags / 'dyn', model, params=AnalysisParams(prediction='recorded',
                                                                 **PARAMS))
    off = analyze_bag(bags / 'rep145', model, params=AnalysisParams(prediction='offline',
                                                                    **PARAMS))
    assert rec.prediction.source == 'recorded' and off.prediction.source == 'offline'
    assert not [w for w in rec.warnings if 'gravity' in w]    # the record said it
    # the truth: the offline prediction from the same inputs (the recorded one settles from
    # the node's own DC blocker start, compared over slightly other rows)
    assert rec.time.rms_error == pytest.approx(off.time.rms_error, rel=0.02)
    assert rec.time.rel_rms_error == pytest.approx(off.time.rel_rms_error, rel=0.05)
    assert rec.time.rms_error < 0.1                           # not 9.81: g was removed
    # and the dynamic recording of the same prediction: equal but for the rounding of + g
    a, b = _numbers(rec), _numbers(dyn)
    np.testing.assert_allclose(a[:3], b[:3], rtol=1e-9)
    for ha, hb in zip(a[3], b[3], strict=True):
        np.testing.assert_allclose(ha, hb, rtol=1e-9, atol=1e-12)


def _series(bag):
    """Return the topics the analysis reads (inputs, seat, prediction) as in the bag."""
    fields = requests(load_model('rear_mounted'), 'recorded').fields
    data = bagio.read_fields(bag, fields)
    return {t: data[t] for t in fields}


def test_a_recording_without_record_is_judged_from_its_mean(bags, tmp_path):
    # what ros2 bag record of the node gives: the topics, no vibtx.predict custom data
    model = load_model('rear_mounted')
    params = AnalysisParams(prediction='recorded', **PARAMS)
    plain = bagio.write_topics(tmp_path / 'plain', _series(bags / 'rep145'))
    assert recorded_gravity(bagio.bag_summary(plain).custom) is None
    res = analyze_bag(plain, model, params=params)
    ref = analyze_bag(bags / 'rep145', model, params=params)
    found = [w for w in res.warnings if 'gravity' in w]
    assert len(found) == 1 and 'no vibtx.predict record' in found[0], res.warnings
    mean = float(found[0].split('a mean of ')[1].split(' m/s^2')[0])
    assert abs(mean - G) < 0.05 and '9.80665 m/s^2 removed' in found[0]
    np.testing.assert_allclose(_numbers(res)[:3], _numbers(ref)[:3], rtol=1e-12)
    # the live analyzer's path (topics in memory): the same judgement, the same numbers
    live = analyze_streams(_series(bags / 'rep145'), model, params=params, name='live')
    assert [w for w in live.warnings if 'gravity' in w] == found
    np.testing.assert_allclose(_numbers(live)[:3], _numbers(ref)[:3], rtol=1e-9)
    # a dynamic recording without a record: nothing removed, nothing said
    dyn = bagio.write_topics(tmp_path / 'dyn', _series(bags / 'dyn'))
    res = analyze_bag(dyn, model, params=params)
    assert not [w for w in res.warnings if 'gravity' in w]
    np.testing.assert_allclose(_numbers(res)[:3], _numbers(ref)[:3], rtol=1e-9)
