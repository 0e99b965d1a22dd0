# SPDX-License-Identifier: Apache-2.0
"""
Header stamps and log times: nanoseconds to seconds, seconds to ``(sec, nanosec)``.

Stamps are float64 seconds ``sec + nanosec * 1e-9`` (:func:`ns_to_s`, the formula of the
header stamps, for the receive times too); seconds are split back into ``(sec,
nanosec)`` by :func:`split_stamps` (nearest nanosecond of the exact float value) and
:func:`split_stamp` (one time, the same result).
"""

from __future__ import annotations

import math

import numpy as np

from vibtx_ros.errors import BagError

__all__ = ['ns_to_s', 'split_stamp', 'split_stamps']


def ns_to_s(ns, out: np.ndarray | None = None) -> np.ndarray:
    """
    Nanoseconds to seconds as ``sec + nanosec * 1e-9``, the formula of the header stamps.

    ``out``, a float64 array of ``ns``'s shape, receives the seconds (a reader's final
    array: no temporary of the result).
    """
    ns = np.asarray(ns, dtype=np.int64)
    sec = ns // 1_000_000_000  # floor, as divmod; a division by a constant is 2x cheaper
    if not ns.ndim:
        return sec.astype(np.float64) + (ns - sec * 1_000_000_000).astype(np.float64) * 1e-9
    nsec = np.multiply(sec, 1_000_000_000)
    np.subtract(ns, nsec, out=nsec)  # exact: in [0, 1e9) (int64 wraps, the result fits)
    if out is None:
        out = sec.astype(np.float64)  # in place from here: the same operations, fewer arrays
    else:
        out[...] = sec
    frac = nsec.astype(np.float64)
    frac *= 1e-9
    out += frac
    return out


def split_stamp(t: float) -> tuple[int, int]:
    """
    Split one time in seconds into ``(sec, nanosec)``, exactly as :func:`split_stamps`.

    Parameters
    ----------
    t : float
        Time, s (finite).

    Returns
    -------
    tuple of int
        ``sec`` and ``nanosec`` in ``[0, 1e9)``.
    """
    sec = math.floor(t)
    nsec = round((t - sec) * 1e9)  # round half to even, as numpy's rint
    if nsec >= 1_000_000_000:
        return sec + 1, 0
    return sec, nsec


def split_stamps(stamps, what: str = 'stamps') -> tuple[np.ndarray, np.ndarray]:
    """
    Split times in seconds into ``(sec, nanosec)`` header stamps.

    Parameters
    ----------
    stamps : array_like
        Times, s; finite and in ``[0, 2**31)``.
    what : str
        Named in the error message.

    Returns
    -------
    sec, nanosec : numpy.ndarray
        int64 arrays; ``nanosec`` in ``[0, 1e9)``, the nearest nanosecond of
        the exact float value (``sec + nanosec * 1e-9`` gives the value back
        to within its float64 spacing).

    Raises
    ------
    BagError
        Non-finite or out-of-range times.
    """
    t = np.asarray(stamps, dtype=np.float64)
    if not np.all(np.isfinite(t)):
        raise BagError(f'{what}: header stamps must be finite')
    sec = np.floor(t)
    nsec = np.rint((t - sec) * 1e9)  # t - floor(t) is exact
    carry = nsec >= 1e9
    sec, nsec = sec + carry, np.where(carry, 0.0, nsec)
    if sec.size and (sec.min() < 0 or sec.max() > 2**31 - 1):
        raise BagError(f'{what}: header stamps must lie in [0, 2**31) s')
    return sec.astype(np.int64), nsec.astype(np.int64)
