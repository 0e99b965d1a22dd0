# SPDX-License-Identifier: Apache-2.0
"""
Identification on simulated drives with known departures.

The truth is the unreduced model, time-integrated, with the departure applied. Each
departed parameter must come back within 5 % with an interval holding the truth and be
named as the explanation; a drive without departure must flag nothing. The drives are
sampled at 200 Hz with the seat-noise density of updating_support's default 0.02 m/s^2 at
500 Hz (:data:`NOISE`): the bands fitted end at 20 Hz, far below the 100 Hz Nyquist
frequency, and a drive has 2.5 times fewer samples to simulate and fit.
"""

import math
from dataclasses import replace

import numpy as np
import pytest
from updating_support import drive, front_only, record, truth
from vibtx_ros.dynamics.config import load_model
from vibtx_ros.errors import ConfigError
from vibtx_ros.updating.identify import identify

FS = 200.0                              # Hz
NOISE = 0.02 * math.sqrt(FS / 500.0)    # m/s^2 r.m.s.: 0.02 at 500 Hz, the same density
CASES = {
    'seat damping x1.5': ('tractor', (('seat_damping', 1.5),), 11, 0.0),
    'rear tyre stiffness x0.8': ('tractor', (('rear_tyre_stiffness', 0.8),), 12, 0.0),
    'both': ('tractor', (('seat_damping', 1.5), ('rear_tyre_stiffness', 0.8)), 13, 0.0),
    'implement mass x1.3': ('rear_mounted', (('implement_mass', 1.3),), 14, 500.0),
}
CANON = {'seat_damping': 'tractor.c1', 'rear_tyre_stiffness': 'tractor.k2',
         'implement_mass': 'rear_machine.implement.mass'}


@pytest.fixture(scope='module', params=list(CASES))
def case(request):
    config, perturb, seed, hitch = CASES[request.param]
    res = drive(config, perturb, seed=seed, hitch=hitch, noise=NOISE, fs=FS)
    return config, perturb, res, identify([record(res)], config)


def _effect_in_flagged_bands(config, res, result, name) -> float:
    """Return the largest relative change of the seat FRFs in the flagged bands by ``name``."""
    from vibtx_ros.dynamics.parameters import load_with

    nominal = load_model(config)
    moved = load_with(nominal.config, {name: truth(res, name)})
    f = np.concatenate([np.linspace(b['lo'], b['hi'], 20) for b in result.bands
                        if b['flagged_before']])
    a, b = nominal.frf_to_output(f), moved.frf_to_output(f)
    scale = np.abs(a).max(axis=0)
    keep = scale > 0
    return float(np.max(np.abs(b - a)[:, keep] / np.abs(a)[:, keep]))


@pytest.mark.slow(reason='a 120 s drive simulated and identified per departure')
def test_departure_recovered_within_5_percent_and_explained(case):
    config, perturb, res, r = case
    departed = {CANON[k] for k, _ in perturb}
    assert any(b['flagged_before'] for b in r.bands), 'the departure must flag bands'
    for name in departed:
        assert _effect_in_flagged_bands(config, res, r, name) > 0.10
        e = r.parameter(name)
        want = truth(res, name)
        assert e.identifiable, e.reason
        assert e.estimate == pytest.approx(want, rel=0.05)
        assert e.ci95[0] <= want <= e.ci95[1], (e.ci95, want)
        assert e.changed
    assert set(r.changed) == departed
    assert set(r.explanation) == departed
    for name, v in r.explanation_values.items():
        assert v == pytest.approx(truth(res, name), rel=0.05)
    assert not any(b['flagged_after'] for b in r.bands)
    for b in r.bands:  # the departure's band errors are gone
        if b['n_lines'] and b['coherence'] > 0.9:
            assert abs(b['after']) < max(0.5, b['bound_db'])
    for e in r.parameters:
        if e.name not in departed and e.identifiable:
            assert not e.changed, e.name


def test_no_departure_flags_nothing():
    res = drive('tractor', (), seed=15, noise=NOISE, fs=FS)
    r = identify([record(res)], 'tractor')
    assert r.changed == [] and r.explanation == []
    assert not any(b['flagged_before'] or b['flagged_after'] for b in r.bands)
    for e in r.parameters:
        assert e.identifiable, e.reason
        assert e.ci95[0] <= e.model <= e.ci95[1], (e.name, e.ci95, e.model)
        assert abs(e.ratio - 1) < 0.05
    corr = r.correlation
    np.testing.assert_allclose(np.diag(corr), 1.0, rtol=1e-12)
    np.testing.assert_allclose(corr, corr.T, rtol=1e-12)
    assert np.all(np.abs(corr) <= 1 + 1e-12)


def test_front_wheel_only_cannot_inform_the_rear_tyre_damping():
    """
    Exciting only the front wheel leaves the rear tyre damping undetermined.

    The same drive on both wheels (same length and noise) determines it.
    """
    # at FS with the rig's seat noise density (0.2 m/s^2 at 500 Hz), as the drives here:
    # the bands fitted end at 20 Hz; at 500 Hz the same verdicts (c2 interval x0.53..x1.88
    # alone, sigma_log 0.022 with both wheels; 0.025 here) at twice the CPU
    rig = {'fs': FS, 'noise': 0.2 * math.sqrt(FS / 500.0)}
    front = identify([front_only(**rig)], 'tractor')
    both = identify([front_only(both=True, **rig)], 'tractor')
    assert any("['rear_wheel'] carry no signal" in w for w in front.warnings)
    c2 = front.parameter('tractor.c2')
    assert not c2.identifiable and c2.estimate is None and c2.ci95 is None
    assert 'interval would span' in c2.reason or 'collinear' in c2.reason
    assert math.isnan(front.correlation[3, 3])
    ok = both.parameter('tractor.c2')
    assert ok.identifiable and ok.ci95[0] <= ok.model <= ok.ci95[1]
    assert ok.sigma_log < 0.2


def test_named_parameters_and_bad_names():
    res = drive('tractor', (('seat_damping', 1.5),), seed=11, noise=NOISE, fs=FS)
    r = identify([record(res)], 'tractor', ['seat_damping', 'k1'])
    assert [e.name for e in r.parameters] == ['tractor.c1', 'tractor.k1']
    assert r.parameter('tractor.c1').ratio == pytest.approx(1.5, rel=0.02)
    with pytest.raises(ConfigError, match="did you mean 'tractor.c1'"):
        identify([record(res)], 'tractor', ['tractor.c11'])
    with pytest.raises(ConfigError, match=r'cannot inform tractor.x_A: flat sensitivity'):
        identify([record(res)], 'tractor', ['tractor.c1', 'tractor.x_A'])


def test_too_short_for_the_resolution_is_named():
    from vibtx_ros.errors import SignalError

    res = drive('tractor', (), seed=15, noise=NOISE, fs=FS)
    rec = record(res)
    n = int(14.0 * FS)   # 14 s (7000 rows at 500 Hz before): under 8 segments of 2 s
    short = replace(rec, t=rec.t[:n], X=rec.X[:n], valid=rec.valid[:n],
                    column_valid=rec.column_valid[:n])
    with pytest.raises(SignalError, match=r'too short for the fit: .* 8 Welch segments of at '
                                          r'least 2 s'):
        identify([short], 'tractor')
