# SPDX-License-Identifier: Apache-2.0
r"""
Parameter identification from records: which physical parameters changed, and by how much.

The fit (:func:`identify`) minimizes the whitened cross-spectral output error
of :mod:`vibtx_ros.updating.fit_spectra` over the log-parameters
:math:`\varphi = \ln\theta` with :func:`scipy.optimize.least_squares`
(trust-region reflective, bounded to a factor 10 either way), the Jacobian
from the model's FRF sensitivities pushed through the same prediction and
Welch estimate. Weights: first from the smaller of the conditioned seat
spectrum and the residual PSD at the model values (both bound the noise from
above), then from the residual's own PSD at each estimate until it settles (model
error is counted as noise, so intervals widen where the model cannot follow the
data).

Intervals: the Gauss-Newton sandwich
:math:`\mathrm{Cov}\,\hat\varphi = A^{-1} B A^{-1}`, :math:`A = J^T J`,
:math:`B` the exact covariance of the score for the estimated output noise
(:meth:`~vibtx_ros.updating.fit_spectra.FitSpectra.score_covariance`: overlapped
segments and neighbouring lines are correlated, which :math:`J^T J` alone
ignores); 95 % intervals :math:`\exp(\hat\varphi \pm 1.96\,\sigma)`.

Identifiability: a parameter whose sensitivity is flat (a change does not move
the seat FRF) or whose log-standard error exceeds ``max_sigma`` (0.2: an
interval wider than x0.68..x1.48), alone or because it is collinear with
others, is not estimated: it is held at its model value and reported as not
identifiable from these records, with the reason; the most uncertain one is
dropped first and the rest re-examined.

Adequacy: every decision is judged against a noise from the data alone, the local
polynomial estimate of the seat part no linear system of the inputs explains
(:func:`~vibtx_ros.updating.fit_spectra.lpm_noise`), never the fit's residual (which counts
model error as noise). Per 1/3-octave band a chi-square of the whitened cross-spectral
residual (:func:`_bands`); a band is judged at a mean multiple coherence above
``coherence_min`` and not explained when its chi-square rejects at the family-wise level
and its complex error exceeds ``error_db`` (:func:`_remaining`). The status: ``explained``
(an admissible parameter set leaves no judged band unexplained), ``partly explained``,
``not explained by the candidates`` (no cause named) or ``no departure``.

Changes: a parameter moved *significantly* when the joint Wald test of "nothing
changed" rejects at the chosen confidence, its own test rejects at the family-wise
level (Bonferroni over the estimated parameters: several are tested at once) and
it moved by more than ``min_change``. The *explanation* is chosen by :func:`_select`:
candidate sets ranked by their sensitivities, refitted alone on the data's noise, the
simplest of those the Bayesian information criterion cannot separate from the best; the
others are its ``alternatives``. A parameter *changed* when it moved significantly and
belongs to the explanation (a weakly determined one that moved only with the noise is
reported as significant, not as changed). Where bands remain, :func:`_mode_hint` fits
one extra mode to the level error (a hint).
"""

from __future__ import annotations

import importlib
import itertools
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from vibtx_ros.dynamics.parameters import resolve
from vibtx_ros.errors import ConfigError, SignalError
from vibtx_ros.files.jsonio import number
from vibtx_ros.signal import estimation as est
from vibtx_ros.updating.parametric import ParametricModel, default_candidates
from vibtx_ros.updating.fit_spectra import (FitSettings, FitSpectra, fit_spectra,
                                            input_settle_time)


class _Lazy:
    """A scipy subpackage imported on first use: scipy.stats costs 0.4-1 s of every start."""

    def __init__(self, name: str):
        self._name = name

    def __getattr__(self, attr: str):
        return getattr(importlib.import_module(self._name), attr)


optimize, stats = _Lazy('scipy.optimize'), _Lazy('scipy.stats')


__all__ = ['Estimate', 'UpdateOptions', 'UpdateResult', 'identify', 'identify_bags',
           'likely_causes']

#: Largest factor the fit may move a parameter either way.
BOUND_FACTOR = 10.0
#: A parameter whose 100 % change moves the seat FRF by less than this (relative) is flat.
FLAT = 1e-6
#: The re-weighting stops when no line's noise estimate changes by more than this share.
NOISE_SETTLED = 0.1


@dataclass(frozen=True)
class UpdateOptions:
    """
    Decisions of the identification.

    Parameters
    ----------
    max_sigma : float
        Log-standard error above which a parameter is not identifiable.
    confidence : float
        Two-sided confidence of the intervals and tests.
    min_change : float
        Smallest relative change called a change.
    error_db : float
        A band is flagged when its level error exceeds this (dB) ...
    coherence_min : float
        ... at a mean multiple coherence above this.
    stages : int
        Most weighting stages (1: the stage-1 noise only; then re-weighted by the
        residual's PSD at each estimate until it changes by less than
        :data:`NOISE_SETTLED`).
    max_explanation : int
        Largest parameter set searched for the explanation.
    explain_share : float
        Unused (kept for callers): the explanation is chosen by an information
        criterion on the data's noise (:func:`_select`), not by a share of the gain.
    """

    max_sigma: float = 0.2
    confidence: float = 0.95
    min_change: float = 0.05
    error_db: float = 1.5
    coherence_min: float = 0.9
    stages: int = 5
    max_explanation: int = 4
    explain_share: float = 0.01


