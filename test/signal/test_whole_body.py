# SPDX-License-Identifier: Apache-2.0
"""
Three-axis exposure and SEAT % against an independent computation with scipy.

The truth: the ISO 2631-1:1997 Annex A weightings written from the standard's table (not
from vibtx_ros: ``test/helpers/iso_weighting.py``, the tests' one home for them), each
analog section turned digital by scipy's plain bilinear transform at 2 kHz (its warping is
below 0.1 % up to 80 Hz there) and run by ``scipy.signal.lfilter``; the metrics by their
definitions (§6.1, §6.3.2, eq. 10, the Directive's A(8) and VDV(8) from the highest of
1.4 x, 1.4 y, 1.0 z). The product's own design (matched poles, fitted numerators) and meter
must agree within 1 %.
"""

import math

import numpy as np
import pytest
import scipy.signal as ss
from analysis_support import band_noise
from helpers.iso_weighting import KIND, K, sections
from vibtx_ros.errors import SignalError
from vibtx_ros.signal.iso2631 import exposure_metrics
from vibtx_ros.signal.whole_body import seat_effectiveness, three_axis_exposure

FS = 2000.0
T_EXP = 8 * 3600.0


def _weighted(a, kind):
    y = np.asarray(a, float) - a[0]   # from rest, the offset removed (the high-pass's job)
    for b, den in sections(kind):
        bd, ad = ss.bilinear(b, den, FS)
        y = ss.lfilter(bd, ad, y)
    return y


def _truth(axes):
    """a_w, VDV per axis; A(8), VDV(8) and their axes; a_v; the level's deciding axis."""
    aw, vdv = {}, {}
    for ax, a in axes.items():
        w = _weighted(a, KIND[ax])
        aw[ax] = math.sqrt(np.mean(w ** 2))
        vdv[ax] = (np.sum(w ** 4) / FS) ** 0.25
    t = len(next(iter(axes.values()))) / FS
    a8 = {ax: K[ax] * aw[ax] * math.sqrt(T_EXP / 28800.0) for ax in axes}
    vdv8 = {ax: K[ax] * vdv[ax] * (T_EXP / t) ** 0.25 for ax in axes}
    a8_ax, vdv_ax = max(a8, key=a8.get), max(vdv8, key=vdv8.get)

    def level(x, eav, elv):
        return 2 if x >= elv else 1 if x >= eav else 0

    by_vdv = level(vdv8[vdv_ax], 9.1, 21.0) > level(a8[a8_ax], 0.5, 1.15)
    return {'aw': aw, 'a8': a8[a8_ax], 'a8_axis': a8_ax, 'vdv8': vdv8[vdv_ax],
            'vdv8_axis': vdv_ax, 'a_v': math.sqrt(sum((K[ax] * aw[ax]) ** 2 for ax in axes)),
            'deciding': vdv_ax if by_vdv else a8_ax, 'by_vdv': by_vdv}


def _band(rng, n, lo, hi, rms):
    return band_noise(n, FS, rng, hi, rms, f_lo=lo, discard=4000)


@pytest.fixture(scope='module')
def drive():
    """60 s at a seat: fore-aft pitch sway at 1-3 Hz, lateral, vertical at 2-8 Hz + g."""
    rng = np.random.default_rng(7)
    n = int(60 * FS)
    return {'x': _band(rng, n, 0.8, 3.0, 0.55), 'y': _band(rng, n, 0.8, 4.0, 0.25),
            'z': 9.80665 + _band(rng, n, 2.0, 8.0, 0.6)}


def test_fore_aft_decides_and_every_value_matches_the_independent_computation(drive):
    want = _truth(drive)
    assert want['a8_axis'] == 'x', 'the drive was meant to be decided by x: nothing tested'
    got = three_axis_exposure(drive, FS, exposure_s=T_EXP)
    assert got.deciding_axis == got.a8_axis == 'x' and got.deciding_metric == 'A(8)'
    assert got.a8 == pytest.approx(want['a8'], rel=0.01)
    assert got.vdv8 == pytest.approx(want['vdv8'], rel=0.01)
    assert got.vdv8_axis == want['vdv8_axis']
    assert got.a_v == pytest.approx(want['a_v'], rel=0.01)
    for ax in 'xyz':
        e = got.axis(ax)
        assert (e.weighting, e.k) == (KIND[ax], K[ax])
        assert e.a_w == pytest.approx(want['aw'][ax], rel=0.01), ax
    # x decides although z has the largest unweighted and weighted r.m.s. without k
    assert got.axis('z').a_w > got.axis('x').a_w
    assert got.level == ('WARN' if want['a8'] >= 0.5 else 'OK')
    d = got.to_dict()
    assert d['axes']['x']['a8'] == got.a8 and d['deciding_axis'] == 'x'
    assert list(d) == ['axes', 'exposure_s', 'a8', 'a8_axis', 'vdv8', 'vdv8_axis', 'a_v',
                       'level', 'deciding_axis', 'deciding_metric', 'missing', 'silent']
    assert list(d['axes']['x']) == ['axis', 'weighting', 'k', 'a_w', 'mtvv', 'peak',
                                    'crest_factor', 'vdv', 'a8', 'vdv8', 'duration_s']


