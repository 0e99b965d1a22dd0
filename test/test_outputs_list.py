# SPDX-License-Identifier: Apache-2.0
"""
Outputs as a list (issue 26): the seat's fore-aft and the floor under the seat, predicted.

Truth: the lumped tractor's own M, C, K (``model.system``, partitioned here by name, not
by the product's Partition/StateSpace) integrated in time with ``scipy.signal.lsim`` (on
a grid 4x finer than the predictor's) under ground motions whose displacement and
velocity are the exact integrals of the accelerations the predictor is fed; the fore-aft
at the seat is then the kinematics of the frame's pitch, ``h th2''`` (h = 0.90 m,
``tractor.yaml``), and the floor ``z2'' - x_seat th2''``, computed from the integrated
states, not from the product's output terms. A config entry adds an output (the cab floor
at another x) and nothing else changes.
"""

import textwrap

import numpy as np
import pytest
from scipy.signal import lsim

from vibtx_ros.dynamics.config import load_model
from vibtx_ros.errors import ConfigError
from vibtx_ros.engine.predictor import (PredictorParams, SeatPredictor, predict_outputs,
                                        predict_series)
from vibtx_ros.engine.rep145 import prediction_topics

FS = 200.0
H_SEAT = 0.90      # m, the seat's height above the pitch axis (tractor.yaml, an assumption)
X_SEAT = -0.28     # m, the seat's x from the frame CoG (tractor.yaml x_seat, paper l1)
# ground accelerations: a few sines per wheel (m/s^2, Hz, rad), switched on at t = 0
WHEELS = {'tractor.zF': [(0.8, 1.3, 0.0), (0.5, 2.9, 1.0), (0.3, 6.1, 2.0)],
          'tractor.zR': [(0.7, 1.9, 0.4), (0.4, 3.7, 2.5), (0.2, 7.3, 0.3)]}


@pytest.fixture(scope='module')
def tractor():
    return load_model('tractor')


def _ground(t, sines):
    """Acceleration, velocity, displacement of a ground point, exact from rest at t = 0."""
    a = v = d = 0.0
    for amp, f, ph in sines:
        w = 2 * np.pi * f
        a = a + amp * np.sin(w * t + ph)
        v = v + amp / w * (np.cos(ph) - np.cos(w * t + ph))
        d = d + amp / w * (t * np.cos(ph) - (np.sin(w * t + ph) - np.sin(ph)) / w)
    return a, v, d


def _integrated(model, t):
    """Return the frame's pitch and heave accelerations (th2'', z2''): lsim on M, C, K."""
    sys = model.system
    names = list(sys.dofs)
    M, C, K = (np.asarray(getattr(sys, k).toarray() if hasattr(getattr(sys, k), 'toarray')
                          else getattr(sys, k), dtype=float) for k in ('M', 'C', 'K'))
    g = [names.index(d) for d in WHEELS]
    f = [i for i in range(len(names)) if i not in g]
    Minv = np.linalg.inv(M[np.ix_(f, f)])
    n = len(f)
    # x = [q, q'] of the free DoFs; u = [ground displacement, velocity, acceleration]
    Cq = np.hstack([-Minv @ K[np.ix_(f, f)], -Minv @ C[np.ix_(f, f)]])   # q'' from the state
    Du = np.hstack([-Minv @ K[np.ix_(f, g)], -Minv @ C[np.ix_(f, g)], -Minv @ M[np.ix_(f, g)]])
    A = np.vstack([np.hstack([np.zeros((n, n)), np.eye(n)]), Cq])
    B = np.vstack([np.zeros((n, Du.shape[1])), Du])
    fine = np.arange(4 * len(t) - 3) * (t[1] - t[0]) / 4   # 4x finer: the input's hold error
    parts = [_ground(fine, s) for s in WHEELS.values()]
    U = np.stack([p[2] for p in parts] + [p[1] for p in parts] + [p[0] for p in parts], axis=1)
    _, qdd, _ = lsim((A, B, Cq, Du), U, fine)
    qdd = qdd[::4]
    free = [names[i] for i in f]
    return qdd[:, free.index('tractor.th2')], qdd[:, free.index('tractor.z2')]


def _rel_rms(a, b):
    return float(np.sqrt(np.mean((a - b) ** 2)) / np.sqrt(np.mean(b ** 2)))