@dataclass
class Estimate:
    """
    One parameter's result.

    Parameters
    ----------
    name : str
        Canonical parameter name.
    unit : str
        SI unit.
    model : float
        Config value.
    estimate, ratio : float or None
        Estimate and estimate / model (None when not identifiable).
    ci95 : tuple of float or None
        Interval at the chosen confidence (95 % by default).
    identifiable : bool
        Whether the records determine it.
    reason : str
        Why not, when not identifiable; when identifiable, why the estimate is none
        (:func:`at_limit`), else ``''``.
    sigma_log : float
        Standard error of the log-estimate (at the model value when not identifiable).
    z : float
        ``ln(ratio) / sigma_log``.
    significant : bool
        Moved significantly (see the module docstring).
    changed : bool
        Significant and part of the explanation.
    """

    name: str
    unit: str
    model: float
    estimate: float | None = None
    ratio: float | None = None
    ci95: tuple[float, float] | None = None
    identifiable: bool = True
    reason: str = ''
    sigma_log: float = math.nan
    z: float = math.nan
    significant: bool = False
    changed: bool = False

    def departs(self, fraction: float) -> bool:
        """
        Return whether it departs from the model by more than ``fraction``.

        True when identifiable, ``|ratio - 1| > fraction`` and the interval excludes
        the model value (the analyzer's WARN rule).
        """
        return bool(self.identifiable and abs(self.ratio - 1.0) > fraction
                    and not self.ci95[0] <= self.model <= self.ci95[1])

    def to_dict(self) -> dict:
        """Return the JSON form."""
        return {'name': self.name, 'unit': self.unit, 'model': self.model,
                'estimate': self.estimate, 'ratio': self.ratio,
                'ci95': list(self.ci95) if self.ci95 is not None else None,
                'identifiable': self.identifiable, 'reason': self.reason,
                'sigma_log': number(self.sigma_log), 'z': number(self.z),
                'significant': self.significant, 'changed': self.changed}


