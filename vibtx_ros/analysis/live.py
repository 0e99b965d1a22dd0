# SPDX-License-Identifier: Apache-2.0
r"""
The transmissibility_analyzer's core: its settings, live buffers and what it publishes.

The node (:mod:`vibtx_ros.nodes.transmissibility_analyzer`) declares
:data:`NODE_SETTINGS`, keeps live samples in :class:`RingBuffer` s, runs the analysis
(:mod:`vibtx_ros.analysis`) and publishes what the functions here return, as plain
values: :func:`summary` and :func:`parameter_diagnostics` give
:class:`~vibtx_ros.engine.health.Diagnostic` s (levels and key/values), :func:`frf_rows` the
per-channel array. Nothing here imports ROS or reads a clock.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from vibtx_ros.analysis import OPTIONS
from vibtx_ros.analysis.exposure import TimeComparison
from vibtx_ros.engine.health import Diagnostic
from vibtx_ros.files.slug import topic_slug
from vibtx_ros.engine.predictor import INPUT_QOS, MODEL_CONFIG
from vibtx_ros.settings import Setting, Table

__all__ = ['NODE_SETTINGS', 'PARAMETERS_TOPIC', 'ROWS', 'SUMMARY_TOPIC', 'RingBuffer',
           'frf_rows', 'frf_topic', 'parameter_diagnostics', 'seat_coherent_fraction',
           'summary']

SUMMARY_TOPIC = 'transmissibility/summary'
PARAMETERS_TOPIC = 'transmissibility/parameters'
ROWS = ('f_hz', 'abs_H_measured', 'abs_H_predicted', 'abs_H_model', 'coherence')
"""Rows of the per-channel array (:func:`frf_rows`), in order."""
MAX_BUFFERED_ROWS = 5e7
"""Most rows a live ring buffer may hold per topic (``window_s * window_rate_hz``)."""


def _set(name: str):
    def rule(v) -> tuple[str, str] | None:
        return (name, 'is empty') if name in v and not str(v[name]).strip() else None
    return rule


def _buffer_bounded(v) -> tuple[str, str] | None:
    live = not v.get('bag_path', '')
    rows = v.get('window_s', 0.0) * v.get('window_rate_hz', 0.0)
    if live and rows > MAX_BUFFERED_ROWS:
        return ('window_s', f"and window_rate_hz={v['window_rate_hz']:g} Hz ask for "
                f'more than {MAX_BUFFERED_ROWS:g} buffered rows per topic')
    return None


NODE_SETTINGS = Table('transmissibility_analyzer', [
    MODEL_CONFIG,
    Setting('bag_path', '', 'Bag to analyse (folder or .mcap/.db3 file); empty: live mode on '
            'the topics'),
    Setting('output_dir', 'vibtx_report', 'Bag mode: report folder'),
    Setting('plots', True, 'Bag mode: also write the PNGs'),
    Setting('accept_mismatch', False, 'Bag mode: analyse a bag that names another config or '
            'carries sensor topics model_config does not use (a warning, not a refusal)'),
    *OPTIONS,
    Setting('linger', 2.0, 'Bag mode: time to stay up after publishing the summary', 's',
            0.0, 3600.0),
    Setting('update_period', 5.0, 'Live mode: estimate period (without new samples the last '
            'estimate is republished)', 's', 0.1, 3600.0),
    Setting('window_s', 300.0, 'Live mode: analysed history, stamp time', 's', 1.0, 7200.0,
            aliases=('window',)),
    Setting('window_rate_hz', 1000.0, 'Live mode: highest input rate kept over the whole '
            'window (each topic has a ring buffer of window_s * window_rate_hz rows; beyond '
            "it the oldest rows are overwritten and counted); not the predictor's "
            'max_input_rate_hz, which sizes its short aligner buffers', 'Hz', 1.0, 100000.0,
            aliases=('max_input_rate_hz', 'max_rate')),
    Setting('parameters_period', 60.0, 'Live mode: re-estimate the physical parameters over '
            'the window (as vibtx update) at most this often; 0: never', 's', 0.0, 86400.0),
    Setting('parameter_warn', 0.1, 'Live mode: WARN when a parameter departs from the model '
            'by more than this fraction with its 95 % interval excluding the model value', '',
            0.0, 10.0),
    INPUT_QOS,
], rules=[*OPTIONS.rules, _set('model_config'), _set('output_dir'), _buffer_bounded]).fixed()
"""The node's parameters: the analysis options (:data:`vibtx_ros.analysis.OPTIONS`, the
``vibtx analyze`` options of the same names) and the node's own; all read at start-up."""


