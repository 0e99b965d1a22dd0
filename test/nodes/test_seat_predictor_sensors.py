# SPDX-License-Identifier: Apache-2.0
"""
The seat_predictor process fed by raw IMUs on the front axle and the rear frame.

The prescribed-motion encoding over DDS: the node hears the full model's front-axle and
rear-frame accelerations as a REP 145 driver reports them (gravity +9.81 m/s^2 and a
0.05 m/s^2 bias on z), with tractor_axle_frame.yaml, and must publish what ``vibtx
predict``'s engine (:func:`vibtx_ros.engine.predictor.replay`) gives for the same messages, bit
for bit; its diagnostics say when it settles and how much it kept out of the exposure.
The numbers themselves (the machine's seat within 1 % r.m.s. at 200 and 500 Hz, gravity
and bias changing nothing) are proven without ROS: test/test_sensor_inputs.py.
"""

import numpy as np
import pytest

from rosutil import Imu, Probe, start_predictor
from vibtx_ros.dynamics.config import load_model
from vibtx_ros.engine.predictor import PredictorParams, SeatPredictor, replay
from vibtx_ros.sim.simulator import simulate_scenario

pytestmark = [pytest.mark.ros]
CONFIG = 'tractor_axle_frame'
FS = 200.0
G = 9.80665   # standard gravity, m/s^2
DC_WINDOW_S = 2.0   # settles in 3.6 s (20 s by default): a short stream shows the settling


@pytest.mark.slow(reason='a node process fed a simulated drive over DDS')
def test_node_from_raw_axle_and_frame_imus_is_the_engine_bit_for_bit(procs):
    # the node starts up while this process simulates the drive and replays it
    p = start_predictor(procs, '-p', f'model_config:={CONFIG}.yaml', '-p',
                        f'fs:={FS}', '-p', 'max_latency_s:=5.0', '-p',
                        'input_qos:=reliable', '-p', 'diagnostics_period:=0.2', '-p',
                        f'dc_window_s:={DC_WINDOW_S}')
    sc = simulate_scenario(load_model(CONFIG, reduce=False), profile_class='C', speed=2.0,
                           duration=8.0, fs=FS, seed=5, start_time=500.0,
                           gravity=9.80665, accel_bias=0.05)
    measured = {o.measured_topic.lstrip('/') for o in sc.model.outputs}   # seat, floor IMUs
    topics = {t.lstrip('/'): s for t, s in sc.topics.items() if t.lstrip('/') not in measured}
    series = {t: (Imu, s.stamps, s.values[:, 0]) for t, s in topics.items()}
    params = PredictorParams(fs=FS, dc_window_s=DC_WINDOW_S)
    t_eng, y_eng, _ = replay(load_model(CONFIG), topics, params)
    probe = Probe(reliable=True)
    try:
        assert probe.wait_matched([(t, Imu) for t in series], timeout=60), procs.stop(p)
        probe.stream(series, rate_msgs_per_s=2000)
        probe.drain()
        stream = probe.diag_status('seat_predictor: stream')
        exposure = probe.diag_status('ISO 2631-1 exposure')
        procs.stop(p)
    finally:
        probe.close()
    assert stream is not None and exposure is not None
    kv = {k.key: k.value for k in stream.values}
    assert int(kv['resets']) == 0 and kv['settling'] == 'False', kv
    assert int(kv['published']) >= len(t_eng) - 64, (kv, len(t_eng))
    start = SeatPredictor(load_model(CONFIG), params).settling_times()
    assert float(kv['excluded_s']) == pytest.approx(start['start_s'], abs=0.05)
    assert 'excluded' in exposure.message
    heard = dict(probe.seat)
    keys = [s for s in t_eng.tolist() if s in heard]
    assert len(keys) > 0.95 * len(t_eng), (len(keys), len(t_eng))
    # the node's default include_gravity (REP 145): the engine's z plus g, the same float op
    np.testing.assert_array_equal([heard[s] for s in keys], y_eng[np.isin(t_eng, keys)] + G)
