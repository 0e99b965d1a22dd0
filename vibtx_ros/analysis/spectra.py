# SPDX-License-Identifier: Apache-2.0
r"""
Welch cross-spectral matrix of the compared rows: inputs, measured and predicted seat.

The columns of ``S`` are the model's input channels, the measured seat and the predicted
seat; only Welch segments lying entirely in compared rows are averaged
(:func:`vibtx_ros.signal.estimation.cross_spectral_matrix`). :func:`segment_rows` shortens
the segment (with a warning) until ``min_averages`` segments fit.

Frequencies are in Hz; ``G`` is ``(n_freq, n_columns, n_columns)``, one-sided, in the
columns' units squared per Hz.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import NamedTuple

import numpy as np

from vibtx_ros.analysis.params import AnalysisParams
from vibtx_ros.errors import BagError, SignalError
from vibtx_ros.signal import estimation as est
from vibtx_ros.signal.cleaning import MAX_VALUE
from vibtx_ros.signal.iso2631 import BandLimit, band_limit

__all__ = ['Bands', 'SpectralSummary', 'Spectra', 'check_magnitudes', 'comparison_bands',
           'cross_spectra', 'n_segments', 'segment_rows']


def n_segments(ok: np.ndarray, nperseg: int, overlap: float) -> int:
    """Welch segments of ``nperseg`` rows lying entirely in valid rows."""
    step = max(1, nperseg - int(math.floor(overlap * nperseg + 0.5)))
    starts = np.arange(0, ok.size - nperseg + 1, step)
    bad = np.concatenate([[0], np.cumsum(~ok)])
    return int((bad[starts + nperseg] == bad[starts]).sum())


def segment_rows(name: str, ok: np.ndarray, fs: float,
                 params: AnalysisParams) -> tuple[int, list[str]]:
    """
    Return ``segment_s`` in rows, shortened (with a warning) to get ``min_averages``.

    Halves the length down to ``min_segment_s`` while fewer than ``min_averages``
    complete valid segments fit.

    Returns
    -------
    nperseg : int
        Segment length, rows.
    warnings : list of str
        A shortened segment, or too few averages.

    Raises
    ------
    BagError
        Not even two segments fit.
    """
    n = int(round(params.segment_s * fs))
    n_min = max(8, int(round(params.min_segment_s * fs)))
    k = n_segments(ok, n, params.overlap) if ok.size >= n else 0
    n0, k0 = n, k
    while k < params.min_averages and n // 2 >= n_min:
        n //= 2
        k = n_segments(ok, n, params.overlap)
    if k < 2:
        raise BagError(f'{name}: only {ok.sum() / fs:.1f} s of valid, settled data where '
                       f'all topics overlap: fewer than 2 Welch segments of '
                       f'{n / fs:g} s (segment_s={params.segment_s:g} s, min_segment_s='
                       f'{params.min_segment_s:g} s)')
    if n != n0:
        return n, [f'Welch segment shortened from {n0 / fs:g} s ({k0} averages) to '
                   f'{n / fs:g} s ({k} averages, resolution {fs / n:.3g} Hz) to get '
                   f'min_averages={params.min_averages} from '
                   f'{ok.sum() / fs:.1f} s of valid data']
    if k < params.min_averages:
        return n, [f'only {k} Welch averages of {n / fs:g} s: coherence and random '
                   'errors are coarse']
    return n, []


def check_magnitudes(S: np.ndarray, names: Sequence[str], t: np.ndarray) -> None:
    """
    Name the column whose compared rows are non-finite or too large for the spectra.

    Raises
    ------
    SignalError
        Naming the column, the first bad value and its time.
    """
    for j, name in enumerate(names):
        col = S[:, j]
        bad = ~(np.abs(col) <= MAX_VALUE)   # NaN and inf too (a convolution overflow)
        if bad.any():
            i = int(np.argmax(bad))
            raise SignalError(f'{name}: value {col[i]:.3g} at t={t[i]:.3f} s ({int(bad.sum())} '
                              f'compared rows beyond +-{MAX_VALUE:g} or not finite); are '
                              'its values in SI units?')


@dataclass(frozen=True)
class SpectralSummary:
    """
    How the spectra of one bag were estimated (Welch), report.json's ``spectral``.

    :attr:`AnalysisResult.spectral <vibtx_ros.analysis.AnalysisResult>`; :meth:`to_dict`
    gives report.json's keys in its order.
    """

    nperseg: int
    """Segment length, rows."""
    noverlap: int
    """Rows shared by consecutive segments."""
    n_avg: int
    """Segments averaged."""
    n_d: float
    """Equivalent number of independent averages (overlap and window)."""
    df: float
    """Frequency resolution, Hz."""
    window: str
    """Segment window (``'hann'``)."""
    detrend: str
    """Per-segment detrending."""
    f_max_hz: float
    """Highest frequency kept, Hz (NaN: none)."""
    weighting_band_limit: BandLimit | None
    """What the ISO 2631-1 weighting leaves out of the measured seat below 200 Hz; None at
    200 Hz and above."""

    def to_dict(self) -> dict:
        """Return report.json's ``spectral`` (these fields, in this order)."""
        bl = self.weighting_band_limit
        return {'nperseg': self.nperseg, 'noverlap': self.noverlap, 'n_avg': self.n_avg,
                'n_d': self.n_d, 'df': self.df, 'window': self.window,
                'detrend': self.detrend, 'f_max_hz': self.f_max_hz,
                'weighting_band_limit': asdict(bl) if bl is not None else None}


