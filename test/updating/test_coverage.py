# SPDX-License-Identifier: Apache-2.0
"""
Interval coverage over simulation seeds.

The 95 % intervals must hold the truth 85-99 % of the time (seat damping x1.5 on the
tractor, every default candidate, 20 drives of 40 s with 0.05 m/s^2 seat noise).
"""

import pytest
from updating_support import drive, record, truth
from vibtx_ros.updating.identify import identify

SEEDS = range(300, 320)


@pytest.mark.slow(reason='a coverage rate: 20 seeds x a 40 s identification')
def test_interval_coverage_over_20_seeds():
    hits = total = 0
    misses = []
    for seed in SEEDS:
        res = drive('tractor', (('seat_damping', 1.5),), seed=seed, duration=40.0, noise=0.05)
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
    assert total >= 20 * 6
    assert 0.85 <= coverage <= 0.99, misses
