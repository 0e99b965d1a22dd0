# SPDX-License-Identifier: Apache-2.0
"""
``vibtx predict BAG --config C --out BAG2`` end to end: a whole copy plus the right prediction.

Truths: the input bag itself, read with rosbags' reader (every message copied unchanged);
the README's published convention (REP 145 covariances, ``frame_id`` ``seat``, one
prediction per grid row); and the bag's measured seat, which is the unreduced model
integrated in time (exact first-order hold) plus white sensor noise of a stated r.m.s.:
after the model has settled, the prediction (FIR convolution of the recorded inputs)
differs from it by that noise and no more.
"""

import contextlib
import io
import json

import numpy as np
import pytest
import yaml
from conftest import REPO, bag_excerpt
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from vibtx_ros.cli import main
from vibtx_ros.engine.predictor import PredictorParams, SeatPredictor, load_predictor_model

BAG = REPO / 'bags' / 'tractor'
G = 9.80665
STORE = get_typestore(Stores.ROS2_JAZZY)
SIMULATED = json.loads(yaml.safe_load((BAG / 'metadata.yaml').read_text())[
    'rosbag2_bagfile_information']['custom_data']['vibtx.simulate'])
FS = float(SIMULATED.get('fs', SIMULATED.get('rate')))  # Hz, the bag's input rate (issue 12)
# The first 30 s of the sample bag (30000 messages, several MCAP chunks and write batches):
# 25 s, 6270 rows, after the model's 4.9 s settling. The residual's r.m.s. estimates the
# noise's to 1/sqrt(2 N) = 0.9 % there (0.45 % over the whole 120 s), far inside the
# -10 %/+15 % bounds either way; a model error e fails the +15 % bound from e = 0.57 x the
# noise whatever the length, and the mean residual's 0.1 x noise bound is 8 standard errors.
EXCERPT_S = 30.0


def _messages(bag):
    """Topic -> [(log time ns, raw CDR bytes)] in bag order."""
    out = {}
    with AnyReader([bag], default_typestore=STORE) as reader:
        for conn, ns, raw in reader.messages():
            out.setdefault(conn.topic.lstrip('/'), []).append((ns, bytes(raw)))
    return out


@pytest.fixture(scope='module')
def predicted(tmp_path_factory):
    """``vibtx predict`` of the tractor sample bag's first 30 s at its rate, DC blocker off."""
    tmp = tmp_path_factory.mktemp('predict')
    bag = bag_excerpt(BAG, tmp / 'tractor', EXCERPT_S)
    out = tmp / 'tractor_predicted'
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(['predict', str(bag), '--config', 'tractor.yaml', '--out', str(out),
                     '--dc-window-s', '0', '--fs', f'{FS:g}'])
    return code, buf.getvalue(), out, bag


def test_every_input_message_is_copied_unchanged(predicted):
    code, text, out, bag = predicted
    assert code == 0, text
    src, dst = _messages(bag), _messages(out)
    assert sum(map(len, src.values())) == 4 * EXCERPT_S * FS   # 4 topics, the whole excerpt
    # tractor.yaml's outputs: seat vertical and fore-aft on one Imu, the floor on another
    assert set(dst) == set(src) | {'seat/accel_predicted', 'floor/accel_predicted'}
    for topic, msgs in src.items():
        assert dst[topic] == msgs, topic
    n_pred = len(dst['seat/accel_predicted'])
    assert text.startswith(f'wrote {out}: {sum(map(len, src.values()))} messages copied, '
                           f'{n_pred} predictions')
    with Reader(out) as r:
        types = {c.topic.lstrip('/'): c.msgtype for c in r.connections}
        assert types['seat/accel_predicted'] == types['floor/accel_predicted'] == \
            'sensor_msgs/msg/Imu'
    assert len(dst['floor/accel_predicted']) == n_pred
    assert ('outputs: seat (z), seat_fore_aft (x) on seat/accel_predicted; floor (z) on '
            'floor/accel_predicted') in text


def test_the_prediction_is_the_measured_seat_within_its_noise(predicted):
    _, _, out, _ = predicted
    seat, pred = {}, []
    with AnyReader([out], default_typestore=STORE) as reader:
        for conn, ns, raw in reader.messages():
            topic = conn.topic.lstrip('/')
            if topic not in ('seat/accel', 'seat/accel_predicted'):
                continue
            msg = reader.deserialize(raw, conn.msgtype)
            st = msg.header.stamp.sec * 10 ** 9 + msg.header.stamp.nanosec
            if topic == 'seat/accel':
                seat[st] = msg.linear_acceleration.z
                continue
            assert ns == st                                  # logged at its stamp
            assert msg.header.frame_id == 'seat'
            assert msg.orientation_covariance[0] == -1 and msg.angular_velocity_covariance[0] == -1
            # issues 26/28: z and x (the fore-aft) predicted with the stated 1-sigma
            # (0.1 m/s^2)^2, y (lateral) unpredicted (1000 m/s^2)^2
            assert list(msg.linear_acceleration_covariance) == [0.1 ** 2, 0, 0, 0, 1e6, 0,
                                                                0, 0, 0.1 ** 2]
            assert msg.linear_acceleration.y == 0 and np.isfinite(msg.linear_acceleration.x)
            # REP 145, the default include_gravity: g added to z (with the DC blocker off
            # the inputs' own gravity passes too, as it does into the measured seat)
            pred.append((st, msg.linear_acceleration.z - G))
    t_ns = np.array([s for s, _ in pred])
    fs = FS
    # one prediction per grid row of the inputs, from the first one on
    np.testing.assert_array_equal(np.diff(t_ns), np.full(len(t_ns) - 1, round(1e9 / fs)))
    assert t_ns[0] == min(seat) and len(t_ns) >= len(seat) - 32
    y = np.array([v for _, v in pred])
    measured = np.array([seat[s] for s in t_ns])
    # after the model's 1 % settling from rest, the residual is the sensor noise
    settle = SeatPredictor(load_predictor_model('tractor.yaml', ''),
                           PredictorParams(fs=fs, dc_window_s=0.0)
                           ).settling_times()['reset_s']
    noise = SIMULATED['noise_rms']
    keep = (t_ns - t_ns[0]) / 1e9 >= settle
    resid = float(np.sqrt(np.mean((y[keep] - measured[keep]) ** 2)))
    rms = float(np.std(measured[keep]))
    print(f'vibtx predict, tractor bag: residual {resid:.4f} m/s^2 r.m.s. after {settle:.1f} s '
          f'(sensor noise {noise}, seat {rms:.3f} m/s^2)')
    assert 0.9 * noise < resid < 1.15 * noise
    assert abs(np.mean(y[keep] - measured[keep])) < 0.1 * noise
