# SPDX-License-Identifier: Apache-2.0
"""
vibtx_ros.sim.time_integration: exact time-domain simulation against analytic solutions and scipy.

Truths: closed-form SDOF base-excitation steady state (|T| and phase) and free
decay; ``scipy.signal.lsim`` on a quarter car written out by hand here; the
frequency-domain solution ``(K - w^2 M + j w C)^-1`` for a full FE model.
"""

import numpy as np
import pytest
from scipy import signal

from vibtx_ros.dynamics.model import Channel, MatrixModel, InputSpec, OutputSpec
from vibtx_ros.dynamics.system import Substructure
from vibtx_ros.errors import ModelError, SignalError
from vibtx_ros.sim.excitation import band_limited_noise
from vibtx_ros.sim.time_integration import InputSignal, simulate

M1, K1, C1 = 88.0, 16e3, 712.0   # the paper's seat, zeta = 0.3


def _ground_input(name, dof):
    return InputSpec(name, f'{name}/accel', 'sensor_msgs/msg/Imu', 'ground_acceleration',
                     (Channel(name, name, 'linear_acceleration.z', dof, 'ground_acceleration'),))


def _sdof(m=M1, k=K1, c=C1):
    K = k * np.array([[1.0, -1.0], [-1.0, 1.0]])
    C = c * np.array([[1.0, -1.0], [-1.0, 1.0]])
    sub = Substructure('q', ('q.z', 'q.zg'), np.diag([m, 0.0]), C, K)
    return MatrixModel(sub, ('q.zg',), (_ground_input('ground', 'q.zg'),),
                        OutputSpec('seat', 'q.z', 'seat/accel_predicted', 'seat/accel'), 'sdof')


MS, MU, KS, CS, KT, CT = 300.0, 40.0, 2.0e4, 1500.0, 2.0e5, 100.0


def _quarter_car():
    K = np.array([[KS, -KS, 0.0], [-KS, KS + KT, -KT], [0.0, -KT, KT]])
    C = np.array([[CS, -CS, 0.0], [-CS, CS + CT, -CT], [0.0, -CT, CT]])
    sub = Substructure('car', ('car.zs', 'car.zu', 'car.zr'), np.diag([MS, MU, 0.0]), C, K)
    force = InputSpec('push', 'push/wrench', 'geometry_msgs/msg/WrenchStamped', 'force',
                      (Channel('push', 'push', 'wrench.force.z', 'car.zs', 'force'),))
    return MatrixModel(sub, ('car.zr',), (_ground_input('road', 'car.zr'), force),
                        OutputSpec('seat', 'car.zs', 'seat/accel_predicted', 'seat/accel'),
                        'quarter_car')


def _sine(amp, w, phase=0.0):
    return InputSignal.ground(lambda t: amp * np.sin(w * t + phase),
                              lambda t: amp * w * np.cos(w * t + phase),
                              lambda t: -amp * w * w * np.sin(w * t + phase))


@pytest.mark.parametrize('method', ['dense', 'modal'])
@pytest.mark.parametrize('f_hz', [0.7, 2.13, 9.0])
def test_sdof_base_sine_steady_state_amplitude_and_phase(method, f_hz):
    w, Z = 2 * np.pi * f_hz, 0.01
    T = (K1 + 1j * w * C1) / (K1 - M1 * w * w + 1j * w * C1)  # displacement transmissibility
    t = np.arange(0, 3.0, 1 / 500)
    # start on the steady state, so the exact solution is the steady state for all t
    x0 = [Z * abs(T) * np.sin(np.angle(T)), Z * abs(T) * w * np.cos(np.angle(T))]
    r = simulate(_sdof(), {'ground': _sine(Z, w)}, t, x0=x0, substeps=8, method=method,
                 dofs=['q.zg'])
    want = -w * w * Z * abs(T) * np.sin(w * t + np.angle(T))
    assert r['method'] == method
    np.testing.assert_allclose(r['output'], want, rtol=0, atol=2e-5 * np.abs(want).max())
    # amplitude and phase of the fitted sinusoid: |T| and angle(T) of the acceleration ratio
    basis = np.column_stack([np.sin(w * t), np.cos(w * t)])
    a, b = np.linalg.lstsq(basis, r['output'], rcond=None)[0]
    gain = np.hypot(a, b) / (w * w * Z)
    phase = np.arctan2(b, a) - np.pi  # accel = -w^2 z: half a turn
    assert gain == pytest.approx(abs(T), rel=2e-5)
    assert np.angle(np.exp(1j * (phase - np.angle(T)))) == pytest.approx(0.0, abs=2e-5)
    np.testing.assert_allclose(r['disp']['q.zg'], Z * np.sin(w * t), rtol=0, atol=1e-15)