@dataclass
class UpdateResult:
    r"""
    What :func:`identify` found.

    Parameters
    ----------
    status : str
        ``'explained'`` (every judged band within its noise after the explanation),
        ``'partly explained'`` (some judged bands remain: ``adequacy['remaining']``),
        ``'not explained by the candidates'`` (no admissible set reaches any band: no
        cause is named) or ``'no departure'`` (nothing flagged, nothing to explain).
    parameters : list of Estimate
        Every candidate, in the order given.
    correlation : numpy.ndarray
        Correlation matrix of the identifiable estimates (``nan`` rows for the others).
    changed : list of str
        Parameters that changed significantly, largest ``|z|`` first.
    explanation : list of str
        Smallest set explaining the departure (empty when nothing changed).
    explanation_values : dict
        Its refitted values, SI.
    bands : list of dict
        Per 1/3-octave band: ``fc, lo, hi, n_lines, coherence, bound_db`` and the
        level error (dB, measured over predicted seat PSD coherent with the inputs)
        ``before`` (model), ``after`` (explanation), ``full`` (all estimates), with
        ``flagged_before``/``flagged_after``.
    records : list of str
        Record names.
    fit : dict
        Cost, evaluations (``n_eval``/``n_jac`` of the estimation, ``select_n_eval``/
        ``select_n_jac`` of the explanation search), the Wald statistic, timing, the
        fast-path check.
    warnings : list of str
        What the reader must know.
    spectra : list of FitSpectra
        The fit spectra with their final weights, one per record (not in the JSON).
    sensitivity : dict
        ``f_hz`` (the first record's fitted lines) and ``dlnP`` (parameter name ->
        :math:`\partial \ln P / \partial \ln \theta` of the seat PSD coherent with
        the inputs, per line, at the estimates): where each parameter acts.
    adequacy : dict
        The goodness of fit against the data-alone noise: ``text`` (the verdict in
        words), ``chi2_before/after``, ``dof``, ``p_before/after`` (judged bands),
        ``judged_bands_hz``, ``not_judged_bands_hz``, ``remaining`` (bands left,
        with their errors), ``hint`` (an unmodelled mode, when bands remain).
    alternatives : list of dict
        The explanations the data cannot separate (the chosen one first):
        ``parameters, values, chi2, bic, p`` (likelihood ratio against the preferred),
        ``residual_db`` (largest complex error of a judged band), ``chosen``,
        ``preferred`` (smallest information criterion).
    """

    status: str
    parameters: list[Estimate]
    correlation: np.ndarray
    changed: list[str]
    explanation: list[str]
    explanation_values: dict
    bands: list[dict]
    records: list[str]
    fit: dict = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    spectra: list = field(default_factory=list, repr=False)
    sensitivity: dict = field(default_factory=dict, repr=False)
    adequacy: dict = field(default_factory=dict)
    alternatives: list = field(default_factory=list)

    @property
    def verdict(self) -> str:
        """Return the diagnosis in words (the status first)."""
        return self.adequacy.get('text', self.status)

    def parameter(self, name: str) -> Estimate:
        """Return the estimate of ``name`` (canonical)."""
        for p in self.parameters:
            if p.name == name:
                return p
        raise KeyError(f'no parameter {name!r}; have {[p.name for p in self.parameters]}')

    def to_dict(self) -> dict:
        """
        Return the JSON form (the ``vibtx update --json`` object).

        Returns
        -------
        dict
            ``status``, ``parameters`` (``name, model, estimate, ratio, ci95,
            identifiable`` ...), ``correlation`` (``names``, ``matrix``),
            ``residual_db_before``, ``residual_db_after``, ``bands_hz``,
            ``flagged_bands_hz_before/after``, ``changed``, ``explanation``,
            ``explanation_values``, ``records``, ``fit``, ``warnings``.
        """
        corr = [[number(v) for v in row] for row in np.asarray(self.correlation)]

        def clean(v):
            if isinstance(v, dict):
                return {k: clean(x) for k, x in v.items()}
            if isinstance(v, (list, tuple)):
                return [clean(x) for x in v]
            return number(v) if isinstance(v, float) else v

        return {
            'status': self.status,
            'verdict': self.verdict,
            'adequacy': clean(self.adequacy),
            'alternatives': clean(self.alternatives),
            'bands': clean([{k: b[k] for k in ('fc', 'judged', 'coherence', 'before',
                                               'after', 'misfit_db', 'misfit_db_after',
                                               'p', 'p_after', 'remaining_before',
                                               'remaining_after') if k in b}
                            for b in self.bands]),
            'parameters': [p.to_dict() for p in self.parameters],
            'correlation': {'names': [p.name for p in self.parameters], 'matrix': corr},
            'bands_hz': [b['fc'] for b in self.bands],
            'residual_db_before': [number(b['before']) for b in self.bands],
            'residual_db_after': [number(b['after']) for b in self.bands],
            'residual_db_full': [number(b['full']) for b in self.bands],
            'flagged_bands_hz_before': [b['fc'] for b in self.bands if b['flagged_before']],
            'flagged_bands_hz_after': [b['fc'] for b in self.bands if b['flagged_after']],
            'changed': list(self.changed),
            'explanation': list(self.explanation),
            'explanation_values': dict(self.explanation_values),
            'records': list(self.records),
            'sensitivity': {'f_hz': [float(x) for x in self.sensitivity.get('f_hz', [])],
                            'dlnP': {k: [number(float(x)) for x in v] for k, v in
                                     self.sensitivity.get('dlnP', {}).items()}},
            'fit': {k: (number(v) if isinstance(v, float) else v) for k, v in self.fit.items()},
            'warnings': list(self.warnings),
        }


# --------------------------------------------------------------------------- the problem


class _Problem:
    """Residuals and Jacobians of the fit over a subset of the parameters."""

    def __init__(self, pm: ParametricModel, specs: list[FitSpectra]):
        self.pm, self.specs = pm, specs
        self.n_eval = 0
        self.n_jac = 0

    def theta(self, free: Sequence[int], phi: np.ndarray, base: np.ndarray) -> np.ndarray:
        t = np.array(base, dtype=float)
        t[list(free)] = np.exp(phi)
        return t

    def evaluate(self, theta: np.ndarray, free: Sequence[int], jac: bool):
        """Per record: predicted cross spectrum and, with ``jac``, its derivatives."""
        out = []
        for s in self.specs:
            if jac:
                H, dH = self.pm.frf_sensitivity(theta, s.f_pred, s.channels, which=free)
                Y = s.predict(np.concatenate([H[:, :, None], dH], axis=2))
            else:
                Y = s.predict(self.pm.frf(theta, s.f_pred, s.channels))
            G = s.cross(Y)
            out.append((G[:, :, 0], G[:, :, 1:], Y[:, 0]))
        if jac:
            self.n_jac += 1
        else:
            self.n_eval += 1
        return out

    @staticmethod
    def stack(specs, parts, jac: bool) -> np.ndarray:
        if jac:
            blocks = [s.residual(dG) for s, (_, dG, _) in zip(specs, parts, strict=True)]
            J = np.concatenate([b.reshape(-1, b.shape[-1]) for b in blocks])
            return np.concatenate([J.real, J.imag])
        r = np.concatenate([s.residual(G).ravel() for s, (G, _, _) in zip(specs, parts,
                                                                          strict=True)])
        return np.concatenate([r.real, r.imag])

    def fit(self, free: list[int], base: np.ndarray, phi0: np.ndarray, ftol: float = 1e-8):
        """
        Least-squares fit of ``free``; returns (phi, J, parts at the optimum, result).

        ``ftol``: the relative decrease of the cost below which the fit stops
        (:func:`scipy.optimize.least_squares`' default 1e-8; :func:`_select` screens
        candidate sets at :data:`SCREEN_FTOL` first).
        """
        cache: dict = {}

        def parts(phi, jac):
            key = (phi.tobytes(), jac)
            if key not in cache:
                cache.clear()
                cache[key] = self.evaluate(self.theta(free, phi, base), free, jac)
            return cache[key]

        def fun(phi):
            key = (phi.tobytes(), True)
            p = cache[key] if key in cache else parts(phi, False)
            return self.stack(self.specs, p, False)

        def jac(phi):
            return self.stack(self.specs, parts(phi, True), True)

        lo = np.log(base[free]) - math.log(BOUND_FACTOR)
        hi = np.log(base[free]) + math.log(BOUND_FACTOR)
        x0 = np.clip(phi0, lo + 1e-9, hi - 1e-9)
        res = optimize.least_squares(fun, x0, jac=jac, bounds=(lo, hi), method='trf',
                                     x_scale='jac', max_nfev=60, ftol=ftol)
        p = parts(res.x, True)
        return res.x, self.stack(self.specs, p, True), p, res

    def covariance(self, J: np.ndarray, parts) -> np.ndarray:
        """Sandwich covariance of the log-estimates."""
        A = J.T @ J
        B = sum(s.score_covariance(dG) for s, (_, dG, _) in zip(self.specs, parts,
                                                               strict=True))
        Ai = np.linalg.pinv(A, hermitian=True)
        return Ai @ B @ Ai

    def cost(self, parts) -> float:
        r = self.stack(self.specs, parts, False)
        return 0.5 * float(r @ r)