def test_seat_fore_aft_and_floor_are_the_integrated_pitch_kinematics(tractor):
    assert [o.name for o in tractor.outputs] == ['seat', 'seat_fore_aft', 'floor']
    t = np.arange(int(10 * FS)) / FS
    X = np.stack([_ground(t, s)[0] for s in WHEELS.values()], axis=1)
    assert [c.dof for c in tractor.channels] == list(WHEELS)
    pred = SeatPredictor(tractor, PredictorParams(fs=FS, ir_tolerance=1e-5))
    Y = predict_outputs(pred, t, X)
    th2dd, z2dd = _integrated(tractor, t)
    keep = t >= 6.0     # the start from rest has decayed (the model's 1 % settling: ~5 s)
    err = {'seat_fore_aft': _rel_rms(Y[keep, 1], H_SEAT * th2dd[keep]),
           'floor': _rel_rms(Y[keep, 2], z2dd[keep] - X_SEAT * th2dd[keep])}
    print('predicted vs lsim kinematics, relative r.m.s.: '
          + ', '.join(f'{k} {100 * v:.3f} %' for k, v in err.items()))
    assert err['seat_fore_aft'] < 0.01 and err['floor'] < 0.01
    # the first column is the seat's vertical, exactly what predict_series gives
    fresh = SeatPredictor(tractor, PredictorParams(fs=FS, ir_tolerance=1e-5))
    np.testing.assert_array_equal(Y[:, 0], predict_series(fresh, t, X))


def test_streaming_gives_every_output_as_the_bulk_path(tractor):
    # feed_all (the node's and vibtx predict's path) against the bulk convolution
    pred = SeatPredictor(tractor, PredictorParams(fs=FS, dc_window_s=0.0))
    t = 1.0 + np.arange(int(3 * FS)) / FS
    X = np.stack([_ground(t - 1.0, s)[0] for s in WHEELS.values()], axis=1)
    ts, Ys = [], []
    for i in range(len(t)):
        for k in range(2):
            tt, Y = pred.feed_all(k, float(t[i]), float(X[i, k]))
            ts.append(tt)
            Ys.append(Y)
    ts, Y = np.concatenate(ts), np.concatenate(Ys)
    assert Y.shape[1] == 3 and len(ts) > 0.9 * len(t)
    ref = predict_outputs(SeatPredictor(tractor, PredictorParams(fs=FS, dc_window_s=0.0)),
                          t, X)[:len(ts)]
    np.testing.assert_allclose(Y, ref, rtol=0, atol=1e-12 * np.abs(ref).max())


def _with_cab_front(tmp_path, extra=''):
    cfg = tmp_path / 'cab.yaml'
    cfg.write_text(textwrap.dedent("""\
        include: tractor.yaml
        name: cab
        outputs:
          - name: cab_floor_front          # one config entry: the cab floor 0.6 m ahead
            quantity: rigid_point_acceleration
            axis: z
            body: {heave: tractor.z2, pitch: tractor.th2}
            point: {x: 0.32, z: 0.45}
            topic: cab/accel_predicted
            measured_topic: cab/accel
        """) + extra)
    return cfg


def test_a_new_output_is_one_config_entry(tractor, tmp_path):
    model = load_model(_with_cab_front(tmp_path))
    assert [o.name for o in model.outputs] == ['seat', 'seat_fore_aft', 'floor',
                                               'cab_floor_front']
    topics = {p.topic: p for p in prediction_topics(model)}
    assert topics['cab/accel_predicted'].fields == ('linear_acceleration.z',)
    f = np.array([0.7, 1.6, 2.4, 5.0])
    H = model.output_frf(f, 'cab_floor_front')
    # truth: the frame point's kinematics from the model's own z2 and th2 FRFs
    z2 = np.stack([tractor.frf('tractor.z2', c.name, 'transmissibility', f)[0]
                   for c in tractor.channels], axis=1)
    th2 = np.stack([tractor.frf('tractor.th2', c.name, 'transmissibility', f)[0]
                    for c in tractor.channels], axis=1)
    np.testing.assert_allclose(H, z2 - 0.32 * th2, rtol=1e-9, atol=1e-12)
    # and the predictor runs it beside the others
    pred = SeatPredictor(model, PredictorParams(fs=FS))
    assert len(pred.irs) == 4


