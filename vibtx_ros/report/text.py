# SPDX-License-Identifier: Apache-2.0
"""
Words and numbers of a report: one rounding rule, the exposure verdict, why a value is missing.

The console (``vibtx report``, ``vibtx analyze``), the plots and ``index.html`` all
format through :func:`fmt`, so a number reads the same everywhere:

* physical values (m/s^2, Hz, N, s ...): 3 significant figures (``0.387``, ``6.28``,
  ``1.89``, ``12.6``, ``2.63e-05``);
* measures bounded by 1 whose distance from 1 is the point (correlation, FRAC,
  coherence): 4 decimals (``0.9996``);
* decibels: signed, 2 decimals (``+0.41``); percentages: 3 significant figures.

A value that does not exist (NaN in the analysis, ``null`` in the JSON) prints as
``n/a`` followed by the reason in one short phrase (:func:`channel_notes`): *not
excited* (the input is constant), *low coherence* (the seat's response to that input
is buried in noise or other inputs), *too short* (the record allows no finer
resolution than the mode needs), *no model data* (an FRF model above its lines).
"""

from __future__ import annotations

import math
from pathlib import Path

from vibtx_ros.analysis.exposure import ExposureComparison, SeatExposure
from vibtx_ros.dynamics.input_quantities import INPUT_QUANTITIES
from vibtx_ros.signal.iso2631 import EAV_A8, EAV_VDV8, ELV_A8, ELV_VDV8

__all__ = ['CAVEAT_WORDS', 'NA', 'axes_lines', 'channel_line', 'channel_notes',
           'exposure_lines', 'hz',
           'exposure_verdict', 'exposure_window', 'fmt', 'not_excited', 'null_reasons',
           'signal_name',
           'source_name',
           'split_warnings', 'with_note']

NA = 'n/a'

_KINDS = ('value', 'unit', 'db', 'percent', 'hz')


def fmt(x, kind: str = 'value') -> str:
    """
    Format one number by the report's rounding rule.

    Parameters
    ----------
    x : float or None
        The number (None or NaN: :data:`NA`).
    kind : str
        ``'value'`` or ``'hz'`` (3 significant figures), ``'unit'`` (a measure in
        [0, 1]: 4 decimals), ``'db'`` (signed, 2 decimals), ``'percent'`` (3
        significant figures, the number already in %).

    Returns
    -------
    str
        The text.
    """
    if kind not in _KINDS:
        raise ValueError(f'kind {kind!r}: one of {_KINDS}')
    if x is None or not math.isfinite(float(x)):
        return NA
    x = float(x)
    if kind == 'unit':
        return f'{x:.4f}'
    if kind == 'db':
        return f'{x:+.2f}'
    if x == 0:
        return '0'
    if not 1e-3 <= abs(x) < 1e4:
        return f'{x:.3g}'
    text = f'{x:#.3g}'
    return text.rstrip('.') if '.' in text and text.endswith('.') else text


def exposure_verdict(e: SeatExposure | None) -> str:
    """
    Say where a daily exposure stands against Directive 2002/44/EC.

    Parameters
    ----------
    e : SeatExposure or None
        ``a8`` (m/s^2), ``vdv8`` (m/s^1.75) and ``level`` of one exposure (``None``:
        none computed).

    Returns
    -------
    str
        ``'OK: below the action values'``, ``'WARN: A(8) above the action value 0.5
        m/s^2'``, ``'ERROR: VDV(8) above the limit value 21 m/s^1.75'``, or the
        reason there is none (``'no measurement: ...'``: a dead seat or prediction).
    """
    if e is not None and e.no_measurement:   # a dead sensor or prediction: say which, why
        return f'no measurement: {e.no_measurement}'
    a8, vdv8 = (e.a8, e.vdv8) if e is not None else (None, None)
    if a8 is None or vdv8 is None or not (math.isfinite(a8) and math.isfinite(vdv8)):
        return 'no exposure: no valid stretch of 1 s or more was compared'
    over = []
    level = e.level or ''
    if level == 'ERROR':
        over = [f'A(8) above the limit value {ELV_A8:g} m/s^2'] * (a8 >= ELV_A8) + \
            [f'VDV(8) above the limit value {ELV_VDV8:g} m/s^1.75'] * (vdv8 >= ELV_VDV8)
    elif level == 'WARN':
        over = [f'A(8) above the action value {EAV_A8:g} m/s^2'] * (a8 >= EAV_A8) + \
            [f'VDV(8) above the action value {EAV_VDV8:g} m/s^1.75'] * (vdv8 >= EAV_VDV8)
    if not over:
        return (f'{level or "OK"}: below the action values ({EAV_A8:g} m/s^2, '
                f'{EAV_VDV8:g} m/s^1.75)')
    return f'{level}: ' + ', '.join(over)


