# SPDX-License-Identifier: Apache-2.0
r"""
ISO 2631-1:1997 whole-body vibration: frequency weightings and exposure metrics.

Weightings
----------
Annex A of ISO 2631-1 defines each weighting as a product of analog
sections in :math:`p = j 2\pi f` (:math:`\omega_i = 2\pi f_i`):

.. math::

    H_h = \frac{1}{1 + \sqrt2\,\omega_1/p + (\omega_1/p)^2},\quad
    H_l = \frac{1}{1 + \sqrt2\,p/\omega_2 + (p/\omega_2)^2},

    H_t = \frac{1 + p/\omega_3}{1 + p/(Q_4\omega_4) + (p/\omega_4)^2},\quad
    H_s = \frac{1 + p/(Q_5\omega_5) + (p/\omega_5)^2}
               {1 + p/(Q_6\omega_6) + (p/\omega_6)^2}
          \left(\frac{\omega_5}{\omega_6}\right)^2,

band limiting (high-pass :math:`f_1 = 0.4` Hz, low-pass :math:`f_2 = 100` Hz,
:math:`Q = 1/\sqrt2`), acceleration-velocity transition :math:`H_t` and upward
step :math:`H_s`. ``'Wk'`` (vertical, z): :math:`f_3 = f_4 = 12.5` Hz,
:math:`Q_4 = 0.63`, :math:`f_5 = 2.37` Hz, :math:`Q_5 = 0.91`,
:math:`f_6 = 3.35` Hz, :math:`Q_6 = 0.91`. ``'Wd'`` (horizontal, x and y):
:math:`f_3 = f_4 = 2.0` Hz, :math:`Q_4 = 0.63`, no :math:`H_s`.
:func:`analog_weighting` evaluates the product.

Digital filters
---------------
:func:`weighting_sos` gives one causal biquad per analog section. The plain
bilinear transform fails at low rates (at ``fs = 200`` Hz the band-limiting
low-pass sits at Nyquist and the 12.5 Hz sections warp by several % at
40 Hz), so each section is designed as follows:

* poles by the matched z-transform, :math:`z = e^{s T}` (the analog decay and
  frequency exactly);
* the high-pass keeps its exact double zero at ``z = 1`` (DC rejected);
* every other numerator is fitted in magnitude: with the poles written in the
  bilinear variable, :math:`w_i = (2/T)\tanh(s_i T/2)`, a digital biquad is an
  analog biquad in :math:`\Omega = (2/T)\tan(\pi f / f_s)`, so
  :math:`|N(j\Omega)|^2 = q_0 + q_1\Omega^2 + q_2\Omega^4` is fitted to
  :math:`|H_{analog}(f)|^2 |D(j\Omega)|^2` by relative least squares over
  0.1 Hz .. min(100 Hz, 0.3 fs) (log spaced), and factored into a
  minimum-phase :math:`N(w) = n_0 + n_1 w + n_2 w^2`, :math:`n_i \ge 0`.

Magnitude error against :func:`analog_weighting` (tested): below 0.35 % over
0.5-40 Hz for every ``fs >= 200`` Hz (below 1e-4 from 1 kHz); over 40-80 Hz
below 0.35 % for ``fs >= 300`` Hz, 1.6 % at 256 Hz, about 10 % at 200 Hz
(80 Hz is then 0.8 of Nyquist). The phase equals the analog phase plus a
constant lead of about one sample and a residual below 0.02 rad; the
metrics below do not depend on a constant delay.

Below 200 Hz (down to :data:`MIN_FS_HZ` = 100 Hz, a common IMU rate on tractors) the
band-limiting low-pass (100 Hz) lies above Nyquist and has no digital twin: its magnitude
is folded into the fit of the transition section's numerator, fitted up to 0.45 fs, and the
weighting ends at the upper band limit ``fs / 2``. Magnitude error over 0.5 Hz .. min(40 Hz,
0.4 fs) below 2.5 % for Wk and 3.5 % for Wd (where Wd is down to 0.05; tested at 100-199
Hz). What the band
above ``fs / 2`` would have added to :math:`a_w` is not in the record;
:func:`band_limit` states the weighting there and estimates it from a measured spectrum.

Exposure metrics
----------------
:class:`ExposureMeter` filters acceleration samples (m/s^2) with the chosen
weighting and keeps, in O(1) memory (the filter state and one integration
window):

* running r.m.s. (ISO 2631-1 §6.3.1, eq. 2, *linear* integration over
  :math:`\tau = 1` s): :math:`a_w(t_0) = [\frac{1}{\tau}\int_{t_0-\tau}^{t_0}
  a_w^2(t)\,dt]^{1/2}`, the window zero before the first sample;
* MTVV, the maximum of the running r.m.s.;
* :math:`a_w`, the overall r.m.s. since the start (§6.1);
* crest factor, peak :math:`|a_w(t)|` over :math:`a_w` (§6.2);
* VDV :math:`= [\int a_w^4\,dt]^{1/4}`, m/s^1.75 (§6.3.2);
* the daily projections of Directive 2002/44/EC: :math:`A(8) = k\,a_w
  \sqrt{T_{exp}/8\,h}` and :math:`VDV(8) = k\,VDV\,(T_{exp}/T_{meas})^{1/4}`
  (``k = 1.4`` for x and y, 1.0 for z), and their level against the action
  values (0.5 m/s^2, 9.1 m/s^1.75) and limit values (1.15 m/s^2, 21
  m/s^1.75).

:func:`exposure_metrics` is the same computation on a whole record; both give an
:class:`Exposure`.
"""

