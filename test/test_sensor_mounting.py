# SPDX-License-Identifier: Apache-2.0
"""
IMUs mounted turned, tilted or upside down: the mounting reads the upright sensor back.

Truth: the full, unreduced tractor_axle_frame model simulated from the road (exact FOH
integration). The same run is recorded by upright IMUs and by IMUs turned by known
rotations (scipy's :class:`~scipy.spatial.transform.Rotation` turns the world specific
force, gravity included, into each sensor frame, and the quaternion goes into
``orientation``). ``vibtx predict`` with the matching mounting (a direction, a sign,
``gravity: orientation``) must give the upright sensors' prediction, and both the
full model's seat, within 1 % r.m.s. after settling; the analysis of a turned seat IMU
the upright one's.
"""

from __future__ import annotations

import re
import textwrap

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from vibtx_ros import bagio
from vibtx_ros.analysis import AnalysisParams, analyze_bag
from vibtx_ros.cli import main
from vibtx_ros.dynamics.config import load_model
from vibtx_ros.sensors.layout import sensor_layout
from vibtx_ros.errors import ConfigError
from vibtx_ros.engine.predictor import PredictorParams, SeatPredictor
from vibtx_ros.sim.simulator import simulate_scenario

G = 9.80665
CONFIG = 'tractor_axle_frame'
FS = 200.0
#: The IMUs' orientations (sensor frame in the world frame): front axle turned about an
#: oblique axis, rear frame rolled and pitched, seat yawed and tilted.
TURNS = {'front_axle': Rotation.from_euler('zyx', [35.0, -20.0, 110.0], degrees=True),
         'rear_frame': Rotation.from_euler('xyz', [30.0, 15.0, 0.0], degrees=True),
         'seat': Rotation.from_euler('zxy', [90.0, 12.0, -7.0], degrees=True)}
RIGHT_ANGLES = {'front_axle': (Rotation.from_euler('x', 180.0, degrees=True),  # upside down
                               'linear_acceleration.z', -1.0),
                'rear_frame': (Rotation.from_euler('x', 90.0, degrees=True),   # on its side
                               'linear_acceleration.y', 1.0)}
CHANNELS = {'front_axle': ('front_axle/imu', 'tractor.z3'),
            'rear_frame': ('rear_frame/imu', 'tractor.R.z')}


def _up(rot: Rotation) -> list[float]:
    """Return the world vertical in the sensor frame (what the mounting projects onto)."""
    return rot.inv().apply([0.0, 0.0, 1.0]).tolist()


def _config(path, name: str, channels: dict, gravity: str | dict = 'none',
            seat: str = '') -> str:
    """Write a sensor layout of tractor_axle_frame: channel blocks, gravity (per input)."""
    inputs = []
    for inp, ch in channels.items():
        topic, dof = CHANNELS[inp]
        g = gravity.get(inp, 'none') if isinstance(gravity, dict) else gravity
        inputs.append({'name': inp, 'topic': topic, 'msg_type': 'sensor_msgs/msg/Imu',
                       'quantity': 'prescribed_acceleration', 'gravity': g,
                       'channels': [dict(ch, dof=dof)]})
    doc = {'include': f'{CONFIG}.yaml', 'name': name, 'inputs': inputs}
    text = yaml.safe_dump(doc, sort_keys=False).replace('inputs:', 'inputs: !replace', 1)
    if seat:
        text += seat
    file = path / f'{name}.yaml'
    file.write_text(text)
    return str(file)


@pytest.fixture(scope='module')
def runs(tmp_path_factory):
    """One road run of the full model, recorded by upright, turned and right-angled IMUs."""
    full = load_model(CONFIG, reduce=False)
    kw = dict(profile_class='C', speed=2.0, duration=40.0, fs=FS, seed=23, start_time=50.0,
              gravity=G, accel_bias=0.05, input_noise_rms=0.02, noise_rms=0.02)
    tmp = tmp_path_factory.mktemp('mounting')
    out = {}
    turns = {'turned': {k: r.as_quat() for k, r in TURNS.items()},
             'right': {k: r.as_quat() for k, (r, _, _) in RIGHT_ANGLES.items()},
             'upright': {}}
    for name, orientations in turns.items():
        sc = simulate_scenario(full, orientations=orientations, **kw)
        out[name] = (sc, bagio.write_topics(tmp / name, sc.topics))
    return out


