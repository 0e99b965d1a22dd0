# SPDX-License-Identifier: Apache-2.0
"""
The prediction read as a generic consumer reads a ``sensor_msgs/Imu`` (issue 28, REP 145).

Two seat_predictors (``/grav``: the defaults; ``/dyn``: ``include_gravity:=false``,
``prediction_std:=0.2``) hear the same wheel inputs (their input topics remapped to one
pair). A consumer that knows only the message definition checks every field of the
default's against its documented meaning: ``covariance[0] == -1`` means "no estimate,
disregard"; an all-zero covariance would mean "unknown"; a variance on the diagonal weighs
the axis; REP 145: an upright accelerometer at rest reads +g on z (and none on x).
Truths: the message comments of ``sensor_msgs/msg/Imu``, REP 145, standard gravity
9.80665 m/s^2, and the ``/dyn`` node's own z (the default's z must be it plus g at every
stamp).
``seat/exposure`` is read by key, as PlotJuggler and Foxglove read a DiagnosticArray.
"""

import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.qos import QoSProfile, ReliabilityPolicy

from conftest import ProcessGroup
from rosutil import Imu, Probe, start_predictor

pytestmark = pytest.mark.ros

FS = 200.0
G = 9.80665
# reliable inputs: both nodes must hear the same samples for /grav = /dyn + g at every stamp
# (best effort lost one on a loaded machine: the two predictions differed at that stamp), and
# both must complete every row with all its inputs: max_latency_s 2 s of stamp time (1 s of
# wall time at this stream's twice real time), as in test_play. With the default 0.25 s a node
# that hears one input's queue that far ahead of the other's (a loaded fresh-clone run) stops,
# resets and predicts from rest: /grav was 8.62 where /dyn + g was 9.81 at one stamp.
COMMON = ['-p', 'model_config:=tractor.yaml', '-p', f'fs:={FS}', '-p', 'dc_window_s:=0.0',
          '-p', 'diagnostics_period:=0.25', '-p', 'input_qos:=reliable',
          '-p', 'max_latency_s:=2.0',
          '-r', 'front_wheel/accel:=/shared/front', '-r', 'rear_wheel/accel:=/shared/rear']


@pytest.fixture(scope='module')
def heard():
    group = ProcessGroup()
    probe = Probe('rep145_probe', reliable=True)
    msgs = {'/dyn': [], '/grav': []}
    exposure = []
    deep = QoSProfile(depth=100000, reliability=ReliabilityPolicy.RELIABLE)
    try:
        start_predictor(group, *COMMON, '-r', '__ns:=/grav')     # the defaults: REP 145
        start_predictor(group, *COMMON, '-r', '__ns:=/dyn', '-p', 'include_gravity:=false',
                        '-p', 'prediction_std:=0.2')
        for ns, out in msgs.items():
            probe.node.create_subscription(Imu, f'{ns}/seat/accel_predicted', out.append, deep)
        probe.node.create_subscription(DiagnosticArray, '/dyn/seat/exposure',
                                       exposure.append, 10)
        front = probe.publisher('/shared/front')
        rear = probe.publisher('/shared/rear')
        assert probe.spin_until(lambda: front.get_subscription_count() == 2
                                and rear.get_subscription_count() == 2
                                and probe.node.count_publishers('/grav/seat/accel_predicted'),
                                60)
        t = 1.0 + np.arange(int(7.0 * FS)) / FS   # > the model's 4.9 s settling
        probe.stream({'/shared/front': (Imu, t, np.sin(2 * np.pi * 1.7 * t)),
                      '/shared/rear': (Imu, t, np.sin(2 * np.pi * 2.3 * t + 0.5))},
                     rate_msgs_per_s=4 * FS)   # twice real time
        end = time.monotonic() + 20
        while time.monotonic() < end and not (len(msgs['/dyn']) > 300
                                              and len(msgs['/grav']) > 300 and exposure):
            probe.spin(0.2)
        probe.spin(0.5)
        yield msgs, exposure
    finally:
        probe.close()
        group.close()


def _stamp(m):
    return m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec


def test_every_field_means_what_the_type_says(heard):
    msgs, _ = heard
    assert len(msgs['/grav']) > 300, len(msgs['/grav'])
    for m in msgs['/grav']:   # the default node's
        # no orientation, no angular velocity: element 0 = -1, "disregard the estimate"
        assert m.orientation_covariance[0] == -1.0
        assert m.angular_velocity_covariance[0] == -1.0
        cov = np.asarray(m.linear_acceleration_covariance).reshape(3, 3)
        # not "unknown" (all zero): a covariance a consumer can use
        assert np.any(cov != 0)
        assert np.all(cov == np.diag(np.diag(cov)))          # uncorrelated axes
        var_x, var_y, var_z = np.diag(cov)
        # z (vertical) and x (fore-aft, from the pitch: issue 26) predicted with the stated
        # default 1-sigma 0.1 m/s^2
        assert var_z == pytest.approx(0.1 ** 2, rel=1e-12)
        assert var_x == pytest.approx(0.1 ** 2, rel=1e-12)
        # y (lateral) not predicted by a pitch-plane model: the value 0 is no measurement
        # of 0 (a million times less weight: 1000 m/s^2 dwarfs any seat vibration)
        assert m.linear_acceleration.y == 0.0
        assert var_y >= 1e6 * var_z
        assert np.isfinite(m.linear_acceleration.z) and np.isfinite(m.linear_acceleration.x)
        assert m.header.frame_id == 'seat'
    # the default (REP 145): an upright accelerometer at rest reads +g on z, swinging
    # about it; x (fore-aft) carries no gravity: it swings about 0
    z = np.array([m.linear_acceleration.z for m in msgs['/grav']])
    x = np.array([m.linear_acceleration.x for m in msgs['/grav']])
    assert abs(z.mean() - G) < 0.5 * z.std() + 1e-3, (z.mean(), z.std())
    assert abs(x.mean()) < 0.5 * x.std() + 1e-3, (x.mean(), x.std())


def test_include_gravity_false_is_the_default_minus_g_with_the_stated_std(heard):
    msgs, _ = heard
    dyn = {_stamp(m): m for m in msgs['/dyn']}
    grav = {_stamp(m): m for m in msgs['/grav']}
    common = sorted(set(dyn) & set(grav))
    assert len(common) > 300, len(common)
    for s in common:
        d = dyn[s].linear_acceleration
        assert grav[s].linear_acceleration.z == d.z + G  # the same float operation
        assert grav[s].linear_acceleration.x == d.x      # gravity is on z only
    m = dyn[common[0]]
    assert m.linear_acceleration_covariance[8] == pytest.approx(0.2 ** 2, rel=1e-12)
    assert m.linear_acceleration_covariance[0] == pytest.approx(0.2 ** 2, rel=1e-12)
    # include_gravity:=false: the dynamic acceleration, a mean of 0 rather than g
    z = np.array([dyn[s].linear_acceleration.z for s in common])
    assert abs(z.mean()) < 0.5 * z.std() + 1e-3, (z.mean(), z.std())


def test_exposure_has_named_numeric_fields(heard):
    _, exposure = heard
    assert exposure, 'no seat/exposure message'
    st = exposure[-1].status[0]
    values = {kv.key: kv.value for kv in st.values}
    assert st.name == '/dyn/seat_predictor: ISO 2631-1 exposure (predicted seat)'
    for key in ('a_w', 'a_w_running', 'mtvv', 'crest_factor', 'vdv', 'a8', 'vdv8',
                'duration_s', 'n_samples', 'exposure_s'):
        assert key in values, (key, sorted(values))
        float(values[key])   # a number, never 'nan' text
    assert values['level'] in ('OK', 'WARN', 'ERROR')
    assert float(values['exposure_s']) == 28800.0
    # A(8) = a_w * sqrt(T_exp / 8 h) (Directive 2002/44/EC, Annex): T_exp = 8 h here
    assert float(values['a8']) == pytest.approx(float(values['a_w']), rel=1e-12)
    assert float(values['duration_s']) > 0 and int(values['n_samples']) > 0
    # the predicted seat's axes (issue 26): the Directive's highest axis decides, named
    assert values['deciding_axis'] in ('x', 'z') and values['deciding_metric'] == 'A(8)'
    top = max(float(values['a8_x']), float(values['a8_z']))
    assert float(values['a8_axes']) == pytest.approx(top, rel=1e-12)
    assert float(values['a8_z']) == pytest.approx(float(values['a8']), rel=1e-12)
    assert 'pitch-plane' in values['not_predicted_y'] and float(values['seat_pct']) > 0
