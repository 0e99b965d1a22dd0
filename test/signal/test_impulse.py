# SPDX-License-Identifier: Apache-2.0
"""
FIR impulse responses against a base-excited 1-DoF oscillator with known solutions.

The oscillator: mass m on a spring k and damper c to a moving base. Its
ground-acceleration -> mass-acceleration FRF is the transmissibility
``T = (k + j w c) / (k - w^2 m + j w c)`` with the analytic impulse response

    g(t) = e^{-s t} (2 s cos(wd t) + (wn^2 - 2 s^2) / wd sin(wd t)),  s = zeta wn,

which jumps by ``c/m`` at t = 0. A force on the mass gives the inertance
``-w^2 / (k - w^2 m + j w c) = (1 - T) / m``.
"""

import math

import numpy as np
import pytest
import scipy.integrate as si
from numpy.testing import assert_allclose
from scipy.special import sici

from vibtx_ros.dynamics.model import Channel, MatrixModel, InputSpec, OutputSpec
from vibtx_ros.dynamics.system import Substructure
from vibtx_ros.errors import SignalError
from vibtx_ros.signal.impulse import (
    ImpulseResponse,
    band_edge_taper,
    fir_from_frf,
    frequency_sampled_impulse,
    impulse_response,
    taps_for_tolerance,
    truncation_error,
)

M_KG, FN_HZ, ZETA = 88.0, 2.0, 0.1
WN = 2 * math.pi * FN_HZ
K_N_M = M_KG * WN ** 2
C_NS_M = 2 * ZETA * M_KG * WN
SIGMA = ZETA * WN
WD = WN * math.sqrt(1 - ZETA ** 2)
JUMP = C_NS_M / M_KG                      # g(0+), 1/s
FS = 500.0


def transmissibility(f_hz):
    w = 2 * np.pi * np.asarray(f_hz, dtype=float)
    return (K_N_M + 1j * w * C_NS_M) / (K_N_M - w ** 2 * M_KG + 1j * w * C_NS_M)


def g_analytic(t):
    t = np.asarray(t, dtype=float)
    return np.exp(-SIGMA * t) * (2 * SIGMA * np.cos(WD * t)
                                 + (WN ** 2 - 2 * SIGMA ** 2) / WD * np.sin(WD * t))


@pytest.fixture(scope='module')
def sdof():
    """Build the oscillator as a real MatrixModel: ground input at the base, force on mass."""
    sub = Substructure('sdof', ('sdof.z', 'sdof.zg'), np.diag([M_KG, 0.0]),
                       C_NS_M * np.array([[1.0, -1.0], [-1.0, 1.0]]),
                       K_N_M * np.array([[1.0, -1.0], [-1.0, 1.0]]))
    ground = Channel('ground', 'ground', 'linear_acceleration.z', 'sdof.zg',
                     'ground_acceleration')
    force = Channel('push', 'push', 'wrench.force.z', 'sdof.z', 'force')
    return MatrixModel(
        sub, ('sdof.zg',),
        (InputSpec('ground', 'ground/accel', 'sensor_msgs/msg/Imu', 'ground_acceleration',
                   (ground,)),
         InputSpec('push', 'push/wrench', 'geometry_msgs/msg/WrenchStamped', 'force',
                   (force,))),
        OutputSpec('seat', 'sdof.z', 'seat/accel_predicted', 'seat/accel'), name='sdof')


def test_model_frf_is_the_transmissibility(sdof):
    f = np.linspace(0, 50, 101)
    frf = sdof.frf_to_output(f)
    assert_allclose(frf[:, 0], transmissibility(f), rtol=1e-12)
    assert_allclose(frf[:, 1], (1 - transmissibility(f)) / M_KG, rtol=1e-10, atol=1e-16)


