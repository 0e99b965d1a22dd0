# SPDX-License-Identifier: Apache-2.0
r"""
The adequacy of the explanation and the hint of a mode the model lacks, in words.

:func:`adequacy_and_hint` judges the bands left after the explanation against the
data-alone noise, says the verdict in words (:func:`words`: the parameters as a service
engineer reads them) and, where bands remain, fits one extra mode to the level error (a
hint). Imported by :mod:`~vibtx_ros.updating.identify`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from vibtx_ros.updating.fit_problem import at_limit, stats
from vibtx_ros.updating.results import UpdateOptions

__all__ = ['WORDS', 'adequacy_and_hint', 'words']

#: Words a service engineer reads, by parameter key (the last part of the name).
WORDS = {'k1': 'the seat suspension spring', 'c1': 'the seat damper',
         'k2': 'the rear tyre stiffness', 'c2': 'the rear tyre damping',
         'k3': 'the front axle suspension spring', 'c3': 'the front axle suspension damping',
         'k4': 'the front tyre stiffness', 'c4': 'the front tyre damping',
         'k5': 'the trailer tyre stiffness', 'c5': 'the trailer tyre damping',
         'mass': 'the implement mass', 'body_mass': 'the trailer body mass',
         'oil_bulk_modulus': 'the lift hydraulics stiffness',
         'occupant_mass': "the occupant's body mass",
         'occupant_k': "the occupant's body stiffness",
         'occupant_c': "the occupant's body damping"}


def words(names: Sequence[str], factors: dict | None = None) -> str:
    """Return a parameter set in words (``the seat damper c1 x0.60 with the rear ...``)."""
    out = []
    for n in names:
        key = n.split('.')[-1]
        w = f'{WORDS.get(key, n)} {key}' if key in WORDS else n
        if factors and n in factors:
            w += f' x{factors[n]:.2f}'
        out.append(w)
    return ' with '.join(out) if out else 'nothing'


def adequacy_and_hint(rows: list[dict], sel: dict, opts: UpdateOptions, model: dict,
                       warnings: list[str]) -> dict:
    """Return the adequacy with a one-mode hint where bands remain; warn of no cause."""
    status = sel['status']
    adequacy = _adequacy(rows, sel, opts, model)
    hint = _mode_hint(rows) if status in ('partly explained',
                                          'not explained by the candidates') else None
    if hint is not None:
        adequacy['hint'] = hint
        adequacy['text'] += '; ' + hint['text']
    if status == 'not explained by the candidates':
        warnings.append('the candidate parameters do not explain the departure: no cause '
                        'is named (bands ' + ', '.join(
                            f'{r["fc"]:.3g}' for r in rows if r['remaining_before'])
                        + ' Hz remain)')
    return adequacy


def _adequacy(rows: list[dict], sel: dict, opts: UpdateOptions, model: dict) -> dict:
    """Return the adequacy summary: statistic, remaining bands, the verdict in words."""
    judged = [r for r in rows if r['judged']]
    chi_b = sum(r['chi2'] for r in judged)
    chi_a = sum(r['chi2_after'] for r in judged)
    dof = sum(r['dof'] for r in judged)
    remaining = [{'fc': r['fc'], 'error_db': r['after'], 'misfit_db': r['misfit_db_after'],
                  'p': r['p_after']} for r in rows if r['remaining_after']]
    status = sel['status']
    alts = sel['alternatives']
    factors = {n: v / model[n] for n, v in sel['values'].items()}
    if status == 'no departure':
        text = 'no departure: the model explains the measurement within its noise'
    elif status == 'explained':
        text = f'explained by {words(sel["explanation"], factors)}'
    elif status == 'partly explained':
        text = (f'partly explained by {words(sel["explanation"], factors)}; remaining: '
                + ', '.join(f'{b["fc"]:.3g} Hz ({b["error_db"]:+.1f} dB)' for b in remaining))
    else:
        text = ('not explained by the candidates: no candidate parameter set explains the '
                'bands ' + ', '.join(f'{r["fc"]:.3g}' for r in rows if r['remaining_before'])
                + ' Hz without making others worse; no cause is named')
    limits = [f'{n.split(".")[-1]} {at_limit(math.log(factors[n]))}'
              for n in sel['explanation'] if n in factors and at_limit(math.log(factors[n]))]
    if limits and status in ('explained', 'partly explained'):
        text += ' (' + '; '.join(limits) + ')'
    if len(alts) > 1:
        pref = next(a for a in alts if a['preferred'])
        parts = [words(a['parameters']) + (' alone' if len(a['parameters']) == 1 else '')
                 for a in alts]
        text += ('; the data cannot separate ' + ', or '.join(parts) + ': the data prefer '
                 + '+'.join(n.split('.')[-1] for n in pref['parameters']) + ' (' + '; '.join(
                     f'{"+".join(n.split(".")[-1] for n in a["parameters"])}: p = {a["p"]:.2g}'
                     f', residual {a["residual_db"]:.2f} dB' for a in alts) + ')')
    eq = sel.get('equivalent', [])
    if eq and len(alts) > 1:  # the data cannot separate them: say which act alike
        text += '; ' + '; '.join(f'{words([e["like"]])} acts on the seat almost as '
                                 f'{words([e["parameter"]])} does (sensitivity correlation '
                                 f'{e["correlation"]:.2f})' for e in eq)
    n = max(len(judged), 1)
    return {'status': status, 'text': text, 'equivalent': eq, 'chi2_before': chi_b,
            'chi2_after': chi_a,
            'dof': dof, 'p_before': float(stats.chi2.sf(2 * chi_b, 2 * dof)) if dof else
            math.nan, 'p_after': float(stats.chi2.sf(2 * chi_a, 2 * dof)) if dof else
            math.nan, 'judged_bands_hz': [r['fc'] for r in judged],
            'not_judged_bands_hz': [r['fc'] for r in rows if not r['judged']],
            'remaining': remaining, 'alpha_band': (1 - opts.confidence) / n,
            'noise': 'local polynomial method (data alone)'}


def _mode_hint(rows: list[dict]) -> dict | None:
    r"""
    Fit the measured/model level error of the judged bands with one extra mode (a hint).

    A mode in series on the path (a mount between frame and seat: the transmissibility
    :math:`|1 + 2j\zeta r| / |1 - r^2 + 2j\zeta r|`, :math:`r = f / f_n`) or its
    inverse (a mode hanging on the seat that absorbs, as a seated body does), on a
    grid of :math:`f_n` 1-15 Hz and :math:`\zeta` 0.05-0.7; kept when it removes at
    least half of the squared level error.
    """
    judged = [r for r in rows if r['judged'] and math.isfinite(r['before'])]
    if len(judged) < 3:
        return None
    f = np.array([r['fc'] for r in judged])
    e = np.array([r['before'] for r in judged])
    ss0 = float(e @ e)
    if ss0 <= 0:
        return None
    fn = np.geomspace(1.0, 15.0, 90)[:, None, None]
    zeta = np.geomspace(0.05, 0.7, 30)[None, :, None]
    rr = f[None, None, :] / fn
    T = 20 * np.log10(np.abs((1 + 2j * zeta * rr) / (1 - rr ** 2 + 2j * zeta * rr)))
    best = None
    for sign, where in ((1.0, 'between frame and seat (a mode in series on the path)'),
                        (-1.0, 'on the seat side (a mode hanging on the seat, as an '
                               'occupant or an absorber)')):
        ss = np.sum((e - sign * T) ** 2, axis=2)
        i, j = np.unravel_index(int(np.argmin(ss)), ss.shape)
        if best is None or ss[i, j] < best[0]:
            best = (float(ss[i, j]), float(fn[i, 0, 0]), float(zeta[0, j, 0]), where)
    ss, f0, z0, where = best
    if ss > 0.5 * ss0:
        return None
    return {'f_hz': f0, 'zeta': z0, 'where': where, 'explained_share': 1 - ss / ss0,
            'text': f'an unmodelled mode near {f0:.2g} Hz, zeta about {z0:.1g}, {where} '
                    f'(hint: a one-mode fit of the measured/model level, '
                    f'{100 * (1 - ss / ss0):.0f} % of the level error)'}
