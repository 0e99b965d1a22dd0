# SPDX-License-Identifier: Apache-2.0
"""
Time-domain comparison of measured and predicted seat acceleration, and ISO 2631-1 exposure.

Over the compared rows (valid, settled runs of 1 s or more, each with its mean removed:
gravity and offsets): r.m.s. of both and of their difference, correlation, and the
ISO 2631-1 values (Wk, k = 1: a_w, MTVV, VDV, A(8), VDV(8)) of both; plus the short
excerpt of the record with the most measured vibration, for the report's plot.

Accelerations are in m/s^2 (VDV in m/s^1.75), times in s, rates in Hz.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from vibtx_ros.analysis.liveness import is_flat
from vibtx_ros.analysis.params import AnalysisParams
from vibtx_ros.analysis.rows import row_runs
from vibtx_ros.signal.iso2631 import exposure_level, exposure_metrics

__all__ = ['EXPOSURE_KEYS', 'ExposureComparison', 'ExposureErrors', 'SeatExposure',
           'TimeComparison', 'TimeDomain', 'Excerpt', 'excerpt', 'exposure_over', 'time_domain']

EXPOSURE_KEYS = ('a_w', 'mtvv', 'vdv', 'crest_factor', 'a8', 'vdv8')


def _set(obj) -> dict:
    """Return the fields of ``obj`` that are set (not ``None``), in their order."""
    return {f.name: v for f in fields(obj) if (v := getattr(obj, f.name)) is not None}


@dataclass(frozen=True)
class SeatExposure:
    """
    ISO 2631-1 values (Wk, k = 1) of a vertical seat acceleration over runs of rows.

    A value not computed is ``None`` (a seat without measurement has only :attr:`level`
    and :attr:`no_measurement`).

    Attributes
    ----------
    a_w, mtvv : float or None
        Weighted r.m.s. and maximum transient vibration value, m/s^2.
    vdv : float or None
        Vibration dose value, m/s^1.75.
    crest_factor : float or None
        Peak over a_w.
    a8 : float or None
        Daily exposure A(8), m/s^2.
    vdv8 : float or None
        Daily VDV(8), m/s^1.75.
    duration_s : float or None
        Time the values are over, s.
    runs : int or None
        Runs combined.
    level : str
        ``'OK'``, ``'WARN'``, ``'ERROR'``, ``''`` (no run) or ``'no measurement'``.
    no_measurement : str or None
        Why the seat has no measurement (a dead sensor).
    """

    a_w: float | None = None
    mtvv: float | None = None
    vdv: float | None = None
    crest_factor: float | None = None
    a8: float | None = None
    vdv8: float | None = None
    duration_s: float | None = None
    runs: int | None = None
    level: str = ''
    no_measurement: str | None = None

    def to_dict(self) -> dict:
        """Return the values set as a JSON-ready dict (``report.json`` ``exposure.measured``)."""
        return _set(self)


@dataclass(frozen=True)
class ExposureErrors:
    """
    The predicted seat's ISO 2631-1 values over the measured seat's, ``20 log10``, dB.

    :attr:`ExposureComparison.error_db`; NaN where either value is 0.

    Attributes
    ----------
    a_w, mtvv, vdv, a8, vdv8 : float
        Of the weighted r.m.s., MTVV, VDV, A(8) and VDV(8).
    """

    a_w: float
    mtvv: float
    vdv: float
    a8: float
    vdv8: float

    def to_dict(self) -> dict:
        """Return report.json's ``exposure.error_db`` (these fields, in this order)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


