# SPDX-License-Identifier: Apache-2.0
r"""
The per-band tests of a prediction against the data-alone noise, per 1/3-octave band.

:func:`bands` gives each band's level error, coherence, chi-square and complex error;
:func:`remaining_bands` the judged bands the prediction does not explain; :func:`flags`
the bands whose level error exceeds its bound. Imported by
:mod:`~vibtx_ros.updating.identify` (the bands before, with every estimate and with the
explanation) and :mod:`~vibtx_ros.updating.explanation` (each candidate set judged).
"""

from __future__ import annotations

import math

import numpy as np

from vibtx_ros.signal import estimation as est
from vibtx_ros.updating.fit_problem import stats
from vibtx_ros.updating.fit_spectra import FitSpectra
from vibtx_ros.updating.results import UpdateOptions

__all__ = ['bands', 'flags', 'remaining_bands']


def bands(specs: list[FitSpectra], G_pred: list[np.ndarray], opts: UpdateOptions
           ) -> list[dict]:
    r"""
    Per 1/3-octave band: level error of the coherent seat PSD, coherence, bound, chi-square.

    ``specs`` carry the data-alone noise (:func:`~vibtx_ros.updating.fit_spectra.lpm_noise`):
    ``chi2`` is :math:`T_b = \sum n_d \lVert W (\hat G_{xy} - G_{pred}) \rVert^2` over
    the band's lines, ``dof`` its expectation :math:`m_b` (the lines' input ranks) when
    the prediction is right, :math:`2T_b \sim \chi^2_{2 m_b}`; ``p`` its upper tail;
    ``misfit_db`` :math:`20\log_{10}(1 + \sqrt{T_b / S_b})`, :math:`S_b` the same norm of
    the measured cross spectrum (the complex error, level and phase, in dB).
    """
    lo_all = min(s.band_hz[0] for s in specs)
    hi_all = max(s.band_hz[1] for s in specs)
    centres, lo, hi = est.third_octave_bands(lo_all * 10 ** 0.05, hi_all * 10 ** -0.05)
    z = float(stats.norm.ppf(0.5 + opts.confidence / 2))
    # per record, once: the line arrays every band sums a part of
    per = [(s, s.coherent_power(s.Gxy), s.coherent_power(G), s.multiple_coherence,
            np.abs(s.residual(G)) ** 2, np.abs(s.residual(np.zeros_like(G))) ** 2)
           for s, G in zip(specs, G_pred, strict=True)]
    rows = []
    for b in range(centres.size):
        pm = pp = 0.0
        coh, eps, n = [], [], 0
        T = S = m = 0.0
        for s, cp_meas, cp_pred, gamma, r2, s2 in per:
            inb = (s.f >= lo[b]) & (s.f < hi[b])
            if not inb.any():
                continue
            df = s.fs / s.plan.nperseg
            pm += float(np.sum(cp_meas[inb])) * df
            pp += float(np.sum(cp_pred[inb])) * df
            g = gamma[inb]
            coh.extend(g.tolist())
            eps.extend(est.random_error_magnitude(g, s.n_d).tolist())
            n += int(inb.sum())
            T += s.n_d * float(np.sum(r2[inb]))
            S += s.n_d * float(np.sum(s2[inb]))
            m += float(np.sum(s.rank[inb]))
        err = 10 * math.log10(pm / pp) if pm > 0 and pp > 0 else math.nan
        e = float(np.median(eps)) if eps else math.nan
        c = float(np.mean(coh)) if coh else math.nan
        rows.append({'fc': float(centres[b]), 'lo': float(lo[b]), 'hi': float(hi[b]),
                     'n_lines': n, 'coherence': c,
                     'bound_db': 20 * math.log10(1 + z * e) if math.isfinite(e) else math.nan,
                     'error_db': err, 'chi2': T, 'dof': m,
                     'p': float(stats.chi2.sf(2 * T, 2 * m)) if m > 0 else math.nan,
                     'misfit_db': 20 * math.log10(1 + math.sqrt(T / S)) if S > 0 else math.nan,
                     'judged': bool(n > 0 and m > 0 and c > opts.coherence_min)})
    return rows


def remaining_bands(rows: list[dict], opts: UpdateOptions) -> list[bool]:
    """
    Judged bands the prediction does not explain.

    Its chi-square rejects at the family-wise level (Bonferroni over the judged bands)
    and its complex error exceeds ``error_db``.
    """
    n = max(sum(r['judged'] for r in rows), 1)
    alpha = (1 - opts.confidence) / n
    return [bool(r['judged'] and r['p'] < alpha and r['misfit_db'] > opts.error_db)
            for r in rows]


def flags(rows: list[dict], key: str, opts: UpdateOptions) -> list[bool]:
    """Return the bands whose ``key`` level error exceeds ``error_db`` and its bound, coherent."""
    return [bool(r['n_lines'] > 0 and r['coherence'] > opts.coherence_min
                 and math.isfinite(r[key]) and abs(r[key]) > opts.error_db
                 and abs(r[key]) > r['bound_db']) for r in rows]
