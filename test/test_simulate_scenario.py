# SPDX-License-Identifier: Apache-2.0
"""
vibtx_ros.sim.simulator.simulate_scenario: field tests over ISO 8608 tracks.

The independent truth: the track is a sum of cosines, so after the warm-up
the seat acceleration is the sum of the same cosines through the model's
displacement transmissibilities (``MatrixModel.frf_to_output``), each wheel
delayed by its distance behind the front axle over the speed.
"""

import dataclasses

import numpy as np
import pytest

from vibtx_ros.dynamics.config import load_model
from vibtx_ros.errors import ConfigError, ModelError
from vibtx_ros.settings import SettingError
from vibtx_ros.sim.excitation import wheel_offsets
from vibtx_ros.sim.simulated_model import perturbed_model
from vibtx_ros.sim.simulator import simulate_scenario


@pytest.fixture(scope='module')
def tractor():
    return load_model('tractor', reduce=False)


def _frf_truth(res, model):
    """Steady-state seat acceleration synthesized in the frequency domain."""
    prof, par = res.profile, res.params
    v = par['speed']
    k = 2 * np.pi * prof.n_cpm
    w = k * v
    chans = [c.name for c in model.channels if c.quantity == 'ground_acceleration']
    T = model.frf_to_output(w / (2 * np.pi), chans)  # (n_freq, n_wheels)
    t = res.t - par['track_origin_time']
    total = np.zeros(k.size, dtype=complex)
    for j, name in enumerate(chans):
        d = par['offsets'][name]
        total += T[:, j] * prof.amplitude_m * np.exp(1j * (prof.phase_rad - k * d))
    phasor = -(w ** 2) * total
    out = np.empty(t.size)
    for a in range(0, t.size, 500):
        out[a:a + 500] = (np.exp(1j * np.multiply.outer(t[a:a + 500], w)) @ phasor).real
    return out


def test_seat_equals_frequency_domain_synthesis(tractor):
    res = simulate_scenario(tractor, profile_class='C', speed=2.0, duration=6.0, fs=200.0,
                            warmup=25.0, seed=4)
    want = _frf_truth(res, tractor)
    rms = np.sqrt(np.mean(want ** 2))
    err = np.sqrt(np.mean((res.seat_true - want) ** 2))
    assert err < 3e-4 * rms  # first-order hold at 800 Hz internal rate, content to 20 Hz
    np.testing.assert_array_equal(res.seat, res.seat_true)  # no noise asked
    with pytest.raises(dataclasses.FrozenInstanceError):  # a result, not a scratch dict
        res.seat = None


def test_rear_wheel_sees_the_front_track_delayed(tractor):
    rate, speed = 500.0, 2.0
    res = simulate_scenario(tractor, speed=speed, duration=4.0, fs=rate, warmup=2.0)
    wheelbase = res.params['offsets']['rear_wheel']
    assert wheelbase == pytest.approx(1.68 + 1.16, abs=1e-12)  # x_front_axle - x_rear_axle
    lag = int(round(wheelbase / speed * rate))  # 1.42 s = 710 samples
    front, rear = res.inputs['front_wheel'], res.inputs['rear_wheel']
    np.testing.assert_allclose(rear[lag:], front[:-lag], rtol=0,
                               atol=1e-9 * np.abs(front).max())
    g = res.ground['front_wheel']
    np.testing.assert_array_equal(g['d2z'], front)  # measured = ground acceleration
    # and it is the profile's exact second derivative at the wheel, times v^2
    x = speed * (res.t - res.params['track_origin_time'])
    np.testing.assert_allclose(front, speed ** 2 * res.profile.d2z(x), rtol=1e-10,
                               atol=1e-12)
    s = res.topics['rear_wheel/accel']
    assert s.msg_type == 'sensor_msgs/msg/Imu' and s.fields == ('linear_acceleration.z',)
    np.testing.assert_array_equal(s.values[:, 0], rear)
    np.testing.assert_allclose(np.diff(s.stamps), 1 / rate, rtol=1e-9)
    assert s.frame_id == 'rear_wheel_link' and 'seat/accel' in res.topics
    # the front axle is at x = 0 at the first stamp, whatever the warm-up
    longer = simulate_scenario(tractor, speed=speed, duration=4.0, fs=rate, warmup=3.0)
    np.testing.assert_allclose(longer.inputs['front_wheel'], front, rtol=0,
                               atol=1e-9 * np.abs(front).max())