from __future__ import annotations

import functools
import math
from dataclasses import asdict, dataclass

import numpy as np

from vibtx_ros.errors import SignalError
from vibtx_ros.signal.shared_settings import (EIGHT_HOURS_S, EXPOSURE_S, FULL_BAND_FS_HZ,
                                              MIN_FS_HZ)

__all__ = [
    'EXPOSURE_S',
    'BandLimit',
    'Exposure',
    'EAV_A8',
    'EAV_VDV8',
    'ELV_A8',
    'ELV_VDV8',
    'ExposureMeter',
    'FULL_BAND_FS_HZ',
    'MIN_FS_HZ',
    'WeightingParams',
    'analog_sections',
    'analog_weighting',
    'band_limit',
    'exposure_level',
    'exposure_metrics',
    'weight_signal',
    'weighting_sos',
]

EAV_A8 = 0.5          #: exposure action value, A(8), m/s^2 (2002/44/EC art. 3)
ELV_A8 = 1.15         #: exposure limit value, A(8), m/s^2
EAV_VDV8 = 9.1        #: exposure action value, VDV(8), m/s^1.75
ELV_VDV8 = 21.0       #: exposure limit value, VDV(8), m/s^1.75
# EIGHT_HOURS_S, MIN_FS_HZ, FULL_BAND_FS_HZ and the exposure duration setting EXPOSURE_S are
# defined in vibtx_ros.signal.shared_settings (without numpy, for the node's start).
_PIECE = 1 << 16      # samples per running-r.m.s. step inside one update
_SLACK = 4096         # samples a block may have for the fast path (the ring's slack)


@dataclass(frozen=True)
class WeightingParams:
    """
    Parameters of an ISO 2631-1 Annex A weighting (Hz and dimensionless Q).

    Parameters
    ----------
    f1, f2 : float
        Band-limiting high-pass and low-pass corner frequencies, Hz.
    f3, f4, q4 : float
        Acceleration-velocity transition (zero at f3, poles at f4, Q4).
    f5, q5, f6, q6 : float or None
        Upward step (zeros at f5, Q5; poles at f6, Q6); None when absent.
    """

    f1: float = 0.4
    f2: float = 100.0
    f3: float = 12.5
    f4: float = 12.5
    q4: float = 0.63
    f5: float | None = None
    q5: float | None = None
    f6: float | None = None
    q6: float | None = None


WEIGHTINGS = {
    'Wk': WeightingParams(f3=12.5, f4=12.5, q4=0.63, f5=2.37, q5=0.91, f6=3.35, q6=0.91),
    'Wd': WeightingParams(f3=2.0, f4=2.0, q4=0.63),
}


def _params(kind: str) -> WeightingParams:
    try:
        return WEIGHTINGS[kind]
    except KeyError:
        raise SignalError(f'weighting kind={kind!r} is not one of {sorted(WEIGHTINGS)} '
                          '(Wk vertical, Wd horizontal)') from None


def analog_sections(kind: str = 'Wk') -> list[tuple[str, np.ndarray, np.ndarray]]:
    """
    Return the Annex A sections as polynomials in ``s`` (rad/s), highest power first.

    Parameters
    ----------
    kind : str
        ``'Wk'`` or ``'Wd'``.

    Returns
    -------
    list of (str, numpy.ndarray, numpy.ndarray)
        ``(name, b, a)`` for ``'highpass'``, ``'lowpass'``, ``'transition'``
        and (Wk) ``'step'``; the weighting is the product of ``b(s)/a(s)``.
    """
    p = _params(kind)
    w = {name: 2 * math.pi * getattr(p, name) for name in ('f1', 'f2', 'f3', 'f4')}
    q = 1 / math.sqrt(2)
    secs = [
        ('highpass', np.array([1.0, 0.0, 0.0]), np.array([1.0, w['f1'] / q, w['f1'] ** 2])),
        ('lowpass', np.array([w['f2'] ** 2]), np.array([1.0, w['f2'] / q, w['f2'] ** 2])),
        ('transition', np.array([w['f4'] ** 2 / w['f3'], w['f4'] ** 2]),
         np.array([1.0, w['f4'] / p.q4, w['f4'] ** 2])),
    ]
    if p.f5 is not None:
        w5, w6 = 2 * math.pi * p.f5, 2 * math.pi * p.f6
        secs.append(('step', np.array([1.0, w5 / p.q5, w5 ** 2]),
                     np.array([1.0, w6 / p.q6, w6 ** 2])))
    return secs


