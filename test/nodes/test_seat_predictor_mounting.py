# SPDX-License-Identifier: Apache-2.0
"""
The seat_predictor process with turned IMUs, bad orientations and bad prescribed configs.

Truth: the full tractor_axle_frame model simulated from the road, recorded by IMUs
turned by known rotations (scipy), gravity and the quaternion included. Over DDS, with
a direction mounting and ``gravity: orientation``, the node must publish what ``vibtx
predict``'s engine gives for the same messages (bit for bit; that the engine's answer is
the upright sensors' prediction and the machine's seat within 1 % r.m.s. is proven without
ROS: test/test_sensor_mounting.py); a message whose orientation is unusable is
an ERROR naming the input, feeds nothing, and the node keeps running. A config that
prescribes a DoF that does not exist, a ground DoF, or one DoF twice ends the node with
one line, exit 2, as any bad config does.
"""

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from rosutil import Imu, Probe, start_predictor
from vibtx_ros.dynamics.config import load_model
from vibtx_ros.errors import VibtxError
from vibtx_ros.engine.predictor import PredictorParams, load_predictor_model, replay
from vibtx_ros.sim.simulator import simulate_scenario

pytestmark = [pytest.mark.ros]
CONFIG = 'tractor_axle_frame'
FS = 200.0
G = 9.80665   # standard gravity, m/s^2
DC_WINDOW_S = 2.0   # the DC blocker settles in 3.6 s (20 s by default): a short stream
TURNS = {'front_axle': Rotation.from_euler('zyx', [35.0, -20.0, 110.0], degrees=True),
         'rear_frame': Rotation.from_euler('xyz', [30.0, 15.0, 0.0], degrees=True)}
DOFS = {'front_axle': 'tractor.z3', 'rear_frame': 'tractor.R.z'}
FIELDS = ['linear_acceleration.x', 'linear_acceleration.y', 'linear_acceleration.z',
          'orientation.x', 'orientation.y', 'orientation.z', 'orientation.w']


def _layout(path, name, inputs) -> str:
    doc = {'include': f'{CONFIG}.yaml', 'name': name, 'inputs': inputs}
    text = yaml.safe_dump(doc, sort_keys=False).replace('inputs:', 'inputs: !replace', 1)
    file = path / f'{name}.yaml'
    file.write_text(text)
    return str(file)


def _imu(name, dof, **channel):
    return {'name': name, 'topic': f'{name}/imu', 'msg_type': 'sensor_msgs/msg/Imu',
            'quantity': 'prescribed_acceleration', **channel.pop('input', {}),
            'channels': [dict(channel, dof=dof)]}


