# SPDX-License-Identifier: Apache-2.0
r"""
The spectra a parameter fit reads from one record, and the model's seat prediction through them.

The fit compares the measured input-output cross spectra of a record with the
same estimate made on the model's prediction from the *measured inputs*:

.. math::

    r_i(f_k;\theta) = \hat G_{x_i y}(f_k) - \hat G_{x_i \hat y(\theta)}(f_k),\qquad
    \hat y(\theta) = \sum_j h_j(\theta) * x_j ,

both Welch estimates over the same settled rows, segments and window
(:class:`~vibtx_ros.signal.estimation.WelchPlan`), so their leakage and
resolution biases are the same and cancel; with :math:`\hat y` exact this is
the output-error form :math:`\hat G_{xy} - \hat G_{xx} H(\theta)` without the
bias a Welch :math:`\hat G_{xx}` times a sampled :math:`H` has near sharp modes.
Nothing is inverted, so it stays well posed when the wheel inputs are coherent
(front and rear see the same profile, delayed by the wheelbase). The
prediction is one FFT convolution of the whole record (zero padded; the
model FRF on the record's DFT lines, tapered to zero above the fitted band);
rows within :attr:`FitSpectra.settle_s` of the start or of an input gap, where
the unknown earlier inputs still matter, are not compared.

Weights: the residual is whitened per line by
:math:`Q_k = \hat G_{xx}^{+}(f_k) / G_{nn}(f_k)`, the inverse of its covariance
for independent output noise of PSD :math:`G_{nn}` given the measured inputs
(Bendat & Piersol: :math:`\mathrm{Cov}\,\hat G_{xn} = \hat G_{xx} G_{nn} / n_d`).
:math:`G_{nn}` starts as the conditioned output spectrum
:math:`\hat G_{yy} - \hat G_{yx}\hat G_{xx}^{+}\hat G_{xy}` (bias-corrected for
the :math:`n_d` equivalent averages, :func:`~vibtx_ros.signal.estimation.
equivalent_averages`) and can be replaced by the residual's own PSD at the fit
(:meth:`FitSpectra.with_noise`). The lines' residuals are not independent
(50 % overlapped Hann segments; neighbouring lines share the window's
bandwidth): :meth:`FitSpectra.score_covariance` gives the exact covariance of
the fit's score for that noise, which the interval estimate uses. The adequacy test
and the model selection use :attr:`FitSpectra.data_noise` instead, from the data alone
(:func:`lpm_noise`: the conditioned spectrum is inflated by leakage where a mode is
sharper than the Welch resolution, the residual's PSD counts model error as noise).

Units: frequencies Hz, accelerations m/s^2, forces N; the spectra in the
channels' units squared per Hz.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np
import scipy.fft as sfft

from vibtx_ros.errors import SignalError
from vibtx_ros.settings import Setting, Table
from vibtx_ros.signal import estimation as est

__all__ = ['SETTINGS', 'FitSettings', 'FitSpectra', 'fit_spectra', 'input_settle_time',
           'lpm_noise', 'settle_time']

#: Eigenvalues of the coherence-normalized input matrix below this share of the largest are
#: directions the record does not excite (dropped from the weights).
EIG_FLOOR = 1e-8


def _band_in_order(v) -> tuple[str, str] | None:
    if v.get('band_lo_hz', 0.0) > v.get('band_hi_hz', math.inf):
        return 'band_lo_hz', f"must not exceed band_hi_hz={v['band_hi_hz']:g} Hz"
    return None


SETTINGS = Table('fit', [
    Setting('band_lo_hz', 0.5, 'Lowest 1/3-octave band centre fitted', 'Hz', 0.01, 1000.0),
    Setting('band_hi_hz', 20.0, 'Highest 1/3-octave band centre fitted', 'Hz', 0.01, 1000.0),
    Setting('segment_s', 8.0, 'Welch segment length of the fit spectra (and of the what-if '
            'replay PSDs); halved (down to 1 / band_lo_hz, so the lowest band still has a '
            'line) until min_averages segments fit (a setting of its own, not the analysis '
            'segment_s)', 's', 0.5, 600.0, aliases=('segment',)),
    Setting('min_averages', 8, 'Fewest Welch segments a record must give', '', 2, 100000),
    est.OVERLAP,
    Setting('settle_energy', 1e-7, 'Rows are compared once the part of the seat impulse '
            'response not yet seen holds less than this share of its energy (settle_time)',
            '', 1e-15, 0.5),
    Setting('smooth_lines', 5, 'Lines of the running mean that smooths the noise PSD', '',
            1, 1000),
], rules=[_band_in_order])
"""The fit settings of ``vibtx update`` (:class:`FitSettings`)."""


@SETTINGS.dataclass
class FitSettings:
    """How records become fit spectra (:data:`SETTINGS`)."""

    band_lo_hz: float
    band_hi_hz: float
    segment_s: float
    min_averages: int
    overlap: float
    settle_energy: float
    smooth_lines: int


def settle_time(frf: Callable[[np.ndarray], np.ndarray], fs: float, *,
                energy: float = 1e-5, inputs: tuple[np.ndarray, np.ndarray] | None = None,
                horizon_s: float = 60.0) -> float:
    r"""
    Time after which the inputs before a record's start no longer matter.

    A prediction started from rest at :math:`t = 0` misses
    :math:`e(t) = \sum_j \int_t^\infty h_j(	au)\, x_j(t - 	au)\, d	au`, the
    response to the earlier inputs through the tail of each channel's impulse
    response :math:`h_j` (the inverse FFT of its FRF on ``0 .. fs/2``). With the
    inputs' cross-spectral matrix :math:`G_{xx}(f)` on some lines (``inputs``) its
    expected power there is :math:`\int \mathrm{Re}\, \hat h_t^H G_{xx} \hat h_t\, df`
    (:math:`\hat h_t` the spectrum of the tail beyond :math:`t`), and the settle time
    is the first :math:`t` where that is below ``energy`` of the power at
    :math:`t = 0`; the wheels' coherence and each channel's share of the seat
    response count. Without ``inputs``, the largest over the channels of the time
    their own tail energy falls below ``energy``.

    Parameters
    ----------
    frf : callable
        ``frf(f_hz) -> (n_freq, n_channels)`` complex FRFs.
    fs : float
        Sample rate, Hz.
    energy : float
        Remaining energy share.
    inputs : tuple of numpy.ndarray, optional
        ``(f_hz (n_lines,), Gxx (n_lines, q, q))``: where and how the channels are
        excited (only these lines count).
    horizon_s : float
        Longest impulse response considered, s.

    Returns
    -------
    float
        Settle time, s.
    """
    n = int(sfft.next_fast_len(int(2 * horizon_s * fs)))
    f = np.fft.rfftfreq(n, 1.0 / fs)
    H = np.asarray(frf(f))
    h = np.fft.irfft(H * _taper(f, 0.8 * fs / 2, fs / 2)[:, None], n=n, axis=0)[:n // 2]
    if inputs is None:
        e = np.cumsum((h ** 2)[::-1], axis=0)[::-1]
        t = 0.0
        for j in range(h.shape[1]):
            if e[0, j] > 0:
                below = np.flatnonzero(e[:, j] < energy * e[0, j])
                t = max(t, (below[0] if below.size else h.shape[0]) / fs)
        return float(t)
    f_lines, Gxx = (np.asarray(a) for a in inputs)
    pick = np.clip(np.searchsorted(f, f_lines), 0, f.size - 1)

    def power(i0: int) -> float:
        tail = np.zeros((n, h.shape[1]))
        tail[i0:n // 2] = h[i0:]
        Ht = np.fft.rfft(tail, axis=0)[pick]
        return float(np.real(np.einsum('fi,fij,fj->', np.conj(Ht), Gxx, Ht)))

    total = power(0)
    if total <= 0:
        return 0.0
    lo, hi = 0, h.shape[0]  # power(lo) >= energy * total > power(hi) (monotone tail)
    if power(hi - 1) >= energy * total:
        return float(hi / fs)
    while hi - lo > max(1, int(0.05 * fs)):
        mid = (lo + hi) // 2
        if power(mid) < energy * total:
            hi = mid
        else:
            lo = mid
    return float(hi / fs)


def input_settle_time(frf: Callable[[np.ndarray], np.ndarray], X: np.ndarray, fs: float, *,
                      valid: np.ndarray | None = None, band_hz: tuple[float, float],
                      energy: float) -> float:
    """
    :func:`settle_time` weighted by a record's own input spectra in a band.

    Parameters
    ----------
    frf : callable
        ``frf(f_hz) -> (n_freq, n_channels)`` for the columns of ``X``.
    X : numpy.ndarray
        ``(n, n_channels)`` inputs on a uniform grid.
    fs : float
        Grid rate, Hz.
    valid : numpy.ndarray of bool, optional
        Rows to estimate the input spectra from.
    band_hz : tuple of float
        Lines that count, Hz.
    energy : float
        Remaining energy share.

    Returns
    -------
    float
        Settle time, s.
    """
    n = X.shape[0]
    ok = np.ones(n, bool) if valid is None else np.asarray(valid, bool)
    nper = int(min(4.0 * fs, max(8, ok.sum() // 4)))
    try:
        f, G, _ = est.cross_spectral_matrix(np.where(ok[:, None], X, 0.0), fs, nperseg=nper,
                                            valid=ok)
    except SignalError:
        return settle_time(frf, fs, energy=energy)
    sel = (f >= band_hz[0]) & (f <= band_hz[1])
    return settle_time(frf, fs, energy=energy, inputs=(f[sel], G[sel]))


def _taper(f: np.ndarray, f0: float, f1: float) -> np.ndarray:
    """1 below ``f0``, a raised cosine to 0 at ``f1``, 0 above."""
    x = np.clip((f - f0) / max(f1 - f0, 1e-12), 0.0, 1.0)
    return 0.5 * (1.0 + np.cos(np.pi * x))


@dataclass
class FitSpectra:
    r"""
    The spectra input to the fit from one record, and the model prediction through them.

    Build it with :func:`fit_spectra`. Line arrays are over the fitted DFT lines
    (:attr:`f`), channel axes over the live input channels (:attr:`channels`).

    Parameters
    ----------
    name : str
        Record (bag) name.
    channels : tuple of str
        Live input channel names (channels without signal are left out).
    plan : WelchPlan
        Segments, window and detrending shared by every estimate.
    lines : numpy.ndarray of int
        Fitted DFT lines of a segment; :attr:`f` their frequencies, Hz.
    X : numpy.ndarray
        ``(n, q)`` gridded live inputs (0 where invalid); :attr:`fs` the rate, Hz.
    Xs, Ys : numpy.ndarray
        Segment DFTs of the inputs ``(n_seg, n_lines, q)`` and of the measured
        seat ``(n_seg, n_lines)``.
    Gxx, Gxy, Gyy : numpy.ndarray
        Welch estimates on the fitted lines.
    n_fft : int
        Length of the prediction FFT; :attr:`f_pred` its lines up to the taper's
        end (Hz) and :attr:`X_pred` the inputs' spectrum there ``(n_pred, q)``.
    noise : numpy.ndarray
        Output noise PSD on the fitted lines, (m/s^2)^2/Hz.
    settle_s : float
        Rows compared start this long after the record's start or an input gap.
    n_d : float
        Equivalent independent averages.
    band_hz : tuple of float
        Edges of the fitted 1/3-octave bands, Hz.
    warnings : list of str
        What the reader should know (segment shortened, channels left out).
    data_noise : numpy.ndarray, optional
        Output noise PSD on the fitted lines from the data alone (:func:`lpm_noise`
        over the longest run of compared rows), (m/s^2)^2/Hz.
    """

    name: str
    channels: tuple[str, ...]
    fs: float
    plan: est.WelchPlan
    lines: np.ndarray
    f: np.ndarray
    X: np.ndarray
    Xs: np.ndarray
    Ys: np.ndarray
    Gxx: np.ndarray
    Gxy: np.ndarray
    Gyy: np.ndarray
    n_fft: int
    f_pred: np.ndarray
    X_pred: np.ndarray
    taper: np.ndarray
    noise: np.ndarray
    settle_s: float
    n_d: float
    band_hz: tuple[float, float]
    warnings: list[str]
    data_noise: np.ndarray | None = None

    def __post_init__(self):
        self._whiten()

    # ------------------------------------------------------------------ weights
    def _whiten(self) -> None:
        """Per line W with W^H W = Gxx^+ / G_nn, dropping unexcited directions."""
        d = np.sqrt(np.real(np.diagonal(self.Gxx, axis1=1, axis2=2)))
        d = np.where(d > 0, d, 1.0)
        C = self.Gxx / (d[:, :, None] * d[:, None, :])
        lam, U = np.linalg.eigh(C)
        keep = lam > EIG_FLOOR * lam[:, -1:]
        inv = np.where(keep, 1.0 / np.sqrt(np.where(keep, lam, 1.0)), 0.0)
        # W = diag(lam^-1/2) U^H D^-1 / sqrt(G_nn)
        W = inv[:, :, None] * np.conj(np.swapaxes(U, 1, 2)) / d[:, None, :]
        self.W = W / np.sqrt(self.noise)[:, None, None]
        self.rank = keep.sum(axis=1)

    def with_noise(self, noise: np.ndarray) -> FitSpectra:
        """Return a copy weighted by another output-noise PSD on the fitted lines."""
        noise = _smooth(np.asarray(noise, dtype=float), self._smooth)
        floor = 1e-12 * max(float(np.max(self.Gyy)), 1e-300)
        return replace(self, noise=np.maximum(noise, floor))

    _smooth: int = 5

    # ------------------------------------------------------------------ prediction
    def predict(self, H: np.ndarray) -> np.ndarray:
        """
        Seat predictions from the measured inputs for one or more FRF sets.

        Parameters
        ----------
        H : numpy.ndarray
            ``(n_pred, q)`` or ``(n_pred, q, m)``: FRFs of the live channels on
            :attr:`f_pred` (seat acceleration per input unit).

        Returns
        -------
        numpy.ndarray
            ``(n, m)`` predicted seat accelerations on the record's grid, m/s^2.
        """
        H = np.asarray(H)
        if H.ndim == 2:
            H = H[:, :, None]
        Y = np.einsum('fjm,fj->fm', H, self.X_pred) * self.taper[:, None]
        full = np.zeros((self.n_fft // 2 + 1, Y.shape[1]), dtype=complex)
        full[:Y.shape[0]] = Y
        return sfft.irfft(full, n=self.n_fft, axis=0)[:self.X.shape[0]]

    def cross(self, y: np.ndarray) -> np.ndarray:
        r"""
        Welch cross spectra of the inputs with one or more seat signals, fitted lines.

        Parameters
        ----------
        y : numpy.ndarray
            ``(n,)`` or ``(n, m)`` signals on the record's grid.

        Returns
        -------
        numpy.ndarray
            ``(n_lines, q, m)``: :math:`\hat G_{x_i y}` (``(n_lines, q)`` for one signal).
        """
        Ysp = self.plan.spectra(y, self.lines)
        # sum over segments as one small product per line (BLAS; einsum loops in C)
        G = np.matmul(np.conj(self.Xs).transpose(1, 2, 0), Ysp.transpose(1, 0, 2)) \
            * self.density[:, None, None]
        return G[:, :, 0] if np.ndim(y) == 1 else G

    @property
    def density(self) -> np.ndarray:
        """One-sided density factor of the fitted lines."""
        return self.plan.density(self.lines)

    def residual(self, G_pred: np.ndarray) -> np.ndarray:
        """
        Whitened complex residuals of a predicted cross spectrum.

        Parameters
        ----------
        G_pred : numpy.ndarray
            ``(n_lines, q)`` (or ``(n_lines, q, m)`` for derivatives, which are
            whitened without the measured part: pass ``-dG``).

        Returns
        -------
        numpy.ndarray
            ``(n_lines, q)`` (``(n_lines, q, m)``): ``W (Gxy - G_pred)``.
        """
        if G_pred.ndim == 2:
            return np.einsum('fij,fj->fi', self.W, self.Gxy - G_pred)
        return -np.matmul(self.W, G_pred)

    # ------------------------------------------------------------------ covariance
    def score_covariance(self, dG: np.ndarray) -> np.ndarray:
        r"""
        Covariance of the fit's score :math:`J^T\rho` from the output noise.

        The score of the weighted fit is linear in the seat noise
        :math:`n(t)`: :math:`s_p = \sum_t \beta_p(t)\, n(t)` (each Welch segment's
        detrended, windowed DFT is a linear form of its samples), so with
        :math:`G_{nn}` smooth over the window's bandwidth

        .. math:: \mathrm{Cov}(s) = \frac{1}{N}\sum_\nu \hat\beta(\nu)\hat\beta(\nu)^H
                  \frac{f_s}{2} G_{nn}(\nu),

        which holds for overlapping segments and correlated neighbouring lines
        alike (where the textbook :math:`J^T J` assumes independent lines).

        Parameters
        ----------
        dG : numpy.ndarray
            ``(n_lines, q, p)``: derivatives of the predicted cross spectrum.

        Returns
        -------
        numpy.ndarray
            ``(p, p)``.
        """
        Q = np.einsum('fki,fkj->fij', np.conj(self.W), self.W)          # W^H W
        v = np.einsum('fij,fjp->fip', Q, dG)                             # (lines, q, p)
        # score_p = Re sum_s sum_k a_{s,k,p} N_s(f_k), a = c conj(v . X_s)
        a = np.conj(np.einsum('fip,sfi->sfp', v, self.Xs)) * self.density[None, :, None]
        L = self.plan.nperseg
        p = dG.shape[2]
        A = np.zeros((a.shape[0], L, p), dtype=complex)
        A[:, self.lines] = a
        b = np.fft.fft(A, axis=1).real                                    # sum_k a e^{-2pi ikn/L}
        import scipy.signal as ss  # noqa: PLC0415 -- start-up: scipy.signal

        b = ss.detrend(b * self.plan.window[None, :, None], axis=1, type=self.plan.detrend)
        beta = np.zeros((self.X.shape[0], p))
        for s, start in enumerate(self.plan.starts):
            beta[start:start + L] += b[s]
        n = int(sfft.next_fast_len(beta.shape[0] + L))
        Bh = sfft.rfft(beta, n=n, axis=0)
        f = np.fft.rfftfreq(n, 1.0 / self.fs)
        G = np.interp(f, self.f, self.noise)
        w = np.full(f.size, 2.0)
        w[0] = 1.0
        if n % 2 == 0:
            w[-1] = 1.0
        S = w * G * self.fs / 2.0 / n
        return np.real(np.einsum('fp,fq,f->pq', Bh, np.conj(Bh), S))

    # ------------------------------------------------------------------ summaries
    def noise_from(self, y_pred: np.ndarray) -> np.ndarray:
        """PSD of ``y - y_pred`` on the fitted lines (same segments), (m/s^2)^2/Hz."""
        E = self.Ys - self.plan.spectra(y_pred, self.lines)[:, :, 0]
        return np.sum(np.abs(E) ** 2, axis=0) * self.density

    def coherent_power(self, G: np.ndarray) -> np.ndarray:
        r"""
        Seat PSD coherent with the inputs: :math:`G_{yx} G_{xx}^{+} G_{xy}`, per line.

        Parameters
        ----------
        G : numpy.ndarray
            ``(n_lines, q)`` input-seat cross spectra (measured or predicted).

        Returns
        -------
        numpy.ndarray
            ``(n_lines,)``, (m/s^2)^2/Hz.
        """
        e = np.einsum('fij,fj->fi', self.W, G) * np.sqrt(self.noise)[:, None]
        return np.sum(np.abs(e) ** 2, axis=1)

    @property
    def multiple_coherence(self) -> np.ndarray:
        """Multiple coherence of the measured seat with the live inputs, per line."""
        with np.errstate(divide='ignore', invalid='ignore'):
            return np.clip(self.coherent_power(self.Gxy) / self.Gyy, 0.0, 1.0)


#: Half-width (DFT lines) of the local polynomial windows of :func:`lpm_noise`.
LPM_HALF = 12
#: Degree of the local polynomials of :func:`lpm_noise`.
LPM_DEGREE = 3


def lpm_noise(X: np.ndarray, y: np.ndarray, fs: float, f_lines: np.ndarray, *,
              half: int = LPM_HALF, degree: int = LPM_DEGREE) -> np.ndarray:
    r"""
    Output-noise PSD from the data alone: the local polynomial method.

    On the DFT of the whole (settled) record, :math:`Y(k) = H(k)^T X(k) + T(k) + V(k)`
    with :math:`H` (the FRFs) and :math:`T` (transients, leakage) smooth in :math:`k`:
    both are fitted as polynomials of degree ``degree`` over the ``2 half + 1``
    lines around each line, and the residual's variance (divided by its degrees of
    freedom) estimates :math:`\mathrm{E}|V(k)|^2`, the part of the seat that no
    linear time-invariant system of the inputs explains (Pintelon, Schoukens et al.
    2010, Mech. Syst. Signal Process. 24: 573-595). No model and no fit enter, and
    unlike the conditioned Welch spectrum it is not inflated by leakage where a
    mode is sharper than the Welch resolution. Averaged over the DFT lines nearest
    each of ``f_lines``.

    Parameters
    ----------
    X : numpy.ndarray
        ``(n, q)`` inputs (rows compared only).
    y : numpy.ndarray
        ``(n,)`` measured seat.
    fs : float
        Rate, Hz.
    f_lines : numpy.ndarray
        Frequencies wanted (increasing), Hz.
    half, degree : int
        Window half-width (lines) and polynomial degree.

    Returns
    -------
    numpy.ndarray
        ``(len(f_lines),)`` one-sided PSD, (m/s^2)^2/Hz.
    """
    n, q = X.shape
    Xf = np.fft.rfft(X - X.mean(axis=0), axis=0)
    Yf = np.fft.rfft(y - y.mean())
    df = fs / n
    spacing = float(np.median(np.diff(f_lines))) if f_lines.size > 1 else df
    k_lo = max(half + 1, int(np.floor((f_lines[0] - spacing) / df)))
    k_hi = min(Yf.size - half - 1, int(np.ceil((f_lines[-1] + spacing) / df)))
    ks = np.arange(k_lo, k_hi + 1)
    r = np.arange(-half, half + 1)
    P = np.vander(r / half, degree + 1, increasing=True)                 # (w, d+1)
    idx = ks[:, None] + r[None, :]                                        # (K, w)
    Xw = Xf[idx]                                                          # (K, w, q)
    A = np.concatenate([(Xw[:, :, :, None] * P[None, :, None, :]).reshape(
        ks.size, r.size, q * (degree + 1)), np.broadcast_to(P, (ks.size,) + P.shape)],
        axis=2)                                                           # (K, w, p)
    b = Yf[idx]
    # residual of the least-squares fit per window: b - A A^+ b (batched SVD)
    U, sv, _ = np.linalg.svd(A, full_matrices=False)
    rank = (sv > 1e-10 * sv[:, :1]).sum(axis=1)
    keep = np.arange(U.shape[2])[None, :] < rank[:, None]
    proj = np.einsum('kwp,kp->kw', U, np.einsum('kwp,kw->kp', np.conj(U), b) * keep)
    dof = np.maximum(r.size - rank, 1)
    var = np.sum(np.abs(b - proj) ** 2, axis=1) / dof
    psd = 2.0 * var / (fs * n)
    f_k = ks * df
    edges = np.concatenate([[f_lines[0] - spacing / 2], (f_lines[1:] + f_lines[:-1]) / 2,
                            [f_lines[-1] + spacing / 2]])
    which = np.searchsorted(edges, f_k) - 1
    out = np.zeros(f_lines.size)
    cnt = np.zeros(f_lines.size)
    ok = (which >= 0) & (which < f_lines.size)
    np.add.at(out, which[ok], psd[ok])
    np.add.at(cnt, which[ok], 1.0)
    return np.where(cnt > 0, out / np.maximum(cnt, 1.0), np.interp(f_lines, f_k, psd))


def _longest_run(mask: np.ndarray) -> slice:
    """Return the longest run of True in ``mask``."""
    m = np.concatenate([[False], np.asarray(mask, bool), [False]])
    d = np.flatnonzero(np.diff(m.astype(int)))
    starts, ends = d[::2], d[1::2]
    if starts.size == 0:
        return slice(0, 0)
    i = int(np.argmax(ends - starts))
    return slice(int(starts[i]), int(ends[i]))


def _smooth(x: np.ndarray, k: int) -> np.ndarray:
    """Return the running mean over ``k`` lines (shorter at the ends)."""
    if k <= 1 or x.size < 2:
        return x
    h = k // 2
    c = np.concatenate([[0.0], np.cumsum(x)])
    i = np.arange(x.size)
    lo, hi = np.maximum(i - h, 0), np.minimum(i + h + 1, x.size)
    return (c[hi] - c[lo]) / (hi - lo)


def fit_spectra(X: np.ndarray, y: np.ndarray, fs: float, channels: Sequence[str], *,
                valid: np.ndarray | None = None, inputs_valid: np.ndarray | None = None,
                settle_s: float, settings: FitSettings | None = None,
                name: str = 'record') -> FitSpectra:
    """
    Build the fit spectra of one record.

    Parameters
    ----------
    X : numpy.ndarray
        ``(n, n_channels)`` input channels on a uniform grid (SI units).
    y : numpy.ndarray
        ``(n,)`` measured seat acceleration, m/s^2.
    fs : float
        Grid rate, Hz.
    channels : sequence of str
        Names of the columns of ``X``.
    valid : numpy.ndarray of bool, optional
        Rows where inputs and seat are valid (all by default).
    inputs_valid : numpy.ndarray of bool, optional
        Rows where every input is valid (``valid`` by default): after an input
        gap the prediction restarts and needs ``settle_s``.
    settle_s : float
        Time a prediction started from rest needs (:func:`settle_time`), s.
    settings : FitSettings, optional
        Band, segments, smoothing.
    name : str
        Record name for messages.

    Returns
    -------
    FitSpectra
        The spectra and the prediction operator.

    Raises
    ------
    SignalError
        The record is too short for the segments the fit needs (named: how long it
        is, how long it must be), no input carries signal, or the seat is dead or
        constant (:func:`~vibtx_ros.analysis.liveness.signal_state`).
    """
    from vibtx_ros.analysis import settled_rows  # noqa: PLC0415 -- start-up: analysis
    from vibtx_ros.analysis.liveness import signal_state  # noqa: PLC0415 -- start-up: analysis

    st = settings or FitSettings()
    X = np.asarray(X, dtype=float)
    y = np.asarray(y, dtype=float).ravel()
    n = y.size
    if X.ndim != 2 or X.shape[0] != n or X.shape[1] != len(channels):
        raise SignalError(f'{name}: X has shape {X.shape}, expected ({n}, {len(channels)})')
    valid = np.ones(n, bool) if valid is None else np.asarray(valid, bool)
    in_ok = valid if inputs_valid is None else np.asarray(inputs_valid, bool)
    n_settle = int(math.ceil(settle_s * fs))
    ok = valid & settled_rows(~in_ok, n_settle)
    X = np.where(in_ok[:, None], X, 0.0)
    warnings = []
    live = [i for i in range(X.shape[1])
            if np.std(X[ok, i]) > 1e-12 * (1.0 + abs(float(np.mean(X[ok, i]))))] \
        if ok.any() else []
    dead = [channels[i] for i in range(X.shape[1]) if i not in live]
    if not live:
        raise SignalError(f'{name}: no input channel carries signal in the settled rows')
    seat = signal_state(y[ok])
    if seat is not None and seat[0] in ('dead', 'constant'):   # 1e-16 of rounding to fit
        raise SignalError(f'{name}: the measured seat is {seat[0]}: {seat[1]}; no measurement '
                          'to fit the model to')
    if dead:
        warnings.append(f'{name}: input channel(s) {dead} carry no signal; left out of the fit')
    # Segments: halve until min_averages fit, down to one line per lowest band edge.
    centres, lo, hi = est.third_octave_bands(st.band_lo_hz, st.band_hi_hz)
    n_min = int(math.ceil(fs / st.band_lo_hz))
    nper = max(int(round(st.segment_s * fs)), n_min)
    plan = None
    while True:
        try:
            plan = est.welch_plan(n, fs, nperseg=nper, overlap=st.overlap, valid=ok) \
                if nper <= n else None
        except SignalError:
            plan = None
        k = plan.n_avg if plan is not None else 0
        if k >= st.min_averages or nper // 2 < n_min:
            break
        nper //= 2
    if plan is None or plan.n_avg < st.min_averages:
        step = 1.0 - st.overlap
        need = (st.min_averages - 1) * step * n_min / fs + n_min / fs
        raise SignalError(
            f'{name}: too short for the fit: {ok.sum() / fs:.1f} s of valid rows after the '
            f'{settle_s:.1f} s the prediction needs to settle; the fit needs '
            f'{st.min_averages} Welch segments of at least {n_min / fs:g} s (the '
            f'{fs / n_min:.3g} Hz resolution of the {st.band_lo_hz:g} Hz band): '
            f'{need:.1f} s of settled data')
    if nper != int(round(st.segment_s * fs)):
        warnings.append(f'{name}: Welch segment {nper / fs:g} s ({plan.n_avg} averages, '
                        f'{fs / nper:.3g} Hz) instead of {st.segment_s:g} s')
    f_seg = plan.f_hz
    lines = np.flatnonzero((f_seg >= lo[0]) & (f_seg < hi[-1]))
    Xl = X[:, live]
    Xs = plan.spectra(Xl, lines)
    Ys = plan.spectra(y, lines)[:, :, 0]
    c = plan.density(lines)
    Gxx = np.einsum('sfi,sfj->fij', np.conj(Xs), Xs) * c[:, None, None]
    Gxy = np.einsum('sfi,sf->fi', np.conj(Xs), Ys) * c[:, None]
    Gyy = np.sum(np.abs(Ys) ** 2, axis=0) * c
    n_d = est.equivalent_averages(plan.n_avg, plan.nperseg, st.overlap)
    q = len(live)
    # Prediction: one FFT convolution of the record; the FRF tapered to 0 above the band.
    n_fft = int(sfft.next_fast_len(n + n_settle + int(fs)))
    f_top = min(hi[-1] * 1.3 + 2.0, 0.95 * fs / 2)
    f_full = np.fft.rfftfreq(n_fft, 1.0 / fs)
    n_pred = int(np.searchsorted(f_full, f_top, side='right'))
    f_pred = f_full[:n_pred]
    X_pred = sfft.rfft(Xl, n=n_fft, axis=0)[:n_pred]
    taper = _taper(f_pred, hi[-1] * 1.05, f_top)
    # Stage-1 noise: the conditioned seat spectrum, corrected for the averages.
    spec = FitSpectra(name=name, channels=tuple(channels[i] for i in live), fs=float(fs),
                      plan=plan, lines=lines, f=f_seg[lines], X=Xl, Xs=Xs, Ys=Ys, Gxx=Gxx,
                      Gxy=Gxy, Gyy=Gyy, n_fft=n_fft, f_pred=f_pred, X_pred=X_pred,
                      taper=taper, noise=np.maximum(Gyy, 1e-300), settle_s=float(settle_s),
                      n_d=float(n_d), band_hz=(float(lo[0]), float(hi[-1])),
                      warnings=warnings, _smooth=int(st.smooth_lines))
    cond = Gyy - spec.coherent_power(Gxy)
    cond *= n_d / max(n_d - q, 1.0)
    run = _longest_run(ok)
    data = lpm_noise(Xl[run], y[run], fs, f_seg[lines]) if run.stop - run.start > 4 * nper \
        else cond
    out = spec.with_noise(cond)
    return replace(out, data_noise=np.maximum(data, 1e-12 * max(float(np.max(Gyy)), 1e-300)))