def analog_weighting(f_hz, kind: str = 'Wk') -> np.ndarray:
    r"""
    Complex ISO 2631-1 Annex A weighting at frequencies ``f_hz``.

    Parameters
    ----------
    f_hz : array_like
        Frequencies, Hz.
    kind : str
        ``'Wk'`` (vertical) or ``'Wd'`` (horizontal).

    Returns
    -------
    numpy.ndarray of complex
        :math:`W(j 2\pi f)`, dimensionless, same shape as ``f_hz``.
    """
    s = 2j * np.pi * np.asarray(f_hz, dtype=float)
    out = np.ones_like(s)
    for _, b, a in analog_sections(kind):
        out = out * np.polyval(b, s) / np.polyval(a, s)
    return out


def _check_fs(fs) -> float:
    fs = float(fs)
    if not math.isfinite(fs) or fs < MIN_FS_HZ:
        raise SignalError(f'sample rate fs={fs!r} Hz: the ISO 2631-1 weighting needs fs >= '
                          f'{MIN_FS_HZ:g} Hz (its band would end at fs / 2 below 50 Hz, where '
                          'Wk still passes a quarter); record the seat faster')
    return fs


def _signal():
    """Return :mod:`scipy.signal`, imported on first use (0.5 s: not at every start)."""
    import scipy.signal  # noqa: PLC0415 -- start-up: scipy.signal

    return scipy.signal


_KERNEL: list = []  # [scipy's sosfilt kernel or None], found on first use


def _sosfilt_kernel():
    """
    Return the compiled kernel :func:`scipy.signal.sosfilt` runs (None: this scipy has none).

    ``sosfilt`` checks and reshapes its arguments (~20 numpy calls) and then filters a
    C-contiguous copy of ``x`` with a copy of ``zi`` in place with this kernel; a meter
    that passes float64 arrays of its own shapes calls the kernel directly, for the same
    bits at a fraction of the cost (a predictor meters a block of 32 samples at a time).
    """
    if not _KERNEL:
        _signal()
        try:
            from scipy.signal._sosfilt import (  # noqa: PLC0415, PLC2701 -- start-up: scipy.signal
                _sosfilt)
        except ImportError:  # pragma: no cover - another scipy layout: sosfilt itself
            _sosfilt = None
        _KERNEL.append(_sosfilt)
    return _KERNEL[0]


def weighting_sos(kind: str, fs: float) -> np.ndarray:
    """
    Causal digital ISO 2631-1 weighting as second-order sections.

    Parameters
    ----------
    kind : str
        ``'Wk'`` or ``'Wd'``.
    fs : float
        Sample rate, Hz, ``>= 100`` (below 200 the band ends at ``fs / 2``).

    Returns
    -------
    numpy.ndarray
        ``(n_sections, 6)`` for :func:`scipy.signal.sosfilt`, one row per
        Annex A section; below 200 Hz without the band-limiting low-pass, whose
        magnitude the transition section takes over (see the module notes for the
        design and accuracy).

    Raises
    ------
    SignalError
        If ``fs < 100`` Hz or ``kind`` is unknown.
    """
    return _designed(kind, _check_fs(fs)).copy()


@functools.lru_cache(maxsize=32)
def _designed(kind: str, fs: float) -> np.ndarray:
    """Design :func:`weighting_sos` once per weighting and rate (40 ms each)."""
    t = 1.0 / fs
    low = fs < FULL_BAND_FS_HZ
    f_fit = np.geomspace(0.1, min(100.0, (0.45 if low else 0.3) * fs), 600)
    omega = (2 / t) * np.tan(np.pi * f_fit / fs)
    s = 2j * np.pi * f_fit
    sections = analog_sections(kind)
    folded = np.ones(f_fit.size)
    if low:   # the 100 Hz pole pair is above Nyquist: fold its magnitude into the fit
        _, b, a = next(x for x in sections if x[0] == 'lowpass')
        folded = np.abs(np.polyval(b, s) / np.polyval(a, s)) ** 2
        sections = [x for x in sections if x[0] != 'lowpass']
    rows = []
    for name, b, a in sections:
        poles = np.roots(a)
        den = np.real(np.poly((2 / t) * np.tanh(poles * t / 2)))     # matched poles, in w
        if name == 'highpass':
            num = np.array([1.0, 0.0, 0.0])
        else:
            target = (np.abs(np.polyval(b, s) / np.polyval(a, s)) ** 2
                      * (folded if name == 'transition' else 1.0)
                      * np.abs(np.polyval(den, 1j * omega)) ** 2)
            basis = np.stack([np.ones_like(omega), omega ** 2, omega ** 4], axis=1)
            basis = basis / target[:, None]
            scale = np.abs(basis).max(axis=0)
            q = np.linalg.lstsq(basis / scale, np.ones_like(omega), rcond=None)[0] / scale
            n0, n2 = math.sqrt(max(q[0], 0.0)), math.sqrt(max(q[2], 0.0))
            n1 = math.sqrt(max(q[1] + 2 * n0 * n2, 0.0))
            num = np.array([n2, n1, n0])
        bd, ad = _signal().bilinear(num, den, fs)
        rows.append(np.concatenate([np.pad(bd, (3 - bd.size, 0)), ad]))
    return np.array(rows)


