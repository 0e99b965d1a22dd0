# SPDX-License-Identifier: Apache-2.0
"""
The console lines of an analysis: the evidence under the verdict and the likely causes.

What ``vibtx analyze`` (one bag) and ``vibtx report`` print after the verdict
(:func:`evidence_lines`), and the likely causes in a few lines (:func:`format_causes`),
each parameter named in the config's words.
"""

from __future__ import annotations

from vibtx_ros.dynamics.config import load_config
from vibtx_ros.dynamics.parameters import label
from vibtx_ros.report.text import (NA, channel_line, exposure_lines, fmt, not_excited,
                                   split_warnings, with_note)
from vibtx_ros.report.verdict import bands_text, flag_count, ratio_text

__all__ = ['evidence_lines', 'format_causes']


def format_causes(causes, config=None) -> str:
    """
    Format the likely causes in a few lines, each parameter named in words.

    Parameters
    ----------
    causes : UpdateResult
        The estimates.
    config : dict, str or pathlib.Path, optional
        The model config, for the parameters' words (its ``labels:``).

    Returns
    -------
    str
        One line for the explanation, one per changed parameter: ``seat damper
        (tractor.c1): x0.60, 95 % 0.597-0.603``; the intervals never collapse
        (:func:`vibtx_ros.report.verdict.ratio_text`).
    """
    words = _words(config)

    def name(n: str) -> str:
        w = words(n)
        return f'{w} ({n})' if w and w != n else n

    bands = [b for b in causes.bands if b.get('flagged_before')]
    after = [b for b in causes.bands if b.get('flagged_after')]
    status = getattr(causes, 'status', '')
    lines = [f'diagnosis: {causes.verdict}'] if getattr(causes, 'verdict', '') else []
    lines += [f'likely causes{f" ({status})" if status and status != "ok" else ""}: '
             + (', '.join(name(n) for n in causes.explanation)
                or 'none found among the candidate parameters')
             + f' [fit of the seat level coherent with the inputs: {len(bands)} bands '
               f'flagged before, {len(after)} after]']
    for n in causes.changed:
        p = causes.parameter(n)
        text = (f'{ratio_text(p.ratio)}, {p.reason.split(";")[0]}' if p.reason  # no estimate
                else ratio_text(p.ratio, p.ci95[0] / p.model, p.ci95[1] / p.model))
        lines.append(f'  {name(n)}: {text}')
    return '\n'.join(lines)


def _words(config):
    """``name -> words`` from the config's ``labels:`` (the name itself without one)."""
    if config is None:
        return lambda n: n
    cfg = config if isinstance(config, dict) else load_config(config)
    return lambda n: label(cfg, n)


def evidence_lines(result, doc: dict, causes, config) -> list[str]:
    """
    Return the console lines after the verdict: the seat, exposure, causes, channels, notes.

    Parameters
    ----------
    result : AnalysisResult
        The analysis.
    doc : dict
        Its ``report.json`` (``flag_count``).
    causes : UpdateResult or None
        The likely causes.
    config : dict, str or pathlib.Path
        The model config (the parameters' words).

    Returns
    -------
    list of str
        The seat level with its flagged bands counted, the exposure with its window,
        the likely causes, one line per channel (its flagged bands), the channels not
        excited, then the notes on the data and, last, the caveats of the estimates.
    """
    flags = doc.get('flag_count') or flag_count(doc)
    n_bands = len(result.seat.bands) if result.seat is not None else 0
    t = result.time
    lines = [f'seat level: {len(flags["seat"])} of {n_bands} 1/3-octave bands flagged '
             f'({bands_text(flags["seat"])})'
             + (f'; r.m.s. error {fmt(100 * t.rel_rms_error)} % of the measured r.m.s., '
                f"correlation {fmt(t.correlation, 'unit')}, {fmt(t.s)} s "
                'compared' if t is not None and t.rel_rms_error is not None else '')]
    lines += exposure_lines(result, doc.get('exposure_verdict'))
    if causes is not None:
        lines.append(format_causes(causes, config))
    elif (doc.get('likely_causes') or {}).get('error'):
        lines.append(f'likely causes: not estimated ({doc["likely_causes"]["error"]})')
    lines += _channel_lines(result, flags)
    data, caveats = split_warnings(result.warnings)
    lines += [f'note: {w}' for w in data]
    lines += [f'caveat of the estimates: {w}' for w in caveats]
    return lines


def _channel_lines(result, flags: dict) -> list[str]:
    """One line for the channels' flagged bands, one per channel, one for those not excited."""
    sp = result.spectral
    live = [ch for ch in result.channels if ch.estimator != 'none']
    n_ch = sum(len(v) for v in flags['channels'].values())
    lines = []
    if live:
        lines.append(f"channels (Welch {sp.n_avg if sp else None} averages, df "
                     f"{fmt(sp.df if sp else None)} Hz): {n_ch} flagged "
                     f"band{'s' * (n_ch != 1)} in all")
    for ch in live:
        h = fmt(ch.peak.comparison.height_error_db if ch.peak else None, 'db')
        h = with_note(h, 'no peak to compare') if h == NA else f'{h} dB'
        lines.append(f'  {channel_line(result, ch)}; peak height measured / predicted {h}')
    dead = not_excited(result)
    if dead:
        lines.append(f'  not excited by this bag (input constant; no estimate, no plot): '
                     f'{", ".join(dead)}')
    return lines