@dataclass(frozen=True)
class ExposureComparison:
    """
    The ISO 2631-1 exposure of the measured and of the predicted seat, compared.

    Attributes
    ----------
    measured : SeatExposure
        Of the measured seat.
    predicted : SeatExposure or None
        Of the predicted seat (``None``: not computed).
    error_db : ExposureErrors or None
        Predicted over measured, ``20 log10``, dB, per value (``a_w``, ``mtvv``,
        ``vdv``, ``a8``, ``vdv8``; NaN where either is 0).
    weighting : str or None
        ``'Wk'``.
    k : float or None
        Axis factor, 1.0.
    exposure_s : float or None
        Daily exposure duration of A(8) and VDV(8), s.
    """

    measured: SeatExposure
    predicted: SeatExposure | None = None
    error_db: ExposureErrors | None = None
    weighting: str | None = None
    k: float | None = None
    exposure_s: float | None = None

    def of(self, who: str) -> SeatExposure | None:
        """Return :attr:`measured` or :attr:`predicted` by name (``None``: not computed)."""
        return {'measured': self.measured, 'predicted': self.predicted}[who]

    def to_dict(self) -> dict:
        """Return the values set as a JSON-ready dict (``report.json`` ``exposure``)."""
        d = _set(self)
        for who in ('measured', 'predicted'):
            if who in d:
                d[who] = d[who].to_dict()
        if 'error_db' in d:
            d['error_db'] = d['error_db'].to_dict()
        return d


def centred(y: np.ndarray) -> np.ndarray:
    """
    Remove the mean of a run of samples; zeros where the run is flat.

    A dead sensor's constant output leaves about 1e-15 m/s^2 of rounding after its mean is
    removed; read as a level it would give ratios of -300 dB and noise-only correlations.
    Zeros make every level 0 and every ratio NaN (no measurement). Flat is
    :func:`vibtx_ros.analysis.liveness.is_flat`, the one rule for a constant signal.

    Parameters
    ----------
    y : numpy.ndarray
        ``(n,)`` samples of one valid run, n >= 1.

    Returns
    -------
    numpy.ndarray
        ``(n,)`` ``y - mean(y)``, or zeros when ``y`` is flat.
    """
    c = y - np.mean(y)
    return np.zeros_like(c) if is_flat(y) else c


def exposure_over(a: np.ndarray, runs: list[tuple[int, int]], fs: float,
                  exposure_s: float = 8 * 3600.0) -> SeatExposure:
    """
    ISO 2631-1 values (Wk, k = 1) of a vertical acceleration over runs of rows, combined.

    Each run is evaluated on its own (mean removed); the runs combine as one
    exposure: energy-weighted :math:`a_w`, fourth-power sum for VDV, maximum MTVV.

    Parameters
    ----------
    a : numpy.ndarray
        ``(n,)`` acceleration, m/s^2.
    runs : list of (int, int)
        ``[start, stop)`` rows of each valid run (:func:`row_runs`).
    fs : float
        Sample rate, Hz, >= 100 (below 200 the weighting's band ends at ``fs / 2``:
        :func:`vibtx_ros.signal.iso2631.band_limit`).
    exposure_s : float
        Daily exposure duration for A(8) and VDV(8), s.

    Returns
    -------
    SeatExposure
        ``a_w, mtvv, vdv, crest_factor, a8, vdv8`` (m/s^2, m/s^1.75, NaN without a
        run), ``duration_s``, ``runs`` and the exposure ``level``.
    """
    parts = []
    for i0, i1 in runs:
        m = exposure_metrics(centred(a[i0:i1]), fs, kind='Wk', k=1.0, exposure_s=exposure_s)
        parts.append((i1 - i0, {k: float(getattr(m, k)) for k in EXPOSURE_KEYS}))
    if not parts:
        return SeatExposure(**dict.fromkeys(EXPOSURE_KEYS, math.nan), duration_s=0.0, runs=0,
                            level='')
    if len(parts) == 1:
        n, m = parts[0]
        return SeatExposure(**m, duration_s=n / fs, runs=1,
                            level=exposure_level(m['a8'], m['vdv8']))
    n_tot = sum(n for n, _ in parts)
    a_w = math.sqrt(sum(n * m['a_w'] ** 2 for n, m in parts) / n_tot)
    vdv = sum(m['vdv'] ** 4 for _, m in parts) ** 0.25
    t_meas = n_tot / fs
    a8 = a_w * math.sqrt(exposure_s / 28800.0)
    vdv8 = vdv * (exposure_s / t_meas) ** 0.25
    return SeatExposure(a_w=a_w, mtvv=max(m['mtvv'] for _, m in parts), vdv=vdv,
                        crest_factor=(max(m['crest_factor'] * m['a_w'] for _, m in parts) / a_w
                                      if a_w > 0 else math.nan),
                        a8=a8, vdv8=vdv8, duration_s=t_meas, runs=len(parts),
                        level=exposure_level(a8, vdv8))