@dataclass(frozen=True)
class BandLimit:
    """
    What the weighting of a record sampled below 200 Hz leaves out (:func:`band_limit`).

    Attributes
    ----------
    fs : float
        Sample rate, Hz.
    kind : str
        Weighting.
    f_limit_hz : float
        Upper band limit used, ``fs / 2``, Hz (the standard's band-limiting low-pass
        is at 100 Hz).
    weight : float
        ``|W(fs / 2)|``: the weighting's gain at the limit (dimensionless).
    white : float
        Relative increase of :math:`a_w` the band above ``fs / 2`` would bring for a
        white acceleration spectrum.
    slope : float or None
        Log-log slope of the measured spectrum over ``fs / 4 .. 0.45 fs``
        (``None`` without a spectrum).
    estimate : float or None
        Relative increase of :math:`a_w` the band above ``fs / 2`` would bring if the
        measured spectrum continued with that slope.
    """

    fs: float
    kind: str
    f_limit_hz: float
    weight: float
    white: float
    slope: float | None = None
    estimate: float | None = None

    def message(self, what: str = 'the measured seat') -> str:
        """Return the one-paragraph warning."""
        text = (f'ISO 2631-1 {self.kind} weighting at fs = {self.fs:g} Hz: its band ends at '
                f'fs / 2 = {self.f_limit_hz:g} Hz, below the 100 Hz band limit (|{self.kind}| '
                f'is {self.weight:.3g} there), so a_w, VDV and A(8) leave out what lies above')
        if self.estimate is None:
            return text + (f'; for a white spectrum that would be {100 * self.white:.2g} % '
                           'of a_w')
        return text + (f'; {what} spectrum, continued beyond with the slope of its top '
                       f'octave ({self.slope:+.1f}), would add {100 * self.estimate:.2g} % to '
                       f'a_w (a white one {100 * self.white:.2g} %)')


def _weighted_power(f_lo: float, kind: str, slope: float) -> float:
    """``int_{f_lo}^{inf} |W(f)|^2 (f / f_lo)^slope df`` (the integrand falls as f^(slope-6))."""
    f = np.geomspace(f_lo, 64 * max(f_lo, 100.0), 4000)
    return float(np.trapezoid(np.abs(analog_weighting(f, kind)) ** 2 * (f / f_lo) ** slope, f))


def band_limit(fs: float, kind: str = 'Wk', f_hz=None, psd=None) -> BandLimit | None:
    r"""
    State what a weighting below 200 Hz leaves out, for a measured spectrum if given.

    The record holds nothing above ``fs / 2``, so the weighted power there is not
    known; with the one-sided PSD :math:`G(f)` of the signal, :math:`G` is continued
    beyond ``fs / 2`` as the power law fitted over ``fs / 4 .. 0.45 fs`` (below the
    anti-alias roll-off), and

    .. math:: \frac{\Delta a_w}{a_w} = \sqrt{1 + \frac{\int_{f_s/2}^\infty |W|^2
              G\,df}{\int_0^{f_s/2} |W|^2 G\,df}} - 1.

    Parameters
    ----------
    fs : float
        Sample rate, Hz.
    kind : str
        ``'Wk'`` or ``'Wd'``.
    f_hz, psd : array_like, optional
        Frequencies (Hz, up to ``fs / 2``) and one-sided PSD ((m/s^2)^2/Hz) of the
        signal.

    Returns
    -------
    BandLimit or None
        None from 200 Hz up (the full band is weighted).
    """
    fs = _check_fs(fs)
    if fs >= FULL_BAND_FS_HZ:
        return None
    fl = fs / 2
    f_in = np.linspace(0.0, fl, 2001)
    w_in = np.abs(analog_weighting(f_in, kind)) ** 2
    white = math.sqrt(1 + _weighted_power(fl, kind, 0.0) / np.trapezoid(w_in, f_in)) - 1
    out = BandLimit(fs, kind, fl, float(abs(analog_weighting(fl, kind))), white)
    if f_hz is None or psd is None:
        return out
    f = np.asarray(f_hz, dtype=float)
    g = np.asarray(psd, dtype=float)
    top = (f >= fs / 4) & (f <= 0.45 * fs) & (g > 0) & np.isfinite(g)
    inside = (f > 0) & (f <= fl) & np.isfinite(g)
    if top.sum() < 3 or not inside.any():
        return out
    slope, icpt = np.polyfit(np.log(f[top]), np.log(g[top]), 1)
    p_in = np.trapezoid(np.abs(analog_weighting(f[inside], kind)) ** 2 * g[inside], f[inside])
    if not p_in > 0:
        return out
    tail = math.exp(icpt) * fl ** slope * _weighted_power(fl, kind, slope)
    return BandLimit(fs, kind, fl, out.weight, white, float(slope),
                     float(math.sqrt(1 + tail / p_in) - 1))