@pytest.mark.slow(reason='a node process fed turned IMUs over DDS')
def test_node_from_turned_imus_with_gravity_from_the_orientation(procs, tmp_path):
    cfg = _layout(tmp_path, 'turned', [
        _imu(k, DOFS[k], field='linear_acceleration',
             direction=TURNS[k].inv().apply([0.0, 0.0, 1.0]).tolist(),
             input={'gravity': 'orientation'}) for k in TURNS])
    # the node starts up while this process simulates, builds the messages and replays them
    p = start_predictor(procs, '-p', f'model_config:={cfg}', '-p', f'fs:={FS}', '-p',
                        'max_latency_s:=5.0', '-p', 'input_qos:=reliable', '-p',
                        'diagnostics_period:=0.2', '-p', f'dc_window_s:={DC_WINDOW_S}')
    full = load_model(CONFIG, reduce=False)
    kw = dict(profile_class='C', speed=2.0, duration=6.0, fs=FS, seed=5, start_time=500.0,
              gravity=9.80665, accel_bias=0.05, input_noise_rms=0.02)
    turned = simulate_scenario(full, orientations={k: r.as_quat() for k, r in TURNS.items()},
                               **kw)
    topics = {f'{k}/imu': turned.topics[f'{k}/imu'] for k in TURNS}
    series = {t: (Imu, s.stamps, [dict(zip(FIELDS, row, strict=True))
                                  for row in s.select(FIELDS).values.tolist()])
              for t, s in topics.items()}
    # the engine's answer: the same messages through vibtx predict's replay
    model = load_model(cfg)
    t_eng, y_eng, _ = replay(model, topics, PredictorParams(fs=FS, dc_window_s=DC_WINDOW_S))
    probe = Probe(reliable=True)
    try:
        assert probe.wait_matched([(t, Imu) for t in series], timeout=60), procs.stop(p)
        probe.stream(series, rate_msgs_per_s=2000)
        probe.drain()
        heard = dict(probe.seat)
        before = probe.diag_status('seat_predictor: input front_axle')
        # the driver loses its orientation: 40 messages with a zero quaternion (rclpy's
        # default is the identity: w set to 0) while the rear IMU keeps going; nothing of
        # them is fed, the node says so and keeps running
        t_end = float(turned.t[-1])
        bad = {'front_axle/imu': (Imu, t_end + (1 + np.arange(40)) / FS,
                                  [{'linear_acceleration.z': 9.8, 'orientation.w': 0.0}] * 40),
               'rear_frame/imu': series['rear_frame/imu'][:1] + (
                   t_end + (1 + np.arange(40)) / FS, series['rear_frame/imu'][2][-40:])}
        probe.diagnostics.clear()
        probe.stream(bad, rate_msgs_per_s=400)
        def refused():
            st = probe.diag_status('seat_predictor: input front_axle')
            # wait for all 40: the status turns ERROR at the first, the rest may follow
            done = st is not None and 'refused' in st.message and any(
                k.key == 'bad_orientation' and k.value == '40' for k in st.values)
            return done and st
        assert probe.spin_until(refused, timeout=10)
        error = refused()
        alive = p.poll() is None
        out = procs.stop(p)
    finally:
        probe.close()
    assert alive, out
    assert error.level == b'\x02'  # ERROR
    assert 'orientation quaternion has zero norm' in error.message, error.message
    assert 'refused for their orientation' in error.message
    kv = {k.key: k.value for k in error.values}
    kb = {k.key: k.value for k in before.values}
    assert kv['received'] == kb['received'] == str(len(series['front_axle/imu'][1])), (kv, kb)
    assert int(kv['bad_orientation']) == 40
    assert 'front_axle' in out and 'zero norm at stamp' in out
    keys = [s for s in t_eng.tolist() if s in heard]
    assert len(keys) > 0.95 * len(t_eng), (len(keys), len(t_eng))
    # the node's default include_gravity (REP 145): the engine's z plus g, the same float op
    np.testing.assert_array_equal([heard[s] for s in keys], y_eng[np.isin(t_eng, keys)] + G)


BAD = {
    'missing': ({'field': 'linear_acceleration.z', 'dof': 'tractor.Q.z'},
                "inputs[0].channels[0].dof: 'tractor.Q.z' is not a DoF of the coupled model"),
    'ground': ({'field': 'linear_acceleration.z', 'dof': 'tractor.zF'},
               "inputs[0].channels[0].dof: 'tractor.zF' is a ground DoF"),
    'twice': ({'field': 'linear_acceleration.z', 'dof': 'tractor.R.z'},
              "inputs[1].channels[0].dof: 'tractor.R.z' is prescribed by inputs[0] (s0) "
              'already'),
}


def test_bad_prescribed_configs_end_the_node_with_one_line(procs, tmp_path):
    """
    Each config's one-line error from the predictor's loader; one node process ends with it.

    The node prints its loader's ConfigError as one line and exits 2 whatever the config's
    fault: the process run for one case ('twice'), the words for every case in this process
    (:func:`vibtx_ros.engine.predictor.load_predictor_model`, what the node calls).
    """
    files = {}
    for case, (channel, _) in BAD.items():
        inputs = [_imu('s0', channel['dof'], field=channel['field']),
                  _imu('s1', 'tractor.R.z', field='linear_acceleration.z')]
        files[case] = _layout(tmp_path, case, inputs)
    p = start_predictor(procs, '-p', f"model_config:={files['twice']}")
    for case, file in files.items():
        with pytest.raises(VibtxError) as err:
            load_predictor_model(file)
        text = str(err.value)
        assert '\n' not in text and f'{case}.yaml:' in text, (case, text)
        assert BAD[case][1] in text, (case, text)
    out = p.communicate(timeout=120)[0]
    lines = [x for x in out.strip().splitlines() if x.strip()]
    assert p.returncode == 2, out
    # what it was building (the first log line, before the engine's imports), then the error
    assert len(lines) == 2, lines
    assert '[INFO]' in lines[0] and 'building the model' in lines[0], lines
    assert 'twice.yaml' in lines[0], lines
    assert lines[1].startswith('[SeatPredictorNode] error: ') and 'twice.yaml:' in lines[1]
    assert BAD['twice'][1] in lines[1], lines[1]