@dataclass(frozen=True)
class Excerpt:
    """
    The fully valid stretch of a record with the most measured vibration (the report's plot).

    :attr:`AnalysisResult.excerpt <vibtx_ros.analysis.AnalysisResult>`; not in report.json.
    """

    t: np.ndarray
    """``(n,)`` stamps from the grid's start, s (empty: no stretch long enough)."""
    measured: np.ndarray
    """``(n,)`` measured seat acceleration, m/s^2."""
    predicted: np.ndarray
    """``(n,)`` predicted seat acceleration, m/s^2."""
    t0_abs: float = math.nan
    """The grid's first stamp, s (NaN: no excerpt)."""


def excerpt(t: np.ndarray, ym: np.ndarray, yp: np.ndarray, ok: np.ndarray, fs: float,
            length_s: float) -> Excerpt:
    """Pick the fully valid stretch of ``length_s`` with the most measured vibration."""
    runs = row_runs(ok)
    longest = max((b - a for a, b in runs), default=0)
    L = max(2, min(int(round(length_s * fs)), longest))
    bad = np.concatenate([[0], np.cumsum(~ok)])
    e = np.where(ok, ym - np.mean(ym[ok]), 0.0) ** 2 if ok.any() else np.zeros(ok.size)
    ce = np.concatenate([[0.0], np.cumsum(e)])
    # every half second, and the start and end of each valid run (a run shorter than
    # the grid of starts, or ending off it, still gives its excerpt)
    ends = [x for a, b in runs if b - a >= L for x in (a, b - L)]
    starts = np.unique(np.concatenate([np.arange(0, t.size - L + 1, max(1, int(fs / 2))),
                                       np.asarray(ends, dtype=int)])).astype(int)
    full = starts[bad[starts + L] == bad[starts]]
    if full.size == 0:
        return Excerpt(np.zeros(0), np.zeros(0), np.zeros(0))
    i0 = int(full[np.argmax(ce[full + L] - ce[full])])
    sl = slice(i0, i0 + L)
    return Excerpt(t[sl] - t[0], ym[sl].copy(), yp[sl].copy(), float(t[0]))


@dataclass(frozen=True)
class TimeComparison:
    """
    Measured and predicted seat acceleration compared in the time domain.

    Over the compared rows: valid, settled runs of 1 s or more, each with its mean
    removed (gravity, offsets). With no such run only :attr:`n` (0) and :attr:`s` (0.0)
    are set; the values are ``None`` then (not computed, not a number).

    Attributes
    ----------
    rms_measured, rms_predicted, rms_error : float or None
        R.m.s. of the measured and of the predicted seat acceleration and of their
        difference (predicted - measured), m/s^2.
    rel_rms_error : float or None
        ``rms_error / rms_measured`` (NaN without measured vibration).
    rms_ratio_db : float or None
        ``20 log10(rms_measured / rms_predicted)``, dB.
    correlation : float or None
        Correlation coefficient of the two.
    n : int
        Rows compared.
    s : float
        Time compared, s.
    runs : int or None
        Valid runs the rows come from.
    note : str or None
        How the values were computed.
    """

    rms_measured: float | None = None
    rms_predicted: float | None = None
    rms_error: float | None = None
    rel_rms_error: float | None = None
    rms_ratio_db: float | None = None
    correlation: float | None = None
    n: int = 0
    s: float = 0.0
    runs: int | None = None
    note: str | None = None

    def to_dict(self) -> dict:
        """Return the values set as a JSON-ready dict (``report.json`` ``time``)."""
        return _set(self)


