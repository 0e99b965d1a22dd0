"""
The seat_predictor process fed by raw IMUs on the front axle and the rear frame.

Truth: the full model simulated from the road; the node hears its own front-axle
and rear-frame accelerations as a REP 145 driver reports them (gravity +9.81 m/s^2
and a 0.05 m/s^2 bias on z) over DDS, with tractor_axle_frame.yaml, and must
publish the seat acceleration within 1 % r.m.s. of the truth after its settling
window, at 200 and 500 Hz; its diagnostics say when it settles and how much it
kept out of the exposure.
"""

import numpy as np
import pytest

from rosutil import Imu, Probe, start_predictor
from vibtx_ros.dynamics.config import load_model
from vibtx_ros.predictor import PredictorParams, SeatPredictor
from vibtx_ros.simulate import simulate_scenario

pytestmark = [pytest.mark.ros, pytest.mark.slow]
CONFIG = 'tractor_axle_frame'


@pytest.mark.parametrize('fs', [200.0, 500.0])
def test_node_from_raw_axle_and_frame_imus_matches_the_machine(procs, fs):
    sc = simulate_scenario(load_model(CONFIG, reduce=False), profile_class='C', speed=2.0,
                           duration=30.0, fs=fs, seed=5, start_time=500.0,
                           gravity=9.80665, accel_bias=0.05)
    series = {t.lstrip('/'): (Imu, s.stamps, s.values[:, 0]) for t, s in sc['topics'].items()
              if t.lstrip('/') != 'seat/accel'}
    probe = Probe(reliable=True)
    try:
        p = start_predictor(procs, '-p', f'model_config:={CONFIG}.yaml', '-p',
                            f'fs:={fs}', '-p', 'max_latency_s:=5.0', '-p',
                            'input_qos:=reliable', '-p', 'diagnostics_period:=0.2')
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
    assert int(kv['published']) >= len(sc['t']) - 64, kv  # the test's receiver may miss some
    start = SeatPredictor(load_model(CONFIG), PredictorParams(fs=fs)).settling_times()
    assert float(kv['excluded_s']) == pytest.approx(start['start_s'], abs=0.05)
    assert 'excluded' in exposure.message
    t0 = float(sc['t'][0])
    got = {int(round((s - t0) * fs)): v for s, v in probe.seat}
    keys = np.array(sorted(k for k in got if k >= int(np.ceil(start['start_s'] * fs))))
    assert keys.size > 2 * fs, f'{keys.size} settled predictions heard'
    pred = np.array([got[k] for k in keys])
    truth = np.asarray(sc['seat_true'])[keys]
    rel = np.sqrt(np.mean((pred - truth) ** 2) / np.mean(truth ** 2))
    print(f'node over DDS, raw axle + frame IMUs at {fs:g} Hz: r.m.s. error {100 * rel:.3f} % '
          f'of the seat over {keys.size / fs:.1f} s')
    assert rel < 0.01, rel