def band_limited_sample(n):
    """T g_bl(nT) by adaptive quadrature of the analytic FRF over |f| < fs/2."""
    w = 2 * np.pi * n / FS
    total = 0.0
    for a, b in ((0.0, 5.0), (5.0, 20.0), (20.0, FS / 2)):
        if n == 0:
            total += si.quad(lambda f: transmissibility(f).real, a, b, limit=200)[0]
        else:
            total += si.quad(lambda f: transmissibility(f).real, a, b, weight='cos', wvar=w,
                             limit=200)[0]
            total -= si.quad(lambda f: transmissibility(f).imag, a, b, weight='sin', wvar=w,
                             limit=200)[0]
    return 2.0 / FS * total


def test_fir_equals_band_limited_impulse_response_by_quadrature():
    h = fir_from_frf(transmissibility, FS, 3000, taper=0.0)       # brick-wall band edge
    assert h.shape == (3000, 1)
    idx = [0, 1, 2, 5, 17, 50, 200, 1000, 2999]
    truth = np.array([band_limited_sample(n) for n in idx])
    peak = np.abs(h).max()
    # Remaining difference: time alias of the non-causal part across N = 4 * 3000.
    assert_allclose(h[idx, 0], truth, rtol=0, atol=5e-6 * peak)


def test_fir_is_the_analytic_impulse_response_plus_gibbs_of_the_jump():
    n_taps = 3000
    h = fir_from_frf(transmissibility, FS, n_taps, taper=0.0)[:, 0] * FS
    n = np.arange(n_taps)
    g = g_analytic(n / FS)
    peak = np.abs(g).max()
    # Away from t = 0 the only difference is the band-limited step's ringing,
    # |1/2 - Si(pi n)/pi| <= 1/(pi^2 n) times the jump c/m.
    far = n >= 10
    assert np.all(np.abs(h - g)[far] <= 1.05 * JUMP / (np.pi ** 2 * n[far]) + 1e-5 * peak)
    # ... and it is that ringing: the leading Gibbs term of the jump J e^{-st} cos(wd t).
    gibbs = -JUMP * (0.5 - sici(np.pi * n[1:])[0] / np.pi) * np.exp(-SIGMA * n[1:] / FS)
    assert_allclose((h - g)[1:400], gibbs[:399], rtol=0, atol=0.03 * JUMP / np.pi ** 2)
    # At the jump itself the band-limited response takes the mid value g(0+)/2.
    assert_allclose(h[0], g[0] - JUMP / 2, rtol=0.05)


def test_force_channel_is_delta_minus_transmissibility_over_mass(sdof):
    h = fir_from_frf(sdof.frf_to_output, FS, 2000, taper=0.0)
    delta = np.zeros(2000)
    delta[0] = 1.0
    assert_allclose(h[:, 1], (delta - h[:, 0]) / M_KG, rtol=0, atol=1e-12 / M_KG)