@pytest.mark.parametrize('method', ['dense', 'modal'])
def test_sdof_free_decay_is_exact(method):
    wn = np.sqrt(K1 / M1)
    zeta = C1 / (2 * np.sqrt(K1 * M1))
    wd = wn * np.sqrt(1 - zeta ** 2)
    z0 = 0.02
    t = np.arange(0, 2.0, 1 / 200)
    r = simulate(_sdof(), {}, t, x0=[z0, 0.0], method=method)
    env = z0 * np.exp(-zeta * wn * t)
    z = env * (np.cos(wd * t) + zeta * wn / wd * np.sin(wd * t))
    v = -env * wn ** 2 / wd * np.sin(wd * t)
    a = -(C1 * v + K1 * z) / M1
    np.testing.assert_allclose(r['disp']['q.z'], z, rtol=0, atol=1e-12 * z0)
    np.testing.assert_allclose(r['vel']['q.z'], v, rtol=0, atol=1e-11 * z0 * wn)
    np.testing.assert_allclose(r['output'], a, rtol=0, atol=1e-10 * z0 * wn * wn)


def test_hold_error_falls_as_h_squared():
    w, Z = 2 * np.pi * 6.0, 0.01
    T = (K1 + 1j * w * C1) / (K1 - M1 * w * w + 1j * w * C1)
    t = np.arange(0, 1.0, 1 / 250)
    x0 = [Z * abs(T) * np.sin(np.angle(T)), Z * abs(T) * w * np.cos(np.angle(T))]
    want = -w * w * Z * abs(T) * np.sin(w * t + np.angle(T))
    errs = []
    subs = [1, 2, 4, 8]
    for m in subs:
        r = simulate(_sdof(), {'ground': _sine(Z, w)}, t, x0=x0, substeps=m)
        errs.append(np.abs(r['output'] - want).max())
    slope = np.polyfit(np.log(1.0 / np.array(subs)), np.log(errs), 1)[0]
    assert slope == pytest.approx(2.0, abs=0.1)


def _road(t):
    """Return a smooth road (three sines) and its exact derivatives at ``t``."""
    amps = np.array([0.01, 0.004, 0.001])
    ws = 2 * np.pi * np.array([1.1, 3.7, 11.0])
    ph = np.array([0.3, 1.0, 2.0])
    arg = np.multiply.outer(t, ws) + ph
    return ((np.sin(arg) * amps).sum(-1), (np.cos(arg) * amps * ws).sum(-1),
            -(np.sin(arg) * amps * ws ** 2).sum(-1))


@pytest.mark.parametrize('method', ['dense', 'modal'])
def test_quarter_car_matches_scipy_lsim(method):
    t = np.arange(0, 4.0, 1 / 400)
    zr, dzr, d2zr = _road(t)
    force = 200.0 * np.sin(2 * np.pi * 2.5 * t) * np.exp(-t)
    # lsim on the same equations written out here (states zs, zu, dzs, dzu; inputs zr, dzr, F)
    A = np.array([[0, 0, 1, 0], [0, 0, 0, 1],
                  [-KS / MS, KS / MS, -CS / MS, CS / MS],
                  [KS / MU, -(KS + KT) / MU, CS / MU, -(CS + CT) / MU]])
    B = np.array([[0, 0, 0], [0, 0, 0], [0, 0, 1 / MS], [KT / MU, CT / MU, 0]])
    C = np.vstack([np.eye(4), A[2]])
    D = np.vstack([np.zeros((4, 3)), B[2]])
    _, y, _ = signal.lsim((A, B, C, D), np.column_stack([zr, dzr, force]), t)
    r = simulate(_quarter_car(), {'road': InputSignal.ground(zr, dzr, d2zr),
                                  'push': InputSignal.force(force)}, t,
                 dofs=['car.zu'], method=method)
    scale = np.abs(y).max(axis=0)
    np.testing.assert_allclose(r['disp']['car.zs'], y[:, 0], rtol=0, atol=1e-9 * scale[0])
    np.testing.assert_allclose(r['disp']['car.zu'], y[:, 1], rtol=0, atol=1e-9 * scale[1])
    np.testing.assert_allclose(r['vel']['car.zu'], y[:, 3], rtol=0, atol=1e-9 * scale[3])
    np.testing.assert_allclose(r['output'], y[:, 4], rtol=0, atol=1e-9 * scale[4])
    # the acceleration comes from the equation of motion, not from differencing
    a = (-KS * (y[:, 0] - y[:, 1]) - CS * (y[:, 2] - y[:, 3]) + force) / MS
    np.testing.assert_allclose(r['accel']['car.zs'], a, rtol=0, atol=1e-9 * scale[4])


def test_quarter_car_force_steady_state_is_the_inertance():
    w, F = 2 * np.pi * 4.0, 150.0
    M = np.diag([MS, MU])
    K = np.array([[KS, -KS], [-KS, KS + KT]])
    C = np.array([[CS, -CS], [-CS, CS + CT]])
    X = np.linalg.solve(K - w * w * M + 1j * w * C, [F, 0.0])  # F sin(wt) = Im(F e^{jwt})
    x0 = np.concatenate([X.imag, (1j * w * X).imag])
    t = np.arange(0, 2.0, 1 / 1000)
    r = simulate(_quarter_car(), {'push': InputSignal.force(lambda s: F * np.sin(w * s))}, t,
                 x0=x0, substeps=4)
    want = (-w * w * X[0] * np.exp(1j * w * t)).imag
    np.testing.assert_allclose(r['output'], want, rtol=0, atol=1e-4 * np.abs(want).max())
    inertance = _quarter_car().frf_to_output([4.0], ['push'])[0, 0]
    assert inertance == pytest.approx(-w * w * X[0] / F, rel=1e-12)


