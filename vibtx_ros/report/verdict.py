# SPDX-License-Identifier: Apache-2.0
"""
The verdict: one sentence a service engineer can act on, before any evidence.

``The seat damper is worn (damping x0.60, 95 % 0.597-0.603) and the rear tyres are soft
(stiffness x0.80, 95 % 0.79-0.81). Exposure OK: below the action values.``

The console (``vibtx report``, ``vibtx analyze``), ``index.html`` and the analyzer's log
open with it. It is built from the JSON a report folder holds (``report.json`` and the
likely causes, :meth:`vibtx_ros.updating.identify.UpdateResult.to_dict`), so every
output says the same words:

* the diagnosis: the parameters of the explanation, named in words from the config's
  ``labels:`` (:func:`vibtx_ros.dynamics.parameters.label`), each with its ratio to
  the model and its 95 % interval (:func:`ratio_text`: enough digits that the two
  ends differ, or ``±<0.005``); the diagnosis's ``status`` when it has one
  (``'explained'``, ``'partly explained'``, ``'not explained by the candidates'``,
  ``'no departure'``; a result without one is read from its explanation and flags);
  a departure not explained names no cause;
* the seat: how many 1/3-octave bands of the seat level are flagged (:func:`flag_count`);
* the exposure of the measured seat against Directive 2002/44/EC: over its axes, naming the
  deciding one, where more than the vertical is measured (:mod:`~vibtx_ros.report.exposure_words`).

Words describe the machine or the data, never a bare "ok": the analysis's own status
(did it complete) is ``analysis complete`` / ``analysis partial`` (:func:`analysis_words`).
"""

from __future__ import annotations

import math

from vibtx_ros.dynamics.parameters import label as config_label
from vibtx_ros.errors import printable
from vibtx_ros.report.exposure_words import axes_verdict, not_covered
from vibtx_ros.report.text import fmt

__all__ = ['DIAGNOSIS_WORDS', 'analysis_words', 'diagnosis_status', 'flag_count',
           'parameter_phrase', 'ratio_text', 'verdict']

#: The statuses a diagnosis may carry (``vibtx update``'s adequacy test).
DIAGNOSIS_WORDS = ('explained', 'partly explained', 'not explained by the candidates',
                   'no departure')


def analysis_words(status: str | None) -> str:
    """
    Say whether the analysis completed, in words that cannot be read as the machine's health.

    Parameters
    ----------
    status : str or None
        :attr:`AnalysisResult.status <vibtx_ros.analysis.AnalysisResult>` (``'ok'``,
        ``'partial'``, ``'error'``).

    Returns
    -------
    str
        ``'analysis complete'``, ``'analysis partial'``, ``'analysis failed'``.
    """
    return {'ok': 'analysis complete', 'partial': 'analysis partial',
            'error': 'analysis failed'}.get(status or '', f'analysis {status}')


def ratio_text(ratio: float, lo: float | None = None, hi: float | None = None) -> str:
    """
    Format a ratio to the model with its 95 % interval, so the interval never collapses.

    Two decimals when they tell the ends apart; else as many more as needed (up to 4);
    an interval narrower than that is said as ``±<0.00005``.

    Parameters
    ----------
    ratio : float
        Estimate over model value.
    lo, hi : float, optional
        The interval's ends, as ratios.

    Returns
    -------
    str
        ``'x0.60, 95 % 0.597-0.603'``, ``'x0.80 (95 % ±<0.00005)'``, ``'x1.52'``.
    """
    if ratio is None or not math.isfinite(ratio):
        return 'x?'
    if lo is None or hi is None or not (math.isfinite(lo) and math.isfinite(hi)):
        return f'x{ratio:.2f}'
    for d in (2, 3, 4):
        a, b = f'{lo:.{d}f}', f'{hi:.{d}f}'
        if a != b:
            return f'x{ratio:.{d}f}, 95 % {a}-{b}'
    return f'x{ratio:.2f}, 95 % ±<0.00005'


def _kind(unit: str, name: str) -> str:
    key = name.rsplit('.', 1)[-1]
    if unit == 'N s/m' or key.startswith('c'):
        return 'damping'
    if unit in ('N/m', 'N m/rad') or key.startswith('k'):
        return 'stiffness'
    if unit in ('kg', 'kg m^2') or 'mass' in key or key.startswith(('m', 'I')):
        return 'mass' if unit != 'kg m^2' and not key.startswith('I') else 'inertia'
    if unit == 'Pa' or 'modulus' in key:
        return 'stiffness'
    return 'value'


