# SPDX-License-Identifier: Apache-2.0
r"""
Causal FIR impulse responses from a model's FRFs, with their truncation error.

The streaming predictor convolves measured inputs with the impulse response
from each input channel to the seat acceleration. The FRFs come from
:meth:`vibtx_ros.dynamics.model.Model.frf_to_output`, shape
``(n_freq, n_channels)``, frequencies in Hz; the impulse responses here are
``(n_taps, n_channels)`` at sample rate ``fs`` (Hz), in the output unit per
input unit *per sample* (so ``y[n] = sum_k h[k] x[n - k]`` with no ``1/fs``).

Frequency sampling
------------------
:func:`fir_from_frf` samples the continuous FRF :math:`G(f)` on the grid
:math:`f_k = k f_s / N`, :math:`k = 0 \dots N/2` (``N = oversample * n_taps``
rounded up to an even FFT length), takes the inverse real FFT and keeps the
first ``n_taps`` samples:

.. math::

    h_N[n] = \frac{1}{N} \sum_{k=0}^{N-1} G(f_k)\, e^{2\pi j k n / N},
    \qquad h[n] = h_N[n],\; 0 \le n < n_{taps}.

The approximation: :math:`G` restricted to :math:`|f| < f_s/2` is exactly the
DTFT of :math:`h_{bl}[n] = T\, g_{bl}(nT)`, the sampled impulse response of
the *band-limited* system (``g`` convolved with an ideal low-pass at
:math:`f_s/2`, :math:`T = 1/f_s`). Sampling that DTFT at ``N`` points gives
:math:`h_N`, the ``N``-periodic alias of :math:`h_{bl}`. So ``h`` differs from
:math:`h_{bl}` by

* the causal tail :math:`n \ge n_{taps}` (the slowest mode's decay),
* the time alias beyond ``N`` (the tail at ``N``; negligible for ``oversample
  >= 2`` because it is the truncated tail raised to the power ``oversample``),
* the non-causal part :math:`n < 0` of :math:`g_{bl}`, which lands at the end
  of :math:`h_N` and is dropped. It is non-zero when ``g`` jumps at ``t = 0``
  (e.g. a base-excited oscillator with a damper: :math:`g(0^+) = c/m`), whose
  band-limited version rings on both sides (Gibbs; for a brick-wall band edge
  :math:`h_{bl}[-n] \approx J T (1/2 - \mathrm{Si}(\pi n)/\pi)`, of order
  :math:`J T / (\pi^2 n)`, for a jump :math:`J`). Its spectrum is broadband,
  about :math:`(J T / \pi^2) |\ln(2\cos(\pi f / f_s))|` in FRF units
  (:math:`0.07 J T` at low frequency, growing towards :math:`f_s/2`), so it
  matters, relatively, where :math:`|G|` is small (far above resonance). It
  shrinks as :math:`f_s` grows; only a delay (look-ahead) would remove it.

Band edge: by default the sampled FRF is multiplied by a raised-cosine taper
from :math:`(1 - \mathrm{taper}) f_s/2` to :math:`f_s/2` (``taper = 0.1``:
the top 10 % of the band), i.e. the band-limiting low-pass has a smooth edge
instead of a brick wall. Below the taper ``G`` is untouched; the Gibbs
ringing of a jump then decays like :math:`1/n^3` instead of :math:`1/n` on
the causal side, so the FIR length is set by the modes' decay rather than by
the ringing (a base-excited oscillator with zeta = 0.9 at tol = 1e-4 needs
400 taps instead of 15000 at 500 Hz). The
non-causal residual is dominated by its first few samples and barely changes.
All errors below are relative to this tapered, band-limited FRF.

``h`` is *not* the impulse-invariant :math:`T g(nT)`: that sequence's DTFT is
the aliased sum :math:`\sum_m G(f - m f_s)`, whereas ``h`` matches ``G`` itself
in the band. With ``taper = 0`` the Nyquist bin keeps only
:math:`\mathrm{Re}\,G(f_s/2)` (the DTFT of a real sequence is real there);
with a taper it is 0.

Error measure
-------------
:func:`truncation_error` is the relative L2 (r.m.s.) norm of what is dropped,

.. math::

    \varepsilon = \sqrt{\frac{\sum_{n \notin [0, n_{taps})} h_N[n]^2}
                           {\sum_{n} h_N[n]^2}},

per channel: the square root of the dropped energy fraction. By Parseval it is
also the relative r.m.s. error, over the ``N`` grid frequencies, of the FIR's
frequency response against the sampled FRF, and the relative r.m.s. error of
the output for a white-noise input. :func:`taps_for_tolerance` predicts it
from the slowest modal decay rate; :func:`impulse_response` measures it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.fft

from vibtx_ros.errors import SignalError

__all__ = [
    'ImpulseResponse',
    'band_edge_taper',
    'fir_from_frf',
    'frequency_sampled_impulse',
    'impulse_response',
    'taps_for_tolerance',
    'truncation_error',
]

FrfFunction = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class ImpulseResponse:
    """
    Causal FIR impulse responses from input channels to one output.

    Parameters
    ----------
    h : numpy.ndarray
        ``(n_taps, n_channels)`` float, output unit per input unit per sample
        (``y[n] = sum_k h[k, c] x_c[n - k]``).
    fs : float
        Sample rate, Hz.
    n_taps : int
        FIR length, samples.
    error_bound : numpy.ndarray
        ``(n_channels,)`` relative L2 error of each FIR against the
        frequency-sampled band-limited response (see :func:`truncation_error`):
        causal tail and dropped non-causal part together.
    channels : tuple of str
        Channel names, in column order.
    acausal_error : numpy.ndarray, optional
        ``(n_channels,)`` the non-causal part alone (relative L2); more taps
        do not reduce it, a higher ``fs`` does.
    """

    h: np.ndarray
    fs: float
    n_taps: int
    error_bound: np.ndarray
    channels: tuple[str, ...]
    acausal_error: np.ndarray | None = None

    @property
    def tail_error(self) -> np.ndarray:
        """Causal-tail part of ``error_bound``: ``sqrt(error_bound**2 - acausal_error**2)``."""
        ac = 0.0 if self.acausal_error is None else self.acausal_error
        return np.sqrt(np.maximum(self.error_bound ** 2 - np.asarray(ac) ** 2, 0.0))

    @property
    def duration_s(self) -> float:
        """FIR length in seconds, ``n_taps / fs``."""
        return self.n_taps / self.fs


def _check_fs(fs: float) -> float:
    fs = float(fs)
    if not math.isfinite(fs) or fs <= 0:
        raise SignalError(f'sample rate fs={fs!r} Hz must be finite and > 0')
    return fs


def _fft_length(n_taps: int, oversample: float) -> int:
    if not oversample >= 2:
        raise SignalError(f'oversample={oversample!r} must be >= 2 (the frequency grid needs '
                          'at least twice the FIR length to keep the non-causal part apart)')
    n = scipy.fft.next_fast_len(int(math.ceil(oversample * n_taps)), real=True)
    while n % 2:
        n = scipy.fft.next_fast_len(n + 1, real=True)
    return n


def band_edge_taper(f_hz, fs: float, taper: float = 0.1) -> np.ndarray:
    """
    Raised-cosine band edge: 1 below ``(1 - taper) fs/2``, 0 at ``fs/2``.

    Parameters
    ----------
    f_hz : array_like
        Frequencies, Hz.
    fs : float
        Sample rate, Hz.
    taper : float, optional
        Fraction of the band ``[0, fs/2]`` that rolls off, ``0 <= taper < 1``
        (0: brick wall).

    Returns
    -------
    numpy.ndarray
        The weights, same shape as ``f_hz``.
    """
    if not 0 <= taper < 1:
        raise SignalError(f'taper={taper!r} must be in [0, 1)')
    f = np.asarray(f_hz, dtype=float)
    if taper == 0:
        return np.ones_like(f)
    f0 = (1 - taper) * fs / 2
    x = np.clip((f - f0) / (fs / 2 - f0), 0.0, 1.0)
    return 0.5 * (1 + np.cos(np.pi * x))


def frequency_sampled_impulse(frf_fn: FrfFunction, fs: float, n_fft: int, *,
                              taper: float = 0.1) -> np.ndarray:
    """
    Sample an FRF on ``n_fft // 2 + 1`` frequencies and inverse-FFT it.

    Parameters
    ----------
    frf_fn : callable
        ``frf_fn(f_hz) -> (n_freq, n_channels)`` complex (or ``(n_freq,)``
        for one channel), frequencies in Hz.
    fs : float
        Sample rate, Hz.
    n_fft : int
        Even grid length ``N``; the grid is ``k fs / N``, ``k = 0 .. N/2``.
    taper : float, optional
        Band-edge roll-off fraction (:func:`band_edge_taper`).

    Returns
    -------
    numpy.ndarray
        ``(n_fft, n_channels)``: the ``N``-periodic impulse response
        :math:`h_N` (causal part first, non-causal part at the end).

    Raises
    ------
    SignalError
        If ``n_fft`` is not an even integer >= 2 or the FRF has the wrong
        shape or non-finite values.
    """
    fs = _check_fs(fs)
    n_fft = int(n_fft)
    if n_fft < 2 or n_fft % 2:
        raise SignalError(f'n_fft={n_fft} must be an even integer >= 2')
    f = np.arange(n_fft // 2 + 1) * (fs / n_fft)
    g = np.asarray(frf_fn(f))
    if g.ndim == 1:
        g = g[:, None]
    if g.ndim != 2 or g.shape[0] != f.size:
        raise SignalError(f'frf_fn returned shape {g.shape}; expected ({f.size}, n_channels) '
                          f'for {f.size} frequencies')
    if not np.all(np.isfinite(g)):
        bad = f[~np.all(np.isfinite(g), axis=1)]
        raise SignalError(f'frf_fn returned non-finite values at {bad[:5]} Hz '
                          '(a singular dynamic stiffness, e.g. an unrestrained rigid-body mode?)')
    return scipy.fft.irfft(g * band_edge_taper(f, fs, taper)[:, None], n=n_fft, axis=0)


def fir_from_frf(frf_fn: FrfFunction, fs: float, n_taps: int, *,
                 oversample: float = 4, taper: float = 0.1) -> np.ndarray:
    """
    Causal FIR of length ``n_taps`` whose response samples a continuous FRF.

    Parameters
    ----------
    frf_fn : callable
        ``frf_fn(f_hz) -> (n_freq, n_channels)`` complex FRF (output unit per
        input unit), frequencies in Hz, for ``0 <= f <= fs/2``.
    fs : float
        Sample rate, Hz.
    n_taps : int
        FIR length, samples.
    oversample : float, optional
        Frequency-grid length over ``n_taps`` (>= 2); the grid spacing is
        ``fs / (oversample * n_taps)`` rounded to an FFT-friendly length.
    taper : float, optional
        Band-edge roll-off fraction (:func:`band_edge_taper`; 0: brick wall).

    Returns
    -------
    numpy.ndarray
        ``(n_taps, n_channels)`` float, per sample (see the module notes for
        what the approximation is).
    """
    n_taps = _check_taps(n_taps)
    n_fft = _fft_length(n_taps, oversample)
    return frequency_sampled_impulse(frf_fn, fs, n_fft, taper=taper)[:n_taps]


def _check_taps(n_taps) -> int:
    if int(n_taps) != n_taps or n_taps < 1:
        raise SignalError(f'n_taps={n_taps!r} must be a positive integer')
    return int(n_taps)


def truncation_error(h_full: np.ndarray, n_taps: int) -> np.ndarray | float:
    """
    Relative L2 norm of the part of ``h_full`` outside ``[0, n_taps)``.

    Parameters
    ----------
    h_full : numpy.ndarray
        ``(N,)`` or ``(N, n_channels)``: a long (or ``N``-periodic, from
        :func:`frequency_sampled_impulse`) impulse response.
    n_taps : int
        Number of leading samples kept.

    Returns
    -------
    float or numpy.ndarray
        ``sqrt(sum(h_full[n_taps:]**2) / sum(h_full**2))``, per channel
        (``(n_channels,)`` for 2-D input); 0 for an all-zero channel.
    """
    n_taps = _check_taps(n_taps)
    h = np.asarray(h_full, dtype=float)
    tail = np.sum(h[n_taps:] ** 2, axis=0)
    total = np.sum(h ** 2, axis=0)
    with np.errstate(invalid='ignore', divide='ignore'):
        err = np.where(total > 0, np.sqrt(tail / np.where(total > 0, total, 1.0)), 0.0)
    return float(err) if h.ndim == 1 else err


def taps_for_tolerance(decay_rates_per_s: Sequence[float] | np.ndarray, fs: float,
                       tol: float) -> int:
    r"""
    FIR length at which the slowest mode's decay has shrunk below ``tol``.

    With the slowest decay rate :math:`\sigma = \min_i \zeta_i \omega_{n,i}`
    (1/s) the impulse response envelope is :math:`e^{-\sigma t}`. Its tail
    beyond sample ``n`` has the relative L2 norm (the error measure of
    :func:`truncation_error`) :math:`e^{-\sigma n / f_s}` exactly for a pure
    exponential (the discrete geometric sums give the same), so

    .. math::

        n_{taps} = \lceil f_s \ln(1/tol) / \sigma \rceil .

    For one damped mode :math:`e^{-\sigma t}\cos(\omega_d t + \phi)` the
    tail norm oscillates about this value within the factor
    :math:`\sqrt{(1+\zeta)/(1-\zeta)}`; faster modes only add energy to the
    head. It is an estimate of the decay part only: the band-limiting
    residual (see the module notes) is measured by :func:`impulse_response`.

    Parameters
    ----------
    decay_rates_per_s : array_like
        Modal decay rates :math:`\sigma_i = -\mathrm{Re}\,\lambda_i`, 1/s.
    fs : float
        Sample rate, Hz.
    tol : float
        Target relative L2 tail norm, ``0 < tol < 1``.

    Returns
    -------
    int
        Number of taps.

    Raises
    ------
    SignalError
        If a rate is not finite and positive (an undamped or unstable mode
        never decays) or ``tol`` is outside ``(0, 1)``.
    """
    fs = _check_fs(fs)
    if not 0 < tol < 1:
        raise SignalError(f'tol={tol!r} must be in (0, 1)')
    rates = np.atleast_1d(np.asarray(decay_rates_per_s, dtype=float))
    if rates.size == 0:
        raise SignalError('decay_rates_per_s is empty')
    if not np.all(np.isfinite(rates)) or np.any(rates <= 0):
        raise SignalError(f'decay rates must be finite and > 0 1/s, got min {rates.min()!r}: '
                          'an undamped, rigid-body or unstable mode has no finite FIR')
    return max(1, int(math.ceil(fs * math.log(1.0 / tol) / float(rates.min()))))


def _errors(h_full: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Relative causal-tail norm for every length 1..N/2, and the acausal residual."""
    n_half = h_full.shape[0] // 2
    e2 = h_full ** 2
    total = e2.sum(axis=0)
    safe = np.where(total > 0, total, 1.0)
    causal = e2[:n_half]
    tail = causal.sum(axis=0) - np.cumsum(causal, axis=0)  # tail[n - 1]: beyond n taps
    tail_err = np.sqrt(np.maximum(tail, 0.0) / safe)
    acausal = np.sqrt(e2[n_half:].sum(axis=0) / safe)
    tail_err[:, total == 0] = 0.0
    acausal[total == 0] = 0.0
    return tail_err, acausal