def _predict(tmp_path, bag, config, tag) -> tuple[np.ndarray, np.ndarray]:
    out = tmp_path / f'pred_{tag}'
    assert main(['predict', str(bag), '--config', config, '--out', str(out),
                 '--fs', str(FS)]) == 0
    got = bagio.read_fields(out, {'seat/accel_predicted': ['linear_acceleration.z']})
    s = got['seat/accel_predicted']
    return s.stamps, s.values[:, 0] - G   # REP 145: g on z by default; the dynamic compared


@pytest.fixture(scope='module')
def upright(runs, tmp_path_factory):
    """``vibtx predict`` of the upright record (its stamps and seat) and the settling times."""
    t0, y0 = _predict(tmp_path_factory.mktemp('upright'), runs['upright'][1],
                      f'{CONFIG}.yaml', 'upright')
    return t0, y0, SeatPredictor(load_model(CONFIG), PredictorParams(fs=FS)).settling_times()


def _rel(a, b) -> float:
    return float(np.sqrt(np.mean((a - b) ** 2) / np.mean(b ** 2)))


def test_the_turned_imus_record_their_frame_and_orientation(runs):
    # What the bag holds is the rotated specific force (gravity included) and the quaternion.
    up, _ = runs['upright']
    sc, _ = runs['turned']
    for inp in ('front_axle', 'rear_frame'):
        s = sc.topics[CHANNELS[inp][0]]
        f = np.column_stack([s.column(f'linear_acceleration.{a}') for a in 'xyz'])
        q = np.column_stack([s.column(f'orientation.{a}') for a in 'xyzw'])
        np.testing.assert_allclose(q, np.broadcast_to(TURNS[inp].as_quat(), q.shape))
        world = TURNS[inp].apply(f - 0.05)  # bias on each sensor axis
        vertical = up.topics[CHANNELS[inp][0]].column('linear_acceleration.z') - 0.05
        np.testing.assert_allclose(world[:, 2], vertical, rtol=0, atol=1e-12)
        assert abs(np.mean(world[:, 2]) - G) < 0.05          # gravity is in it
        assert 0.015 < np.std(world[:, 0]) < 0.025           # horizontal noise of 0.02


def test_vibtx_predict_from_turned_imus_equals_the_upright_prediction(tmp_path, runs, upright):
    up_sc, _ = runs['upright']
    t0, y0, settle = upright
    ok = t0 >= up_sc.t[0] + settle['start_s']
    truth = up_sc.seat_true[np.round((t0[ok] - up_sc.t[0]) * FS).astype(int)]
    assert ok.sum() > 10 * FS and _rel(y0[ok], truth) < 0.01
    _, bag = runs['turned']
    errors = {}
    for gravity in ('none', 'orientation'):
        chans = {k: {'field': 'linear_acceleration', 'direction': _up(TURNS[k])}
                 for k in CHANNELS}
        cfg = _config(tmp_path, f'turned_{gravity}', chans, gravity)
        t, y = _predict(tmp_path, bag, cfg, gravity)
        np.testing.assert_array_equal(t, t0)
        errors[gravity] = (_rel(y[ok], y0[ok]), _rel(y[ok], truth))
    _, bag = runs['right']
    chans = {k: {'field': f, 'scale': s} for k, (_, f, s) in RIGHT_ANGLES.items()}
    t, y = _predict(tmp_path, bag, _config(tmp_path, 'right', chans), 'right')
    errors['sign'] = (_rel(y[ok], y0[ok]), _rel(y[ok], truth))
    t, y = _predict(tmp_path, bag, _config(tmp_path, 'right_g', chans, 'orientation'), 'rg')
    errors['sign, gravity: orientation'] = (_rel(y[ok], y0[ok]), _rel(y[ok], truth))
    for case, (vs_upright, vs_truth) in errors.items():
        print(f'vibtx predict, turned IMUs ({case}): r.m.s. difference {100 * vs_upright:.2e} '
              f"% of the upright prediction, {100 * vs_truth:.3f} % of the full model's "
              f'seat over {ok.sum() / FS:.1f} s')
        assert vs_upright < 0.01 and vs_truth < 0.01, (case, vs_upright, vs_truth)


