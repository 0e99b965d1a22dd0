# SPDX-License-Identifier: Apache-2.0
r"""
ISO 8608 road and field profiles, and the wheel inputs they produce.

ISO 8608 fits the one-sided displacement PSD of a profile, against spatial
frequency ``n`` (cycles/m), as

.. math:: G_d(n) = G_d(n_0) \left(\frac{n}{n_0}\right)^{-w}, \qquad
          n_0 = 0.1\ \mathrm{cycles/m},\ w = 2,

in m^3 (m^2 per cycle/m); the angular form is :math:`\Phi(\Omega) = G_d(n)/(2\pi)`
at :math:`\Omega = 2\pi n` rad/m. The classes A .. H have geometric-mean
:math:`G_d(n_0) = 16 \cdot 4^k \times 10^{-6}` m^3 (A 16e-6, B 64e-6, C 256e-6,
D 1024e-6, E 4096e-6, F 16384e-6, G 65536e-6, H 262144e-6), class limits at half
and twice that.

Two generators:

* :class:`SineProfile`: a sum of cosines with seeded random phases, each
  carrying the exact PSD integral of its spatial-frequency cell; ``z``, ``dz/dx``
  and ``d^2z/dx^2`` are analytic, so a wheel at ``x(t) = x_0 + v t`` sees
  :math:`\dot z = v z'(x)` and :math:`\ddot z = v^2 z''(x)` exactly.
* :func:`white_noise_profile`: white noise through the first-order shaping
  filter :math:`z' = -2\pi n_c z + \xi` (exact AR(1) sampling), PSD
  :math:`G_d(n_0) n_0^2 / (n^2 + n_c^2)` (``w = 2`` only), returned as a
  :class:`SampledProfile` (cubic-spline derivatives).

Distances in m, spatial frequencies in cycles/m, speeds in m/s, times in s.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.signal import lfilter

from vibtx_ros.errors import SignalError

__all__ = ['ISO8608_CLASSES', 'N0_CPM', 'SampledProfile', 'SineProfile', 'iso8608_gd0',
           'point_inputs', 'psd_iso8608', 'white_noise_profile', 'wheel_inputs']

ISO8608_CLASSES = 'ABCDEFGH'
N0_CPM = 0.1  # cycles/m, ISO 8608 reference spatial frequency
LEVELS = {'lower': 0.5, 'mean': 1.0, 'upper': 2.0}
_CHUNK = 2 ** 21  # elements per evaluation chunk (positions times components)
_BLOCK = 128  # positions per block of the uniform-grid evaluation


def iso8608_gd0(road_class: str, level: str = 'mean') -> float:
    """
    Return ``G_d(n_0)`` of an ISO 8608 class, m^3.

    Parameters
    ----------
    road_class : str
        ``'A'`` .. ``'H'``.
    level : {'mean', 'lower', 'upper'}
        Geometric mean of the class, or its lower / upper limit (half, twice).

    Returns
    -------
    float
        ``16e-6 * 4**k * {0.5, 1, 2}`` m^3, ``k`` = 0 for A.
    """
    cls = str(road_class).upper()
    if len(cls) != 1 or cls not in ISO8608_CLASSES:
        raise SignalError(f'road class {road_class!r} is not one of A..H (ISO 8608)')
    if level not in LEVELS:
        raise SignalError(f'level={level!r} must be one of {tuple(LEVELS)}')
    return 16e-6 * 4.0 ** ISO8608_CLASSES.index(cls) * LEVELS[level]


def psd_iso8608(n_cpm, road_class: str = 'C', *, level: str = 'mean', n0: float = N0_CPM,
                w: float = 2.0) -> np.ndarray:
    """
    ISO 8608 displacement PSD ``G_d(n) = G_d(n0) (n / n0)^-w``, m^3.

    Parameters
    ----------
    n_cpm : array_like
        Spatial frequencies, cycles/m (> 0).
    road_class : str
        ``'A'`` .. ``'H'``.
    level : {'mean', 'lower', 'upper'}
        Class geometric mean or limit.
    n0 : float
        Reference spatial frequency, cycles/m.
    w : float
        Waviness.

    Returns
    -------
    numpy.ndarray
        One-sided PSD, m^2 per cycle/m.
    """
    n = np.asarray(n_cpm, dtype=float)
    if not (n > 0).all():
        raise SignalError('psd_iso8608: spatial frequencies must be > 0 cycles/m')
    return iso8608_gd0(road_class, level) * (n / n0) ** (-w)


def _psd_integral(a, b, gd0: float, n0: float, w: float) -> np.ndarray:
    """Exact integral of ``gd0 (n / n0)^-w`` from ``a`` to ``b``, m^2."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if abs(w - 1.0) < 1e-12:
        return gd0 * n0 * np.log(b / a)
    return gd0 * n0 ** w * (b ** (1 - w) - a ** (1 - w)) / (1 - w)