def test_error_bound_is_the_relative_l2_frf_error_off_grid(sdof):
    ir = impulse_response(sdof, FS, tol=1e-3, channels=['ground'])
    h = ir.h[:, 0]
    n_dense = 1 << 18                     # 35x finer than the design grid
    f = np.arange(n_dense // 2 + 1) * FS / n_dense
    fir = np.fft.rfft(h, n_dense)
    # Target: the FRF with the default raised-cosine edge over the top 10 % of the band.
    edge = np.clip((f - 0.9 * FS / 2) / (0.1 * FS / 2), 0, 1)
    g = transmissibility(f) * 0.5 * (1 + np.cos(np.pi * edge))
    rel_l2 = np.linalg.norm(fir - g) / np.linalg.norm(g)
    # Parseval over the band: the FIR's FRF error is its dropped norm.
    assert_allclose(rel_l2, ir.error_bound[0], rtol=0.02)
    # Far above resonance the error is the dropped Gibbs ringing of the jump c/m,
    # about (J T / pi^2) |ln(2 cos(pi f / fs))| in FRF units.
    band = (f > 20) & (f < 80)
    gibbs = JUMP / FS / np.pi ** 2 * np.abs(np.log(2 * np.cos(np.pi * f[band] / FS)))
    assert np.all(np.abs(fir - g)[band] <= 1.25 * gibbs)


def test_acausal_residual_is_the_gibbs_tail_of_the_jump(sdof):
    ir = impulse_response(sdof, FS, tol=1e-3, channels=['ground'], taper=0.0)
    n = np.arange(1, 200_001)
    ring = np.sum((0.5 - sici(np.pi * n)[0] / np.pi) ** 2)        # sum of squared n < 0 samples
    band = sum(si.quad(lambda f: abs(transmissibility(f)) ** 2, a, b, limit=200)[0]
               for a, b in ((0.0, 5.0), (5.0, 20.0), (20.0, FS / 2)))
    energy = 2.0 / FS * band                                       # Parseval: sum of h_bl^2
    expected = math.sqrt((JUMP / FS) ** 2 * ring / energy)
    assert_allclose(ir.acausal_error[0], expected, rtol=0.03)


def test_taps_for_tolerance_exact_for_an_exponential():
    sigma, tol = 3.0, 1e-3
    n_taps = taps_for_tolerance([sigma, 10.0, 50.0], FS, tol)
    assert n_taps == math.ceil(FS * math.log(1 / tol) / sigma)
    h = np.exp(-sigma * np.arange(40 * n_taps) / FS)              # decays to 1e-52
    assert truncation_error(h, n_taps) <= tol
    assert truncation_error(h, n_taps - 1) > tol
    assert_allclose(truncation_error(h, n_taps), math.exp(-sigma * n_taps / FS), rtol=1e-12)


@pytest.mark.parametrize('tol', [1e-2, 1e-3, 1e-4])
def test_taps_for_tolerance_bounds_the_oscillator_tail(sdof, tol):
    rates = sdof.decay_rates()
    assert_allclose(rates, [SIGMA, SIGMA], rtol=1e-10)
    t_n = taps_for_tolerance(rates, FS, tol) / FS
    # Continuous tail energy of the analytic g beyond t_n, by quadrature.
    def tail(t0):
        edges = t0 + np.arange(0, 60 / SIGMA, 1 / FN_HZ)
        return sum(si.quad(lambda t: g_analytic(t) ** 2, a, b)[0]
                   for a, b in zip(edges[:-1], edges[1:], strict=True))
    ratio = math.sqrt(tail(t_n) / tail(0.0))
    spread = math.sqrt((1 + ZETA) / (1 - ZETA))
    assert tol / spread * 0.999 <= ratio <= tol * spread * 1.001


def test_impulse_response_meets_tol_with_the_shortest_length(sdof):
    tol = 1e-3
    ir = impulse_response(sdof, FS, tol=tol)
    assert isinstance(ir, ImpulseResponse)
    assert ir.channels == ('ground', 'push')
    assert ir.h.shape == (ir.n_taps, 2) and ir.fs == FS
    assert np.all(ir.tail_error <= tol)
    assert_allclose(ir.error_bound ** 2, ir.tail_error ** 2 + ir.acausal_error ** 2,
                    rtol=1e-9)
    assert ir.duration_s == ir.n_taps / FS
    # One tap fewer would miss tol: rebuild the grid and look.
    n_fft = 4 * taps_for_tolerance([SIGMA], FS, tol)
    h_full = frequency_sampled_impulse(sdof.frf_to_output, FS, n_fft)
    causal = np.concatenate([h_full[:n_fft // 2], np.zeros_like(h_full[n_fft // 2:])])
    total = np.sum(h_full ** 2, axis=0)
    shorter = np.sqrt(np.sum(causal[ir.n_taps - 1:] ** 2, axis=0) / total)
    assert shorter.max() > tol
    # The length follows the decay estimate within the single-mode spread.
    assert abs(ir.n_taps - taps_for_tolerance([SIGMA], FS, tol)) <= 0.02 * ir.n_taps


def test_fixed_length_reports_its_error(sdof):
    ir = impulse_response(sdof, FS, n_taps=500)
    assert ir.n_taps == 500 and ir.h.shape == (500, 2)
    # 1 s of the mode: the ground channel keeps its exponential envelope's tail.
    spread = math.sqrt((1 + ZETA) / (1 - ZETA))
    assert math.exp(-SIGMA) / spread <= ir.error_bound[0] <= math.exp(-SIGMA) * spread
    assert 0 < ir.error_bound[1] < ir.error_bound[0]   # the force channel's delta dominates


def test_truncation_error_shapes():
    h = np.zeros((10, 2))
    h[:, 0] = 1.0
    err = truncation_error(h, 5)
    assert err.shape == (2,)
    assert_allclose(err, [math.sqrt(0.5), 0.0])
    assert truncation_error(np.ones(4), 4) == 0.0


@pytest.mark.parametrize('call, match', [
    (lambda: taps_for_tolerance([0.0, 1.0], FS, 1e-3), 'decay rates'),
    (lambda: taps_for_tolerance([1.0], FS, 1.5), 'tol=1.5'),
    (lambda: taps_for_tolerance([1.0], -1.0, 1e-3), 'fs=-1.0'),
    (lambda: fir_from_frf(transmissibility, FS, 0), 'n_taps=0'),
    (lambda: fir_from_frf(transmissibility, FS, 10, oversample=1), 'oversample=1'),
    (lambda: fir_from_frf(lambda f: np.where(f > 0, 1.0, np.nan), FS, 10), 'non-finite'),
    (lambda: fir_from_frf(lambda f: np.ones((3, 1)), FS, 10), 'shape'),
    (lambda: frequency_sampled_impulse(transmissibility, FS, 7), 'n_fft=7'),
])
def test_bad_input_raises_signal_error(call, match):
    with pytest.raises(SignalError, match=match):
        call()


def test_too_long_for_max_taps(sdof):
    with pytest.raises(SignalError, match='max_taps=100'):
        impulse_response(sdof, FS, tol=1e-3, max_taps=100)


def test_heavily_damped_oscillator_meets_tol():
    """At zeta = 0.9 the jump c/m is large; the band-edge taper keeps its ringing short."""
    zeta, tol = 0.9, 1e-4
    c = 2 * zeta * M_KG * WN
    sub = Substructure('d', ('d.z', 'd.zg'), np.diag([M_KG, 0.0]),
                       c * np.array([[1.0, -1.0], [-1.0, 1.0]]),
                       K_N_M * np.array([[1.0, -1.0], [-1.0, 1.0]]))
    ch = Channel('ground', 'ground', 'linear_acceleration.z', 'd.zg', 'ground_acceleration')
    model = MatrixModel(sub, ('d.zg',), (InputSpec('ground', 'g', 'sensor_msgs/msg/Imu',
                                                    'ground_acceleration', (ch,)),),
                         OutputSpec('seat', 'd.z', 'p', 'm'))
    ir = impulse_response(model, FS, tol=tol)
    sigma, wd = zeta * WN, WN * math.sqrt(1 - zeta ** 2)

    def g(t):
        return np.exp(-sigma * t) * (2 * sigma * np.cos(wd * t)
                                     + (WN ** 2 - 2 * sigma ** 2) / wd * np.sin(wd * t))

    t0 = ir.n_taps / FS
    tail = si.quad(lambda t: g(t) ** 2, t0, t0 + 40 / sigma, limit=200)[0]
    total = si.quad(lambda t: g(t) ** 2, 0, 40 / sigma, limit=200)[0]
    assert math.sqrt(tail / total) <= 1.05 * tol
    assert ir.tail_error[0] <= tol
    assert ir.n_taps <= 1.5 * taps_for_tolerance([sigma], FS, tol)
    # A brick-wall edge leaves 1/n Gibbs ringing in the causal tail: far longer FIRs.
    assert impulse_response(model, FS, tol=tol, taper=0.0).n_taps > 10 * ir.n_taps


def test_band_edge_taper():
    f = np.array([0.0, 200.0, 225.0, 237.5, 250.0])
    assert_allclose(band_edge_taper(f, FS), [1.0, 1.0, 1.0, 0.5, 0.0], atol=1e-15)
    assert_allclose(band_edge_taper(f, FS, 0.0), np.ones(5))
    with pytest.raises(SignalError, match='taper=1.0'):
        band_edge_taper(f, FS, 1.0)