def exposure_level(a8: float, vdv8: float) -> str:
    """
    Level of a daily exposure against Directive 2002/44/EC.

    Parameters
    ----------
    a8 : float
        A(8), m/s^2.
    vdv8 : float
        VDV(8), m/s^1.75.

    Returns
    -------
    str
        ``'ERROR'`` if ``a8 >= 1.15`` or ``vdv8 >= 21`` (limit value),
        ``'WARN'`` if ``a8 >= 0.5`` or ``vdv8 >= 9.1`` (action value), else
        ``'OK'``.
    """
    if a8 >= ELV_A8 or vdv8 >= ELV_VDV8:
        return 'ERROR'
    if a8 >= EAV_A8 or vdv8 >= EAV_VDV8:
        return 'WARN'
    return 'OK'


def _positive(name: str, value) -> float:
    value = float(value)
    if not math.isfinite(value) or value <= 0:
        raise SignalError(f'{name}={value!r} must be finite and > 0')
    return value


@dataclass(frozen=True)
class Exposure:
    r"""
    The ISO 2631-1 values of one axis (what :meth:`ExposureMeter.metrics` reports).

    Attributes
    ----------
    a_w_running : float
        Latest running r.m.s. (``tau_s`` window), m/s^2.
    a_w, mtvv, peak : float
        Overall weighted r.m.s., maximum transient vibration value, largest
        ``|a_w(t)|``, m/s^2 (without k).
    crest_factor : float
        peak / a_w (NaN while a_w is 0).
    mtvv_ratio : float
        MTVV / a_w (ISO 2631-1 §6.3.3 asks for the additional methods above 1.5).
    vdv : float
        Vibration dose value, m/s^1.75 (without k).
    vdv_ratio : float
        VDV / (a_w T^(1/4)) (the additional methods above 1.75).
    a8 : float
        Daily exposure :math:`k\,a_w\sqrt{T_{exp}/8\,h}`, m/s^2.
    vdv8 : float
        Daily :math:`k\,VDV\,(T_{exp}/T_{meas})^{1/4}`, m/s^1.75.
    duration_s : float
        Measured (counted) time, s.
    excluded_s : float
        Time fed but not counted, s.
    n_samples : int
        Samples counted.
    level : str
        ``'OK'``, ``'WARN'`` or ``'ERROR'`` for A(8) and VDV(8) (:func:`exposure_level`).
    """

    a_w_running: float
    a_w: float
    mtvv: float
    peak: float
    crest_factor: float
    mtvv_ratio: float
    vdv: float
    vdv_ratio: float
    a8: float
    vdv8: float
    duration_s: float
    excluded_s: float
    n_samples: int
    level: str

    def to_dict(self) -> dict:
        """Return the fields as a JSON-ready dict, in the order above."""
        return asdict(self)