def parameter_phrase(label: str, kind: str, ratio: float, interval: str) -> str:
    """
    Say what a changed parameter means: ``'the seat damper is worn (damping x0.60, ...)'``.

    Parameters
    ----------
    label : str
        The parameter in words (``'seat damper'``; a dotted name is used as is).
    kind : str
        ``'damping'``, ``'stiffness'``, ``'mass'``, ``'inertia'`` or ``'value'``.
    ratio : float
        Estimate over model value.
    interval : str
        :func:`ratio_text`.

    Returns
    -------
    str
        The phrase, lower case first.
    """
    plural = label.endswith('s') and not label.endswith(('ss', 'us', 'is'))
    verb = 'are' if plural else 'is'
    lower = ratio < 1
    words = ('lower than the model', 'higher than the model')
    if kind == 'damping' and 'damper' in label:
        words = ('worn', 'stiffer than the model')
    elif kind == 'stiffness' and any(w in label for w in ('tyre', 'spring', 'tire')):
        words = ('soft', 'stiff')
    elif kind == 'mass':
        words = ('lighter than the model', 'heavier than the model')
    the = '' if '.' in label else 'the '
    what = f' ({kind} {interval})' if kind != 'value' else f' ({interval})'
    return f'{the}{label} {verb} {words[0] if lower else words[1]}{what}'


def diagnosis_status(causes: dict | None, seat_flagged: int) -> str | None:
    """
    Read a diagnosis's status: its own when it carries one, else from today's fields.

    Parameters
    ----------
    causes : dict or None
        The likely causes (``to_dict`` form; ``{'error': ...}`` when they failed).
    seat_flagged : int
        Flagged seat-level bands.

    Returns
    -------
    str or None
        One of :data:`DIAGNOSIS_WORDS`; None without a diagnosis.
    """
    if not causes or 'error' in causes:
        return None
    status = str(causes.get('status') or '')
    if status in DIAGNOSIS_WORDS:
        return status
    for w in DIAGNOSIS_WORDS:  # 'partly explained: ...' and the like
        if status.startswith(w):
            return w
    if causes.get('explanation'):
        return 'explained'
    flagged = causes.get('flagged_bands_hz_before') or []
    return 'not explained by the candidates' if (flagged or seat_flagged) else 'no departure'


def flag_count(doc: dict) -> dict:
    """
    Count the flagged 1/3-octave bands the same way everywhere.

    Parameters
    ----------
    doc : dict
        ``report.json``.

    Returns
    -------
    dict
        ``seat``: the flagged bands of the seat level (Hz), ``channels``: channel name ->
        its flagged bands (Hz); ``total``: the distinct bands flagged anywhere.
    """
    seat = [b['fc'] for b in (doc.get('seat') or {}).get('bands', []) if b.get('flagged')]
    chans = {c['name']: [b['fc'] for b in c.get('bands', []) if b.get('flagged')]
             for c in doc.get('channels', []) if c.get('estimator') != 'none'}
    allb = sorted({round(f, 6) for f in seat} | {round(f, 6) for v in chans.values()
                                                 for f in v})
    return {'seat': seat, 'channels': chans, 'total': allb}


def bands_text(fc: list[float]) -> str:
    """``'1, 1.26, 3.98-10 Hz'``: neighbouring 1/3-octave bands as a run."""
    if not fc:
        return 'none'
    fc = sorted(fc)
    runs: list[list[float]] = [[fc[0]]]
    for f in fc[1:]:
        if f / runs[-1][-1] < 1.3:  # the next 1/3-octave band (ratio 1.26)
            runs[-1].append(f)
        else:
            runs.append([f])
    parts = [fmt(r[0]) if len(r) == 1 else (f'{fmt(r[0])}, {fmt(r[1])}' if len(r) == 2
                                            else f'{fmt(r[0])}-{fmt(r[-1])}') for r in runs]
    return ', '.join(parts) + ' Hz'


