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
residual (:func:`~vibtx_ros.updating.band_tests.bands`); a band is judged at a mean
multiple coherence above ``coherence_min`` and not explained when its chi-square rejects
at the family-wise level and its complex error exceeds ``error_db``
(:func:`~vibtx_ros.updating.band_tests.remaining_bands`). The status: ``explained``
(an admissible parameter set leaves no judged band unexplained), ``partly explained``,
``not explained by the candidates`` (no cause named) or ``no departure``.

Changes: a parameter moved *significantly* when the joint Wald test of "nothing
changed" rejects at the chosen confidence, its own test rejects at the family-wise
level (Bonferroni over the estimated parameters: several are tested at once) and
it moved by more than ``min_change``. The *explanation* is chosen by
:func:`~vibtx_ros.updating.explanation.select`: candidate sets ranked by their
sensitivities, refitted alone on the data's noise, the simplest of those the Bayesian
information criterion cannot separate from the best; the others are its
``alternatives``. A parameter *changed* when it moved significantly and belongs to the
explanation (a weakly determined one that moved only with the noise is reported as
significant, not as changed). Where bands remain,
:func:`~vibtx_ros.updating.adequacy.adequacy_and_hint` fits one extra mode to the level
error (a hint).

Here: :func:`identify` (the screening, the weighting rounds and the estimates),
:func:`identify_bags` and :func:`likely_causes`. Its parts, each imported from here:
:mod:`~vibtx_ros.updating.results` (:class:`UpdateOptions`, :class:`Estimate`,
:class:`UpdateResult`, re-exported), :mod:`~vibtx_ros.updating.fit_problem` (the
least-squares problem, :data:`BOUND_FACTOR` and :func:`at_limit`, re-exported),
:mod:`~vibtx_ros.updating.band_tests` (the per-band tests),
:mod:`~vibtx_ros.updating.explanation` (the choice of the explanation) and
:mod:`~vibtx_ros.updating.adequacy` (the adequacy, the mode hint, the words).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from vibtx_ros.dynamics.parameters import resolve
from vibtx_ros.errors import ConfigError, SignalError
from vibtx_ros.updating.adequacy import adequacy_and_hint
from vibtx_ros.updating.band_tests import bands, flags, remaining_bands
from vibtx_ros.updating.explanation import select
from vibtx_ros.updating.fit_problem import BOUND_FACTOR, Problem, at_limit, stats
from vibtx_ros.updating.fit_spectra import (FitSettings, FitSpectra, fit_spectra,
                                            input_settle_time)
from vibtx_ros.updating.parametric import ParametricModel, default_candidates
from vibtx_ros.updating.results import Estimate, RecordStatus, UpdateOptions, UpdateResult

# BOUND_FACTOR, at_limit and the results are imported from here too (tests, README, jobs)
__all__ = ['BOUND_FACTOR', 'Estimate', 'RecordStatus', 'UpdateOptions', 'UpdateResult',
           'at_limit', 'identify', 'identify_bags', 'likely_causes', 'record_status_of']

#: A parameter whose 100 % change moves the seat FRF by less than this (relative) is flat.
FLAT = 1e-6
#: The re-weighting stops when no line's noise estimate changes by more than this share.
NOISE_SETTLED = 0.1


def _sensitivity_norms(pm: ParametricModel, specs: list[FitSpectra]) -> np.ndarray:
    """Relative change of the seat FRFs per unit log-parameter, on the fitted lines."""
    worst = np.zeros(len(pm.names))
    for s in specs:
        H, dH = pm.frf_sensitivity(pm.theta0, s.f, s.channels)
        scale = np.abs(H).max(axis=0)
        scale[scale == 0] = 1.0
        worst = np.maximum(worst, (np.abs(dH) / scale[None, :, None]).max(axis=(0, 1)))
    return worst