def frf_topic(channel: str) -> str:
    """Return the topic of a channel's array (``'transmissibility/hitch_wrench_force_z'``)."""
    return f'transmissibility/{topic_slug(channel)}'


class RingBuffer:
    """
    Bounded ring buffer of ``(stamp, values)`` rows (the oldest overwritten).

    Parameters
    ----------
    capacity : int
        Rows kept.
    n_fields : int
        Values per row.
    """

    def __init__(self, capacity: int, n_fields: int):
        self.stamps = np.zeros(capacity)
        self.values = np.zeros((capacity, n_fields))
        self.n = 0            # rows ever appended
        self.capacity = capacity

    def append(self, stamp: float, values) -> None:
        """Add one row (stamp in s)."""
        i = self.n % self.capacity
        self.stamps[i] = stamp
        self.values[i] = values
        self.n += 1

    @property
    def overwritten(self) -> int:
        """Rows lost to the capacity (oldest first)."""
        return max(0, self.n - self.capacity)

    def snapshot(self, window: float) -> tuple[np.ndarray, np.ndarray]:
        """
        Copy the rows within ``window`` s of the newest finite stamp, in arrival order.

        Non-finite stamps are kept: the analysis counts them.
        """
        k = min(self.n, self.capacity)
        idx = (np.arange(self.n - k, self.n)) % self.capacity
        s, v = self.stamps[idx], self.values[idx]
        fin = np.isfinite(s)
        if fin.any():
            keep = ~fin | (s >= s[fin].max() - window)
            s, v = s[keep], v[keep]
        return s, v


def seat_coherent_fraction(result) -> float:
    r"""
    Fraction of the measured seat power the prediction explains, over the comparison range.

    :math:`\sum \gamma^2_{pm} G_{mm} / \sum G_{mm}` over the bins from ``band_lo_hz``
    to ``band_hi_hz`` (measured PSD :math:`G_{mm}`, coherence :math:`\gamma^2_{pm}` of
    predicted and measured seat): the power-weighted coherence, 1 for a perfect model
    and noise-free sensor.

    Parameters
    ----------
    result : vibtx_ros.analysis.AnalysisResult
        The analysis.

    Returns
    -------
    float
        The fraction (NaN without a seat spectrum or power in the range).
    """
    if result.seat is None or result.f.size == 0:
        return math.nan
    coh, psd, f = result.seat.coherence_pm, result.seat.psd_measured, result.f
    sel = ((f >= result.params.band_lo_hz) & (f <= result.params.band_hi_hz)
           & np.isfinite(coh) & np.isfinite(psd))
    total = float(np.sum(psd[sel]))
    return float(np.sum(coh[sel] * psd[sel]) / total) if total > 0 else math.nan