#: Words that make a warning a caveat of the estimates (how far to trust a number), not a
#: note on the data (what was recorded).
CAVEAT_WORDS = ('MIMO', 'G_xx', 'resolution', 'biased', 'coherence', 'Welch', 'segment',
                'df ')


def split_warnings(warnings) -> tuple[list[str], list[str]]:
    """
    Group warnings: notes on the data first, then the caveats of the estimates.

    Parameters
    ----------
    warnings : sequence of str
        An analysis's warnings.

    Returns
    -------
    data, caveats : list of str
        Notes on what was recorded (inputs without signal, dropped or missing data, the
        recorded prediction), and caveats of the estimators (MIMO trust, conditioning,
        resolution), each in the order given.
    """
    caveats = [w for w in warnings if any(k in w for k in CAVEAT_WORDS)]
    return [w for w in warnings if w not in caveats], caveats


def not_excited(result) -> list[str]:
    """
    Return the channels the bag does not excite (constant in the compared rows).

    Parameters
    ----------
    result : AnalysisResult
        The analysis.

    Returns
    -------
    list of str
        Channel names; they have no estimate and no plot.
    """
    return [ch.name for ch in result.channels if ch.estimator == 'none']


def _in_range(result, values):
    p = result.params
    f = result.f
    sel = (f >= p.band_lo_hz / 2 ** (1 / 6)) & (f < p.band_hi_hz * 2 ** (1 / 6))
    return [v for v in (values[sel] if len(values) == f.size else []) if math.isfinite(v)]


def _segment_shortened(result) -> bool:
    p, sp = result.params, result.spectral
    fs = result.grid.fs if result.grid else None
    return bool(fs and sp and sp.nperseg and sp.nperseg < round(p.segment_s * fs))


def _resolution_note(result, f_hz: float) -> str | None:
    """Why the resolution cannot follow a mode at ``f_hz``: the record is too short."""
    for b in (result.channels[0].bands if result.channels else []):
        if b.lo <= f_hz < b.hi and b.resolution_limited:
            df = fmt(result.spectral.df if result.spectral else None)
            if _segment_shortened(result):
                return f'too short: df {df} Hz is too coarse for the mode'
            return f'coarse resolution: df {df} Hz (use longer segments)'
    return None