@dataclass(frozen=True)
class SineProfile:
    r"""
    Profile as a sum of cosines, with analytic derivatives.

    .. math:: z(x) = \sum_i A_i \cos(2\pi n_i x + \varphi_i)

    Parameters
    ----------
    n_cpm : numpy.ndarray
        Spatial frequencies ``n_i``, cycles/m.
    amplitude_m : numpy.ndarray
        Amplitudes ``A_i``, m.
    phase_rad : numpy.ndarray
        Phases, rad.
    """

    n_cpm: np.ndarray
    amplitude_m: np.ndarray
    phase_rad: np.ndarray

    def __post_init__(self):
        arrs = [np.asarray(getattr(self, k), dtype=float).ravel()
                for k in ('n_cpm', 'amplitude_m', 'phase_rad')]
        if len({a.size for a in arrs}) != 1:
            raise SignalError('SineProfile: n_cpm, amplitude_m and phase_rad must have the '
                              f'same length, got {[a.size for a in arrs]}')
        for k, a in zip(('n_cpm', 'amplitude_m', 'phase_rad'), arrs, strict=True):
            object.__setattr__(self, k, a)

    @classmethod
    def iso8608(cls, road_class: str = 'C', *, band_cpm: tuple[float, float] = (0.01, 10.0),
                n_components: int = 1000, spacing: str = 'linear',
                seed: int | np.random.Generator | None = 0, random_frequencies: bool = False,
                level: str = 'mean', n0: float = N0_CPM, w: float = 2.0) -> SineProfile:
        r"""
        Random-phase realisation of an ISO 8608 class over a band.

        The band is cut into ``n_components`` cells ``[a_i, b_i]`` (equal widths,
        or equal ratios for ``spacing='log'``); cell ``i`` gets one cosine at its
        centre (or, with ``random_frequencies``, uniformly inside it) with

        .. math:: A_i = \sqrt{2 \int_{a_i}^{b_i} G_d(n)\, dn},

        so the variance :math:`\sum A_i^2 / 2` equals the band integral of
        :math:`G_d` exactly and the expected PSD is :math:`G_d` in the band.

        Parameters
        ----------
        road_class : str
            ``'A'`` .. ``'H'``.
        band_cpm : (float, float)
            Spatial frequency band, cycles/m (ISO 8608: 0.01 .. 10 on-road,
            from 0.05 off-road).
        n_components : int
            Number of cosines.
        spacing : {'linear', 'log'}
            Cell spacing. Linear cells of width ``dn`` give a profile periodic
            over ``2 / dn`` m at most; log cells resolve low frequencies better.
        seed : int or numpy.random.Generator or None
            Random phases (and frequencies) source.
        random_frequencies : bool
            Draw each frequency inside its cell (aperiodic profile).
        level : {'mean', 'lower', 'upper'}
            Class geometric mean or limit.
        n0, w : float
            ISO 8608 reference frequency (cycles/m) and waviness.

        Returns
        -------
        SineProfile
            The realisation.
        """
        lo, hi = (float(b) for b in band_cpm)
        if not 0 < lo < hi:
            raise SignalError(f'band_cpm={band_cpm!r} must satisfy 0 < low < high cycles/m')
        k = int(n_components)
        if k < 1:
            raise SignalError(f'n_components={n_components!r} must be >= 1')
        if spacing == 'linear':
            edges = np.linspace(lo, hi, k + 1)
            centres = 0.5 * (edges[:-1] + edges[1:])
        elif spacing == 'log':
            edges = np.geomspace(lo, hi, k + 1)
            centres = np.sqrt(edges[:-1] * edges[1:])
        else:
            raise SignalError(f"spacing={spacing!r} must be 'linear' or 'log'")
        rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
        phase = rng.uniform(0.0, 2 * np.pi, k)
        if random_frequencies:
            centres = rng.uniform(edges[:-1], edges[1:])
        power = _psd_integral(edges[:-1], edges[1:], iso8608_gd0(road_class, level), n0, w)
        return cls(centres, np.sqrt(2.0 * power), phase)

    @property
    def variance_m2(self) -> float:
        """Profile variance ``sum A_i^2 / 2``, m^2."""
        return float(np.sum(self.amplitude_m ** 2) / 2.0)

    def evaluate(self, x_m) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        r"""
        Elevation and its first two derivatives along the track.

        .. math:: z' = -\sum_i 2\pi n_i A_i \sin\theta_i, \qquad
                  z'' = -\sum_i (2\pi n_i)^2 A_i \cos\theta_i,
                  \qquad \theta_i = 2\pi n_i x + \varphi_i

        Uniformly spaced positions (``x = x_0 + j dx``, the usual ``x_0 + v t``)
        are evaluated as matrix products
        :math:`\mathrm{Re} \sum_i e^{i k_i m\,dx} \cdot A_i e^{i\theta_i(x_b)}`
        over blocks starting at ``x_b`` (one real product of the cosines and sines),
        with no recurrence (no drift); other positions directly.

        Parameters
        ----------
        x_m : array_like
            Positions along the track, m.

        Returns
        -------
        z : numpy.ndarray
            Elevation, m.
        dz : numpy.ndarray
            Slope ``dz/dx``, m/m.
        d2z : numpy.ndarray
            Curvature ``d^2z/dx^2``, 1/m.
        """
        x = np.asarray(x_m, dtype=float)
        flat = x.ravel()
        out = self._uniform(flat)
        if out is None:
            out = self._direct(flat)
        return tuple(o.reshape(x.shape) for o in out)

    def _direct(self, x: np.ndarray) -> np.ndarray:
        k = 2 * np.pi * self.n_cpm
        a = self.amplitude_m
        out = np.empty((3, x.size))
        step = max(1, _CHUNK // max(1, k.size))
        for i in range(0, x.size, step):
            th = np.multiply.outer(x[i:i + step], k) + self.phase_rad
            c, s = np.cos(th), np.sin(th)
            out[0, i:i + step] = c @ a
            out[1, i:i + step] = -(s @ (a * k))
            out[2, i:i + step] = -(c @ (a * k * k))
        return out

    def _uniform(self, x: np.ndarray) -> np.ndarray | None:
        """Block evaluation on a uniform grid; None if ``x`` is not one."""
        m = x.size
        if m < 4 * _BLOCK:
            return None
        dx = (x[-1] - x[0]) / (m - 1)
        grid = x[0] + dx * np.arange(m)
        if not np.abs(x - grid).max() <= 1e-14 * np.abs(x).max() + 1e-300:
            return None
        k = 2 * np.pi * self.n_cpm
        n = k.size
        # Re(q e^{i k m dx}) = Re q cos(k m dx) - Im q sin(k m dx): one real product of
        # [Re q, Im q] (3 J, 2N) with [cos; -sin] (2N, B), half the work of the complex one
        mk = np.multiply.outer(k, dx * np.arange(_BLOCK))
        rot = np.vstack([np.cos(mk), -np.sin(mk)])                             # (2N, B)
        n_blk = -(-m // _BLOCK)
        out = np.empty((3, n_blk * _BLOCK))
        # memory: q is 6 J N <= _CHUNK doubles (16 MB), th, c, s J N each (8 MB), the
        # product 3 J _BLOCK: 35 MB at most with the output (measured, 1000 components)
        per = max(1, _CHUNK // (6 * max(1, n)))
        a = self.amplitude_m
        ak, akk = a * k, a * k * k
        for j0 in range(0, n_blk, per):
            js = np.arange(j0, min(n_blk, j0 + per))
            xb = x[0] + dx * _BLOCK * js
            th = np.multiply.outer(xb, k) + self.phase_rad                       # (J, N)
            c, s = np.cos(th), np.sin(th)
            # A e^{i th} times 1, i k, -k^2 (z, z', z''): real and imaginary parts
            q = np.empty((3, js.size, 2, n))
            for row, (w, f) in enumerate(((a, c), (a, s), (-ak, s), (ak, c), (-akk, c),
                                          (-akk, s))):
                np.multiply(w, f, out=q[row // 2, :, row % 2])
            r = q.reshape(3 * js.size, 2 * n) @ rot                              # (3 J, B)
            out[:, js[0] * _BLOCK:(js[-1] + 1) * _BLOCK] = r.reshape(3, -1)
            del th, c, s, q, r  # before the next chunk's are made
        return out[:, :m]

    def z(self, x_m) -> np.ndarray:
        """Elevation at ``x_m``, m."""
        return self.evaluate(x_m)[0]

    def dz(self, x_m) -> np.ndarray:
        """Slope ``dz/dx`` at ``x_m``, m/m."""
        return self.evaluate(x_m)[1]

    def d2z(self, x_m) -> np.ndarray:
        """Curvature ``d^2z/dx^2`` at ``x_m``, 1/m."""
        return self.evaluate(x_m)[2]


@dataclass(frozen=True)
class SampledProfile:
    """
    Profile sampled at ``x0_m + k dx_m``, interpolated by a cubic spline.

    Derivatives are those of the spline (continuous slope and curvature); the
    profile is defined on ``[x0_m, x0_m + (len(z_m) - 1) dx_m]`` only.

    Parameters
    ----------
    x0_m : float
        First sample position, m.
    dx_m : float
        Sample spacing, m.
    z_m : numpy.ndarray
        Elevations, m.
    """

    x0_m: float
    dx_m: float
    z_m: np.ndarray
    _spline: CubicSpline = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        z = np.asarray(self.z_m, dtype=float).ravel()
        if z.size < 4 or not self.dx_m > 0:
            raise SignalError(f'SampledProfile needs >= 4 samples and dx_m > 0, got '
                              f'{z.size} samples, dx_m={self.dx_m!r}')
        object.__setattr__(self, 'z_m', z)
        x = self.x0_m + self.dx_m * np.arange(z.size)
        object.__setattr__(self, '_spline', CubicSpline(x, z))

    @property
    def x_m(self) -> np.ndarray:
        """Sample positions, m."""
        return self.x0_m + self.dx_m * np.arange(self.z_m.size)

    def evaluate(self, x_m) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """
        Elevation (m), slope (m/m) and curvature (1/m) at ``x_m``.

        Raises
        ------
        SignalError
            If a position lies outside the sampled track.
        """
        x = np.asarray(x_m, dtype=float)
        end = self.x0_m + self.dx_m * (self.z_m.size - 1)
        tol = 1e-9 * self.dx_m
        if x.size and (x.min() < self.x0_m - tol or x.max() > end + tol):
            raise SignalError(f'positions {x.min():g}..{x.max():g} m outside the sampled '
                              f'profile {self.x0_m:g}..{end:g} m')
        s = self._spline
        return s(x), s(x, 1), s(x, 2)

    def z(self, x_m) -> np.ndarray:
        """Elevation at ``x_m``, m."""
        return self.evaluate(x_m)[0]


def white_noise_profile(road_class: str = 'C', *, length_m: float, dx_m: float = 0.05,
                        n_cut_cpm: float = 0.01, x0_m: float = 0.0,
                        seed: int | np.random.Generator | None = 0, level: str = 'mean',
                        n0: float = N0_CPM) -> SampledProfile:
    r"""
    ISO 8608 profile (``w = 2``) from white noise through a first-order filter.

    The continuous process :math:`z' = -\alpha z + \beta \xi(x)`,
    :math:`\alpha = 2\pi n_c`, is stationary with variance
    :math:`\sigma^2 = \pi G_d(n_0) n_0^2 / (2 n_c)` and one-sided PSD

    .. math:: G(n) = \frac{G_d(n_0)\, n_0^2}{n^2 + n_c^2},

    i.e. ISO 8608 with ``w = 2`` above the cut-on ``n_c``. It is sampled exactly
    (AR(1)): :math:`z_{k+1} = e^{-\alpha\,dx} z_k + \sigma\sqrt{1 - e^{-2\alpha\,dx}}\,
    \epsilon_k`, :math:`z_0 \sim N(0, \sigma^2)`. The sampled PSD follows ``G``
    closely below about ``1 / (8 dx)`` cycles/m (aliasing above).

    Parameters
    ----------
    road_class : str
        ``'A'`` .. ``'H'``.
    length_m : float
        Track length, m.
    dx_m : float
        Sample spacing, m.
    n_cut_cpm : float
        Cut-on spatial frequency ``n_c``, cycles/m.
    x0_m : float
        Position of the first sample, m.
    seed : int or numpy.random.Generator or None
        Noise source.
    level : {'mean', 'lower', 'upper'}
        Class geometric mean or limit.
    n0 : float
        Reference spatial frequency, cycles/m.

    Returns
    -------
    SampledProfile
        The profile with spline interpolation.
    """
    if not (length_m > 0 and dx_m > 0 and n_cut_cpm > 0):
        raise SignalError(f'white_noise_profile: length_m={length_m!r}, dx_m={dx_m!r}, '
                          f'n_cut_cpm={n_cut_cpm!r} must all be > 0')
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    n = int(np.ceil(length_m / dx_m)) + 1
    alpha = 2 * np.pi * n_cut_cpm
    sigma = np.sqrt(np.pi * iso8608_gd0(road_class, level) * n0 ** 2 / (2 * n_cut_cpm))
    phi = np.exp(-alpha * dx_m)
    e = rng.standard_normal(n) * sigma * np.sqrt(1 - phi ** 2)
    e[0] = sigma * rng.standard_normal()
    z = lfilter([1.0], [1.0, -phi], e)
    return SampledProfile(float(x0_m), float(dx_m), z)


def point_inputs(profile, speed_mps: float, t_s, offsets_m: Mapping[str, float], *,
                 x0_m: float = 0.0) -> dict[str, dict[str, np.ndarray]]:
    r"""
    Vertical ground motion under contact points travelling along a profile.

    A point ``d`` m behind the front axle is at :math:`x(t) = x_0 + v t - d`, so
    it sees the front input delayed by ``d / v`` and, at constant speed,

    .. math:: z(t) = z(x), \quad \dot z = v z'(x), \quad \ddot z = v^2 z''(x).

    Parameters
    ----------
    profile : SineProfile or SampledProfile
        Anything with ``evaluate(x_m) -> (z, dz, d2z)``.
    speed_mps : float
        Travel speed, m/s.
    t_s : array_like
        Times, s.
    offsets_m : mapping of str to float
        Distance of each point behind the front axle, m.
    x0_m : float
        Front-axle position at ``t = 0``, m.

    Returns
    -------
    dict
        ``{name: {'z': m, 'zdot': m/s, 'zddot': m/s^2}}``.
    """
    v = float(speed_mps)
    if not np.isfinite(v):
        raise SignalError(f'speed_mps={speed_mps!r} must be finite')
    t = np.asarray(t_s, dtype=float)
    out = {}
    for name, d in offsets_m.items():
        z, dz, d2z = profile.evaluate(x0_m + v * t - float(d))
        out[name] = {'z': z, 'zdot': v * dz, 'zddot': v * v * d2z}
    return out


def wheel_inputs(profile, speed_mps: float, wheelbase_m: float, t_s, *,
                 x0_m: float = 0.0) -> dict[str, dict[str, np.ndarray]]:
    """
    Front and rear wheel inputs of a two-axle vehicle on one track.

    The rear wheel sees the front one delayed by ``wheelbase_m / speed_mps``.

    Parameters
    ----------
    profile : SineProfile or SampledProfile
        Track profile.
    speed_mps : float
        Travel speed, m/s.
    wheelbase_m : float
        Distance from the front to the rear axle, m.
    t_s : array_like
        Times, s.
    x0_m : float
        Front-axle position at ``t = 0``, m.

    Returns
    -------
    dict
        ``{'front': {'z', 'zdot', 'zddot'}, 'rear': {...}}`` in m, m/s, m/s^2.
    """
    return point_inputs(profile, speed_mps, t_s, {'front': 0.0, 'rear': float(wheelbase_m)},
                        x0_m=x0_m)