def _exposure(doc: dict) -> str:
    """Say where the exposure stands: over the seat's axes where more than z is measured."""
    three = axes_verdict(doc.get('axes'), 'measured')
    if three is not None:
        return f'Exposure {three[0]}: {three[1]}.'
    level = ((doc.get('exposure') or {}).get('measured') or {}).get('level')
    verdict = (doc.get('exposure_verdict_wk') or doc.get('exposure_verdict') or {}).get(
        'measured') or ''
    if not level:
        return 'Exposure not assessed (no valid stretch of 1 s or more).'
    note = not_covered(doc.get('axes'), 'measured')
    if level == 'OK':
        return f'Exposure OK{note}.'
    what = verdict.split(': ', 1)[1] if ': ' in verdict else verdict
    return f'Exposure {level}: {what}{note}.'


def verdict(doc: dict, causes: dict | None = None, config=None) -> str:
    """
    Write the report's first sentence.

    Parameters
    ----------
    doc : dict
        ``report.json`` (:meth:`AnalysisResult.to_dict
        <vibtx_ros.analysis.AnalysisResult.to_dict>` plus the report's additions).
    causes : dict, optional
        The likely causes (the full ``to_dict``); by default ``doc['likely_causes']``;
        neither: not searched.
    config : dict, str or pathlib.Path, optional
        The model config, for the parameters' words (``labels:``); without it, the
        words the likely causes carry (``label``) or the names.

    Returns
    -------
    str
        One sentence (or two: the machine, then the exposure).
    """
    if doc.get('status') == 'error':
        return f'No verdict: the analysis failed ({doc.get("error") or "no reason given"}).'
    if causes is None:
        causes = doc.get('likely_causes')
    flags = flag_count(doc)
    seat = flags['seat']
    status = diagnosis_status(causes, len(seat))
    cfg = _config(config)
    phrases = []
    params = {p['name']: p for p in (causes or {}).get('parameters', [])}
    for name in (causes or {}).get('explanation', []) if status in (
            'explained', 'partly explained') else []:
        p = params.get(name, {'name': name})
        ratio = p.get('ratio')
        if ratio is None:
            value = (causes.get('explanation_values') or {}).get(name)
            ratio = value / p['model'] if value is not None and p.get('model') else math.nan
        ci = p.get('ci95') or [None, None]
        model = p.get('model')
        lo, hi = ((ci[0] / model, ci[1] / model) if model and ci[0] is not None
                  else (None, None))
        label = p.get('label') or (_label(cfg, name) if cfg is not None else name)
        limit = p.get('reason', '') if p.get('identifiable', True) else ''
        interval = (f'{ratio_text(ratio)}, {limit.split(";")[0]}' if limit  # no estimate
                    else ratio_text(ratio, lo, hi))
        phrases.append(parameter_phrase(label, _kind(p.get('unit', ''), name), ratio,
                                        interval))
    where = f'in {len(seat)} band{"s" * (len(seat) != 1)} of the seat level ({bands_text(seat)})'
    if phrases:
        body = ' and '.join([', '.join(phrases[:-1]), phrases[-1]] if len(phrases) > 2
                            else phrases)
        first = body[0].upper() + body[1:]
        if status == 'partly explained':
            first += '; this explains only part of the departure from the model'
    elif status == 'not explained by the candidates':
        first = (f'The seat vibration departs from the model {where}, not explained by the '
                 'candidate parameters: no cause is named')
    elif seat:
        first = (f'The seat vibration departs from the model {where}'
                 + ('; likely causes not searched' if status is None else ''))
    elif any(flags['channels'].values()):
        n = sum(len(v) for v in flags['channels'].values())
        first = (f'The seat level matches the model; {n} input-channel band'
                 f'{" differs" if n == 1 else "s differ"} (see the channels)')
    elif not (doc.get('seat') or {}).get('bands'):   # not reached (a dead seat or prediction)
        first = 'The seat vibration was not compared with the model'
    else:
        first = 'The seat vibration matches the model (no flagged band)'
    partial = (' The analysis is partial: ' + printable(doc.get('error')) + '.'
               if doc.get('status') == 'partial' and doc.get('error') else '')
    return f'{first}. {_exposure(doc)}{partial}'


def _config(config):
    if config is None or isinstance(config, dict):
        return config
    try:
        from vibtx_ros.dynamics.config import (  # noqa: PLC0415 -- start-up: dynamics.config
            load_config)

        return load_config(config)
    except Exception:  # noqa: BLE001 - words only: the names serve without the config
        return None


def _label(cfg: dict, name: str) -> str:
    return config_label(cfg, name)