class ExposureMeter:
    """
    Streaming ISO 2631-1 meter for one axis: feed samples, read the metrics.

    Parameters
    ----------
    fs : float
        Sample rate, Hz, ``>= 100`` (below 200 the band ends at ``fs / 2``).
    kind : str, optional
        ``'Wk'`` (z, vertical) or ``'Wd'`` (x, y).
    k : float, optional
        Axis multiplying factor for A(8), VDV(8): 1.4 for x and y, 1.0 for z.
    exposure_s : float, optional
        Daily exposure duration :math:`T_{exp}`, s.
    tau_s : float, optional
        Running r.m.s. integration time, s (ISO recommends 1 s).
    initial : {'steady', 'zero'}, optional
        Filter initial state: ``'steady'`` (default) as if the first sample
        had been applied forever, so a constant offset such as gravity causes
        no start transient; ``'zero'`` starts from rest.

    Notes
    -----
    Memory is constant: the filter state and a ring of ``round(tau_s * fs)`` + 4096
    squared samples (the running window and the room to append a block to it in place).
    Metrics do not depend on how the samples are split into calls (to rounding).

    A block of up to 4096 samples, all counted, takes a fast path (a predictor's block of
    32: about a dozen numpy calls) with the same values bit for bit as the general one:
    the block's squares are written behind the window in the ring and summed cumulatively
    in place (no concatenation, no copy of the window), and the running r.m.s. is taken
    of the largest window sum only (the square root of a correctly rounded quotient is
    non-decreasing, so the maximum of the roots is the root of the maximum); a
    non-finite sample is found from the block's sum of squares (finite only when every
    sample is) before any state changes.
    """

    def __init__(self, fs: float, kind: str = 'Wk', k: float = 1.0,
                 exposure_s: float = EIGHT_HOURS_S, *, tau_s: float = 1.0,
                 initial: str = 'steady'):
        self.fs = _check_fs(fs)
        self.kind = kind
        _params(kind)  # an unknown kind fails here; the filter is designed on first use
        self._sos: np.ndarray | None = None
        self.k = k
        self.exposure_s = exposure_s
        self.tau_s = _positive('tau_s', tau_s)
        if initial not in ('steady', 'zero'):
            raise SignalError(f"initial={initial!r} must be 'steady' or 'zero'")
        self.initial = initial
        self._n_tau = max(1, round(self.tau_s * self.fs))
        self._direct = False  # scipy's sosfilt kernel filters this meter's arrays
        self._fast = False    # ... and the filter runs (its state set): the fast path
        self._tops = np.empty((2, _SLACK))  # a block's |a_w| and window sums ending there
        self._csum = np.empty(self._n_tau + _SLACK)     # the window's cumulative sums
        self.reset()

    @property
    def sos(self) -> np.ndarray:
        """The weighting filter (:func:`weighting_sos`), designed on first use."""
        if self._sos is None:
            self._sos = weighting_sos(self.kind, self.fs)
        return self._sos

    @property
    def k(self) -> float:
        """Axis multiplying factor for A(8) and VDV(8)."""
        return self._k

    @k.setter
    def k(self, value: float) -> None:
        self._k = _positive('k', value)

    @property
    def exposure_s(self) -> float:
        """Daily exposure duration for the projections, s."""
        return self._exposure_s

    @exposure_s.setter
    def exposure_s(self, value: float) -> None:
        self._exposure_s = _positive('exposure_s', value)

    def reset(self, *, keep_filter: bool = False) -> None:
        """
        Start a new measurement.

        Parameters
        ----------
        keep_filter : bool, optional
            Keep the weighting filter state and the running r.m.s. window (a
            new period of a continuing signal, without a start transient);
            by default everything restarts from the initial state.
        """
        if not keep_filter:
            self._zi = None  # (1, n_sections, 2): the kernel's layout
            self._fast = False
            # the last n_tau squared weighted samples are _ring[_at:_at + n_tau]; a block's
            # squares are appended behind them, and the window moves to the front when full
            # (the second row: a block's fourth powers, beside its squares in the first)
            # (no views kept as attributes: a copy of the meter keeps the layout)
            self._rings = np.zeros((2, self._n_tau + _SLACK))
            self._at = 0
            self._running = 0.0
            self._clean = 0  # counted samples in a row (MTVV windows must be all counted)
        self._n = 0
        self._excluded = 0
        self._sum2 = 0.0
        self._sum4 = 0.0
        self._peak = 0.0
        self._mtvv = 0.0

    def update(self, a, counted=True) -> np.ndarray:
        """
        Add new acceleration samples.

        Parameters
        ----------
        a : array_like
            ``(n,)`` unweighted acceleration, m/s^2 (a scalar is one sample).
        counted : bool or array_like of bool, optional
            Which samples count into the metrics (``(n,)`` or one for all). The
            others still run through the weighting filter and the running
            window, so the signal continues without a new start transient, but
            add nothing to a_w, VDV, peak, the duration or MTVV (a running
            window with an uncounted sample in it is not an MTVV candidate);
            they are reported as :attr:`excluded_s` (a predictor's settling).

        Returns
        -------
        numpy.ndarray
            ``(n,)`` the weighted acceleration :math:`a_w(t)` of these samples.

        Raises
        ------
        SignalError
            If ``a`` is not 1-D or has non-finite samples (state unchanged).
        """
        a = np.asarray(a, dtype=float)
        if a.ndim != 1:
            if a.ndim:
                raise SignalError(f'a has shape {a.shape}; expected (n,) samples of one axis')
            a = a.reshape(1)
        if counted is True and self._fast and 0 < a.size <= _SLACK:
            return self._block(a)
        self._check_finite(a)
        if a.size == 0:
            return a
        sos = self.sos
        if self._zi is None:
            zi = _signal().sosfilt_zi(sos)
            zi = zi * a[0] if self.initial == 'steady' else np.zeros_like(zi)
            self._zi = np.array(zi, dtype=zi.dtype, order='C').reshape(1, *zi.shape)
            self._direct = (_sosfilt_kernel() is not None and sos.dtype == np.float64
                            and zi.dtype == np.float64)
            self._fast = self._direct
        if self._direct:
            x = np.array(a, dtype=np.float64, order='C', ndmin=2)  # (1, n), filtered in place
            zi = self._zi.copy()
            _KERNEL[0](sos, x, zi)
            aw, self._zi = x[0], zi
        else:
            aw, zi = _signal().sosfilt(sos, a, zi=self._zi[0])
            self._zi = zi.reshape(1, *zi.shape)
        # every sample counted (a predictor's block after its settling): no masks to build;
        # the same values as the masked path (run, the sums over the same samples)
        every = counted is True or (type(counted) is not bool  # noqa: E721 - the hot path
                                    and np.asarray(counted, dtype=bool).all())
        use = None if every else np.broadcast_to(np.asarray(counted, dtype=bool), a.shape)
        sq = aw * aw
        n_tau = self._n_tau
        # counted samples in a row at each sample: a window is an MTVV candidate when >= n_tau
        clean = self._clean  # counted samples in a row before this call
        if every:
            run = None  # sample j's: clean + j + 1
            self._clean = clean + a.size
        else:
            idx = np.arange(a.size)
            last_bad = np.maximum.accumulate(np.where(~use, idx, -1))
            run = np.where(last_bad >= 0, idx - last_bad, clean + idx + 1)
            self._clean = int(run[-1])
        window = self._rings[0, self._at:self._at + n_tau]
        for i in range(0, sq.size, _PIECE):        # bounded temporaries and cumsum drift
            piece = sq[i:i + _PIECE]
            ext = np.concatenate([window, piece])
            csum = np.cumsum(ext)
            # Window sum ending at new sample j: ext[j+1 .. j+n_tau] = csum[j+n_tau] - csum[j].
            running = np.sqrt(np.maximum(csum[n_tau:] - csum[:piece.size], 0.0) / n_tau)
            window = ext[-n_tau:]
            if run is None:  # the candidates: from the first with clean + j + 1 >= n_tau
                first = max(0, n_tau - clean - 1 - i)
                if first < piece.size:
                    self._mtvv = max(self._mtvv, float(running[first:].max()))
            else:
                full = run[i:i + _PIECE] >= n_tau
                if full.any():
                    self._mtvv = max(self._mtvv, float(running[full].max()))
            self._running = float(running[-1])
        self._rings[0, :n_tau] = window
        self._at = 0
        k = a.size if every else int(use.sum())
        self._n += k
        self._excluded += a.size - k
        if k:
            sq_used = sq if every else sq[use]
            self._sum2 += float(sq_used.sum())
            self._sum4 += float((sq_used * sq_used).sum())
            self._peak = max(self._peak, float(np.abs(aw if every else aw[use]).max()))
        return aw

    @staticmethod
    def _check_finite(a: np.ndarray) -> None:
        if not np.isfinite(a).all():
            raise SignalError(f'a contains non-finite samples (first at index '
                              f'{int(np.argmin(np.isfinite(a)))})')

    def _block(self, a: np.ndarray) -> np.ndarray:
        # update()'s values for a block of n <= _SLACK counted samples, in a dozen numpy calls;
        # two rows reduced in one call give each row's value of a reduction of that row alone
        n, n_tau, rings, at = a.size, self._n_tau, self._rings, self._at
        ring = rings[0]
        if at + n_tau + n > ring.size:   # the window to the front: room behind it again
            ring[:n_tau] = ring[at:at + n_tau]
            self._at = at = 0
        x = a[None].copy()                 # (1, n), C order, filtered in place
        zi = self._zi.copy()
        _KERNEL[0](self._sos, x, zi)
        aw = x[0]
        end = at + n_tau + n
        sums = rings[:, at + n_tau:end]  # a_w^2 behind the window (in the state when
        sq = np.multiply(aw, aw, out=sums[0])  # _at moves), a_w^4 beside them
        np.multiply(sq, sq, out=sums[1])
        sum2, sum4 = np.add.reduce(sums, 1).tolist()
        if not math.isfinite(sum2):        # a non-finite sample (or an overflow): say which
            self._check_finite(a)
        csum = np.add.accumulate(ring[at:end], out=self._csum[:n_tau + n])
        tops = self._tops[:, :n]           # rows: |a_w|, the window sums ending at the block
        wsum = np.subtract(csum[n_tau:], csum[:n], out=tops[1])
        mag = np.abs(aw, out=tops[0])
        first = n_tau - 1 - self._clean    # the first full counted window: an MTVV candidate
        if first <= 0:
            peak, top = np.maximum.reduce(tops, 1).tolist()
        else:
            peak = float(np.maximum.reduce(mag))
            top = float(np.maximum.reduce(wsum[first:])) if first < n else None
        if top is not None:
            self._mtvv = max(self._mtvv, math.sqrt(max(top, 0.0) / n_tau))
        self._running = math.sqrt(max(float(wsum[-1]), 0.0) / n_tau)
        self._sum2 += sum2
        self._sum4 += sum4
        self._peak = max(self._peak, peak)
        self._at = at + n
        self._zi = zi
        self._clean += n
        self._n += n
        return aw

    # ------------------------------------------------------------------ metrics
    @property
    def n_samples(self) -> int:
        """Samples measured."""
        return self._n

    @property
    def duration_s(self) -> float:
        """Measurement duration :math:`T_{meas}` (counted samples), s."""
        return self._n / self.fs

    @property
    def excluded_s(self) -> float:
        """Time fed but not counted (``counted=False``), s."""
        return self._excluded / self.fs

    @property
    def running_rms(self) -> float:
        """Latest running r.m.s. (linear, ``tau_s`` window), m/s^2."""
        return self._running

    @property
    def a_w(self) -> float:
        """Overall weighted r.m.s. since the start, m/s^2 (0 before any sample)."""
        return math.sqrt(self._sum2 / self._n) if self._n else 0.0

    @property
    def mtvv(self) -> float:
        """Maximum transient vibration value, the largest running r.m.s., m/s^2."""
        return self._mtvv

    @property
    def peak(self) -> float:
        """Largest ``|a_w(t)|``, m/s^2."""
        return self._peak

    @property
    def crest_factor(self) -> float:
        """Peak over ``a_w`` (NaN while ``a_w`` is 0)."""
        a_w = self.a_w
        return self._peak / a_w if a_w > 0 else math.nan

    @property
    def vdv(self) -> float:
        """Vibration dose value, m/s^1.75."""
        return (self._sum4 / self.fs) ** 0.25

    @property
    def a8(self) -> float:
        """Daily exposure A(8) = k a_w sqrt(T_exp / 8 h), m/s^2."""
        return self._k * self.a_w * math.sqrt(self._exposure_s / EIGHT_HOURS_S)

    @property
    def vdv8(self) -> float:
        """Daily VDV(8) = k VDV (T_exp / T_meas)^(1/4), m/s^1.75 (0 before any sample)."""
        if not self._n:
            return 0.0
        return self._k * self.vdv * (self._exposure_s / self.duration_s) ** 0.25

    def level(self) -> str:
        """Return ``'OK'``, ``'WARN'`` or ``'ERROR'`` for A(8) and VDV(8) (see exposure_level)."""
        return exposure_level(self.a8, self.vdv8)

    def metrics(self) -> Exposure:
        """
        All metrics so far.

        Returns
        -------
        Exposure
            The values (``to_dict()`` for JSON).
        """
        a_w = self.a_w
        t = self.duration_s
        return Exposure(
            a_w_running=self.running_rms,
            a_w=a_w,
            mtvv=self.mtvv,
            peak=self.peak,
            crest_factor=self.crest_factor,
            mtvv_ratio=self.mtvv / a_w if a_w > 0 else math.nan,
            vdv=self.vdv,
            vdv_ratio=self.vdv / (a_w * t ** 0.25) if a_w > 0 else math.nan,
            a8=self.a8,
            vdv8=self.vdv8,
            duration_s=t,
            excluded_s=self.excluded_s,
            n_samples=self._n,
            level=self.level(),
        )


