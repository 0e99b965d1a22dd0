# SPDX-License-Identifier: Apache-2.0
"""
Interval coverage over simulation seeds.

The 95 % intervals must hold the truth 85-99 % of the time (seat damping x1.5 on the
tractor, every default candidate, 10 drives of 40 s sampled at 200 Hz with 0.0316 m/s^2
seat noise: the noise density of 0.05 m/s^2 at 500 Hz, the rate the drives had before).

The tolerance, as a binomial count (each drive gives 7 identifiable intervals, about 70
in all): a correct 95 % interval falls outside 85-99 % with probability 0.0007 (too few)
plus 0.028 (all 70 hold); an interval half as wide (true coverage 67 %) passes with
probability 0.0004, one 1.5 times too wide (99.7 %) fails with probability 0.79, twice
too wide 0.994. The seeds are fixed, so the verdict is the same on every run (20 drives
at 500 Hz gave 130/140 = 0.929; these 10 give 66/70 = 0.943 at 200 Hz as at 500 Hz, every
seed explained by the seat damper with 7 identifiable intervals). 200 Hz: the bands fitted
(1/3 octaves up to 20 Hz) end far below its 100 Hz Nyquist frequency, and a drive has
2.5 times fewer samples to simulate and fit.
"""

import math

import pytest
from updating_support import drive, record, truth
from vibtx_ros.updating.identify import identify

SEEDS = range(300, 310)
FS = 200.0                                # Hz
NOISE = 0.05 * math.sqrt(FS / 500.0)      # m/s^2 r.m.s.: 0.05 at 500 Hz, the same density


@pytest.mark.slow(reason='a coverage rate: 10 seeds x a 40 s identification')
def test_interval_coverage_over_10_seeds():
    hits = total = 0
    misses = []
    for seed in SEEDS:
        res = drive('tractor', (('seat_damping', 1.5),), seed=seed, duration=40.0, noise=NOISE,
                    fs=FS)
        r = identify([record(res)], 'tractor')
        assert r.explanation == ['tractor.c1'], (seed, r.explanation)
        for e in r.parameters:
            if not e.identifiable:
                continue
            want = truth(res, e.name)
            ok = e.ci95[0] <= want <= e.ci95[1]
            hits += ok
            total += 1
            if not ok:
                misses.append((seed, e.name, round(e.estimate / want, 4)))
    coverage = hits / total
    print(f'coverage {hits}/{total} = {coverage:.3f}; misses {misses}')
    assert total >= len(SEEDS) * 6
    assert 0.85 <= coverage <= 0.99, misses