def _screen(prob: Problem, idx: list[int], J: np.ndarray, parts, opts: UpdateOptions,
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
    record_status = [record_status_of(r) for r in records]
    warnings += [f'{r.record}: {line}' for r in record_status if r.dropped is not None
                 for line in r.dropped.lines]
    # The data-alone noise (local polynomial method): the adequacy test and the
    # model selection are judged against it, never against the fit's residual.
    data_specs = [s.with_noise(s.data_noise) for s in specs]
    prob = Problem(pm, specs)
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
    prob_d = Problem(pm, data_specs)
    G_model = [G for G, _, _ in prob_d.evaluate(theta0, [], False)]
    G_full = [G for G, _, _ in prob_d.evaluate(theta_hat, [], False)] if keep else G_model
    rows = bands(data_specs, G_model, opts)
    full_rows = bands(data_specs, G_full, opts)
    flagged_before = flags(rows, 'error_db', opts)
    remaining_before = remaining_bands(rows, opts)
    sel = select(prob_d, keep, theta0, phi, rows, remaining_before, flagged_before, opts)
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
    adequacy = adequacy_and_hint(rows, sel, opts, dict(zip(pm.names, theta0.tolist(),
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
                        sensitivity, adequacy=adequacy, alternatives=sel['alternatives'],
                        record_status=record_status)


def record_status_of(rec) -> RecordStatus:
    """
    Say how much of one record the fit rests on (the analysis' rule and words).

    Parameters
    ----------
    rec : Aligned
        A record (:func:`vibtx_ros.analysis.read_aligned`): its ``topics`` (the message
        accounting) and ``stretches`` (the dead or frozen stretches left out).

    Returns
    -------
    RecordStatus
        ``partial`` when what was left out or dropped reaches
        :data:`~vibtx_ros.analysis.drops.PARTIAL_SHARE` of a topic's drive.
    """
    from vibtx_ros.analysis import row_runs  # noqa: PLC0415 -- start-up: analysis
    from vibtx_ros.analysis.drops import (  # noqa: PLC0415 -- start-up: analysis
        PARTIAL_SHARE, dropped_data)

    name = str(rec.source)
    topics, stuck = getattr(rec, 'topics', None), tuple(getattr(rec, 'stretches', ()))
    if not topics:
        return RecordStatus(name)
    d = dropped_data(topics, stuck)
    if not d.partial:
        return RecordStatus(name, dropped=d)
    ok, fs = np.asarray(rec.valid, dtype=bool), rec.fs
    spans = ', '.join(f'{a / fs:.1f}-{b / fs:.1f} s' for a, b in row_runs(ok)) or 'nothing'
    left = ('; '.join(s.words() for s in stuck) if stuck else
            f'{100 * d.share:.0f} % of the drive ({d.seconds:.1f} s) was dropped from a topic')
    why = (f'{left}: fitted to the rows where every signal is live, {spans} '
           f'({ok.sum() / fs:.1f} s, {100 * ok.sum() / ok.size:.0f} % of the {ok.size / fs:.1f} s '
           f'record; at least {100 * PARTIAL_SHARE:g} % of the drive left out or dropped: '
           'partial); see the warnings')
    return RecordStatus(name, 'partial', why, d)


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
        try:
            s = fit_spectra(rec.inputs, rec.y, rec.fs, all_channels, valid=rec.valid,
                            inputs_valid=rec.inputs_valid, settle_s=settle, settings=settings,
                            name=str(rec.source))
        except SignalError as exc:   # too little left: say the dead stretches left out
            from vibtx_ros.analysis.liveness import (  # noqa: PLC0415 -- start-up: analysis
                LEFT_OUT)

            stuck = [w.removesuffix(f': {LEFT_OUT}') for w in getattr(rec, 'warnings', ())
                     if w.endswith(LEFT_OUT)]
            if not stuck:
                raise
            raise SignalError(f'{exc}; left out: {"; ".join(stuck)}') from exc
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


def _fit_rounds(prob: Problem, keep: list[int], theta0: np.ndarray, parts0,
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
    for r, fa, ra in zip(rows, flags([dict(r, error_db=r['after']) for r in rows],
                                      'error_db', opts), remaining_bands(after_rows, opts),
                         strict=True):
        r['flagged_after'] = fa
        r['remaining_after'] = ra


def _candidates(sel: dict) -> list[dict]:
    """
    Return the candidate sets the explanation search tried, as ``info['candidates']`` has them.

    (:func:`~vibtx_ros.updating.explanation.select`'s ``tried``.)
    """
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


def _sensitivity(prob: Problem, theta: np.ndarray) -> dict:
    r"""Return :math:`\partial \ln P / \partial \ln \theta` of the coherent seat PSD by line."""
    s = prob.specs[0]
    G, dG, _ = prob.evaluate(theta, list(range(theta.size)), True)[0]
    wg = np.einsum('fij,fj->fi', s.W, G)
    wd = np.einsum('fij,fjp->fip', s.W, dG)
    P = np.sum(np.abs(wg) ** 2, axis=1)
    with np.errstate(divide='ignore', invalid='ignore'):
        d = 2 * np.real(np.einsum('fi,fip->fp', np.conj(wg), wd)) / P[:, None]
    return {'f_hz': s.f.copy(), 'dlnP': {n: d[:, k] for k, n in enumerate(prob.pm.names)}}