def test_an_axis_holds_the_one_axis_exposure(drive):
    # one home for the values of one axis: AxisExposure reads them from its Exposure,
    # which is exposure_metrics of that axis with its weighting and k
    e = three_axis_exposure(drive, FS, exposure_s=T_EXP).axis('x')
    want = exposure_metrics(drive['x'], FS, kind='Wd', k=1.4, exposure_s=T_EXP)
    assert e.exposure == want
    assert (e.a_w, e.mtvv, e.peak, e.crest_factor, e.vdv, e.a8, e.vdv8, e.duration_s) == (
        want.a_w, want.mtvv, want.peak, want.crest_factor, want.vdv, want.a8, want.vdv8,
        want.duration_s)
    assert {k: v for k, v in e.to_dict().items() if k in want.to_dict()} == {
        k: v for k, v in want.to_dict().items() if k in e.to_dict()}


def test_shocks_on_z_let_vdv8_decide(drive):
    # a smoother ride (0.3 of the drive) with six jolts of 0.1 s, 10 m/s^2, on z: A(8)
    # reaches the action value, VDV(8) the limit value
    rng = np.random.default_rng(3)
    z = 9.80665 + 0.3 * (drive['z'] - 9.80665)
    for i in rng.choice(z.size - 400, 6, replace=False):
        z[i:i + 200] += 10.0 * np.sin(np.linspace(0, np.pi, 200))
    axes = {'x': 0.3 * drive['x'], 'z': z}
    want = _truth(axes)
    assert want['by_vdv'] and want['deciding'] == 'z', 'VDV(8) was meant to decide'
    got = three_axis_exposure(axes, FS, exposure_s=T_EXP)
    assert (got.deciding_axis, got.deciding_metric) == ('z', 'VDV(8)')
    assert got.vdv8 == pytest.approx(want['vdv8'], rel=0.01)
    assert got.level == 'ERROR' and got.missing == ('y',)
    with pytest.raises(KeyError, match="axis 'y' was not measured"):
        got.axis('y')


def test_seat_pct_is_the_ratio_of_the_weighted_values(drive):
    # a seat that passes 2-8 Hz at 70 % and a floor: the independent a_w of both
    floor = drive['z'] - 9.80665
    seat = 9.80665 + 0.7 * floor
    s = seat_effectiveness(seat, floor, FS)
    ws, wf = _weighted(seat, 'Wk'), _weighted(floor, 'Wk')
    want = 100 * math.sqrt(np.mean(ws ** 2)) / math.sqrt(np.mean(wf ** 2))
    assert want == pytest.approx(70.0, rel=1e-3)   # linear: the truth is the gain itself
    assert s.seat_pct == pytest.approx(want, rel=0.01)
    want_vdv = 100 * (np.sum(ws ** 4) / np.sum(wf ** 4)) ** 0.25
    assert s.seat_vdv_pct == pytest.approx(want_vdv, rel=0.01)


def test_a_dead_axis_is_named_and_a_dead_seat_gets_no_verdict(drive):
    # y's sensor dead (a constant, e.g. stuck at its bias): said, the verdict on x and z
    axes = {'x': drive['x'], 'y': np.full(drive['y'].size, 0.03), 'z': drive['z']}
    got = three_axis_exposure(axes, FS, exposure_s=T_EXP)
    want = _truth({'x': drive['x'], 'z': drive['z']})
    assert got.silent == ('y',) and got.axis('y').a_w <= 1e-9
    assert (got.deciding_axis, got.a8) == (want['a8_axis'], pytest.approx(want['a8'], rel=0.01))
    assert three_axis_exposure(drive, FS).silent == ()
    # every axis dead: no "OK" for a seat nobody measured
    dead = {ax: np.full(1000, 9.80665 if ax == 'z' else 0.0) for ax in 'xyz'}
    with pytest.raises(SignalError, match='no axis carries weighted vibration'):
        three_axis_exposure(dead, FS)


def test_bad_records_are_named():
    z = np.ones(1000)
    with pytest.raises(SignalError, match='different lengths'):
        three_axis_exposure({'x': np.zeros(999), 'z': z}, FS)
    with pytest.raises(SignalError, match='expected some of x, y, z'):
        three_axis_exposure({'w': z}, FS)
    with pytest.raises(SignalError, match='non-finite'):
        three_axis_exposure({'z': np.r_[z[:-1], np.nan]}, FS)
    with pytest.raises(SignalError, match='SEAT % is undefined'):
        seat_effectiveness(z + np.sin(np.arange(1000)), z, FS)