# --------------------------------------------------------------------------- bands


def _bands(specs: list[FitSpectra], G_pred: list[np.ndarray], opts: UpdateOptions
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


def _remaining(rows: list[dict], opts: UpdateOptions) -> list[bool]:
    """
    Judged bands the prediction does not explain.

    Its chi-square rejects at the family-wise level (Bonferroni over the judged bands)
    and its complex error exceeds ``error_db``.
    """
    n = max(sum(r['judged'] for r in rows), 1)
    alpha = (1 - opts.confidence) / n
    return [bool(r['judged'] and r['p'] < alpha and r['misfit_db'] > opts.error_db)
            for r in rows]


def _flags(rows: list[dict], key: str, opts: UpdateOptions) -> list[bool]:
    return [bool(r['n_lines'] > 0 and r['coherence'] > opts.coherence_min
                 and math.isfinite(r[key]) and abs(r[key]) > opts.error_db
                 and abs(r[key]) > r['bound_db']) for r in rows]


# --------------------------------------------------------------------------- identify


def _sensitivity_norms(pm: ParametricModel, specs: list[FitSpectra]) -> np.ndarray:
    """Relative change of the seat FRFs per unit log-parameter, on the fitted lines."""
    worst = np.zeros(len(pm.names))
    for s in specs:
        H, dH = pm.frf_sensitivity(pm.theta0, s.f, s.channels)
        scale = np.abs(H).max(axis=0)
        scale[scale == 0] = 1.0
        worst = np.maximum(worst, (np.abs(dH) / scale[None, :, None]).max(axis=(0, 1)))
    return worst


def _screen(prob: _Problem, idx: list[int], J: np.ndarray, parts, opts: UpdateOptions,
            reasons: dict) -> list[int]:
    """Drop the least determined parameter until every kept one has sigma <= max_sigma."""
    keep = list(idx)
    cols = {i: k for k, i in enumerate(idx)}
    while keep:
        sub = [cols[i] for i in keep]
        C = prob.covariance(J[:, sub], [(G, dG[:, :, sub], y) for G, dG, y in parts])
        sig = np.sqrt(np.maximum(np.diag(C), 0.0))
        worst = int(np.argmax(sig))
        if sig[worst] <= opts.max_sigma:
            return keep
        with np.errstate(invalid='ignore', divide='ignore'):
            corr = C / np.outer(sig, sig)
        others = [(abs(corr[worst, k]), keep[k]) for k in range(len(keep)) if k != worst]
        i = keep[worst]
        top = max(others) if others else (0.0, None)
        factor = math.exp(1.96 * sig[worst])
        if top[1] is not None and top[0] > 0.95:
            reasons[i] = (f'collinear with {prob.pm.names[top[1]]} (correlation '
                          f'{corr[worst, keep.index(top[1])]:+.2f})')
        else:
            reasons[i] = (f'weak sensitivity: its 95 % interval would span x{1 / factor:.2f}'
                          f'..x{factor:.2f}')
        keep.pop(worst)
    return keep


def identify(records: Sequence, config, names: Sequence[str] | None = None, *,
             settings: FitSettings | None = None, options: UpdateOptions | None = None,
             reduce: bool = True) -> UpdateResult:
    """
    Estimate physical parameters of a model config from records of its inputs and seat.

    Parameters
    ----------
    records : sequence
        Records with ``source`` (name), ``inputs`` (``(n, n_channels)`` in the config
        model's channel order), ``y`` (measured seat, m/s^2), ``valid``, ``inputs_valid``
        and ``fs``: grids whose output is the seat
        (:class:`~vibtx_ros.signal.gridding.Aligned`,
        :func:`vibtx_ros.analysis.read_aligned`).
    config : dict, str or pathlib.Path
        The model config the records are compared with.
    names : sequence of str, optional
        Parameters to estimate (any form
        :func:`vibtx_ros.dynamics.parameters.resolve` takes); by default
        :func:`~vibtx_ros.updating.parametric.default_candidates`. Named
        parameters the records cannot inform at all raise.
    settings : FitSettings, optional
        Band, segments, settling.
    options : UpdateOptions, optional
        Identifiability, confidence, change and flag thresholds.
    reduce : bool
        Craig-Bampton reduction of FE substructures (the config's).

    Returns
    -------
    UpdateResult
        Estimates, intervals, correlation, changes, explanation, band errors.

    Raises
    ------
    ConfigError
        Unknown parameter names (with suggestions) or a parameter the records
        cannot inform (its sensitivity is flat).
    SignalError
        A record too short for the fit's frequency resolution.
    """
    t_start = time.perf_counter()
    opts = options or UpdateOptions()
    settings = settings or FitSettings()
    from vibtx_ros.dynamics.config import load_config  # noqa: PLC0415 -- start-up: dynamics.config

    cfg = config if isinstance(config, dict) else load_config(config)
    named = names is not None and len(names) > 0
    pm = ParametricModel(cfg, list(names) if named else default_candidates(cfg),
                         reduce=reduce)
    if not pm.names:
        raise ConfigError(f'{cfg["name"]}: no candidate parameters; name them with --params')
    specs, warnings = _record_spectra(records, pm, settings)
    # The data-alone noise (local polynomial method): the adequacy test and the
    # model selection are judged against it, never against the fit's residual.
    data_specs = [s.with_noise(s.data_noise) for s in specs]
    prob = _Problem(pm, specs)
    theta0 = pm.theta0.copy()
    # Stage-1 noise: the smaller of two upper bounds, the conditioned spectrum (inflated by
    # leakage where the FRF is sharp) and the residual at the model values (by a departure).
    y_model = [y for _, _, y in prob.evaluate(theta0, [], False)]
    prob.specs = [s.with_noise(np.minimum(s.noise, s.noise_from(y)))
                  for s, y in zip(specs, y_model, strict=True)]
    reasons: dict[int, str] = {}
    idx = _informed(pm, prob.specs, named, reasons)
    # Screening at the model values (stage-1 weights).
    parts0 = prob.evaluate(theta0, idx, True)
    cost_model = prob.cost(parts0)
    keep = _screen(prob, idx, prob.stack(prob.specs, parts0, True), parts0, opts, reasons)
    keep, phi, C, parts, info = _fit_rounds(prob, keep, theta0, parts0, opts, reasons)
    theta_hat = theta0.copy()
    theta_hat[keep] = np.exp(phi)
    # Cost at the model values with the final weights, for the records.
    cost_model_final = prob.cost(prob.evaluate(theta0, [], False))
    cost_fit = prob.cost(parts) if keep else cost_model_final
    estimates, corr, significant, wald, wald_limit = _estimates(pm, keep, theta0, theta_hat,
                                                                phi, C, opts, reasons)
    # Bands before (model) and with every estimate, judged against the data-alone noise.
    prob_d = _Problem(pm, data_specs)
    G_model = [G for G, _, _ in prob_d.evaluate(theta0, [], False)]
    G_full = [G for G, _, _ in prob_d.evaluate(theta_hat, [], False)] if keep else G_model
    rows = _bands(data_specs, G_model, opts)
    full_rows = _bands(data_specs, G_full, opts)
    flagged_before = _flags(rows, 'error_db', opts)
    remaining_before = _remaining(rows, opts)
    sel = _select(prob_d, keep, theta0, phi, rows, remaining_before, flagged_before, opts)
    status, explanation = sel['status'], sel['explanation']
    # Changed: only when the departure is explained (under model error the estimates
    # follow the misfit; a partial explanation is named, with its values, as such).
    changed = [n for n in significant if n in explanation] if status == 'explained' else []
    for e in estimates:
        e.changed = e.name in changed
    extra = [n for n in significant if n not in explanation]
    if extra and status == 'explained':
        warnings.append(f'{", ".join(extra)} also moved beyond their intervals, but the '
                        f'departure is explained without them')
    _join_rows(rows, full_rows, sel['after'], flagged_before, remaining_before, opts)
    adequacy = _adequacy_and_hint(rows, sel, opts, dict(zip(pm.names, theta0.tolist(),
                                                            strict=True)), warnings)
    sensitivity = _sensitivity(prob, theta_hat)
    fast_err = pm.check(theta_hat, prob.specs[0].f, prob.specs[0].channels) if keep else 0.0
    if fast_err > 1e-6:
        warnings.append(f'the affine parameter path differs from a rebuild by {fast_err:.1e} '
                        'at the estimate')
    info.update(cost_model=cost_model_final, cost_model_stage1=cost_model, cost_fit=cost_fit,
                wald=wald, wald_limit=wald_limit, nonaffine=[n for n, a in zip(
                    pm.names, pm.affine, strict=True) if not a],
                fast_path_error=fast_err, n_eval=prob.n_eval, n_jac=prob.n_jac,
                select_n_eval=prob_d.n_eval, select_n_jac=prob_d.n_jac,
                candidates=_candidates(sel), wall_s=time.perf_counter() - t_start,
                segment_s=[s.plan.nperseg / s.fs for s in prob.specs],
                averages=[s.plan.n_avg for s in prob.specs],
                settle_s=[s.settle_s for s in prob.specs])
    return UpdateResult(status, estimates, corr, changed, explanation, sel['values'], rows,
                        [s.name for s in prob.specs], info, warnings, list(prob.specs),
                        sensitivity, adequacy=adequacy, alternatives=sel['alternatives'])


def _record_spectra(records: Sequence, pm: ParametricModel, settings: FitSettings
                    ) -> tuple[list[FitSpectra], list[str]]:
    """Return each record's fit spectra (settled inputs only) and the warnings of all."""
    all_channels = [ch.name for ch in pm.base.channels]
    specs, warnings = [], []
    for rec in records:
        settle = input_settle_time(pm.base.frf_to_output, rec.inputs, rec.fs,
                                   valid=rec.valid & rec.inputs_valid,
                                   band_hz=(settings.band_lo_hz / 1.2, settings.band_hi_hz * 1.2),
                                   energy=settings.settle_energy)
        s = fit_spectra(rec.inputs, rec.y, rec.fs, all_channels, valid=rec.valid,
                        inputs_valid=rec.inputs_valid, settle_s=settle, settings=settings,
                        name=str(rec.source))
        specs.append(s)
        warnings += s.warnings + list(getattr(rec, 'warnings', []))
    if not specs:
        raise SignalError('no records to fit')
    return specs, warnings


def _informed(pm: ParametricModel, specs: list[FitSpectra], named: bool,
              reasons: dict[int, str]) -> list[int]:
    """
    Return the parameters whose sensitivity is not flat; say why of the others.

    Raises ConfigError when a parameter the user named cannot be informed.
    """
    flat = _sensitivity_norms(pm, specs)
    idx = []
    for i in range(len(pm.names)):
        if flat[i] < FLAT:
            reasons[i] = (f'flat sensitivity: a change does not move the seat FRF in '
                          f'{specs[0].band_hz[0]:.2g}..{specs[0].band_hz[1]:.2g} Hz '
                          f'(relative sensitivity {flat[i]:.1e})')
        else:
            idx.append(i)
    if named and reasons:
        bad = ', '.join(f'{pm.names[i]}: {r}' for i, r in reasons.items())
        raise ConfigError(f'the records cannot inform {bad}')
    return idx


def _fit_rounds(prob: _Problem, keep: list[int], theta0: np.ndarray, parts0,
                opts: UpdateOptions, reasons: dict[int, str]):
    """
    Fit the kept parameters, re-weighting, and re-screen until every interval is narrow.

    Returns ``(keep, phi, C, parts, info)``: the parameters estimated, their
    log-estimates and sandwich covariance, the parts at the optimum (``parts0`` when
    none is kept) and the fit's counters; ``prob.specs`` ends with the final weights.
    """
    pm = prob.pm
    phi = np.log(theta0[keep])
    info = {'stages': 0, 'nfev': 0, 'njev': 0}
    C = np.zeros((0, 0))
    parts = parts0
    for _round in range(3):
        if not keep:
            break
        for stage in range(max(1, opts.stages)):
            pm.relinearize(prob.theta(keep, phi, theta0))
            phi, J, parts, res = prob.fit(keep, theta0, phi)
            info['nfev'] += int(res.nfev)
            info['njev'] += int(res.njev or 0)
            info['stages'] += 1
            if stage + 1 == opts.stages:
                break
            # Re-weight by the residual's PSD at this estimate, until it settles.
            specs = prob.specs
            new = [s.with_noise(s.noise_from(y)) for s, (_, _, y) in zip(specs, parts,
                                                                         strict=True)]
            change = max(float(np.max(np.abs(n.noise / s.noise - 1.0)))
                         for n, s in zip(new, specs, strict=True))
            prob.specs = new
            if change < NOISE_SETTLED:
                pm.relinearize(prob.theta(keep, phi, theta0))
                phi, J, parts, res = prob.fit(keep, theta0, phi)
                info['nfev'] += int(res.nfev)
                break
        C = prob.covariance(J, parts)
        sig = np.sqrt(np.maximum(np.diag(C), 0.0))
        if np.all(sig <= opts.max_sigma):
            break
        before = list(keep)
        keep = _screen(prob, keep, J, parts, opts, reasons)
        phi = phi[[before.index(i) for i in keep]]
    return keep, phi, C, parts, info


def _estimates(pm: ParametricModel, keep: list[int], theta0: np.ndarray,
               theta_hat: np.ndarray, phi: np.ndarray, C: np.ndarray, opts: UpdateOptions,
               reasons: dict[int, str]):
    """
    Return the estimates with their intervals and tests, the correlation and the Wald test.

    ``(estimates, corr, significant, wald, wald_limit)``: ``significant`` the names that
    moved significantly, most significant first.
    """
    p = len(pm.names)
    z = float(stats.norm.ppf(0.5 + opts.confidence / 2))
    sig = np.sqrt(np.maximum(np.diag(C), 0.0)) if keep else np.zeros(0)
    delta = phi - np.log(theta0[keep]) if keep else np.zeros(0)
    try:
        wald = float(delta @ np.linalg.solve(C, delta)) if keep else 0.0
    except np.linalg.LinAlgError:
        wald = float(delta @ np.linalg.pinv(C) @ delta)
    wald_limit = float(stats.chi2.ppf(opts.confidence, max(len(keep), 1)))
    # Several parameters are tested at once: each at the family-wise level (Bonferroni).
    z_family = float(stats.norm.ppf(1 - (1 - opts.confidence) / (2 * max(len(keep), 1))))
    any_change = wald > wald_limit
    estimates = []
    corr = np.full((p, p), np.nan)
    for k, i in enumerate(keep):
        for m, j in enumerate(keep):
            corr[i, j] = C[k, m] / (sig[k] * sig[m]) if sig[k] > 0 and sig[m] > 0 else np.nan
    for i, prm in enumerate(pm.params):
        if i in keep:
            k = keep.index(i)
            est_v = float(theta_hat[i])
            zi = float(delta[k] / sig[k]) if sig[k] > 0 else math.inf
            ci = (float(est_v * math.exp(-z * sig[k])), float(est_v * math.exp(z * sig[k])))
            significant = bool(any_change and abs(zi) > z_family
                               and abs(est_v / prm.value - 1.0) > opts.min_change)
            estimates.append(Estimate(prm.name, prm.unit, prm.value, est_v,
                                      est_v / prm.value, ci, True, at_limit(delta[k]),
                                      float(sig[k]), zi, significant=significant))
        else:
            estimates.append(Estimate(prm.name, prm.unit, prm.value, identifiable=False,
                                      reason=reasons.get(i, 'not estimated')))
    significant = [e.name for e in sorted(estimates, key=lambda e: -abs(e.z)
                                          if math.isfinite(e.z) else 0.0) if e.significant]
    return estimates, corr, significant, wald, wald_limit


def _join_rows(rows: list[dict], full_rows: list[dict], after_rows: list[dict],
               flagged_before: list[bool], remaining_before: list[bool],
               opts: UpdateOptions) -> None:
    """Put the bands with every estimate (full) and with the explanation (after) in rows."""
    for r, rf, ra, fb, rb in zip(rows, full_rows, after_rows, flagged_before,
                                 remaining_before, strict=True):
        r['before'] = r.pop('error_db')
        r['full'] = rf['error_db']
        r['after'] = ra['error_db']
        r['flagged_before'] = fb
        r['remaining_before'] = rb
        for k in ('chi2', 'p', 'misfit_db'):
            r[k + '_after'] = ra[k]
            r[k + '_full'] = rf[k]
    for r, fa, ra in zip(rows, _flags([dict(r, error_db=r['after']) for r in rows],
                                      'error_db', opts), _remaining(after_rows, opts),
                         strict=True):
        r['flagged_after'] = fa
        r['remaining_after'] = ra


def _adequacy_and_hint(rows: list[dict], sel: dict, opts: UpdateOptions, model: dict,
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


def _candidates(sel: dict) -> list[dict]:
    """Return the candidate sets :func:`_select` tried, as ``info['candidates']`` holds them."""
    return [{'parameters': f['parameters'], 'chi2': f['chi2'], 'p': f.get('p'),
             'admissible': f['admissible'], 'explains': f['explains'], 'fixes': f['fixes'],
             'remaining_hz': [r['fc'] for r, x in zip(f['after'], f['remaining'],
                                                      strict=True) if x]}
            for f in sel.get('tried', [])]


def identify_bags(bags: Sequence, config, names: Sequence[str] | None = None, *,
                  settings: FitSettings | None = None,
                  options: UpdateOptions | None = None) -> UpdateResult:
    """
    Read bags with the config's model and :func:`identify` their parameters.

    Parameters
    ----------
    bags : sequence of str or pathlib.Path
        rosbag2 bags (:func:`vibtx_ros.analysis.read_aligned`: the same reading,
        cleaning and gridding as the analysis).
    config : dict, str or pathlib.Path
        The model config.
    names, settings, options
        As :func:`identify`.

    Returns
    -------
    UpdateResult
        The estimates.
    """
    from vibtx_ros.analysis import read_aligned  # noqa: PLC0415 -- start-up: analysis
    from vibtx_ros.dynamics.config import (  # noqa: PLC0415 -- start-up: dynamics.config
        load_config, model_from_config)

    cfg = config if isinstance(config, dict) else load_config(config)
    if names:  # unknown names fail before any bag is read

        for n in names:
            resolve(cfg, n)
    model = model_from_config(cfg)
    records = [read_aligned(b, model) for b in bags]
    return identify(records, cfg, names, settings=settings, options=options)


def likely_causes(result, bag, model, *, name: str | None = None) -> UpdateResult | None:
    """
    Estimate the parameters behind an analysis's flagged bands (``None``: none flagged).

    Parameters
    ----------
    result : AnalysisResult
        :func:`vibtx_ros.analysis.analyze_bag`'s result for ``bag``.
    bag : str or pathlib.Path
        The bag analysed.
    model : Model
        The model it was analysed with (its ``config`` is the one fitted; it is not
        loaded again).
    name : str, optional
        The bag's name in the estimates (their ``records`` and warnings), when it is
        read where it will not be found afterwards; by default its path.

    Returns
    -------
    UpdateResult or None
        :func:`identify` of the bag with the default candidates, when the analysis
        completed and flagged a band (per channel or at the seat).
    """
    seat = result.seat.flagged_bands_hz if result.seat is not None else []
    if result.status != 'ok' or not (result.flagged or seat):
        return None
    from vibtx_ros.analysis import read_aligned  # noqa: PLC0415 -- start-up: analysis

    record = read_aligned(bag, model)
    if name is not None:
        record = replace(record, source=name)
    return identify([record], model.config)


def _sensitivity(prob: _Problem, theta: np.ndarray) -> dict:
    r"""Return :math:`\partial \ln P / \partial \ln \theta` of the coherent seat PSD by line."""
    s = prob.specs[0]
    G, dG, _ = prob.evaluate(theta, list(range(theta.size)), True)[0]
    wg = np.einsum('fij,fj->fi', s.W, G)
    wd = np.einsum('fij,fjp->fip', s.W, dG)
    P = np.sum(np.abs(wg) ** 2, axis=1)
    with np.errstate(divide='ignore', invalid='ignore'):
        d = 2 * np.real(np.einsum('fi,fip->fp', np.conj(wg), wd)) / P[:, None]
    return {'f_hz': s.f.copy(), 'dlnP': {n: d[:, k] for k, n in enumerate(prob.pm.names)}}


#: Information-criterion difference (2 ln Bayes factor) below which the data cannot
#: separate two explanations (Kass & Raftery 1995: 6 is 'strong' evidence).
SEPARATE = 6.0
#: Sensitivity columns correlated beyond this act on the seat alike (equivalent parameters).
COLLINEAR = 0.9
#: Refits of the best-ranked candidate sets, by size.
REFITS = {1: 4, 2: 4, 3: 3, 4: 2}
#: Relative cost decrease at which :func:`_select` stops a candidate set's fit first; a set
#: that may be chosen (one that explains; without one, an admissible one; the smallest
#: chi-square) is then fitted on from there to the default tolerance (1e-8), which ends
#: where one fit to 1e-8 ends. A wrong set's fit
#: is a large-residual Gauss-Newton fit that creeps (the demo bag: 27 and 42 iterations,
#: the last half within 1e-4 of its end); stopped at 1e-5 its chi-square, reported only,
#: is within 2e-5 of the converged one (measured) and it decides no choice.
SCREEN_FTOL = 1e-5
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


def _chi2_total(specs: list[FitSpectra], parts) -> float:
    r"""Return :math:`\sum n_d \lVert W r \rVert^2` over every fitted line."""
    return float(sum(s.n_d * np.sum(np.abs(s.residual(G)) ** 2)
                     for s, (G, _, _) in zip(specs, parts, strict=True)))


def at_limit(delta_log: float) -> str:
    """
    Say why an estimate is no estimate when it sits at the limit of its search.

    ``delta_log``: ln(estimate / model). The fit is bounded at x :data:`BOUND_FACTOR` either
    way; an estimate there is where the fit ran out, not where the data put it, and its
    interval (from the curvature at an interior optimum) does not hold. ``''`` inside.
    """
    if abs(abs(delta_log) - math.log(BOUND_FACTOR)) > 1e-6:
        return ''
    more, f = ('more', BOUND_FACTOR) if delta_log > 0 else ('less', 1 / BOUND_FACTOR)
    return (f'at the limit of its search (x{f:g}): the data ask for {more}, so the value and '
            "interval are the search's, not the data's; the machine may lie beyond what "
            'this parameter reaches (a part the model lacks, or another config)')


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


def _select(prob: _Problem, keep: list[int], theta0: np.ndarray, phi: np.ndarray,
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
    """Fit and judge candidate parameter sets of :func:`_select` (indices into ``keep``)."""

    def __init__(self, prob: _Problem, keep: list[int], theta0: np.ndarray,
                 rows: list[dict], remaining: list[bool], opts: UpdateOptions):
        self.prob, self.keep, self.theta0, self.opts = prob, keep, theta0, opts
        self.rows, self.remaining = rows, remaining
        self.judged = [r['judged'] for r in rows]

    def judge(self, S, ph, parts) -> dict:
        """Judge set ``S`` at log-values ``ph``: bands after, admissible, explains, fixes."""
        prob, names, remaining = self.prob, self.prob.pm.names, self.remaining
        free = [self.keep[m] for m in S]
        after = _bands(prob.specs, [G for G, _, _ in parts], self.opts)
        rem = _remaining(after, self.opts)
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
