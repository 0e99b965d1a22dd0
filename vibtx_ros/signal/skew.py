# SPDX-License-Identifier: Apache-2.0
r"""
A constant offset between the sensors' stamp clocks, estimated and corrected offline.

One recorder receives every sensor on one clock; each sensor stamps its messages on its
own. The lag of a topic is the median of its receive time minus its stamp,

.. math:: \ell_j = \operatorname{median}_i (r_{ij} - s_{ij}),

and a sensor whose clock is off by :math:`\delta_j` shows :math:`\ell_j` larger by
:math:`\delta_j` than the others. The reference is the median lag of all the sensor
topics (the inputs and the measured seat: the majority clock; of two middle lags, the
smaller in magnitude); a topic's offset is its lag minus the reference (positive: its
stamps lag behind).

An offset of at least ``threshold_s`` (half the predictor's ``max_latency_s`` by default:
beyond ``max_latency_s`` the streaming aligner counts the late input as silent, and no
prediction is made) is corrected (:func:`correct_skew`: that many seconds added to the
topic's stamps) with a warning naming it; smaller offsets are left as they are (transport
latency). Nothing here reads a clock.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import replace

import numpy as np

__all__ = ['correct_skew', 'stamp_offsets']


def _lag(series) -> float:
    r = series.receive_times
    s = np.asarray(series.stamps, dtype=float)
    if r is None or s.size == 0:
        return float('nan')
    d = np.asarray(r, dtype=float) - s
    d = d[np.isfinite(d)]
    return float(np.median(d)) if d.size else float('nan')


def stamp_offsets(series: Mapping[str, object], topics: Iterable[str]) -> dict[str, float]:
    """
    Estimate each topic's stamp offset against the majority clock.

    Parameters
    ----------
    series : mapping of str to StampedSeries
        The topics read (with their receive times).
    topics : iterable of str
        The sensor topics to compare (inputs and measured seat); others are ignored.

    Returns
    -------
    dict of str to float
        ``topic -> offset`` (s; positive: its stamps lag the reference); empty when
        fewer than two topics have stamps and receive times.
    """
    lags = {t: _lag(series[t]) for t in topics if t in series}
    lags = {t: v for t, v in lags.items() if np.isfinite(v)}
    if len(lags) < 2:
        return {}
    v = sorted(lags.values())
    m = len(v) // 2
    # an even count: of the two middle lags, the smaller one (a sane clock stamps near
    # the receive time), not their mean (which would split one sensor's offset over two)
    ref = v[m] if len(v) % 2 else min(v[m - 1], v[m], key=abs)
    return {t: x - ref for t, x in lags.items()}


def correct_skew(series: dict, topics: Iterable[str], threshold_s: float, *,
                 option: str = '--max-latency-s') -> tuple[dict, list[str]]:
    """
    Shift the stamps of every topic whose offset is at least ``threshold_s``.

    Parameters
    ----------
    series : dict of str to StampedSeries
        The topics read; not changed.
    topics : iterable of str
        The sensor topics compared (:func:`stamp_offsets`).
    threshold_s : float
        Smallest offset corrected, s.
    option : str
        Named in the warning (what the streaming predictor would need).

    Returns
    -------
    series : dict
        A copy with the corrected topics' stamps shifted onto the reference clock.
    warnings : list of str
        One per corrected topic, naming its offset.
    """
    offsets = stamp_offsets(series, list(topics))
    out, warnings = dict(series), []
    for t, off in sorted(offsets.items()):
        if abs(off) < threshold_s:
            continue
        s = series[t]
        out[t] = replace(s, stamps=np.asarray(s.stamps, dtype=float) + off)
        side = 'behind' if off > 0 else 'ahead of'
        warnings.append(f'{t}: its stamps run {abs(off):.3f} s {side} the other sensors (median '
                        f'receive-time lag); corrected by {off:+.3f} s here. The seat_predictor '
                        f'node needs the sensor clocks fixed, or {option} above '
                        f'{abs(off):.3f} s')
    return out, warnings