def _summary_values(result) -> dict:
    g, sp, t = result.grid, result.spectral, result.time or TimeComparison()
    kv = {'status': result.status, 'error': result.error, 'model': result.model,
          'prediction': result.prediction.source if result.prediction else '',
          'duration_s': g.duration_s if g else None, 'compared_s': g.compared_s if g else None,
          'fs_hz': g.fs if g else None, 'df_hz': sp.df if sp else None,
          'n_averages': sp.n_avg if sp else None,
          'segment_s': sp.nperseg / g.fs if sp and sp.nperseg and g and g.fs else None}
    for k in ('rms_measured', 'rms_predicted', 'rms_error', 'rel_rms_error', 'correlation'):
        kv[k] = getattr(t, k)
    kv['seat_coherent_fraction'] = seat_coherent_fraction(result)
    for who in ('measured', 'predicted'):
        e = result.exposure.of(who) if result.exposure else None
        for k, v in (e.to_dict() if e else {}).items():
            kv[f'exposure.{who}.{k}'] = v
    kv.update(_axes_values(result.axes))
    for topic, c in result.topics.items():
        for k in ('read', 'used', 'dropped_total', 'gaps'):
            kv[f'{topic}.{k}'] = getattr(c, k)
    kv['flagged'] = [f'{b.channel}@{b.band.fc:.3g}Hz' for b in result.flagged]
    kv['n_warnings'] = len(result.warnings)
    return kv


_THREE = ('deciding_axis', 'deciding_metric', 'level', 'a8', 'a8_axis', 'vdv8', 'vdv8_axis',
          'a_v')


def _axes_values(ax) -> dict:
    """Return the seat's axes: the deciding axis measured and predicted, a_w, SEAT %."""
    if ax is None:
        return {}
    kv = {}
    for who, e in (('measured', ax.measured), ('predicted', ax.predicted)):
        for k in _THREE if e is not None else ():
            kv[f'axes.{who}.{k}'] = getattr(e, k)
        if e is None:
            kv[f'axes.{who}.deciding_axis'] = 'none'
    for r in ax.axes:
        kv[f'axes.{r.axis}.a_w'] = r.measured.a_w if r.measured else r.no_measurement
        kv[f'axes.{r.axis}.predicted_a_w'] = r.predicted.a_w if r.predicted else r.not_predicted
    p = ax.seat_pct
    if p is not None:
        kv['seat_pct.measured'] = p.measured.seat_pct if p.measured else p.no_measurement
        kv['seat_pct.predicted'] = p.predicted.seat_pct if p.predicted else p.not_predicted
    return kv


def _channel(ch) -> Diagnostic:
    vals = {'frac': ch.frac, 'estimator': ch.estimator, 'unit': ch.unit,
            'topic': frf_topic(ch.name)}
    for who, pk in (ch.peak.to_dict() if ch.peak else {}).items():
        for k, v in (pk or {}).items():
            vals[f'peak.{who}.{k}'] = v
    for b in ch.bands:
        vals[f'band_{b.fc:.3g}Hz.mag_error_db'] = b.mag_error_db
        vals[f'band_{b.fc:.3g}Hz.coherence'] = b.coherence
        vals[f'band_{b.fc:.3g}Hz.flagged'] = b.flagged
    return Diagnostic(f'transmissibility_analyzer: {ch.name}', ch.input,
                      'WARN' if ch.flagged else 'OK',
                      f'FRAC {ch.frac:.4f}; flagged bands (Hz): '
                      f'{[round(b.fc, 2) for b in ch.flagged]}', vals)


def summary(result, extra: Mapping | None = None) -> list[Diagnostic]:
    """
    Build the ``transmissibility/summary`` of a result: one summary, one per channel.

    The summary is ERROR when the result is partial or failed, WARN when bands are
    flagged, else OK; its values: status, error, grid and spectral settings, time-domain
    errors, :func:`seat_coherent_fraction`, the exposure measured and predicted, the
    seat's axes (``axes.measured.deciding_axis`` ..., ``axes.x.a_w``, ``seat_pct.measured``;
    a reason where there is no value), the per-topic message counts, then ``extra``. Per
    channel: WARN when it has flagged bands; FRAC, estimator, peaks and per 1/3-octave
    band magnitude error and coherence.

    Parameters
    ----------
    result : vibtx_ros.analysis.AnalysisResult
        Complete, partial or failed result.
    extra : mapping, optional
        More key/values for the summary (live-mode buffer accounting).

    Returns
    -------
    list of Diagnostic
        The summary, then one per channel.
    """
    flagged = result.flagged
    level = 'ERROR' if result.status != 'ok' else 'WARN' if flagged else 'OK'
    if result.status == 'error':
        message = f'error: {result.error}'
    else:
        rel = result.time.rel_rms_error if result.time else None
        err = f'{100 * rel:.1f} %' if rel is not None and math.isfinite(rel) else 'n/a'
        message = (f'{result.status}: {len(flagged)} flagged bands, seat r.m.s. error {err}'
                   + (f'; {result.error}' if result.error else ''))
    values = {**_summary_values(result), **(extra or {})}
    top = Diagnostic('transmissibility_analyzer: summary', str(result.bag), level, message,
                     values)
    return [top] + [_channel(ch) for ch in result.channels]