def channel_notes(result, ch) -> dict[str, str]:
    """
    Say in one short phrase why each missing value of a channel is missing.

    Parameters
    ----------
    result : AnalysisResult
        The analysis.
    ch : ChannelResult
        One of its channels.

    Returns
    -------
    dict
        ``'frac'``, ``'peak_measured'``, ``'peak_predicted'``, ``'peak_model'`` ->
        the reason, for the values that are NaN only.
    """
    notes = {}
    p = result.params
    if ch.estimator == 'none':
        why = 'not excited: the input is constant'
        return {k: why for k in ('frac', 'peak_measured', 'peak_predicted', 'peak_model')}
    matched = ch.peak is None or ch.peak.matched
    coh = _in_range(result, ch.coherence_used if matched else ch.coherence)
    low = (f'low coherence: at most {fmt(max(coh), "unit")} < {p.coherence_min:g}' if coh
           else 'too short: no frequency line in the comparison range')
    if not math.isfinite(ch.frac):
        notes['frac'] = low
    fm = ch.peak.model.f_hz if ch.peak else math.nan
    if not math.isfinite(fm):
        notes['peak_model'] = 'no model data in the band'
    for key in ('measured', 'predicted'):
        pk = getattr(ch.peak, key) if ch.peak else None
        if pk is not None and math.isfinite(pk.f_hz):
            continue
        if not coh or max(coh) <= p.coherence_min:
            notes[f'peak_{key}'] = low
            continue
        res_note = _resolution_note(result, fm) if math.isfinite(fm) else None
        near = f' near the {fmt(fm)} Hz model peak' if math.isfinite(fm) else ''
        notes[f'peak_{key}'] = res_note or f'low coherence{near}'
    return notes


def source_name(result, bag: str | Path | None = None) -> str:
    """
    Name the recording a report is about, for titles.

    Parameters
    ----------
    result : AnalysisResult
        The analysis.
    bag : str or pathlib.Path, optional
        The bag the user gave when the analysed one is a copy (``vibtx report``
        analyses ``<out>/predicted``, the input bag plus the predictions).

    Returns
    -------
    str
        The bag's name (``'rear_mounted'``), ``'+ predictions'`` when it is a copy.
    """
    if bag is not None:
        return f'bag {Path(bag).name} + predictions'
    return f'bag {Path(result.bag).name}'


def signal_name(ch) -> str:
    """
    Name a channel's measured signal, for titles.

    Parameters
    ----------
    ch : ChannelResult
        A channel.

    Returns
    -------
    str
        ``'front_wheel/accel linear_acceleration.z (ground acceleration)'``.
    """
    kind = INPUT_QUANTITIES.get(ch.quantity)
    what = kind.label if kind is not None else ch.quantity
    topic = ch.topic or ch.input
    return f'{topic} {ch.message_field} ({what})'.replace('  ', ' ')


def with_note(value: str, note: str | None) -> str:
    """
    Return ``value``, followed by the reason in brackets when it is :data:`NA`.

    Parameters
    ----------
    value : str
        A formatted value.
    note : str or None
        Why it is missing.

    Returns
    -------
    str
        ``'0.9988'`` or ``'n/a (low coherence: at most 0.6809 < 0.9)'``.
    """
    return f'{value} ({note or "no value"})' if value == NA else value


def channel_line(result, ch) -> str:
    """
    Return one console line for a channel: FRAC, peaks, flagged bands, reasons.

    Parameters
    ----------
    result : AnalysisResult
        The analysis.
    ch : ChannelResult
        One of its channels.

    Returns
    -------
    str
        ``'front_wheel: FRAC 0.9988, peak 1.81 Hz vs model 1.80 Hz, flagged bands none'``;
        where the SISO H1 is judged, its model counterpart first and the model FRF's
        peak beside it (``'peak 1.99 Hz (SISO H1) vs the model as SISO H1 sees it 1.93
        Hz (model FRF 1.80 Hz)'``).
    """
    n = channel_notes(result, ch)
    pm = ch.peak.measured.f_hz if ch.peak else None
    pmod = ch.peak.model.f_hz if ch.peak else None
    siso = ch.peak.model_siso if ch.peak else None
    bands = ', '.join(fmt(b.fc) for b in ch.flagged) or 'none'
    model = f'model {hz(pmod, n.get("peak_model"))}'
    if siso is not None:
        model = (f'the model as SISO H1 sees it {hz(siso.f_hz, n.get("peak_model"))} '
                 f'(model FRF {hz(pmod, n.get("peak_model"))})')
    est = ' (SISO H1)' if siso is not None else ''
    return (f'{ch.name}: FRAC {with_note(fmt(ch.frac, "unit"), n.get("frac"))}, peak '
            f'{hz(pm, n.get("peak_measured"))}{est} vs {model}, '
            f'flagged bands {bands}' + (' Hz' if ch.flagged else ''))


