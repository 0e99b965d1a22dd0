"""
The seat_predictor process against an independent truth.

Truth: a time-domain simulation of the full, unreduced model (exact
first-order-hold discretization of the state space, no FRFs, no FIR) driven
by an ISO 8608 class C track at 2 m/s (rear wheel delayed by the wheelbase)
and, with the rear-mounted machine, random hitch forces. The node, started as
``ros2 run`` would start it, hears those inputs over DDS and must publish the
seat acceleration within 1 % (tractor) / 2 % (tractor + rear machine) r.m.s.
of the truth once its impulse responses have settled, with a_w within 1 %.
"""

import tempfile
from pathlib import Path

import numpy as np
import pytest

from rosutil import Imu, Probe, WrenchStamped, start_predictor
from vibtx_ros.dynamics.config import load_model
from vibtx_ros.signal.iso2631 import exposure_metrics
from vibtx_ros.simulate import simulate_scenario

pytestmark = [pytest.mark.ros, pytest.mark.slow]

FS = 500.0
CLS = {'sensor_msgs/msg/Imu': Imu, 'geometry_msgs/msg/WrenchStamped': WrenchStamped}


def _series(sc):
    """Topic -> (class, stamps, per-message values) as rosutil.Probe.send expects."""
    out = {}
    for topic, s in sc['topics'].items():
        if topic.lstrip('/') == 'seat/accel':
            continue
        if s.msg_type == 'sensor_msgs/msg/Imu':
            vals = s.column('linear_acceleration.z')
        else:
            vals = [tuple(row) for row in s.select(
                ('wrench.force.z', 'wrench.force.x', 'wrench.torque.y')).values]
        out[topic.lstrip('/')] = (CLS[s.msg_type], s.stamps, vals)
    return out


@pytest.mark.parametrize('config, duration, hitch, rtol, rate', [
    ('tractor', 24.0, 0.0, 0.01, 2000),
    ('rear_mounted', 34.0, 500.0, 0.02, 1200),  # 3 topics, 5 channels: a slower replay
])
def test_node_matches_time_domain_truth(procs, config, duration, hitch, rtol, rate):
    full = load_model(config, reduce=False)
    sc = simulate_scenario(full, profile_class='C', speed=2.0, duration=duration, fs=FS,
                           hitch_force_rms=hitch, hitch_torque_rms=hitch * 0.2, seed=7,
                           start_time=1000.0)
    series = _series(sc)
    probe = Probe(reliable=True)
    try:
        # Reliable inputs (as from ros2 bag play) and max_latency 5 s: the test machine
        # (2 cores, test and node in Python) may fall behind the faster-than-real-time
        # replay for a moment; that must neither drop samples nor reset the stream.
        # dc_window_s 0: the truth's ground accelerations carry no DC, and the FIR path is
        # what this compares (the DC blocker's own truth: test_seat_predictor_sensors.py)
        p = start_predictor(procs, '-p', f'model_config:={config}.yaml', '-p',
                            f'fs:={FS}', '-p', 'max_latency_s:=5.0', '-p',
                            'input_qos:=reliable', '-p', 'dc_window_s:=0.0')
        topics = [(t, c) for t, (c, _, _) in series.items()]
        assert probe.wait_matched(topics, timeout=60), procs.stop(p)
        probe.stream(series, rate_msgs_per_s=rate)
        probe.drain()  # every value heard carries its stamp: compared exactly
        n_grid = len(sc['t'])
        assert len(probe.seat) > 0.5 * n_grid, (
            f'{len(probe.seat)} of {n_grid} predictions heard', procs.stop(p)[-3000:])
        published = probe.diag_status('seat_predictor: stream')
        assert published is not None
        kv = {k.key: k.value for k in published.values}
        if int(kv['published']) < n_grid - 64 or int(kv['resets']):
            (Path(tempfile.gettempdir()) / f'seat_predictor_{config}.log').write_text(
                procs.stop(p))
        assert int(kv['published']) >= n_grid - 64, kv
        assert int(kv['resets']) == 0, kv
        log = procs.stop(p)
    finally:
        probe.close()
    got = dict(probe.seat)
    t = np.asarray(sc['t'])
    truth = np.asarray(sc['seat_true'])
    keys = np.round(t * FS).astype(np.int64)
    stamp_index = {int(round(s * FS)): v for s, v in got.items()}
    have = np.array([k in stamp_index for k in keys])
    pred = np.array([stamp_index.get(int(k), np.nan) for k in keys])
    # the FIR starts from rest when the node starts: compare after it has settled
    n_taps = int(log.split('impulse responses ')[1].split(' taps')[0])
    settled = (np.arange(len(t)) >= n_taps + 64) & have
    assert settled.sum() > 6 * FS, f'only {settled.sum()} settled samples to compare'
    err = pred[settled] - truth[settled]
    rms_truth = np.sqrt(np.mean(truth[settled] ** 2))
    rel = np.sqrt(np.mean(err ** 2)) / rms_truth
    print(f'{config}: node vs full-model simulation r.m.s. error {100 * rel:.3f} % of the seat '
          f'r.m.s. over {settled.sum() / FS:.1f} s')
    assert rel < rtol, f'{config}: r.m.s. error {100 * rel:.3f} % of the seat r.m.s.'
    aw_pred = exposure_metrics(pred[settled], FS)['a_w']
    aw_true = exposure_metrics(truth[settled], FS)['a_w']
    print(f'{config}: a_w predicted/true = {aw_pred / aw_true:.5f}')
    assert abs(aw_pred / aw_true - 1) < 0.01, (aw_pred, aw_true)