def test_one_entry_output_form_still_loads_and_merges_over_the_seat(tmp_path):
    old = tmp_path / 'old.yaml'    # a config written before outputs: existed
    old.write_text(textwrap.dedent("""\
        include: tractor.yaml
        name: old
        output: {name: seat, dof: tractor.z1, topic: seat/accel_predicted,
                 measured_topic: seat/accel, field: linear_acceleration.z}
        """))
    m = load_model(old)
    assert m.output.dof == 'tractor.z1' and m.output.terms == (('tractor.z1', 1.0),)
    assert [o.name for o in m.outputs] == ['seat', 'seat_fore_aft', 'floor']


@pytest.mark.parametrize('entry, message', [
    ("""
          - name: seat_lateral
            quantity: rigid_point_acceleration
            axis: y
            body: {heave: tractor.z2, pitch: tractor.th2}
            point: {x: -0.28, z: 0.9}
            topic: seat/accel_predicted
            measured_topic: seat/accel
    """, r'outputs\[3\]: a rigid body in the pitch plane has no lateral \(y\) motion'),
    ("""
          - name: nose
            quantity: rigid_point_acceleration
            body: {heave: tractor.z2, pitch: tractor.th9}
            point: {x: 1.0, z: 0.0}
            topic: nose/accel_predicted
            measured_topic: nose/accel
    """, r"outputs\[3\]: 'tractor\.th9' is not a DoF"),
    ("""
          - name: nose
            quantity: rigid_point_acceleration
            topic: nose/accel_predicted
            measured_topic: nose/accel
    """, r'outputs\[3\]: quantity rigid_point_acceleration needs body, point'),
])
def test_bad_outputs_are_one_clear_line(tmp_path, entry, message):
    cfg = tmp_path / 'bad.yaml'
    cfg.write_text('include: tractor.yaml\nname: bad\noutputs:\n'
                   + textwrap.indent(textwrap.dedent(entry).strip('\n'), '  ') + '\n')
    with pytest.raises(ConfigError, match=message):
        load_model(cfg)


def test_each_predicted_axis_carries_its_own_stated_variance(tmp_path):
    # REP 145 / sensor_msgs/Imu: the diagonal of linear_acceleration_covariance is each
    # axis' variance; an output's std: wins over prediction_std; y stays unknown
    from rosbags.typesys import Stores, get_typestore

    from vibtx_ros.engine.rep145 import prediction_template
    from vibtx_ros.engine.rep145 import UNPREDICTED_VARIANCE
    cfg = tmp_path / 'std.yaml'
    cfg.write_text('include: tractor.yaml\nname: std\noutputs:\n'
                   '  - {name: seat_fore_aft, std: 0.3}\n')
    model = load_model(cfg)
    store = get_typestore(Stores.ROS2_JAZZY)
    seat = prediction_template(model, store, 'seat', prediction_std=0.2)
    raw = next(seat.messages([5.0], [[1.25, -0.5]]))      # z, x: the topic's field order
    msg = store.deserialize_cdr(raw, 'sensor_msgs/msg/Imu')
    assert (msg.linear_acceleration.z, msg.linear_acceleration.x) == (1.25, -0.5)
    assert msg.linear_acceleration.y == 0.0
    cov = np.asarray(msg.linear_acceleration_covariance).reshape(3, 3)
    assert np.array_equal(cov, np.diag([0.3 ** 2, UNPREDICTED_VARIANCE, 0.2 ** 2]))
    floor = prediction_template(model, store, 'seat', topic='floor/accel_predicted')
    msg = store.deserialize_cdr(next(floor.messages([5.0], [[0.75]])), 'sensor_msgs/msg/Imu')
    assert msg.linear_acceleration.z == 0.75
    assert np.array_equal(np.diag(np.asarray(msg.linear_acceleration_covariance).reshape(3, 3)),
                          [UNPREDICTED_VARIANCE, UNPREDICTED_VARIANCE, 0.1 ** 2])
    # where include_gravity adds g: the z fields only
    assert [(p.topic, p.vertical) for p in prediction_topics(model)] == [
        ('seat/accel_predicted', (0,)), ('floor/accel_predicted', (0,))]
