# SPDX-License-Identifier: Apache-2.0
r"""
The choice of the explanation: which candidate parameter set explains the departure.

:func:`select` ranks candidate sets by their sensitivities, refits the best of each size
alone on the data's noise (:class:`_Candidates`), gives each its likelihood ratio and
information criterion (:func:`_likelihoods`) and picks the simplest the data cannot
separate from the best; the others are its alternatives (:func:`_alternatives`), the
parameters acting alike its equivalents (:func:`_equivalent`). Imported by
:mod:`~vibtx_ros.updating.identify`.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from vibtx_ros.updating.band_tests import bands, remaining_bands
from vibtx_ros.updating.fit_problem import Problem, stats
from vibtx_ros.updating.fit_spectra import FitSpectra
from vibtx_ros.updating.results import UpdateOptions

__all__ = ['COLLINEAR', 'REFITS', 'SCREEN_FTOL', 'SEPARATE', 'select']

#: Information-criterion difference (2 ln Bayes factor) below which the data cannot
#: separate two explanations (Kass & Raftery 1995: 6 is 'strong' evidence).
SEPARATE = 6.0
#: Sensitivity columns correlated beyond this act on the seat alike (equivalent parameters).
COLLINEAR = 0.9
#: Refits of the best-ranked candidate sets, by size.
REFITS = {1: 4, 2: 4, 3: 3, 4: 2}
#: Relative cost decrease at which :func:`select` stops a candidate set's fit first; a set
#: that may be chosen (one that explains; without one, an admissible one; the smallest
#: chi-square) is then fitted on from there to the default tolerance (1e-8), which ends
#: where one fit to 1e-8 ends. A wrong set's fit
#: is a large-residual Gauss-Newton fit that creeps (the demo bag: 27 and 42 iterations,
#: the last half within 1e-4 of its end); stopped at 1e-5 its chi-square, reported only,
#: is within 2e-5 of the converged one (measured) and it decides no choice.
SCREEN_FTOL = 1e-5


def _chi2_total(specs: list[FitSpectra], parts) -> float:
    r"""Return :math:`\sum n_d \lVert W r \rVert^2` over every fitted line."""
    return float(sum(s.n_d * np.sum(np.abs(s.residual(G)) ** 2)
                     for s, (G, _, _) in zip(specs, parts, strict=True)))


def select(prob: Problem, keep: list[int], theta0: np.ndarray, phi: np.ndarray,
            rows: list[dict], remaining: list[bool], flagged: list[bool],
            opts: UpdateOptions) -> dict:
    r"""
    Choose the explanation by a likelihood-ratio test on the data-alone noise.

    Candidate sets (up to ``max_explanation`` parameters) are ranked by the cost the
    sensitivities predict for them (the linearized fit at the model values, so
    parameters with near-collinear sensitivity columns rank together), the best of
    each size refitted alone (the others at their model values) up to one size beyond
    the simplest explaining one, and every estimated parameter at the fit's values as
    the reference (a cause only within ``max_explanation``). A set is *admissible* when
    no judged
    band it leaves unexplained was explained by the model or is worse than with the
    model; it *explains* when it leaves none. Among the explaining sets the simplest
    one within :data:`SEPARATE` of the smallest Bayesian information criterion
    :math:`2T/s + p \ln N` wins (:math:`2T` the chi-square, :math:`s` the ratio of the
    score's true covariance, overlapped segments and correlated lines, to the one the
    chi-square assumes, :math:`N` the residual components); the other sets within it
    are its alternatives, the smallest criterion the data's preference, and the
    likelihood ratio of each against that one its ``p``. Without an explaining set, the
    admissible set that reaches the most bands (the simplest, then the smallest chi-square)
    and improves the fit significantly is a partial explanation; under model error the
    chi-square ranks wrong models, so it does not pick among them. Each set is fitted to
    :data:`SCREEN_FTOL` first and on to the default tolerance when it may be chosen.
    """
    alpha = 1 - opts.confidence
    out = {'status': 'no departure', 'explanation': [], 'values': {},
           'after': [dict(r) for r in rows], 'alternatives': [], 'chosen': None,
           'equivalent': []}
    if not any(remaining) and not any(flagged):
        return out
    out['status'] = 'not explained by the candidates'
    if not keep:
        return out
    cand = _Candidates(prob, keep, theta0, rows, remaining, opts)
    parts0 = prob.evaluate(theta0, keep, True)
    T0 = _chi2_total(prob.specs, parts0)
    J = prob.stack(prob.specs, parts0, True)
    r0 = prob.stack(prob.specs, parts0, False)
    fits, scale = cand.reference(phi)
    fits += cand.ranked(J, r0)
    if not any(f['admissible'] and f['explains'] for f in fits):  # a partial one may be
        fits = [cand.refit(f['S'], f['phi']) if f['admissible'] and not f['converged'] else f
                for f in fits]
    ref = min(fits, key=lambda f: f['chi2'])
    if not ref['converged']:  # the reference of every likelihood ratio: converge it
        fits[fits.index(ref)] = ref = cand.refit(ref['S'], ref['phi'])
    out['tried'] = fits
    out['scale'] = scale
    _likelihoods(fits, ref, T0, scale, prob.specs, cand.judged)
    # The reference (every estimate) is a cause only when it is small enough to be one.
    small = [f for f in fits if len(f['S']) <= opts.max_explanation]
    explaining = [f for f in small if f['admissible'] and f['explains']]
    chosen = None
    group = []
    if explaining:
        best = min(explaining, key=lambda f: f['bic'])
        # the data cannot tell these from the best (Bayes factor below e^3, Kass-Raftery)
        close = sorted([f for f in explaining if f['bic'] - best['bic'] < SEPARATE],
                       key=lambda f: (len(f['S']), f['bic']))
        chosen = close[0]
        out['status'] = 'explained'
        group = [f for f in close if f is not chosen
                 and not set(chosen['S']) < set(f['S'])]
    else:
        partial = [f for f in small if f['admissible'] and f['fixes'] > 0
                   and f['gain_p'] < alpha]
        if partial:  # under model error the chi-square ranks wrong models: the simplest
            # set that reaches the most bands
            chosen = min(partial, key=lambda f: (-f['fixes'], len(f['S']), f['chi2']))
            out['status'] = 'partly explained'
    if chosen is None:
        return out
    out.update(explanation=chosen['parameters'], values=chosen['values'],
               after=chosen['after'], chosen=chosen,
               equivalent=_equivalent(J, chosen, keep, prob.pm.names),
               alternatives=_alternatives(chosen, group, scale))
    return out


class _Candidates:
    """Fit and judge candidate parameter sets of :func:`select` (indices into ``keep``)."""

    def __init__(self, prob: Problem, keep: list[int], theta0: np.ndarray,
                 rows: list[dict], remaining: list[bool], opts: UpdateOptions):
        self.prob, self.keep, self.theta0, self.opts = prob, keep, theta0, opts
        self.rows, self.remaining = rows, remaining
        self.judged = [r['judged'] for r in rows]

    def judge(self, S, ph, parts) -> dict:
        """Judge set ``S`` at log-values ``ph``: bands after, admissible, explains, fixes."""
        prob, names, remaining = self.prob, self.prob.pm.names, self.remaining
        free = [self.keep[m] for m in S]
        after = bands(prob.specs, [G for G, _, _ in parts], self.opts)
        rem = remaining_bands(after, self.opts)
        worse = [bool(j and ra and (not rb or a['misfit_db'] > b['misfit_db']))
                 for j, ra, rb, a, b in zip(self.judged, rem, remaining, after, self.rows,
                                            strict=True)]
        return {'S': tuple(S), 'parameters': [names[i] for i in free],
                'values': {names[i]: float(math.exp(v)) for i, v in zip(free, ph,
                                                                         strict=True)},
                'chi2': _chi2_total(prob.specs, parts), 'after': after, 'remaining': rem,
                'admissible': not any(worse), 'explains': not any(rem),
                'fixes': sum(rb and not ra for ra, rb in zip(rem, remaining, strict=True)),
                'phi': ph}

    def refit(self, S, ph=None) -> dict:
        """Fit set ``S`` (from the model values, or on from ``ph``) and judge it."""
        free = [self.keep[m] for m in S]
        screen = ph is None
        theta0 = self.theta0
        ph, _J, parts, res = self.prob.fit(free, theta0,
                                           np.log(theta0[free]) if screen else ph,
                                           ftol=SCREEN_FTOL if screen else 1e-8)
        f = self.judge(S, ph, parts)
        f['converged'] = not screen or res.status != 2  # 2: stopped by ftol
        return f

    def reference(self, phi: np.ndarray) -> tuple[list[dict], float]:
        """
        Judge every estimated parameter at the fit's values, on the data's noise.

        Returns that fit (in a list) and the score's true covariance over the one the
        chi-square assumes at it (the scale of every likelihood ratio, at least 1).
        """
        prob, keep = self.prob, self.keep
        theta_all = self.theta0.copy()
        theta_all[keep] = np.exp(phi)
        parts_all = prob.evaluate(theta_all, keep, True)
        Ja = prob.stack(prob.specs, parts_all, True)
        B = sum(s.score_covariance(dG) for s, (_, dG, _) in zip(prob.specs, parts_all,
                                                               strict=True))
        n_d = float(np.mean([s.n_d for s in prob.specs]))
        scale = max(float(np.trace(np.linalg.pinv(Ja.T @ Ja, hermitian=True) @ B))
                    * 2 * n_d / len(keep), 1.0)
        f = self.judge(tuple(range(len(keep))), phi, parts_all)
        f['converged'] = True
        return [f], scale

    def ranked(self, J: np.ndarray, r0: np.ndarray) -> list[dict]:
        """Refit the best-ranked sets of each size, to one size beyond the first to explain."""
        k = len(self.keep)
        fits = []
        first = None
        for size in range(1, min(k, self.opts.max_explanation) + 1):
            if first is not None and size > first + 1:
                break  # one size beyond the simplest explaining one: the criterion decides
            ranked = []
            for S in itertools.combinations(range(k), size):
                Js = J[:, list(S)]
                d = np.linalg.lstsq(Js, -r0, rcond=None)[0]
                ranked.append((float(np.sum((r0 + Js @ d) ** 2)), S))
            ranked.sort(key=lambda x: x[0])
            n_try = REFITS.get(size, 1) if first is None else 2
            for _c, S in ranked[:n_try]:
                if len(S) == k:
                    continue
                f = self.refit(S)
                if f['admissible'] and f['explains'] and not f['converged']:  # may be chosen
                    f = self.refit(S, f['phi'])
                fits.append(f)
                if first is None and f['admissible'] and f['explains']:
                    first = size
        return fits


def _likelihoods(fits: list[dict], ref: dict, T0: float, scale: float,
                 specs: list[FitSpectra], judged: list[bool]) -> None:
    """Give each fit its likelihood ratio p (against ``ref``), gain p, BIC and residual."""
    n_obs = sum(2 * float(np.sum(s.rank)) for s in specs)
    for f in fits:
        df = len(ref['S']) - len(f['S'])
        lr = max(2 * (f['chi2'] - ref['chi2']), 0.0) / scale
        f['p'] = float(stats.chi2.sf(lr, df)) if df > 0 else (1.0 if f is ref else 0.0)
        f['gain_p'] = float(stats.chi2.sf(max(2 * (T0 - f['chi2']), 0.0) / scale, len(f['S'])))
        f['bic'] = 2 * f['chi2'] / scale + len(f['S']) * math.log(n_obs)
        f['residual_db'] = max((a['misfit_db'] for a, j in zip(f['after'], judged,
                                                                  strict=True) if j),
                               default=math.nan)


def _equivalent(J: np.ndarray, chosen: dict, keep: list[int], names: list[str]) -> list[dict]:
    """
    Return the parameters that act on the seat as a chosen one does.

    Near-collinear sensitivity columns (whitened by the data's noise, at the model values).
    """
    norms = np.linalg.norm(J, axis=0)
    eq = []
    for m in chosen['S']:
        for j in range(len(keep)):
            if j in chosen['S'] or norms[m] == 0 or norms[j] == 0:
                continue
            c = abs(float(J[:, m] @ J[:, j])) / (norms[m] * norms[j])
            if c > COLLINEAR:
                eq.append({'parameter': names[keep[m]], 'like': names[keep[j]],
                           'correlation': c})
    return eq


def _alternatives(chosen: dict, group: list[dict], scale: float) -> list[dict]:
    """Return the chosen set and those the data cannot tell from it, each with its p."""
    seen = []
    for f in [chosen] + group:
        if any(set(f['S']) == set(g['S']) for g in seen):
            continue
        seen.append(f)
    best = min(seen, key=lambda f: f['bic'])
    for f in seen:  # likelihood ratio against the data's preference (nested or not)
        lr = max(2 * (f['chi2'] - best['chi2']), 0.0) / scale
        f['p_pref'] = float(stats.chi2.sf(lr, max(len(best['S']) - len(f['S']), 1))) \
            if f is not best else 1.0
    return [{'parameters': f['parameters'], 'values': f['values'],
             'chi2': f['chi2'], 'bic': f['bic'], 'p': f['p_pref'],
             'residual_db': f['residual_db'], 'chosen': f is chosen,
             'preferred': f is best} for f in seen]