def test_seed_noise_and_gravity(tractor):
    kw = {'duration': 8.0, 'fs': 250.0, 'warmup': 2.0}
    a = simulate_scenario(tractor, seed=1, noise_rms=0.05, gravity=9.80665, **kw)
    b = simulate_scenario(tractor, seed=1, noise_rms=0.05, gravity=9.80665, **kw)
    c = simulate_scenario(tractor, seed=2, **kw)
    np.testing.assert_array_equal(a.seat, b.seat)
    assert np.abs(a.seat_true - c.seat_true).max() > 0.1
    noise = a.seat - a.seat_true - 9.80665
    assert np.std(noise) == pytest.approx(0.05, rel=0.05)  # 2000 samples: ~1.6 % spread
    assert abs(np.mean(noise)) < 4 * 0.05 / np.sqrt(noise.size)
    np.testing.assert_allclose(a.inputs['front_wheel'] - 9.80665,
                               a.ground['front_wheel']['d2z'], rtol=0, atol=1e-12)


def test_perturbation_rebuilds_the_model(tractor):
    m = perturbed_model(tractor, {'seat_damping': 1.5, 'tractor.k2': 0.9})
    p0, p1 = tractor.config, m.config
    c1 = p0['substructures']['tractor']['params']['c1']
    assert p1['substructures']['tractor']['params']['c1'] == pytest.approx(1.5 * c1)
    assert p1['substructures']['tractor']['params']['k2'] == pytest.approx(
        0.9 * p0['substructures']['tractor']['params']['k2'])
    i = m.system.index('tractor.z1')[0]
    dC = np.asarray(m.system.C) - np.asarray(tractor.system.C)
    assert dC[i, i] == pytest.approx(0.5 * c1, rel=1e-12)  # c1 acts on z1 - z2 + x th2
    assert m.meta['perturb'] == {'seat_damping': 1.5, 'tractor.k2': 0.9}
    assert not m.reduced
    res = simulate_scenario(tractor, perturb={'seat_damping': 1.5}, duration=6.0, fs=200.0,
                            warmup=25.0)
    want = _frf_truth(res, perturbed_model(tractor, {'seat_damping': 1.5}))
    assert np.sqrt(np.mean((res.seat_true - want) ** 2)) < 3e-4 * np.std(want)
    with pytest.raises(ConfigError, match="perturb 'seat_colour'.*unknown parameter"):
        perturbed_model(tractor, {'seat_colour': 2.0})
    with pytest.raises(ModelError, match='must be finite and > 0'):
        perturbed_model(tractor, {'c1': -1.0})
    with pytest.raises(SettingError, match=r'speed=0.0: is outside 0.01\.\.100 m/s'):
        simulate_scenario(tractor, speed=0.0)


def test_hitch_forces_and_trailer_offset():
    rear = load_model('rear_mounted', reduce=True)
    res = simulate_scenario(rear, duration=4.0, fs=200.0, warmup=2.0, hitch_force_rms=800.0,
                            hitch_torque_rms=50.0, seed=5)
    f = res.inputs
    assert np.sqrt(np.mean(f['hitch:wrench.force.z'] ** 2)) == pytest.approx(800.0, rel=1e-9)
    assert np.sqrt(np.mean(f['hitch:wrench.torque.y'] ** 2)) == pytest.approx(50.0, rel=1e-9)
    # independent channels: |r| of 4 s of 0.5-30 Hz noise has a spread ~ 1/sqrt(2 B T) = 0.065
    assert np.abs(np.corrcoef(f['hitch:wrench.force.z'], f['hitch:wrench.force.x'])[0, 1]) \
        < 0.3
    s = res.topics['hitch/wrench']
    assert s.msg_type == 'geometry_msgs/msg/WrenchStamped' and s.values.shape == (800, 3)
    assert s.fields == ('wrench.force.z', 'wrench.force.x', 'wrench.torque.y')
    trailed = load_model('trailed', reduce=True)
    offs = wheel_offsets(trailed)
    # front axle 1.68 m ahead of the CoG, hitch point P 1.41 m behind, axle 4.20 m behind P
    assert offs['trailer_wheel'] == pytest.approx(1.68 + 1.41 + 4.20, abs=1e-12)