def hz(f_hz, note: str | None = None) -> str:
    """``'1.80 Hz'``, or ``'n/a (why)'`` (:func:`with_note`)."""
    text = fmt(f_hz)
    return with_note(text, note) if text == NA else f'{text} Hz'


def exposure_window(ex: ExposureComparison) -> str:
    """
    Say over which stretch the exposure values were computed.

    Parameters
    ----------
    ex : ExposureComparison
        :attr:`AnalysisResult.exposure <vibtx_ros.analysis.AnalysisResult>`.

    Returns
    -------
    str
        ``'exposure (ISO 2631-1, Wk): over the 90.4 s compared with the prediction (1
        run)'``: the rows where measured and predicted seat are both valid, so the two
        are compared over the same time; another command over another stretch says its own.
    """
    e = ex.measured
    runs = e.runs if e.runs is not None else 1
    return (f'exposure (ISO 2631-1, Wk): over the {fmt(e.duration_s)} s compared with '
            f'the prediction ({runs} run{"s" * (runs != 1)})')


def exposure_lines(result, words: dict | None = None) -> list[str]:
    """
    Return the console lines of the exposure: the values and the verdict.

    Parameters
    ----------
    result : AnalysisResult
        The analysis.
    words : dict, optional
        The verdict of ``measured`` and ``predicted`` (``report.json`` ``exposure_verdict``:
        over the seat's axes, :mod:`vibtx_ros.report.exposure_words`); by default the
        vertical's (:func:`exposure_verdict`).

    Returns
    -------
    list of str
        One line per measured and predicted, then the 2002/44/EC verdict of each.
    """
    ex = result.exposure
    if not ex:
        return ['exposure: none (no valid stretch of 1 s or more was compared)']
    hours = result.params.exposure_s / 3600
    lines = [exposure_window(ex)]
    for who in ('measured', 'predicted'):
        e = ex.of(who) or SeatExposure()
        lines.append(f'  {who:<9} a_w {fmt(e.a_w)} m/s^2, MTVV {fmt(e.mtvv)} '
                     f'm/s^2, VDV {fmt(e.vdv)} m/s^1.75; A(8) {fmt(e.a8)} m/s^2,'
                     f' VDV(8) {fmt(e.vdv8)} m/s^1.75')
    words = words or {w: exposure_verdict(ex.of(w)) for w in ('measured', 'predicted')}
    lines.append(f'exposure ({hours:g} h day, Directive 2002/44/EC): measured '
                 f'{words["measured"]}; predicted {words["predicted"]}')
    return lines + axes_lines(result)


def _three(e) -> str:
    """``'x decides (A(8)): A(8) 0.61 m/s^2 (x), VDV(8) 9.3 m/s^1.75 (z), a_v ... -> WARN'``."""
    return (f'deciding axis {e.deciding_axis} ({e.deciding_metric}): A(8) {fmt(e.a8)} m/s^2 '
            f'({e.a8_axis}), VDV(8) {fmt(e.vdv8)} m/s^1.75 ({e.vdv8_axis}), a_v '
            f'{fmt(e.a_v)} m/s^2, {e.level}')


def _pct(p) -> str:
    return f'{fmt(p.seat_pct, "percent")} % (VDV {fmt(p.seat_vdv_pct, "percent")} %)'


