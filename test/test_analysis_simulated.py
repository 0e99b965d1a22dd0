# SPDX-License-Identifier: Apache-2.0
"""
The analysis on simulated field tests of the paper's tractor (``vibtx_ros.sim.simulator``).

The simulator integrates the unreduced model exactly in time over an ISO 8608 track
(every wheel sees the same profile, delayed by the wheelbase); the analysis predicts
offline with the reduced model through the FIR engine. Truths: the injected sensor
noise and the analytic SDOF seat-damping peak ratio.
"""

import functools
import math

import pytest
from analysis_support import SEAT_K, SEAT_M, sdof_peak

from vibtx_ros import bagio
from vibtx_ros.analysis import analyze_bag
from vibtx_ros.dynamics.config import load_model
from vibtx_ros.sim.simulator import simulate_scenario

NOISE = 0.02          # m/s^2 on the measured seat
F_SEAT = math.sqrt(SEAT_K / SEAT_M) / (2 * math.pi)   # 2.15 Hz, k1 and m1 of the paper


@pytest.fixture(scope='module')
def models():
    """
    Return ``config -> (reduced, unreduced)`` models, each loaded once per module (read-only).

    A simulation of the unreduced model caches its modal decomposition on the model (2-3 s
    of CPU for the trailed machine): the two drives of one machine share it, and give the
    same bits as with a fresh model.
    """
    return functools.cache(lambda config: (load_model(config), load_model(config,
                                                                        reduce=False)))


@pytest.fixture(scope='module')
def tractor(models):
    return models('tractor')


def _run(tmp_path, tractor, perturb):
    model, full = tractor
    sim = simulate_scenario(full, duration=120.0, fs=200.0, seed=3, noise_rms=NOISE,
                            perturb=perturb)
    bag = bagio.write_topics(tmp_path / 'bag', sim.topics)
    return analyze_bag(bag, model)


def test_nominal_tractor_matches_and_warns_about_delayed_wheels(tmp_path, tractor):
    res = _run(tmp_path, tractor, None)
    assert res.mimo is not None and not res.mimo.trusted
    assert any('MIMO H1 not trusted' in w and 'rear_wheel in ' in w for w in res.warnings)
    assert res.flagged == [] and res.seat.flagged_bands_hz == []
    # Reduced model + FIR against the exact full-model simulation: the error is the noise.
    assert res.time.rms_error == pytest.approx(NOISE, rel=0.15)
    assert res.time.correlation > 0.999
    for ch in res.channels:
        c = ch.peak.comparison
        assert abs(c.height_error_db) < 0.2 and abs(c.f_error_hz) < 0.05
    n = res.grid.n_rows
    for topic, c in res.topics.items():
        assert c.read == 24000 and c.dropped_total == c.read - c.used, topic
    assert n > 23000


def test_seat_damping_plus_50_percent_flags_the_seat_band(tmp_path, tractor):
    res = _run(tmp_path, tractor, {'seat_damping': 1.5})
    sdof = 20 * math.log10(sdof_peak(0.45)[1] / sdof_peak(0.3)[1])    # -2.20 dB
    seat_band = next(b for b in res.seat.bands if b.lo <= F_SEAT < b.hi)
    assert seat_band.flagged and seat_band.coherence > 0.99
    assert seat_band.level_error_db == pytest.approx(sdof, abs=0.5)
    rear = res.channel('rear_wheel')
    band = next(b for b in rear.bands if b.lo <= F_SEAT < b.hi)
    assert band.flagged and band.mag_error_db < -1.5
    c = rear.peak.comparison
    assert c.height_error_db < 0
    assert c.height_error_db == pytest.approx(sdof, abs=0.5)
    assert abs(rear.peak.measured.f_hz - F_SEAT) < 0.3
    assert res.time.rms_measured < res.time.rms_predicted
    assert res.exposure.error_db.a_w > 0.5      # the model overpredicts exposure


@pytest.mark.parametrize('config, seed', [('tractor', 1), ('tractor', 2),
                                          ('rear_mounted', 3), ('rear_mounted', 4),
                                          ('trailed', 5), ('trailed', 6)])
def test_measured_and_model_peaks_agree_within_one_line_on_every_wheel(tmp_path, models,
                                                                       config, seed):
    """
    Drives of the unreduced model itself: the peaks of every wheel agree to a line.

    The wheels of one track are coherent, so each wheel's estimate is the SISO H1 and its
    model counterpart the model as H1 sees it; one mode shows there as two humps beside a
    notch, and the peak must follow the hump of the model's mode (issue 13: a 60 s drive
    printed 'peak 2.17 vs 1.8 Hz'). Default analysis: 16 s segments, 1/16 Hz lines.
    """
    model, full = models(config)
    # one drive per case (two per config, as before): xdist spreads them
    sim = simulate_scenario(full, duration=120.0, fs=250.0, seed=seed, noise_rms=NOISE,
                            hitch_force_rms=500.0 if config == 'rear_mounted' else 0.0)
    res = analyze_bag(bagio.write_topics(tmp_path / f'{config}_{seed}', sim.topics),
                      model)
    df = res.spectral.df
    assert df == 1 / 16
    wheels = [ch for ch in res.channels if ch.quantity == 'ground_acceleration']
    assert len(wheels) == (3 if config == 'trailed' else 2)
    for ch in wheels:
        # the compared model peak: the model as the SISO H1 sees it (issue 24: kept as
        # 'model_siso'; 'model' is the model FRF's own peak)
        ref = ch.peak.model_siso or ch.peak.model
        fm, fp = ch.peak.measured.f_hz, ref.f_hz
        assert abs(fm - fp) <= df, (seed, ch.name, fm, fp, ch.peak)
        # the hump of the channel's own mode: within half an octave of it
        assert abs(math.log2(fp / ref.mode_hz)) <= 0.5, (seed, ch.name)
        assert not ch.flagged