def weight_signal(a, fs: float, kind: str = 'Wk', *, initial: str = 'steady') -> np.ndarray:
    """
    Frequency-weighted acceleration of a whole record.

    Parameters
    ----------
    a : array_like
        ``(n,)`` acceleration, m/s^2.
    fs : float
        Sample rate, Hz, ``>= 100`` (below 200 the band ends at ``fs / 2``).
    kind : str, optional
        ``'Wk'`` or ``'Wd'``.
    initial : {'steady', 'zero'}, optional
        Filter initial state, as in :class:`ExposureMeter`.

    Returns
    -------
    numpy.ndarray
        ``(n,)`` weighted acceleration, m/s^2.
    """
    return ExposureMeter(fs, kind, initial=initial).update(a)


def exposure_metrics(a, fs: float, kind: str = 'Wk', k: float = 1.0,
                     exposure_s: float = EIGHT_HOURS_S, *, tau_s: float = 1.0,
                     initial: str = 'steady') -> Exposure:
    """
    ISO 2631-1 metrics of a whole record (what :class:`ExposureMeter` reports).

    Parameters
    ----------
    a : array_like
        ``(n,)`` unweighted acceleration of one axis, m/s^2.
    fs : float
        Sample rate, Hz, ``>= 100`` (below 200 the band ends at ``fs / 2``).
    kind : str, optional
        ``'Wk'`` (z) or ``'Wd'`` (x, y).
    k : float, optional
        Axis multiplying factor (1.4 for x, y; 1.0 for z).
    exposure_s : float, optional
        Daily exposure duration, s.
    tau_s : float, optional
        Running r.m.s. integration time, s.
    initial : {'steady', 'zero'}, optional
        Filter initial state.

    Returns
    -------
    Exposure
        As :meth:`ExposureMeter.metrics`.
    """
    meter = ExposureMeter(fs, kind, k, exposure_s, tau_s=tau_s, initial=initial)
    meter.update(a)
    return meter.metrics()