def axes_lines(result) -> list[str]:
    """
    Return the console lines of the seat's axes: the deciding axis, each axis, SEAT %.

    Parameters
    ----------
    result : AnalysisResult
        The analysis (:attr:`~vibtx_ros.analysis.AnalysisResult.axes`).

    Returns
    -------
    list of str
        The Directive's exposure over the axes measured and predicted, one line per
        axis (its values or why there are none), then SEAT %; none when not reached.
    """
    ax = getattr(result, 'axes', None)
    if ax is None:
        return []
    meas = _three(ax.measured) if ax.measured is not None else (
        f'no measurement ({ax.no_measurement})')
    pred = _three(ax.predicted) if ax.predicted is not None else 'none'
    lines = [f'exposure per axis (ISO 2631-1 health, Wd x y k 1.4, Wk z k 1.0; over '
             f'{fmt(ax.duration_s)} s): measured {meas}; predicted {pred}']
    for r in ax.axes:
        m = r.measured
        head = f'  {r.axis} ({r.weighting}, k {r.k:g}, {r.source or "no field"})'
        text = (f'a_w {fmt(m.a_w)} m/s^2, MTVV {fmt(m.mtvv)} m/s^2, VDV {fmt(m.vdv)} '
                f'm/s^1.75, crest factor {fmt(m.crest_factor)}' if m is not None
                else f'no measurement ({r.no_measurement})')
        if r.predicted is not None:
            err = (r.error_db or {}).get('a_w')
            text += (f'; predicted a_w {fmt(r.predicted.a_w)} m/s^2'
                     + (f' ({fmt(err, "db")} dB)' if err is not None else ''))
        else:
            text += f'; not predicted ({r.not_predicted})'
        lines.append(f'{head}: {text}')
    p = ax.seat_pct
    if p is not None:
        meas = _pct(p.measured) if p.measured is not None else (
            f'no measurement ({p.no_measurement})')
        pred = _pct(p.predicted) if p.predicted is not None else (
            f'not predicted ({p.not_predicted})')
        lines.append(f'SEAT % (ISO 10326-1, z, Wk, seat a_w / floor a_w): measured {meas}; '
                     f'predicted {pred}')
    return lines


_PARAM_NONE = {'fs': 'not set: the nominal rate of the measured seat topic',
               'settle_s': 'not set: the time the slowest model mode takes to decay to 1 %'}


def _band_reason(row: dict, key: str, ch_note: str | None) -> str:
    if ch_note:
        return ch_note
    if not row.get('n_bins'):
        return 'no frequency line in the band'
    if key.startswith('vs_model.'):
        if row.get('trusted') is False:
            return ('MIMO H1 untrusted in this band: the SISO H1 is compared with the '
                    'SISO H1 of the predicted seat; the model FRF alone has no SISO '
                    'counterpart to compare with')
        return 'no model data in the band'
    if key == 'bound_db':
        return ('unbounded: the random error of |H| at this coherence is too large for a '
                '95 % bound')
    return 'no value: the estimate has no finite line in the band'


def _peak_reason(notes: dict, who: str, key: str) -> str:
    if who in ('measured', 'predicted', 'model'):
        return notes.get(f'peak_{who}') or f'no {who} peak in the band searched'
    if who == 'model_siso':
        return notes.get('peak_model') or 'no peak of the model as the SISO H1 sees it'
    miss = [w for w in ('measured', 'predicted' if who == 'comparison' else 'model')
            if f'peak_{w}' in notes]
    why = '; '.join(dict.fromkeys(notes[f'peak_{w}'] for w in miss))
    return f'no {" and no ".join(miss)} peak to compare' + (f' ({why})' if why else '')