def test_static_start_and_sampled_inputs():
    t = np.arange(0, 2.0, 1 / 500)
    zr, dzr, d2zr = _road(t)
    exact = simulate(_quarter_car(), {'road': InputSignal.ground_motion(_road)}, t,
                     substeps=8, x0='static', dofs=['car.zu'])
    sampled = simulate(_quarter_car(), {'road': InputSignal.ground(zr, dzr, d2zr)}, t,
                       substeps=8, x0='static')
    # Hermite interpolation of sampled z, dz is as good as the exact functions here
    scale = np.abs(exact['output']).max()
    np.testing.assert_allclose(sampled['output'], exact['output'], rtol=0, atol=1e-5 * scale)
    # the static start puts the sprung mass on the road: no initial spring deflection
    assert exact['disp']['car.zs'][0] == pytest.approx(zr[0], rel=1e-12)
    assert exact['disp']['car.zu'][0] == pytest.approx(zr[0], rel=1e-12)


def test_state_space_orders_inputs_and_rejects_bad_models():
    ss = _quarter_car().state_space
    assert ss.free == ('car.zs', 'car.zu') and ss.ground_dofs == ('car.zr',)
    assert ss.force_channels == ('push',) and ss.B.shape == (4, 4)
    K = np.array([[1.0, -1.0], [-1.0, 1.0]])
    sub = Substructure('m', ('m.a', 'm.g'), np.zeros((2, 2)), K, K)
    model = MatrixModel(sub, ('m.g',), (_ground_input('ground', 'm.g'),),
                         OutputSpec('seat', 'm.a', 'x', 'y'))
    with pytest.raises(ModelError, match=r"massless free DoFs, e.g. \['m.a'\]"):
        _ = model.state_space.B
    t = np.arange(0, 1.0, 0.01)
    with pytest.raises(SignalError, match='force channel.*InputSignal.force'):
        simulate(_quarter_car(), {'push': _sine(0.01, 3.0)}, t)
    with pytest.raises(ModelError, match='no input channel'):
        simulate(_quarter_car(), {'nope': _sine(0.01, 3.0)}, t)
    with pytest.raises(SignalError, match='uniformly'):
        simulate(_quarter_car(), {}, np.array([0.0, 0.1, 0.3]))
    with pytest.raises(ModelError, match='no DoF'):
        simulate(_quarter_car(), {}, t, dofs=['car.nothing'])


def test_band_limited_noise_rms_and_band():
    t = np.arange(0, 40.0, 1 / 500)
    y = band_limited_noise(t, 250.0, (0.5, 30.0), seed=3)
    assert np.sqrt(np.mean(y ** 2)) == pytest.approx(250.0, rel=1e-12)
    f, p = signal.welch(y, fs=500.0, nperseg=16384)
    inside = (f > 2) & (f < 25)
    assert p[f > 60].max() < 1e-3 * p[inside].mean()
    assert p[(f > 0.05) & (f < 0.2)].max() < 1e-3 * p[inside].mean()
    np.testing.assert_array_equal(y, band_limited_noise(t, 250.0, (0.5, 30.0), seed=3))


def test_full_fe_model_modal_and_dense_match_frequency_domain():
    """Unreduced rear-mounted model (stiff beams): sine steady state, both methods."""
    from vibtx_ros.dynamics.config import load_model

    model = load_model('rear_mounted', reduce=False)
    p = model.state_space.part
    f, Z = 3.3, 0.01
    w = 2 * np.pi * f
    g = list(model.grounded).index('tractor.zR')
    D = -w * w * p.Mff + 1j * w * p.Cff + p.Kff
    X = np.linalg.solve(D, -(p.Kfg[:, g] + 1j * w * p.Cfg[:, g]) * Z)
    x0 = np.concatenate([X.imag, (1j * w * X).imag])  # steady state of Z sin(wt) at t = 0
    t = np.arange(0, 0.6, 1 / 500)
    i = model.free.index(model.output.dof)
    want = (-w * w * X[i] * np.exp(1j * w * t)).imag
    res = {m: simulate(model, {'rear_wheel': _sine(Z, w)}, t, x0=x0, substeps=8, method=m)
           for m in ('modal', 'dense')}
    scale = np.abs(want).max()
    # hold error ~ (w h)^2 / 12 relative at h = 1/4000 s
    np.testing.assert_allclose(res['modal']['output'], want, rtol=0, atol=1e-5 * scale)
    np.testing.assert_allclose(res['modal']['output'], res['dense']['output'], rtol=0,
                               atol=1e-9 * scale)
    T = model.frf_to_output([f], ['rear_wheel'])[0, 0]
    assert abs(w * w * X[i]) / (w * w * Z) == pytest.approx(abs(T), rel=1e-9)