@dataclass(frozen=True)
class Spectra:
    """
    Cross spectra of the compared rows, up to ``f_keep_hz``.

    Parameters
    ----------
    f : numpy.ndarray
        ``(n_freq,)`` frequencies, Hz (0 excluded).
    G : numpy.ndarray
        ``(n_freq, n_columns, n_columns)`` cross-spectral matrix.
    fs : float
        Grid rate, Hz.
    nperseg : int
        Segment length, rows.
    n_avg : int
        Segments averaged.
    n_d : float
        Equivalent number of independent averages (overlap and window).
    summary : SpectralSummary
        How they were estimated (report.json's ``spectral``).
    warnings : list of str
        What the ISO 2631-1 weighting leaves out of the measured seat below 200 Hz.
    """

    f: np.ndarray
    G: np.ndarray
    fs: float
    nperseg: int
    n_avg: int
    n_d: float
    summary: SpectralSummary
    warnings: list[str] = field(default_factory=list)

    @property
    def df(self) -> float:
        """Frequency resolution, Hz."""
        return self.fs / self.nperseg


def cross_spectra(S: np.ndarray, ok: np.ndarray, fs: float, nperseg: int,
                  params: AnalysisParams) -> Spectra:
    """
    Welch cross-spectral matrix of the columns of ``S`` over the ``ok`` rows.

    Parameters
    ----------
    S : numpy.ndarray
        ``(n, n_columns)`` signals (0 outside ``ok``): the inputs, the measured seat,
        the predicted seat.
    ok : numpy.ndarray of bool
        ``(n,)`` compared rows.
    fs : float
        Grid rate, Hz.
    nperseg : int
        Segment length, rows.
    params : AnalysisParams
        ``overlap, window, detrend, f_keep_hz``.

    Returns
    -------
    Spectra
        The spectra from just above 0 Hz to ``f_keep_hz``; below 200 Hz, with what the
        ISO 2631-1 weighting's band (ending at ``fs / 2``) leaves out of the measured
        seat's a_w, estimated from its spectrum's trend
        (:func:`vibtx_ros.signal.iso2631.band_limit`).
    """
    f_all, G_all, n_avg = est.cross_spectral_matrix(
        S, fs, nperseg=nperseg, overlap=params.overlap, window=params.window,
        detrend=params.detrend, valid=ok)
    keep = (f_all > 0) & (f_all <= params.f_keep_hz)
    f, G = f_all[keep], G_all[keep]
    n_d = est.equivalent_averages(n_avg, nperseg, params.overlap, params.window)
    bl = band_limit(fs, 'Wk', f_all, G_all[:, -2, -2].real)   # the measured seat
    summary = SpectralSummary(nperseg, int(round(params.overlap * nperseg)), int(n_avg),
                              float(n_d), float(fs / nperseg), params.window, params.detrend,
                              float(f[-1]) if f.size else math.nan, bl)
    return Spectra(f=f, G=G, fs=fs, nperseg=nperseg, n_avg=int(n_avg), n_d=float(n_d),
                   summary=summary, warnings=[bl.message()] if bl is not None else [])


class Bands(NamedTuple):
    """The 1/3-octave comparison bands: centre, lower and upper frequencies, Hz."""

    centres: np.ndarray
    lo: np.ndarray
    hi: np.ndarray

    @property
    def span(self) -> tuple[float, float]:
        """Lowest and highest frequency of the comparison range, Hz."""
        return float(self.lo[0]), float(self.hi[-1])

    def inside(self, f: np.ndarray, b: int) -> np.ndarray:
        """Bins of ``f`` in band ``b`` (``lo <= f < hi``)."""
        return (f >= self.lo[b]) & (f < self.hi[b])


def comparison_bands(params: AnalysisParams) -> Bands:
    """Return the 1/3-octave bands from ``band_lo_hz`` to ``band_hi_hz``."""
    return Bands(*est.third_octave_bands(params.band_lo_hz, params.band_hi_hz))