def parameter_diagnostics(result, warn_fraction: float,
                          extra: Mapping | None = None) -> list[Diagnostic]:
    """
    Build the parameter estimates' diagnostics (``transmissibility/parameters``).

    One ``transmissibility_analyzer: parameters`` (WARN when a parameter departs:
    :meth:`~vibtx_ros.updating.identify.Estimate.departs`, or when the status is
    ``partly explained`` / ``not explained by the candidates``; the message starts with
    the status and the diagnosis in words; values: status, explanation, changed,
    departing, ``extra``), then one ``transmissibility_analyzer: parameter <name>`` per
    candidate (WARN when it departs; values: model, estimate, ratio, ci95_low, ci95_high,
    unit, identifiable, reason, changed).

    Parameters
    ----------
    result : vibtx_ros.updating.identify.UpdateResult
        The estimates.
    warn_fraction : float
        Departure (fraction of the model value) that warns.
    extra : mapping, optional
        More key/values for the first status.

    Returns
    -------
    list of Diagnostic
        The overview, then one per parameter.
    """
    departing = [p.name for p in result.parameters if p.departs(warn_fraction)]
    status = getattr(result, 'status', '')
    unexplained = status in ('partly explained', 'not explained by the candidates')
    message = (f'departs from the model: {", ".join(departing)}' if departing else
               'no parameter departs from the model')
    if status:  # the diagnosis first: a live 'not explained' is a WARN that says so
        message = f'{status}: {result.verdict}' + (
            '' if status in ('explained', 'no departure') else f'; {message}')
    out = [Diagnostic(
        'transmissibility_analyzer: parameters', 'live',
        'WARN' if departing or unexplained else 'OK', message,
        {'status': status, 'explanation': ','.join(result.explanation),
         'changed': ','.join(result.changed),
         'departing': ','.join(departing), 'warn_fraction': warn_fraction, **(extra or {})})]
    for p in result.parameters:
        lo, hi = p.ci95 if p.ci95 is not None else (math.nan, math.nan)
        out.append(Diagnostic(
            f'transmissibility_analyzer: parameter {p.name}', p.name,
            'WARN' if p.name in departing else 'OK',
            (f'x{p.ratio:.3f}, {p.reason.split(";")[0]}' if p.reason  # at its search's limit
             else f'x{p.ratio:.3f} ({lo / p.model:.3f}..{hi / p.model:.3f}, 95 %)')
            if p.identifiable else f'not identifiable: {p.reason}',
            {'model': p.model, 'estimate': p.estimate if p.identifiable else math.nan,
             'ratio': p.ratio if p.identifiable else math.nan, 'ci95_low': lo,
             'ci95_high': hi, 'unit': p.unit, 'identifiable': p.identifiable,
             'reason': p.reason, 'changed': p.changed}))
    return out


def frf_rows(f: np.ndarray, ch) -> np.ndarray:
    """
    Return the per-channel array, ``(len(ROWS), n_freq)``, rows :data:`ROWS`.

    Frequency (Hz); ``|H|`` measured, predicted and model; the coherence governing the
    estimate.

    Parameters
    ----------
    f : numpy.ndarray
        Frequencies, Hz ``(n_freq,)``.
    ch : vibtx_ros.analysis.ChannelResult
        The channel.
    """
    return np.vstack([f, np.abs(ch.H), np.abs(ch.H_pred), np.abs(ch.H_model),
                      ch.coherence_used]).astype(float)