@dataclass(frozen=True)
class TimeDomain:
    """
    The time-domain comparison of one record.

    Parameters
    ----------
    time : TimeComparison or None
        :attr:`AnalysisResult.time <vibtx_ros.analysis.AnalysisResult>`.
    exposure : ExposureComparison or None
        :attr:`AnalysisResult.exposure <vibtx_ros.analysis.AnalysisResult>`.
    excerpt : Excerpt or None
        :attr:`AnalysisResult.excerpt <vibtx_ros.analysis.AnalysisResult>`.
    warnings : list of str
        No stretch long enough to compare.
    """

    time: TimeComparison | None
    exposure: ExposureComparison | None = None
    excerpt: Excerpt | None = None
    warnings: list[str] = field(default_factory=list)


def time_domain(t: np.ndarray, ym: np.ndarray, yp: np.ndarray, ok: np.ndarray, fs: float,
                params: AnalysisParams) -> TimeDomain:
    """
    R.m.s. error, correlation and ISO 2631-1 exposure of measured vs predicted.

    Parameters
    ----------
    t : numpy.ndarray
        ``(n,)`` grid stamps, s.
    ym, yp : numpy.ndarray
        ``(n,)`` measured and predicted seat acceleration, m/s^2.
    ok : numpy.ndarray of bool
        ``(n,)`` compared rows.
    fs : float
        Grid rate, Hz.
    params : AnalysisParams
        ``exposure_s``, ``excerpt_s``.

    Returns
    -------
    TimeDomain
        The values, or only ``time = TimeComparison()`` (n = 0) and a warning when no
        valid stretch of 1 s or more exists.
    """
    runs = [r for r in row_runs(ok) if r[1] - r[0] >= int(fs)]
    if not runs:
        return TimeDomain(TimeComparison(), warnings=[
            'no valid stretch of 1 s or more: no time-domain comparison'])
    m = np.concatenate([centred(ym[a:b]) for a, b in runs])
    p = np.concatenate([centred(yp[a:b]) for a, b in runs])
    e = p - m
    rms_m, rms_p, rms_e = (float(np.sqrt(np.mean(x ** 2))) for x in (m, p, e))
    corr = float(np.corrcoef(m, p)[0, 1]) if rms_m > 0 and rms_p > 0 else math.nan
    time = TimeComparison(
        rms_measured=rms_m, rms_predicted=rms_p, rms_error=rms_e,
        rel_rms_error=rms_e / rms_m if rms_m > 0 else math.nan,
        # a dead (flat) seat or prediction has no level to compare: no measurement, not -inf dB
        rms_ratio_db=(float(20 * np.log10(rms_m / rms_p)) if rms_m > 0 and rms_p > 0
                      else math.nan),
        correlation=corr, n=int(m.size), s=m.size / fs, runs=len(runs),
        note='means removed per valid run (gravity, offsets)')
    ex_m = exposure_over(ym, runs, fs, params.exposure_s)
    ex_p = exposure_over(yp, runs, fs, params.exposure_s)
    error_db = {}
    for k in ('a_w', 'mtvv', 'vdv', 'a8', 'vdv8'):
        m_k, p_k = getattr(ex_m, k), getattr(ex_p, k)
        error_db[k] = float(20 * np.log10(p_k / m_k)) if m_k > 0 and p_k > 0 else math.nan
    exposure = ExposureComparison(ex_m, ex_p, ExposureErrors(**error_db), weighting='Wk', k=1.0,
                                  exposure_s=params.exposure_s)
    return TimeDomain(time, exposure, excerpt(t, ym, yp, ok, fs, params.excerpt_s))