def test_gravity_from_the_orientation_follows_a_tilting_imu(tmp_path, runs, upright):
    # The rear-frame IMU's mount tilts slowly (+-8 deg at 0.25 Hz about x, as on a flexing
    # bracket): the share of gravity along its axis changes by g (1 - cos 8 deg) = 0.095
    # m/s^2 at 0.5 Hz, inside the band the DC blocker passes. The quaternion's vertical
    # takes gravity out at every sample; what is left is the vertical acceleration times
    # the tilt's cosine.
    up_sc, _ = runs['upright']
    t0, y0, settle = upright
    tilt = np.radians(8.0) * np.sin(2 * np.pi * 0.25 * up_sc.t)
    rot = Rotation.from_rotvec(np.column_stack([tilt, 0 * tilt, 0 * tilt]))
    rear = up_sc.topics['rear_frame/imu']
    world = np.column_stack([0 * tilt, 0 * tilt, rear.column('linear_acceleration.z')])
    fields = [*(f'linear_acceleration.{a}' for a in 'xyz'),
              *(f'orientation.{a}' for a in 'xyzw'), 'orientation_covariance[0]']
    values = np.column_stack([rot.inv().apply(world), rot.as_quat(), 0 * tilt])
    topics = dict(up_sc.topics)
    topics['rear_frame/imu'] = bagio.StampedSeries('rear_frame/imu', rear.msg_type, fields,
                                                   rear.stamps, values)
    bag = bagio.write_topics(tmp_path / 'tilting', topics)
    ok = t0 >= t0[0] + settle['start_s']
    errors = {}
    for gravity in ('none', 'orientation'):
        chans = {'front_axle': {'field': 'linear_acceleration.z'},
                 'rear_frame': {'field': 'linear_acceleration', 'direction': [0, 0, 1]}}
        # the upright front IMU fills no orientation: gravity from the rear one's only
        cfg = _config(tmp_path, f'tilting_{gravity}', chans, {'rear_frame': gravity})
        _, y = _predict(tmp_path, bag, cfg, f'tilt_{gravity}')
        errors[gravity] = _rel(y[ok], y0[ok])
    print(f'rear IMU tilting +-8 deg at 0.25 Hz: r.m.s. difference to the upright prediction '
          f'{100 * errors["none"]:.2f} % with the DC blocker alone, '
          f'{100 * errors["orientation"]:.3f} % with gravity: orientation')
    assert errors['orientation'] < 0.01 and errors['none'] > 3 * errors['orientation']


def test_the_analysis_of_a_turned_seat_imu_is_the_upright_ones(tmp_path, runs):
    # Inputs and measured seat through the same mounting: the same FRF estimates and
    # exposure as the upright record, to rounding (the DC blocker takes the bias).
    seat = textwrap.dedent(f"""
        output: {{name: seat, dof: tractor.z1, topic: seat/accel_predicted,
                 measured_topic: seat/accel, field: linear_acceleration,
                 direction: {_up(TURNS['seat'])}, gravity: orientation}}
        """)
    chans = {k: {'field': 'linear_acceleration', 'direction': _up(TURNS[k])} for k in CHANNELS}
    cfg = _config(tmp_path, 'turned_seat', chans, 'orientation', seat)
    model = load_model(cfg)
    assert sensor_layout(model).output(model.output).prediction_field == 'linear_acceleration.z'
    params = AnalysisParams(segment_s=8.0)
    got = analyze_bag(runs['turned'][1], model, params=params)
    ref = analyze_bag(runs['upright'][1], load_model(CONFIG), params=params)
    for a, b in zip(got.channels, ref.channels, strict=True):
        np.testing.assert_allclose(a.H, b.H, rtol=1e-7, atol=1e-9 * np.abs(b.H).max())
        np.testing.assert_allclose(a.coherence, b.coherence, rtol=0, atol=1e-7)
    for key in ('a_w', 'vdv'):
        assert getattr(got.exposure.measured, key) == pytest.approx(
            getattr(ref.exposure.measured, key), rel=1e-6)
    assert got.time.rel_rms_error == pytest.approx(ref.time.rel_rms_error, rel=1e-5)


def _readme_example(path) -> str:
    """Write the README's mounting example config to ``path``; return its path."""
    from conftest import REPO

    text = (REPO / 'README.md').read_text()
    block = text[text.index('*Mounting*'):].split('```yaml\n', 1)[1].split('```', 1)[0]
    file = path / 'tractor_axle_frame_mounted.yaml'
    file.write_text(block)
    return str(file)


