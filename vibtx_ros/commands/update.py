# SPDX-License-Identifier: Apache-2.0
"""
``vibtx update BAG [BAG...] --config CONFIG``: which physical parameters changed, from bags.

Fits named physical parameters of the model config (``--params tractor.c1,
tractor.k2``; by default seat, tyre and front-axle suspension stiffness and
damping, implement mass, lift hydraulics) to the measured input-seat cross
spectra of the bags (:func:`vibtx_ros.updating.identify.identify`) and prints per
parameter the model value, the estimate, their ratio and 95 % interval, or why
the bags cannot determine it; which parameters changed; and the smallest set
that explains the departure, with the seat level error per 1/3-octave band
before and after. The status comes first: ``explained`` (every judged band within
the noise of the measurement after the explanation), ``partly explained`` (which
bands remain, by how much), ``not explained by the candidates`` (no cause named),
``no departure``; explanations the data cannot separate are named as a group, and
an unmodelled mode is hinted where bands remain. ``--out`` writes a config that
includes CONFIG and overrides the explanation's values (loadable by
``seat_predictor`` and ``vibtx analyze``), only when the status is ``explained``
(``--force``: the best fit anyway, the status in its header).
The line after the diagnosis says ``records complete``, or ``records partial: <bag>:
<why>`` when a bag's dead stretches left out or data dropped reach 10 % of its drive (as
``vibtx analyze``): exit 3.
Exit 2 on bad input: an unknown parameter (with suggestions), a parameter the
bags cannot inform, a bag too short for the fit's frequency resolution.

The use-case is :func:`vibtx_ros.jobs.model_update.update_model`; this module parses the
options, calls it, formats its result and chooses the exit code.
"""

from __future__ import annotations

import math
import sys

from vibtx_ros.analysis import find_bags
from vibtx_ros.analysis.drops import exit_code
from vibtx_ros.commands import bag_config, help_text
from vibtx_ros.errors import ConfigError, printable
from vibtx_ros.jobs.model_update import UpdateRun, update_model
from vibtx_ros.files.jsonio import dumps
from vibtx_ros.settings import option
from vibtx_ros.updating.fit_spectra import SETTINGS, FitSettings

__all__ = ['format_result', 'records_words', 'register', 'run']


def register(sub) -> None:
    """Add the ``update`` parser."""
    p = sub.add_parser('update', help='estimate which physical parameters changed, from bags',
                       description=help_text(__doc__, 1))
    p.add_argument('bags', nargs='+', metavar='BAG', help='rosbag2 bags (folders or files)')
    bag_config.add_options(p, what="the model config ('rear_mounted')")
    p.add_argument('--params', default='', metavar='NAME,...',
                   help='parameters to estimate (<substructure>.<key>, e.g. tractor.c1); '
                        'default: the candidate set of the config')
    p.add_argument('--out', metavar='UPDATED.yaml',
                   help="write the updated config (the explanation's values)")
    p.add_argument('--force', action='store_true',
                   help='write --out even when the status is not explained (the partial '
                        "explanation's values, else every estimate; the status in the header)")
    p.add_argument('--json', action='store_true', help='print one JSON object')
    SETTINGS.only('segment_s').add_options(p)
    p.add_argument('--band', default='0.5,20', metavar='LO,HI',
                   help='1/3-octave band centres fitted, Hz (band_lo_hz, band_hi_hz)')
    p.set_defaults(func=run)


def _band(text: str) -> tuple[float, float]:
    try:
        lo, hi = (float(x) for x in text.split(','))
    except ValueError:
        raise ConfigError(f'--band {text!r}: expected LO,HI in Hz (e.g. 0.5,20)') from None
    return lo, hi


def _fmt(x: float | None, unit: str = '') -> str:
    if x is None or not math.isfinite(x):
        return '-'
    return f'{x:.4g}{(" " + unit) if unit else ""}'


def _header(res, config_name: str) -> list[str]:
    """Return the status, the diagnosis and what was fitted to what."""
    fit = res.fit
    return [f'status: {res.status}', f'diagnosis: {res.verdict}', records_words(res),
            f'model {config_name}: {len(res.parameters)} parameters from '
            f'{len(res.records)} bag(s), {", ".join(f"{s:g}" for s in fit["segment_s"])} s '
            f'segments ({", ".join(str(a) for a in fit["averages"])} averages), '
            f'{fit["wall_s"]:.1f} s']


def records_words(res) -> str:
    """
    Say whether the fit rests on the whole of every record: ``records complete`` or partial.

    Parameters
    ----------
    res : UpdateResult
        The fit (its ``record_status``).

    Returns
    -------
    str
        ``'records complete'``, or ``'records partial: <bag>: <why>; ...'``.
    """
    part = [r for r in getattr(res, 'record_status', ()) if r.status != 'ok']
    if not part:
        return 'records complete'
    return 'records partial: ' + '; '.join(f'{r.record}: {r.reason}' for r in part)