def null_reasons(doc: dict) -> dict[str, str]:
    """
    Say why each ``null`` of a ``report.json`` is null, by its path.

    Parameters
    ----------
    doc : dict
        The report (with ``notes``, :func:`channel_notes` per channel).

    Returns
    -------
    dict
        ``'channels[1].bands[3].bound_db'`` -> ``'unbounded: ...'``, one entry per null
        (paths as in the JSON: keys joined by ``.``, list items by ``[i]``).
    """
    out: dict[str, str] = {}
    notes = doc.get('notes') or {}
    chans = {c.get('name'): c for c in doc.get('channels', [])}

    def ch_note(ch: dict | None) -> str | None:
        if ch is not None and ch.get('estimator') == 'none':
            return 'not excited: the input is constant'
        return None

    def walk(o, path: str, ch: dict | None, row: dict | None, sub: str) -> None:
        if isinstance(o, dict):
            for k, v in o.items():
                walk(v, f'{path}.{k}' if path else str(k), ch, row,
                     f'{sub}.{k}' if sub else str(k))
        elif isinstance(o, list):
            for i, v in enumerate(o):
                walk(v, f'{path}[{i}]', ch, row, sub)
        elif o is None or (isinstance(o, float) and not math.isfinite(o)):
            out[path] = _reason(path, ch, row, sub)

    def _reason(path: str, ch, row, sub: str) -> str:
        n = notes.get((ch or {}).get('name'), {}) if ch else {}
        if row is not None:
            return _band_reason(row, sub, ch_note(ch))
        if ch is not None:
            if ch_note(ch):
                return ch_note(ch)
            if sub.startswith('peak.'):
                parts = sub.split('.')
                return _peak_reason(n, parts[1], parts[-1])
            if sub == 'frac':
                return n.get('frac') or 'no coherent line in the comparison range'
            return 'no value for this channel'
        top = path.split('.')[0].split('[')[0]
        if top == 'exposure' and _exposure_none(doc.get('exposure') or {}):
            return _exposure_none(doc['exposure'])
        if top == 'params':
            return _PARAM_NONE.get(path.split('.', 1)[-1], 'not set: the default')
        if path == 'source_bag':
            return 'the bag analysed is the one given (no copy with the predictions added)'
        if path == 'error':
            return 'no error: the analysis completed'
        if path == 'spectral.weighting_band_limit':
            return ('none: the grid rate holds the whole ISO 2631-1 weighting band '
                    '(no a_w is lost above fs/2)')
        return 'no value'

    for key, value in doc.items():
        if key == 'channels':
            for i, c in enumerate(value):
                for k, v in c.items():
                    if k == 'bands':
                        for j, b in enumerate(v):
                            for bk, bv in b.items():
                                walk(bv, f'channels[{i}].bands[{j}].{bk}', c, b, bk)
                    else:
                        walk(v, f'channels[{i}].{k}', c, None, k)
        elif key == 'flagged':
            for j, b in enumerate(value):
                c = chans.get(b.get('channel'))
                for bk, bv in b.items():
                    walk(bv, f'flagged[{j}].{bk}', c, b, bk)
        elif key == 'likely_causes' and isinstance(value, dict):
            for k, v in value.items():
                if k == 'parameters':
                    for i, prm in enumerate(v):
                        why = prm.get('reason') or 'not estimated from this bag'
                        for pk, pv in prm.items():
                            if pv is None or (isinstance(pv, float) and not math.isfinite(pv)):
                                out[f'likely_causes.parameters[{i}].{pk}'] = why
                else:
                    sub: dict[str, str] = {}
                    _nulls(v, f'likely_causes.{k}', sub)
                    out.update(dict.fromkeys(sub, 'no line of the fit in the band'))
        elif key not in ('null_reasons', 'notes'):
            walk(value, key, None, None, '')
    return out


def _exposure_none(ex: dict) -> str:
    """Why the exposure errors are null: a side with no measurement, its reason ('': none)."""
    why = '; '.join(e['no_measurement'] for e in (ex.get('measured') or {},
                                                  ex.get('predicted') or {})
                    if e.get('no_measurement'))
    return f'no measurement: {why}' if why else ''


def _nulls(o, path: str, out: dict) -> None:
    if isinstance(o, dict):
        for k, v in o.items():
            _nulls(v, f'{path}.{k}', out)
    elif isinstance(o, list):
        for i, v in enumerate(o):
            _nulls(v, f'{path}[{i}]', out)
    elif o is None or (isinstance(o, float) and not math.isfinite(o)):
        out[path] = ''
