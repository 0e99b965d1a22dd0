# SPDX-License-Identifier: Apache-2.0
"""
What an identification is asked and what it returns: its options, estimates and result.

:class:`UpdateOptions`, :class:`Estimate`, :class:`UpdateResult`: plain data with
their JSON forms; :mod:`vibtx_ros.updating.identify` fills them (and
re-exports them, where callers import them), its parts read :class:`UpdateOptions`
(:mod:`~vibtx_ros.updating.band_tests`, :mod:`~vibtx_ros.updating.explanation`,
:mod:`~vibtx_ros.updating.adequacy`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from vibtx_ros.files.jsonio import number

__all__ = ['Estimate', 'RecordStatus', 'UpdateOptions', 'UpdateResult']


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
        :data:`~vibtx_ros.updating.identify.NOISE_SETTLED`).
    max_explanation : int
        Largest parameter set searched for the explanation.
    explain_share : float
        Unused (kept for callers): the explanation is chosen by an information
        criterion on the data's noise
        (:func:`~vibtx_ros.updating.explanation.select`), not by a share of the gain.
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
        (:func:`~vibtx_ros.updating.fit_problem.at_limit`), else ``''``.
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


@dataclass(frozen=True)
class RecordStatus:
    """
    How much of one record the fit rests on: ``ok``, or ``partial`` and why.

    The analysis' rule and words (:mod:`vibtx_ros.analysis.drops`): ``partial`` when the
    dead or frozen stretches left out and the data dropped reach
    :data:`~vibtx_ros.analysis.drops.PARTIAL_SHARE` of a topic's drive;
    :func:`~vibtx_ros.analysis.drops.exit_code` of the records is ``vibtx update``'s exit
    code (ok 0, partial 3).

    Parameters
    ----------
    record : str
        The record's name (its bag).
    status : str
        ``'ok'`` or ``'partial'``.
    reason : str or None
        Why it is partial: what was left out or dropped, and the rows where every signal
        is live (span, seconds, share of the record); None when ``ok``.
    dropped : DroppedData or None
        What was lost from each input and the seat (``report.json``'s ``dropped``); None
        for a record without message accounting.
    """

    record: str
    status: str = 'ok'
    reason: str | None = None
    dropped: object = None

    def to_dict(self) -> dict:
        """Return ``vibtx update --json``'s ``record_status[]`` row."""
        return {'record': self.record, 'status': self.status, 'reason': self.reason,
                'dropped': self.dropped.to_dict() if self.dropped is not None else None}


@dataclass
class UpdateResult:
    r"""
    What :func:`~vibtx_ros.updating.identify.identify` found.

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
    record_status : list of RecordStatus
        Per record, how much of it the fit rests on (``partial``: why).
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
    record_status: list = field(default_factory=list)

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
            ``explanation_values``, ``records``, ``fit``, ``warnings``,
            ``record_status`` (per record: ``record, status, reason, dropped``).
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
            'record_status': [r.to_dict() for r in self.record_status],
        }