def _parameter_table(res) -> list[str]:
    """Tabulate per parameter: model, estimate, ratio, 95 % interval (or why none)."""
    w = max(len(p.name) for p in res.parameters)
    out = [f'{"parameter":{w}s}  {"model":>12s}  {"estimate":>12s}  {"ratio":>6s}  '
           f'{"95 % interval":>15s}']
    for p in res.parameters:
        if not p.identifiable:
            out.append(f'{p.name:{w}s}  {_fmt(p.model):>12s}  {"-":>12s}  {"-":>6s}  '
                       f'{"-":>15s}  not identifiable from these bags: {p.reason}')
            continue
        ci = 'none' if p.reason else f'{p.ci95[0] / p.model:.3f}..{p.ci95[1] / p.model:.3f}'
        out.append(f'{p.name:{w}s}  {_fmt(p.model):>12s}  {_fmt(p.estimate):>12s}  '
                   f'{p.ratio:6.3f}  {ci:>15s}  {p.unit}'
                   + ('  CHANGED' if p.changed else '') + (f'  {p.reason}' if p.reason else ''))
    return out


def _explanation(res) -> list[str]:
    """Say what changed, the explanation's values and the bands flagged before and after."""
    out = ['changed: ' + (', '.join(
        f'{n} x{res.parameter(n).ratio:.2f} (z {res.parameter(n).z:+.0f})'
        for n in res.changed) or 'nothing')]
    before = [b['fc'] for b in res.bands if b['flagged_before']]
    after = [b['fc'] for b in res.bands if b['flagged_after']]
    if res.explanation:
        vals = ', '.join(f'{n} = {v:.5g} {res.parameter(n).unit} '
                         f'(x{v / res.parameter(n).model:.2f})'
                         for n, v in res.explanation_values.items())
        out.append(f'explanation: {vals}')
    else:
        out.append('explanation: none needed (no departure)' if not before else
                   'explanation: none found')
    out.append('flagged bands (Hz): before ' + (', '.join(f'{f:.3g}' for f in before) or
                                                'none')
               + '; after ' + (', '.join(f'{f:.3g}' for f in after) or 'none'))
    return out


def _band_cell(b: dict, key: str, rem: str) -> str:
    v = f'{b[key]:+.2f}'
    if not b.get('judged', True):
        return f'{"(" + v + ")":>7s}'
    return f'{v + ("*" if b.get(rem) else " "):>7s}'


def _band_table(res) -> list[str]:
    """Tabulate the seat level error per 1/3-octave band, before and after the explanation."""
    rows = [b for b in res.bands if b['n_lines'] > 0]
    return ['seat level error by 1/3-octave band (measured / model, dB; '
            '( ) not judged: coherence too low; * not explained):',
            '  fc Hz   ' + ' '.join(f'{b["fc"]:7.3g}' for b in rows),
            '  before  ' + ' '.join(_band_cell(b, 'before', 'remaining_before') for b in rows),
            '  after   ' + ' '.join(_band_cell(b, 'after', 'remaining_after') for b in rows)]


def _alternatives(res) -> list[str]:
    """List the explanations the data cannot separate (when more than one)."""
    return [f'alternative: {", ".join(a["parameters"])}: p = {a["p"]:.2g}, largest '
            f'band error {a["residual_db"]:.2f} dB' + (' (the data prefer it)' if
                                                       a['preferred'] else '')
            for a in (res.alternatives if len(res.alternatives) > 1 else [])]


def format_result(res, config_name: str) -> str:
    """
    Format the human-readable report of an update.

    Parameters
    ----------
    res : UpdateResult
        The result.
    config_name : str
        The config's name.

    Returns
    -------
    str
        Lines of text.
    """
    out = (_header(res, config_name) + _parameter_table(res) + _explanation(res)
           + _band_table(res) + _alternatives(res) + [f'warning: {w}' for w in res.warnings])
    return '\n'.join(out)


def _settings(args) -> FitSettings:
    """Return the fit settings of ``--band`` and ``--segment-s``, checked (naming options)."""
    lo, hi = _band(args.band)
    values = {'band_lo_hz': lo, 'band_hi_hz': hi, 'segment_s': args.segment_s}
    SETTINGS.check(values, label=lambda n: '--band' if n.startswith('band_') else option(n))
    return FitSettings(**values)


def _print(done: UpdateRun, as_json: bool) -> None:
    if as_json:
        print(dumps(done.to_dict(), indent=None))
        return
    print(format_result(done.result, done.config_name))
    if done.written:
        print(f'updated config: {printable(done.written)}')


def run(args) -> int:
    """Read the bags, fit, print (or write JSON), write ``--out``; return the exit code."""
    settings = _settings(args)
    bags = find_bags(args.bags)
    bag_config.resolve(args, bags, checked=False)
    names = [n.strip() for n in args.params.split(',') if n.strip()]
    result = update_model(bags, args.config, names=names, settings=settings, out=args.out,
                          force=args.force,
                          check_inputs=lambda cfg: bag_config.check(args, bags, cfg))
    _print(result, args.json)
    if result.refused:
        print(f'vibtx update: error: --out {printable(args.out)} not written: the status is '
              f'{result.result.status!r}, not explained; --force writes the best fit anyway',
              file=sys.stderr)
        return 2
    return exit_code(result.result.record_status)   # the analysis' mapping: ok 0, partial 3
