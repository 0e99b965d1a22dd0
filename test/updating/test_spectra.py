# SPDX-License-Identifier: Apache-2.0
"""
The fit's spectra against independent truths.

The prediction against time integration, the score covariance against Monte Carlo, the
short-record message.
"""

import numpy as np
import pytest
from updating_support import drive
from vibtx_ros.errors import SignalError
from vibtx_ros.updating.fit_spectra import FitSettings, fit_spectra, settle_time

NOISE = 0.1


@pytest.fixture(scope='module')
def tractor_drive():
    res = drive('tractor', (), seed=21, duration=40.0, noise=0.0)
    X = np.column_stack([res.inputs[ch.name] for ch in res.model.channels])
    return res, X


def test_prediction_equals_time_integration_after_settling(tractor_drive):
    """
    Check the FFT prediction from the measured inputs against the integrated seat.

    They agree once the inputs before the record have decayed (the settle time).
    """
    res, X = tractor_drive
    model = res.model
    settle = settle_time(model.frf_to_output, 500.0, energy=1e-7)
    spec = fit_spectra(X, res.seat_true, 500.0, [c.name for c in model.channels],
                       settle_s=settle)
    y = spec.predict(model.frf_to_output(spec.f_pred, spec.channels))[:, 0]
    n0 = int(settle * 500)
    err = y[n0:] - res.seat_true[n0:]
    assert np.sqrt(np.mean(err ** 2)) < 1e-4 * np.std(res.seat_true)
    assert np.abs(y[:200] - res.seat_true[:200]).max() > 1e-2  # before: the history shows
    # the residual of the true model vanishes against the data's own spectra
    G = spec.cross(y)
    assert np.abs(G - spec.Gxy).max() < 1e-4 * np.abs(spec.Gxy).max()


def test_score_covariance_matches_monte_carlo(tractor_drive):
    """Cov of J^T rho from white seat noise: the formula against 300 noise realizations."""
    res, X = tractor_drive
    model = res.model
    n = X.shape[0]
    spec = fit_spectra(X, res.seat_true + NOISE * np.random.default_rng(0).standard_normal(n),
                       500.0, [c.name for c in model.channels], settle_s=8.0)
    spec = spec.with_noise(np.full(spec.f.size, 2 * NOISE ** 2 / 500.0))
    rng = np.random.default_rng(1)
    dG = spec.cross(rng.standard_normal((n, 3)))     # any three directions of the fit
    J = spec.residual(dG).reshape(-1, 3)
    J = np.concatenate([J.real, J.imag])
    B = spec.score_covariance(dG)
    scores = []
    for _ in range(300):
        e = spec.residual(spec.Gxy - spec.cross(NOISE * rng.standard_normal(n))).ravel()
        scores.append(J.T @ np.concatenate([e.real, e.imag]))
    C = np.cov(np.array(scores).T)
    np.testing.assert_allclose(np.diag(C), np.diag(B), rtol=0.25)  # 300 samples: ~8 % sd
    corr = C[0, 1] / np.sqrt(C[0, 0] * C[1, 1]) - B[0, 1] / np.sqrt(B[0, 0] * B[1, 1])
    assert abs(corr) < 0.2


def test_short_record_names_what_it_needs(tractor_drive):
    res, X = tractor_drive
    with pytest.raises(SignalError, match=r'too short for the fit: 4.0 s of valid rows after '
                                          r'the 8.0 s .* 9.0 s of settled data'):
        fit_spectra(X[:6000], res.seat_true[:6000], 500.0, ['front_wheel', 'rear_wheel'],
                    settle_s=8.0, settings=FitSettings())


@pytest.mark.parametrize('seat, state', [(0.0, 'dead'), (9.81, 'constant')])
def test_a_dead_seat_is_no_measurement_to_fit(tractor_drive, seat, state):
    # before: spectra of 1e-32 rounding, then a ValueError traceback (a NaN in the fit)
    res, X = tractor_drive
    with pytest.raises(SignalError, match=rf'bag: the measured seat is {state}: .* values.*'
                                          r'; no measurement to fit the model to'):
        fit_spectra(X, np.full(X.shape[0], seat), 500.0, ['front_wheel', 'rear_wheel'],
                    settle_s=2.0, name='bag')