def test_vibtx_simulate_records_the_readme_mounting_and_predict_reads_it(tmp_path, capsys):
    # The README's example through the CLI: the mounted config is recorded by IMUs turned so
    # that what they read is vertical (upside down; rolled 45 deg, with its quaternion), and
    # --orientation turns the seat IMU explicitly; predict reads the inputs back: the seat
    # of the full model within 1 % after settling.
    cfg = _readme_example(tmp_path)
    bag = tmp_path / 'sim'
    q = TURNS['seat'].as_quat()
    assert main(['simulate', cfg, '--out', str(bag), '--sensors', 'realistic', '--duration',
                 '40', '--start-time', '10', '--orientation',
                 'seat=' + ','.join(f'{v:.17g}' for v in q)]) == 0
    data = bagio.read_fields(bag, {'front_axle/imu': ['linear_acceleration.z'],
                                   'rear_frame/imu': ['linear_acceleration.y',
                                                      'linear_acceleration.z',
                                                      'orientation.x', 'orientation.w'],
                                   'seat/accel': ['orientation.x', 'orientation.w']})
    assert np.mean(data['front_axle/imu'].column('linear_acceleration.z')) < -9.0  # upside down
    rear = data['rear_frame/imu']
    np.testing.assert_allclose(np.mean(rear.column('linear_acceleration.y')),
                               np.mean(rear.column('linear_acceleration.z')), atol=0.01)
    turned = Rotation.from_quat(np.column_stack([rear.column('orientation.x'),
                                                 np.zeros((len(rear), 2)),
                                                 rear.column('orientation.w')]))
    np.testing.assert_allclose(turned.as_rotvec()[:, 0], np.radians(45.0), rtol=1e-12)
    np.testing.assert_allclose(data['seat/accel'].column('orientation.w'), q[3])
    out = tmp_path / 'pred'
    assert main(['predict', str(bag), '--config', cfg, '--out', str(out), '--fs', '200']) == 0
    pred = bagio.read_fields(out, {'seat/accel_predicted': ['linear_acceleration.z']})
    t, y = pred['seat/accel_predicted'].stamps, pred['seat/accel_predicted'].values[:, 0] - G
    start = SeatPredictor(load_model(cfg), PredictorParams(fs=200.0)).settling_times()
    ok = t >= t[0] + start['start_s']
    sim = load_model(cfg, reduce=False)
    truth = simulate_scenario(sim, fs=200.0, duration=40.0, start_time=10.0, gravity=G,
                              accel_bias=0.05, input_noise_rms=0.02).seat_true
    rel = _rel(y[ok], truth[np.round((t[ok] - 10.0) * 200.0).astype(int)])
    assert ok.sum() > 2000 and rel < 0.01, rel
    capsys.readouterr()
    assert main(['dofs', cfg]) == 0
    text = capsys.readouterr().out
    with capsys.disabled():
        print(f"README mounting example: r.m.s. error {100 * rel:.3f} % of the full model's "
              'seat')
    assert 'reads linear_acceleration, projected onto the unit direction (0.0000, 0.7071, ' \
           '0.7071) of the sensor frame, minus g = 9.80665 m/s^2' in text
    assert 'reads linear_acceleration.z, times -1' in text


def _one_line(capsys, *args) -> str:
    assert main(list(args)) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


def test_gravity_orientation_without_an_orientation_is_one_line_exit_2(tmp_path, runs,
                                                                      capsys):
    # The upright IMUs say they have no orientation (REP 145: covariance[0] = -1): refused,
    # named with the first stamp, nothing written; vibtx analyze likewise.
    up_sc, bag = runs['upright']
    cfg = _config(tmp_path, 'needs_q', {k: {'field': 'linear_acceleration.z'}
                                        for k in CHANNELS}, 'orientation')
    line = _one_line(capsys, 'predict', str(bag), '--config', cfg, '--out',
                     str(tmp_path / 'p'))
    first = f'{up_sc.t[0]:.9f}'
    assert re.search(rf"topic 'front_axle/imu': orientation_covariance\[0\] = -1 \(REP 145: no "
                     rf"orientation estimate\) at stamp {first} s \(8000 of 8000 messages\)",
                     line), line
    assert not (tmp_path / 'p').exists()
    line = _one_line(capsys, 'analyze', str(bag), '--config', cfg, '--report',
                     str(tmp_path / 'a'), '--no-plots')
    assert 'front_axle/imu' in line and f'-1 (REP 145: no orientation estimate) at stamp ' \
        f'{first} s' in line, line