def impulse_response(model, fs: float, *, tol: float = 1e-3, n_taps: int | None = None,
                     channels: Sequence[str] | None = None, oversample: float = 4,
                     taper: float = 0.1, max_taps: int = 1 << 18,
                     output=None) -> ImpulseResponse:
    """
    FIR impulse responses from a model's input channels to its output.

    Without ``n_taps`` the frequency grid is sized with
    :func:`taps_for_tolerance` from the model's modal decay rates
    (:meth:`~vibtx_ros.dynamics.model.Model.decay_rates`), and the FIR length
    is the shortest whose *measured* causal tail (relative L2, as in
    :func:`truncation_error`) is at most ``tol`` for every channel. A model
    that does not know its poles (an FRF model) starts from ``max_taps`` and
    keeps at least one second. A model whose data end below ``fs/2`` (FRF
    data, ``band_hz``) is tapered to zero at its last line like the band
    edge (``taper`` of that band). The dropped non-causal band-limiting residual (see the
    module notes) cannot be reduced by more taps; it is reported in
    ``acausal_error`` and included in ``error_bound``, so ``error_bound`` may
    exceed ``tol`` for FRFs that fall off slowly towards ``fs/2`` (a single
    spring-damper stage).

    Parameters
    ----------
    model : Model
        A :class:`vibtx_ros.dynamics.model.Model` (``frf_to_output``,
        ``channels``, ``channel``, ``decay_rates``, ``band_hz``).
    fs : float
        Sample rate, Hz.
    tol : float, optional
        Target relative L2 causal-tail norm per channel, ``0 < tol < 1``.
    n_taps : int, optional
        Fixed FIR length; ``tol`` is then not used.
    channels : sequence of str, optional
        Channel names (default: all, in model order).
    oversample : float, optional
        Frequency-grid length over the estimated FIR length (>= 2).
    taper : float, optional
        Band-edge roll-off fraction (:func:`band_edge_taper`; 0: brick wall).
    max_taps : int, optional
        Upper limit on the chosen length.
    output : OutputSpec or str, optional
        One of the model's outputs (:meth:`~vibtx_ros.dynamics.model.Model.output_frf`);
        default the first, ``frf_to_output``.

    Returns
    -------
    ImpulseResponse
        With ``error_bound`` (total) and ``acausal_error`` measured per channel.

    Raises
    ------
    SignalError
        If ``tol`` needs more than ``max_taps`` taps.
    """
    fs = _check_fs(fs)
    names = tuple(ch.name for ch in model.channels) if channels is None else tuple(
        model.channel(c).name for c in channels)

    band = model.band_hz
    to_output = (model.frf_to_output if output is None
                 else lambda f, chans: model.output_frf(f, output, chans))

    def frf(f):
        if band is None or band[1] >= fs / 2:
            return to_output(f, list(names))
        # FRF data end below fs/2: the same raised-cosine edge at the data's last line
        out = np.zeros((f.size, len(names)), dtype=complex)
        inside = f <= band[1]
        edge = band_edge_taper(f[inside], 2 * band[1], taper)[:, None]
        out[inside] = to_output(f[inside], list(names)) * edge
        return out

    def result(h_full, n):
        tail_err, acausal = _errors(h_full)
        return ImpulseResponse(h=np.ascontiguousarray(h_full[:n]), fs=fs, n_taps=n,
                               error_bound=np.atleast_1d(truncation_error(h_full, n)),
                               channels=names, acausal_error=acausal)

    if n_taps is not None:
        n_taps = _check_taps(n_taps)
        n_fft = _fft_length(n_taps, oversample)
        return result(frequency_sampled_impulse(frf, fs, n_fft, taper=taper), n_taps)
    rates = model.decay_rates()
    n_min = 1 if rates is not None else min(int(fs), max_taps)
    n_est = taps_for_tolerance(rates, fs, tol) if rates is not None else max_taps
    while True:
        if n_est > max_taps:
            raise SignalError(
                f'model {getattr(model, "name", "?")!r}: tol={tol:g} at fs={fs:g} Hz needs '
                f'more than max_taps={max_taps} taps (slowest mode decays too slowly); '
                'raise tol or max_taps, or lower fs')
        n_fft = _fft_length(n_est, oversample)
        h_full = frequency_sampled_impulse(frf, fs, n_fft, taper=taper)
        worst = _errors(h_full)[0].max(axis=1)
        n_taps = max(int(np.flatnonzero(worst <= tol)[0]) + 1, n_min)   # worst[-1] == 0
        if n_taps > max_taps:
            n_est = n_taps
            continue
        if 3 * n_taps <= n_fft:
            return result(h_full, n_taps)
        # The decay estimate was short (e.g. near-critical damping): the tail may have
        # wrapped onto the end of the grid. Retry on a grid twice as long.
        n_est *= 2
