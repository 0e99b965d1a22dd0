# SPDX-License-Identifier: Apache-2.0
r"""
Spectral estimation of measured transmissibilities and inertances.

Welch cross-spectral matrix of aligned channels, SISO H1/H2 and coherence,
MIMO H1 with multiple and partial coherences, the Bendat & Piersol random error
of ``|H|``, base-10 third-octave bands and band statistics comparing measured
and predicted FRFs, and resonance peaks with half-power damping.

Conventions
-----------
The one-sided cross-spectral density of channels ``i`` and ``j`` is that of
:func:`scipy.signal.csd` (``scaling='density'``, units^2/Hz):

.. math:: G_{ij}(f) = \frac{2}{n_d f_s \sum_n w_n^2}
          \sum_{s=1}^{n_d} X_{i,s}^*(f) X_{j,s}(f),

with ``X_{i,s}`` the DFT of the detrended, windowed segment ``s`` (DC and, for
even ``nperseg``, Nyquist not doubled). Hence ``G_xy / G_xx`` is the FRF from
``x`` to ``y``. Frequency axes come first; frequencies are in Hz.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

import numpy as np

from vibtx_ros.errors import SignalError
from vibtx_ros.settings import Setting

__all__ = ['OVERLAP', 'PEAK_RISE', 'BandStats', 'MimoH1', 'Peak', 'WelchPlan', 'band_statistics',
           'cross_spectral_matrix', 'equivalent_averages', 'frac', 'mimo_h1', 'peak_and_damping',
           'random_error_magnitude', 'siso', 'third_octave_bands', 'welch_plan']

OVERLAP = Setting('overlap', 0.5, 'Welch segment overlap fraction (Hann window: 0.5-0.67)', '',
                  0.0, 0.9)
"""The Welch overlap, one setting of the analysis and of the fit (``vibtx update``)."""

DETRENDS = ('linear', 'constant')
PEAK_RISE = 0.2   #: least rise of a peak above its valleys, fraction of its height


def _signal():
    """Return :mod:`scipy.signal`, imported on first use (0.5-1 s of every start otherwise)."""
    import scipy.signal  # noqa: PLC0415 -- start-up: scipy.signal

    return scipy.signal


def _window(window, nperseg: int) -> np.ndarray:
    if isinstance(window, str | tuple):
        return _signal().get_window(window, nperseg)
    return np.asarray(window, dtype=float)


def _noverlap(nperseg: int, overlap: float) -> int:
    if not 0.0 <= overlap < 1.0:
        raise SignalError(f'overlap={overlap!r} must be in [0, 1)')
    nov = int(np.floor(overlap * nperseg + 0.5))
    return min(nov, nperseg - 1)


@dataclass(frozen=True)
class WelchPlan:
    """
    The segments of a Welch estimate: where they start, the window, detrending and scale.

    Build it with :func:`welch_plan`. :meth:`spectra` gives the detrended,
    windowed DFTs of the segments of any signal on the same grid, so two
    estimates made with one plan use the same rows, segments and window
    (their estimator biases are the same).

    Parameters
    ----------
    fs : float
        Sample rate, Hz.
    nperseg : int
        Segment length, samples.
    starts : numpy.ndarray of int
        First row of every segment used.
    window : numpy.ndarray
        ``(nperseg,)`` window.
    detrend : str
        ``'linear'`` or ``'constant'``.
    """

    fs: float
    nperseg: int
    starts: np.ndarray
    window: np.ndarray
    detrend: str

    @property
    def f_hz(self) -> np.ndarray:
        """Frequencies of the DFT lines, Hz, ``(nperseg // 2 + 1,)``."""
        return np.fft.rfftfreq(self.nperseg, 1.0 / self.fs)

    @property
    def n_avg(self) -> int:
        """Number of segments."""
        return int(self.starts.size)

    def density(self, lines: np.ndarray | None = None) -> np.ndarray:
        """
        Factor from summed segment products to a one-sided density, per DFT line.

        ``G_ij = density * sum_s conj(X_i,s) X_j,s`` (units^2/Hz): ``2 / (fs
        sum(w^2) n_avg)``, not doubled at DC and, for even ``nperseg``, Nyquist.
        """
        k = np.arange(self.nperseg // 2 + 1) if lines is None else np.asarray(lines)
        c = np.full(k.shape, 2.0 / (self.fs * float(np.sum(self.window ** 2)) * self.n_avg))
        c[k == 0] /= 2.0
        if self.nperseg % 2 == 0:
            c[k == self.nperseg // 2] /= 2.0
        return c

    def spectra(self, X, lines: np.ndarray | None = None, segments=None) -> np.ndarray:
        """
        Detrended, windowed DFTs of the segments of ``X``.

        Parameters
        ----------
        X : array_like
            ``(n, m)`` (or ``(n,)``) samples on the plan's grid.
        lines : array_like of int, optional
            DFT lines to keep (all by default).
        segments : slice or array_like, optional
            Which segments (all by default).

        Returns
        -------
        numpy.ndarray of complex
            ``(n_seg, n_lines, m)``.
        """
        X = np.asarray(X, dtype=float)
        if X.ndim == 1:
            X = X[:, None]
        starts = self.starts if segments is None else self.starts[segments]
        seg = X[starts[:, None] + np.arange(self.nperseg)]          # (b, nperseg, m)
        F = np.fft.rfft(seg * self.window[None, :, None], axis=1)     # (b, n_freq, m)
        pinv, WV = self._trend
        if lines is not None:  # the trend's DFT on the kept lines only (the same sums)
            F, WV = F[:, np.asarray(lines)], WV[np.asarray(lines)]
        F -= np.einsum('kj,bjm->bkm', WV, np.einsum('jn,bnm->bjm', pinv, seg))
        return F

    @cached_property
    def _trend(self) -> tuple[np.ndarray, np.ndarray]:
        """
        Least-squares trend fit of a segment and the windowed DFTs of its basis.

        Detrending is a projection, so the DFT of the windowed, detrended segment is
        that of the windowed segment minus its fitted trend's, ``WV @ (pinv @ x)``.
        """
        n = np.arange(self.nperseg, dtype=float)
        V = np.ones((self.nperseg, 1)) if self.detrend == 'constant' else \
            np.column_stack([np.ones(self.nperseg), n - n.mean()])
        return np.linalg.pinv(V), np.fft.rfft(V * self.window[:, None], axis=0)


def welch_plan(n: int, fs: float, *, nperseg: int, overlap: float = 0.5, window='hann',
               detrend: str = 'linear', valid=None) -> WelchPlan:
    """
    Plan the segments of a Welch estimate over ``n`` rows.

    Parameters
    ----------
    n : int
        Rows of the signals.
    fs : float
        Sample rate, Hz.
    nperseg : int
        Segment length, samples (frequency resolution ``fs / nperseg`` Hz).
    overlap : float
        Segment overlap as a fraction of ``nperseg``; ``noverlap =
        round(overlap * nperseg)``.
    window : str or tuple or array_like
        Window, as for :func:`scipy.signal.get_window` (periodic).
    detrend : {'linear', 'constant'}
        Per-segment detrending.
    valid : array_like of bool, optional
        ``(n,)`` mask of usable rows; segments touching an invalid row are
        skipped.

    Returns
    -------
    WelchPlan
        The segments.

    Raises
    ------
    SignalError
        On bad parameters or no complete valid segment.
    """
    nperseg = int(nperseg)
    if not 2 <= nperseg <= n:
        raise SignalError(f'nperseg={nperseg} must be in [2, n={n}]')
    fs = float(fs)
    if not (np.isfinite(fs) and fs > 0):
        raise SignalError(f'fs={fs!r} Hz must be positive')
    if detrend not in DETRENDS:
        raise SignalError(f'detrend={detrend!r} must be one of {DETRENDS}')
    step = nperseg - _noverlap(nperseg, overlap)
    starts = np.arange(0, n - nperseg + 1, step)
    if valid is not None:
        valid = np.asarray(valid, dtype=bool).ravel()
        if valid.shape != (n,):
            raise SignalError(f'valid has shape {valid.shape}, expected ({n},)')
        cum = np.concatenate([[0], np.cumsum(~valid)])
        starts = starts[cum[starts + nperseg] == cum[starts]]
    if starts.size == 0:
        raise SignalError(f'no complete valid segment of nperseg={nperseg} samples '
                          f'among n={n}')
    win = _window(window, nperseg)
    if win.shape != (nperseg,):
        raise SignalError(f'window has {win.size} points, expected nperseg={nperseg}')
    return WelchPlan(fs, nperseg, starts, win, detrend)


def cross_spectral_matrix(X, fs: float, *, nperseg: int, overlap: float = 0.5,
                          window='hann', detrend: str = 'linear', valid=None,
                          batch: int = 64) -> tuple[np.ndarray, np.ndarray, int]:
    """
    One-sided Welch cross-spectral matrix of all channel pairs.

    Parameters
    ----------
    X : array_like
        Uniformly sampled channels, ``(n, n_ch)`` (or ``(n,)``).
    fs : float
        Sample rate, Hz.
    nperseg : int
        Segment length, samples (frequency resolution ``fs / nperseg`` Hz).
    overlap : float
        Segment overlap as a fraction of ``nperseg`` (0.5 or 0.67 are usual
        with a Hann window); ``noverlap = round(overlap * nperseg)``.
    window : str or tuple or array_like
        Window, as for :func:`scipy.signal.get_window` (periodic).
    detrend : {'linear', 'constant'}
        Per-segment detrending.
    valid : array_like of bool, optional
        ``(n,)`` mask of usable samples; segments touching an invalid sample
        are skipped (their values may be ``nan``).
    batch : int
        Segments transformed at once (memory versus speed).

    Returns
    -------
    f_hz : numpy.ndarray
        Frequencies, Hz, ``(nperseg // 2 + 1,)``.
    G : numpy.ndarray of complex
        ``(n_freq, n_ch, n_ch)``, ``G[:, i, j] = csd(x_i, x_j)`` in units^2/Hz;
        Hermitian in ``(i, j)``, real non-negative diagonal (the PSDs).
    n_avg : int
        Number of segments averaged. For error bounds use
        :func:`equivalent_averages`, which accounts for the overlap.

    Raises
    ------
    SignalError
        On bad shapes or parameters, no complete valid segment, or non-finite
        values inside the segments used.
    """
    X = np.asarray(X, dtype=float)
    if X.ndim == 1:
        X = X[:, None]
    if X.ndim != 2:
        raise SignalError(f'X must be (n, n_ch), got shape {X.shape}')
    n, m = X.shape
    plan = welch_plan(n, fs, nperseg=nperseg, overlap=overlap, window=window,
                      detrend=detrend, valid=valid)
    starts = plan.starts
    bad = ~np.isfinite(X).all(axis=1)
    cum = np.concatenate([[0], np.cumsum(bad)])
    n_bad = int((cum[starts + plan.nperseg] - cum[starts]).astype(bool).sum())
    if n_bad:
        raise SignalError(f'{n_bad} of {starts.size} segments contain NaN/inf samples; '
                          'pass valid= to skip them')
    f_hz = plan.f_hz
    G = np.zeros((f_hz.size, m, m), dtype=complex)
    for b0 in range(0, starts.size, int(batch)):
        F = plan.spectra(X, segments=slice(b0, b0 + int(batch)))
        G += np.einsum('bfi,bfj->fij', F.conj(), F)
    G *= plan.density()[:, None, None]
    return f_hz, G, plan.n_avg


def equivalent_averages(n_avg: int, nperseg: int, overlap: float = 0.5,
                        window='hann') -> float:
    r"""
    Return the independent averages equivalent to ``n_avg`` overlapped segments.

    Welch (1967) for a Gaussian process with a spectrum smooth over the window
    bandwidth:

    .. math:: n_{eq} = \frac{n_{avg}}{1 + 2 \sum_{k\ge1} (1 - k / n_{avg}) \rho_k^2},
              \qquad \rho_k = \frac{\sum_n w_n w_{n + kD}}{\sum_n w_n^2},

    ``D`` the segment step. Hann, 50 % overlap: ``n_eq ~ 0.95 n_avg``; 67 %:
    ``~ 0.69 n_avg``. Use it as ``n_d`` in :func:`random_error_magnitude`.

    Parameters
    ----------
    n_avg : int
        Segments averaged.
    nperseg : int
        Segment length, samples.
    overlap : float
        Fraction of overlap, as in :func:`cross_spectral_matrix`.
    window : str or tuple
        Window specification.

    Returns
    -------
    float
        Equivalent number of independent averages.
    """
    nperseg = int(nperseg)
    step = nperseg - _noverlap(nperseg, overlap)
    w = _window(window, nperseg)
    e = np.sum(w ** 2)
    denom = 1.0
    k = 1
    while k * step < nperseg and k < n_avg:
        rho = np.sum(w[:nperseg - k * step] * w[k * step:]) / e
        denom += 2.0 * (1.0 - k / n_avg) * rho ** 2
        k += 1
    return float(n_avg / denom)


def siso(Gxx, Gyy, Gxy) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""
    H1, H2 and ordinary coherence from auto and cross spectra.

    .. math:: H_1 = \frac{G_{xy}}{G_{xx}}, \quad H_2 = \frac{G_{yy}}{G_{yx}}
              = \frac{G_{yy}}{G_{xy}^*}, \quad
              \gamma^2 = \frac{|G_{xy}|^2}{G_{xx} G_{yy}} = \frac{H_1}{H_2}.

    H1 is unbiased by output noise, H2 by input noise.

    Parameters
    ----------
    Gxx, Gyy : array_like
        Input and output auto spectra (real part used).
    Gxy : array_like
        Cross spectrum ``csd(x, y)`` (``G[:, i_x, i_y]`` of
        :func:`cross_spectral_matrix`).

    Returns
    -------
    H1, H2 : numpy.ndarray of complex
        FRF estimates, units of y per unit of x.
    coherence : numpy.ndarray
        In [0, 1].
    """
    Gxx = np.real(np.asarray(Gxx))
    Gyy = np.real(np.asarray(Gyy))
    Gxy = np.asarray(Gxy, dtype=complex)
    with np.errstate(divide='ignore', invalid='ignore'):
        H1 = Gxy / Gxx
        H2 = Gyy / np.conj(Gxy)
        coh = np.clip(np.abs(Gxy) ** 2 / (Gxx * Gyy), 0.0, 1.0)
    return H1, H2, coh


def random_error_magnitude(coherence, n_d: float) -> np.ndarray:
    r"""
    Return the normalized random error of an H1 gain estimate (Bendat & Piersol).

    .. math:: \varepsilon[|\hat H|] = \frac{\sqrt{1 - \gamma^2}}{|\gamma| \sqrt{2 n_d}}

    It is the standard deviation of ``|H1| / |H| - 1`` and, approximately, of
    the phase in rad, for ``eps`` small (< 0.2).

    Parameters
    ----------
    coherence : array_like
        Ordinary (or, for MIMO, the matching) coherence.
    n_d : float
        Number of independent averages (:func:`equivalent_averages`).

    Returns
    -------
    numpy.ndarray
        Dimensionless error.
    """
    coh = np.clip(np.asarray(coherence, dtype=float), 0.0, 1.0)
    with np.errstate(divide='ignore'):
        return np.sqrt(1.0 - coh) / (np.sqrt(coh) * np.sqrt(2.0 * n_d))


@dataclass
class MimoH1:
    """
    Result of :func:`mimo_h1`; ``n_in`` inputs, one output.

    Attributes
    ----------
    H : numpy.ndarray of complex
        ``(n_freq, n_in)``, FRF of each input to the output.
    multiple_coherence : numpy.ndarray
        ``(n_freq,)``, share of the output spectrum explained by all inputs.
    partial_coherence : numpy.ndarray
        ``(n_freq, n_in)``, coherence of each input with the output, both
        conditioned on all other inputs.
    cond : numpy.ndarray
        ``(n_freq,)``, 2-norm condition number of the input matrix ``Gxx``.
    input_coherence : numpy.ndarray
        ``(n_freq, n_in, n_in)``, ordinary coherence between input pairs.
    random_error : numpy.ndarray or None
        ``(n_freq, n_in)``, normalized random error of ``|H|`` (if ``n_d`` given).
    """

    H: np.ndarray
    multiple_coherence: np.ndarray
    partial_coherence: np.ndarray
    cond: np.ndarray
    input_coherence: np.ndarray
    random_error: np.ndarray | None = None


def _inv(A: np.ndarray) -> np.ndarray:
    try:
        return np.linalg.inv(A)
    except np.linalg.LinAlgError:
        return np.linalg.pinv(A)


def mimo_h1(G, inputs: Sequence[int], output: int, *, n_d: float | None = None) -> MimoH1:
    r"""
    Multiple-input H1 estimate ``H = Gxx^{-1} Gxy`` with its diagnostics.

    With ``y = sum_i H_i x_i + n`` and the convention of
    :func:`cross_spectral_matrix`, ``G_{x_i y} = sum_j G_{x_i x_j} H_j``, so

    .. math:: H = G_{xx}^{-1} G_{xy}, \qquad
              \gamma^2_{y:x} = \frac{G_{xy}^H G_{xx}^{-1} G_{xy}}{G_{yy}}.

    Partial coherences follow from the inverse ``P`` of the spectral matrix of
    ``(x_1 .. x_q, y)``: :math:`\gamma^2_{iy\cdot} = |P_{iy}|^2 / (P_{ii} P_{yy})`.
    The random error of ``|H_i|`` (Bendat & Piersol, multiple input) is

    .. math:: \varepsilon_i = \frac{1}{|H_i|} \sqrt{\frac{(1 - \gamma^2_{y:x}) G_{yy}
              [G_{xx}^{-1}]_{ii}}{2 (n_d - q + 1)}},

    which reduces to :func:`random_error_magnitude` for one input.

    Parameters
    ----------
    G : array_like
        Cross-spectral matrix ``(n_freq, n_ch, n_ch)``.
    inputs : sequence of int
        Channel indices of the inputs (``q`` of them).
    output : int
        Channel index of the output.
    n_d : float, optional
        Independent averages, for :attr:`MimoH1.random_error`.

    Returns
    -------
    MimoH1
        FRFs (output units per input unit) and coherences.

    Raises
    ------
    SignalError
        On bad indices.
    """
    G = np.asarray(G, dtype=complex)
    if G.ndim != 3 or G.shape[1] != G.shape[2]:
        raise SignalError(f'G must be (n_freq, n_ch, n_ch), got {G.shape}')
    ins = [int(i) for i in inputs]
    out = int(output)
    n_ch = G.shape[1]
    if (not ins or len(set(ins)) != len(ins) or out in ins
            or not all(0 <= i < n_ch for i in [*ins, out])):
        raise SignalError(f'inputs={list(inputs)} and output={output} must be distinct '
                          f'channels in 0..{n_ch - 1}')
    q = len(ins)
    Gxx = G[:, ins][:, :, ins]
    Gxy = G[:, ins, out]
    Gyy = G[:, out, out].real
    Gxx_inv = _inv(Gxx)
    H = np.einsum('fij,fj->fi', Gxx_inv, Gxy)
    with np.errstate(divide='ignore', invalid='ignore'):
        mult = np.clip(np.einsum('fi,fi->f', Gxy.conj(), H).real / Gyy, 0.0, 1.0)
        d = np.real(np.diagonal(Gxx, axis1=1, axis2=2))
        coh_in = np.abs(Gxx) ** 2 / (d[:, :, None] * d[:, None, :])
        P = _inv(G[:, ins + [out]][:, :, ins + [out]])
        pd = np.real(np.diagonal(P, axis1=1, axis2=2))
        partial = np.clip(np.abs(P[:, :q, q]) ** 2 / (pd[:, :q] * pd[:, q:q + 1]), 0.0, 1.0)
        err = None
        if n_d is not None:
            dof = 2.0 * (float(n_d) - q + 1)
            gxx_ii = np.real(np.diagonal(Gxx_inv, axis1=1, axis2=2))
            err = np.sqrt((1.0 - mult)[:, None] * Gyy[:, None] * gxx_ii / dof) / np.abs(H)
    return MimoH1(H=H, multiple_coherence=mult, partial_coherence=partial,
                  cond=np.linalg.cond(Gxx), input_coherence=coh_in, random_error=err)


# -- bands -------------------------------------------------------------------------------
def third_octave_bands(fmin: float = 0.5, fmax: float = 20.0
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Base-10 one-third-octave bands (IEC 61260-1 / ISO 266) from ``fmin`` to ``fmax``.

    Exact centres ``10^(n/10)`` Hz (``n`` integer, nominal 0.5, 0.63, 0.8, 1,
    1.25 ... Hz), edges ``centre * 10^(-+1/20)``. ``fmin`` and ``fmax`` select the
    bands whose nominal centre is nearest.

    Parameters
    ----------
    fmin, fmax : float
        Lowest and highest band centres, Hz.

    Returns
    -------
    centres, lower, upper : numpy.ndarray
        Band centres and edges, Hz; ``upper[k] == lower[k + 1]``.
    """
    if not 0 < fmin <= fmax:
        raise SignalError(f'third_octave_bands: need 0 < fmin={fmin} <= fmax={fmax}')
    n = np.arange(round(10 * np.log10(fmin)), round(10 * np.log10(fmax)) + 1)
    c = 10.0 ** (n / 10.0)
    return c, c * 10.0 ** (-1 / 20), c * 10.0 ** (1 / 20)


def frac(H_meas, H_pred, axis: int = 0) -> np.ndarray:
    r"""
    Frequency response assurance criterion of two FRFs.

    .. math:: \mathrm{FRAC} = \frac{|\sum_k H_{m,k}^* H_{p,k}|^2}
              {\sum_k |H_{m,k}|^2 \sum_k |H_{p,k}|^2} \in [0, 1]

    Parameters
    ----------
    H_meas, H_pred : array_like of complex
        Measured and predicted FRFs, same shape.
    axis : int
        Frequency axis summed over.

    Returns
    -------
    numpy.ndarray
        FRAC; 1 when the two FRFs differ only by a complex constant factor.
    """
    Hm = np.asarray(H_meas, dtype=complex)
    Hp = np.asarray(H_pred, dtype=complex)
    num = np.abs(np.sum(Hm.conj() * Hp, axis=axis)) ** 2
    with np.errstate(divide='ignore', invalid='ignore'):
        return num / (np.sum(np.abs(Hm) ** 2, axis=axis) * np.sum(np.abs(Hp) ** 2, axis=axis))


@dataclass
class BandStats:
    """
    Measured versus predicted FRF in frequency bands.

    Attributes
    ----------
    n_bins : numpy.ndarray of int
        ``(n_band,)`` frequency bins used in each band.
    magnitude_error_db : numpy.ndarray
        ``10 log10(sum |H_m|^2 / sum |H_p|^2)``, dB (energy-average magnitude ratio).
    phase_error_rad : numpy.ndarray
        ``angle(sum H_m H_p^*)``, rad in (-pi, pi] (weighted mean phase difference).
    frac : numpy.ndarray
        FRAC within the band.
    """

    n_bins: np.ndarray
    magnitude_error_db: np.ndarray
    phase_error_rad: np.ndarray
    frac: np.ndarray


def band_statistics(f_hz, H_meas, H_pred, lower, upper, *, mask=None) -> BandStats:
    """
    Compare a measured and a predicted FRF band by band.

    A bin at ``f`` belongs to the band ``lower <= f < upper``. Bands without
    bins give ``nan`` (and ``n_bins == 0``).

    Parameters
    ----------
    f_hz : array_like
        Frequencies, Hz, ``(n_freq,)``.
    H_meas, H_pred : array_like of complex
        FRFs, ``(n_freq,)`` or ``(n_freq, ...)``.
    lower, upper : array_like
        Band edges, Hz (e.g. from :func:`third_octave_bands`).
    mask : array_like of bool, optional
        Bins to use (e.g. ``coherence > 0.8``), broadcastable to ``H_meas``.

    Returns
    -------
    BandStats
        Per band (leading axis), trailing axes of the FRFs kept.
    """
    f = np.asarray(f_hz, dtype=float)
    Hm = np.asarray(H_meas, dtype=complex)
    Hp = np.asarray(H_pred, dtype=complex)
    if Hm.shape != Hp.shape or Hm.shape[0] != f.size:
        raise SignalError(f'band_statistics: f {f.shape}, H_meas {Hm.shape}, H_pred '
                          f'{Hp.shape} do not match')
    use = np.ones(Hm.shape, bool) if mask is None else np.broadcast_to(
        np.asarray(mask, bool).reshape(np.shape(mask) + (1,) * (Hm.ndim - np.ndim(mask))),
        Hm.shape)
    lo = np.atleast_1d(np.asarray(lower, float))
    hi = np.atleast_1d(np.asarray(upper, float))
    shape = (lo.size,) + Hm.shape[1:]
    out = {k: np.full(shape, np.nan) for k in ('mag', 'phase', 'frac')}
    nb = np.zeros(shape, int)
    for b in range(lo.size):
        inb = ((f >= lo[b]) & (f < hi[b])).reshape((-1,) + (1,) * (Hm.ndim - 1)) & use
        m = np.where(inb, Hm, 0)
        p = np.where(inb, Hp, 0)
        nb[b] = inb.sum(axis=0)
        cross = np.sum(m * p.conj(), axis=0)
        em = np.sum(np.abs(m) ** 2, axis=0)
        ep = np.sum(np.abs(p) ** 2, axis=0)
        with np.errstate(divide='ignore', invalid='ignore'):
            ok = nb[b] > 0
            out['mag'][b] = np.where(ok, 10 * np.log10(em / ep), np.nan)
            out['phase'][b] = np.where(ok, np.angle(cross), np.nan)
            out['frac'][b] = np.where(ok, np.abs(cross) ** 2 / (em * ep), np.nan)
    return BandStats(n_bins=nb, magnitude_error_db=out['mag'], phase_error_rad=out['phase'],
                     frac=out['frac'])


# -- modal ---------------------------------------------------------------------------------
class Peak(NamedTuple):
    """
    A resonance peak of ``|H|`` (:func:`peak_and_damping`).

    Attributes
    ----------
    f_hz : float
        Peak frequency, Hz (parabola through the three bins around the maximum).
    zeta : float
        Half-power damping ratio ``(f2 - f1) / (2 f_hz)``.
    magnitude : float
        ``|H|`` at the peak (the parabola's vertex), units of ``H``.
    f1_hz, f2_hz : float
        Half-power frequencies below and above the peak, Hz.
    """

    f_hz: float
    zeta: float
    magnitude: float
    f1_hz: float
    f2_hz: float


def _local_maxima(a: np.ndarray, sel: np.ndarray, min_rise: float) -> np.ndarray:
    """
    Return the bins ``sel`` that are maxima of ``a`` standing out of their flanks.

    A maximum counts when, on each side, ``a`` falls by ``min_rise`` of its height
    before it rises above it again (or the data end): the topographic prominence of
    :func:`scipy.signal.find_peaks`, relative to the height, over all bins (so the
    end of a selected run is a peak only when ``a`` falls beyond it).
    """
    x = np.where(np.isfinite(a), a, 0.0)
    idx, props = _signal().find_peaks(x, prominence=0.0)
    keep = (props['prominences'] >= min_rise * x[idx]) & sel[idx]
    return idx[keep]


def peak_and_damping(f_hz, H, *, band: tuple[float, float] | None = None, usable=None,
                     near: float | None = None, min_rise: float = PEAK_RISE) -> Peak:
    r"""
    Resonance frequency, half-power damping and height of an FRF peak.

    The peak of ``|H|`` (finite bins only) is refined by a parabola through the three
    bins around the maximum; the half-power frequencies ``f_1 < f_p < f_2`` where
    ``|H| = |H|_{peak} / \sqrt 2`` are interpolated linearly between bins (of all
    bins), and

    .. math:: \zeta = \frac{f_2 - f_1}{2 f_p}.

    Exact for a mobility (velocity / force) SDOF FRF; for receptance,
    accelerance or transmissibility the error is O(zeta^2) (about 1 % at
    zeta = 0.05).

    Which maximum: only maxima that rise at least ``min_rise`` of their height above
    the valleys to either side count (the random ripple of an estimate, a few % at 8
    averages and coherence 0.9, does not); of these, the highest in ``band`` at a
    ``usable`` bin or, with ``near`` (the frequency of the model's mode, Hz), the one
    nearest to it in log frequency, which must then be usable. A measured estimate of
    one mode may show as two humps beside a notch (inputs that are correlated, such as
    the wheels of one track): the model's mode tells which hump is its peak, and a
    side bump is never taken for it.

    Parameters
    ----------
    f_hz : array_like
        Increasing frequencies, Hz.
    H : array_like
        FRF (complex or magnitude), same length.
    band : (float, float), optional
        Search the peak in ``band[0] <= f <= band[1]`` Hz only; the half-power
        points may lie outside it.
    usable : array_like of bool, optional
        Bins where a peak may be read (e.g. a small random error); the half-power
        points are read from all bins.
    near : float, optional
        Follow the maximum nearest to this frequency, Hz (see above).
    min_rise : float
        The least rise of a maximum above its valleys, as a fraction of its height.

    Returns
    -------
    Peak
        Frequency (Hz), damping ratio, height and half-power frequencies (Hz).

    Raises
    ------
    SignalError
        If no maximum rises ``min_rise`` above its flanks (at a usable bin), the one
        nearest to ``near`` is not usable, or a half-power point is out of range.
    """
    f = np.asarray(f_hz, dtype=float)
    a = np.abs(np.asarray(H))
    if f.shape != a.shape or f.ndim != 1 or f.size < 3:
        raise SignalError(f'peak_and_damping: f {f.shape} and H {a.shape} must be equal 1-D '
                          'with >= 3 points')
    sel = np.isfinite(a) if band is None else (f >= band[0]) & (f <= band[1]) & np.isfinite(a)
    ok = np.ones(f.size, bool) if usable is None else np.asarray(usable, bool)
    where = '' if band is None else f' in {band[0]:g}..{band[1]:g} Hz'
    cand = _local_maxima(a, sel if near is not None else sel & ok, min_rise)
    if cand.size == 0:
        raise SignalError(f'no maximum of |H|{where} rises {100 * min_rise:g} % above its '
                          'flanks' + ('' if usable is None else ' at a usable bin'))
    if near is None:
        i = int(cand[np.argmax(a[cand])])
    else:
        i = int(cand[np.argmin(np.abs(np.log(f[cand] / near)))])
        if not ok[i]:
            raise SignalError(f'the peak nearest to {near:g} Hz, at '
                              f'{f[i]:g} Hz, is not at a usable bin')
    c2, c1, c0 = np.polyfit(f[i - 1:i + 2] - f[i], a[i - 1:i + 2], 2)
    df = -c1 / (2 * c2) if c2 < 0 else 0.0
    f_peak = f[i] + df
    a_peak = max(a[i], c0 + c1 * df + c2 * df ** 2)
    half = a_peak / np.sqrt(2.0)
    below_l = np.flatnonzero(a[:i] <= half)
    below_r = np.flatnonzero(a[i:] <= half)
    if below_l.size == 0 or below_r.size == 0:
        raise SignalError(f'a half-power point of the peak at '
                          f'{f_peak:g} Hz lies outside {f[0]:g}..{f[-1]:g} Hz')
    j = below_l[-1]
    f1 = f[j] + (half - a[j]) * (f[j + 1] - f[j]) / (a[j + 1] - a[j])
    k = i + below_r[0]
    f2 = f[k - 1] + (half - a[k - 1]) * (f[k] - f[k - 1]) / (a[k] - a[k - 1])
    return Peak(float(f_peak), float((f2 - f1) / (2.0 * f_peak)), float(a_peak), float(f1),
                float(f2))