def _imu(t_ns: int, z: float, quat, cov0: float = 0.0) -> dict:
    """Return an Imu message as Foxglove's encoder takes it."""
    x, y, qz, w = quat
    return {'header': {'stamp': {'sec': t_ns // 10**9, 'nanosec': t_ns % 10**9},
                       'frame_id': 'imu'},
            'orientation': {'x': x, 'y': y, 'z': qz, 'w': w},
            'orientation_covariance': [cov0] + [0.0] * 8,
            'angular_velocity': {'x': 0.0, 'y': 0.0, 'z': 0.0},
            'angular_velocity_covariance': [0.0] * 9,
            'linear_acceleration': {'x': 0.0, 'y': 0.0, 'z': z},
            'linear_acceleration_covariance': [0.0] * 9}


@pytest.mark.parametrize('quat, why', [((0.0, 0.0, 0.0, 0.0), 'has zero norm'),
                                       ((float('nan'), 0.0, 0.0, 1.0), 'is not finite')])
def test_a_bad_quaternion_in_a_foxglove_bag_is_named_with_its_stamp(tmp_path, capsys, quat,
                                                                    why):
    # Written by Foxglove's mcap writer and CDR encoder (independent of ours): a driver that
    # loses its orientation estimate for messages 300..309 of the rear frame IMU.
    from mcap.writer import Writer
    from mcap_ros2._dynamic import serialize_dynamic
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    text, _ = ts.generate_msgdef('sensor_msgs/msg/Imu', ros_version=2)
    encode = serialize_dynamic('sensor_msgs/msg/Imu', text)['sensor_msgs/msg/Imu']
    path = tmp_path / 'driver.mcap'
    level = (0.0, 0.0, 0.0, 1.0)
    with path.open('wb') as fh:
        w = Writer(fh)
        w.start('ros2', 'foxglove test')
        sid = w.register_schema('sensor_msgs/msg/Imu', 'ros2msg', text.encode())
        cids = [w.register_channel(t, 'cdr', sid, {}) for t in ('front_axle/imu',
                                                               'rear_frame/imu')]
        for i in range(2000):
            t = 7 * 10**9 + i * 5 * 10**6
            for c, cid in enumerate(cids):
                q = quat if c == 1 and 300 <= i < 310 else level
                w.add_message(cid, t, encode(_imu(t, G + 0.1 * np.sin(i / 9), q)), t)
        w.finish()
    cfg = _config(tmp_path, 'gq', {k: {'field': 'linear_acceleration.z'} for k in CHANNELS},
                  'orientation')
    line = _one_line(capsys, 'predict', str(path), '--config', cfg, '--out',
                     str(tmp_path / 'p'))
    assert re.search(rf"topic 'rear_frame/imu': orientation quaternion {why} at stamp "
                     r"8\.500000000 s \(10 of 2000 messages\)", line), line


@pytest.mark.parametrize('text, message', [
    ('{field: linear_acceleration, direction: [0, 0, 0], dof: tractor.z3}',
     r'needs_q\.yaml:\d+: inputs\[0\]\.channels\[0\]: direction \[0\.0, 0\.0, 0\.0\] .* '
     r'must be a finite non-zero 3-vector'),
    ('{field: linear_acceleration, direction: [0, .nan, 1], dof: tractor.z3}',
     r'direction\[1\]: nan is not a finite number'),
    ('{field: linear_accel, direction: [0, 0, 1], dof: tractor.z3}',
     r"Imu has no field 'linear_accel\.x'"),
    ('{field: linear_acceleration.z, scale: 0, dof: tractor.z3}', r'scale 0\.0 .* non-zero'),
    ('{field: angular_velocity.z, dof: tractor.z3}',
     r"'angular_velocity\.z' is not an accelerometer field"),
])
def test_bad_mountings_are_refused_with_their_line(tmp_path, text, message, capsys):
    path = tmp_path / 'needs_q.yaml'
    path.write_text(textwrap.dedent(f"""\
        include: {CONFIG}.yaml
        name: needs_q
        inputs: !replace
          - name: front_axle
            topic: front_axle/imu
            msg_type: sensor_msgs/msg/Imu
            quantity: prescribed_acceleration
            gravity: {'orientation' if 'angular' in text else 'none'}
            channels: [{text}]
          - {{name: rear_frame, topic: rear_frame/imu, msg_type: sensor_msgs/msg/Imu,
              quantity: prescribed_acceleration,
              channels: [{{field: linear_acceleration.z, dof: tractor.R.z}}]}}
        """))
    with pytest.raises(ConfigError, match=message):
        sensor_layout(load_model(path))  # the physics loads; its sensor layout refuses
    assert re.search(message, _one_line(capsys, 'dofs', str(path)))


def test_gravity_orientation_needs_an_imu(tmp_path):
    path = tmp_path / 'pins.yaml'
    path.write_text(textwrap.dedent("""\
        include: rear_mounted_sensors.yaml
        name: pins
        inputs:
          - {name: pin_left, gravity: orientation}
        """))
    with pytest.raises(ConfigError, match=r'pins\.yaml:\d+: inputs\[2\]\.channels\[0\]: '
                                          r'gravity: orientation needs sensor_msgs/msg/Imu '
                                          r'\(its orientation quaternion\), not '
                                          r'geometry_msgs/msg/WrenchStamped'):
        sensor_layout(load_model(path))
