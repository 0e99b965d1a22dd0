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
Exit 2 on bad input: an unknown parameter (with suggestions), a parameter the
bags cannot inform, a bag too short for the fit's frequency resolution.
"""

from __future__ import annotations

import math

from vibtx_ros.commands import help_text
from vibtx_ros.errors import printable
from vibtx_ros.jsonio import dumps

__all__ = ['register', 'run']


def register(sub) -> None:
    """Add the ``update`` parser."""
    p = sub.add_parser('update', help='estimate which physical parameters changed, from bags',
                       description=help_text(__doc__, 1))
    p.add_argument('bags', nargs='+', metavar='BAG', help='rosbag2 bags (folders or files)')
    from vibtx_ros.commands import bag_config  # noqa: PLC0415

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
    from vibtx_ros.updating.spectra import SETTINGS  # noqa: PLC0415

    SETTINGS.only('segment_s').add_options(p)
    p.add_argument('--band', default='0.5,20', metavar='LO,HI',
                   help='1/3-octave band centres fitted, Hz (band_lo_hz, band_hi_hz)')
    p.set_defaults(func=run)


def _band(text: str) -> tuple[float, float]:
    from vibtx_ros.errors import ConfigError  # noqa: PLC0415

    try:
        lo, hi = (float(x) for x in text.split(','))
    except ValueError:
        raise ConfigError(f'--band {text!r}: expected LO,HI in Hz (e.g. 0.5,20)') from None
    return lo, hi


def _fmt(x: float | None, unit: str = '') -> str:
    if x is None or not math.isfinite(x):
        return '-'
    return f'{x:.4g}{(" " + unit) if unit else ""}'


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
    fit = res.fit
    out = [f'status: {res.status}', f'diagnosis: {res.verdict}']
    out += [f'model {config_name}: {len(res.parameters)} parameters from '
           f'{len(res.records)} bag(s), {", ".join(f"{s:g}" for s in fit["segment_s"])} s '
           f'segments ({", ".join(str(a) for a in fit["averages"])} averages), '
           f'{fit["wall_s"]:.1f} s']
    w = max(len(p.name) for p in res.parameters)
    out.append(f'{"parameter":{w}s}  {"model":>12s}  {"estimate":>12s}  {"ratio":>6s}  '
               f'{"95 % interval":>15s}')
    for p in res.parameters:
        if not p.identifiable:
            out.append(f'{p.name:{w}s}  {_fmt(p.model):>12s}  {"-":>12s}  {"-":>6s}  '
                       f'{"-":>15s}  not identifiable from these bags: {p.reason}')
            continue
        ci = f'{p.ci95[0] / p.model:.3f}..{p.ci95[1] / p.model:.3f}'
        out.append(f'{p.name:{w}s}  {_fmt(p.model):>12s}  {_fmt(p.estimate):>12s}  '
                   f'{p.ratio:6.3f}  {ci:>15s}  {p.unit}'
                   + ('  CHANGED' if p.changed else ''))
    out.append('changed: ' + (', '.join(
        f'{n} x{res.parameter(n).ratio:.2f} (z {res.parameter(n).z:+.0f})'
        for n in res.changed) or 'nothing'))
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
    rows = [b for b in res.bands if b['n_lines'] > 0]
    out.append('seat level error by 1/3-octave band (measured / model, dB; '
               '( ) not judged: coherence too low; * not explained):')
    out.append('  fc Hz   ' + ' '.join(f'{b["fc"]:7.3g}' for b in rows))

    def cell(b, key, rem):
        v = f'{b[key]:+.2f}'
        if not b.get('judged', True):
            return f'{"(" + v + ")":>7s}'
        return f'{v + ("*" if b.get(rem) else " "):>7s}'

    out.append('  before  ' + ' '.join(cell(b, 'before', 'remaining_before') for b in rows))
    out.append('  after   ' + ' '.join(cell(b, 'after', 'remaining_after') for b in rows))
    for a in res.alternatives if len(res.alternatives) > 1 else []:
        out.append(f'alternative: {", ".join(a["parameters"])}: p = {a["p"]:.2g}, largest '
                   f'band error {a["residual_db"]:.2f} dB' + (' (the data prefer it)' if
                                                              a['preferred'] else ''))
    out += [f'warning: {w}' for w in res.warnings]
    return '\n'.join(out)


def run(args) -> int:
    """Read the bags, fit, print (or write JSON), write ``--out``; return the exit code."""
    from contextlib import nullcontext  # noqa: PLC0415

    from vibtx_ros.analysis import find_bags  # noqa: PLC0415
    from vibtx_ros.dynamics.config import load_config  # noqa: PLC0415
    from vibtx_ros.outputs import SafeOutput  # noqa: PLC0415
    from vibtx_ros.settings import option  # noqa: PLC0415
    from vibtx_ros.updating.export import MARKER, write_updated_config  # noqa: PLC0415
    from vibtx_ros.updating.identify import identify_bags  # noqa: PLC0415
    from vibtx_ros.updating.spectra import SETTINGS, FitSettings  # noqa: PLC0415

    lo, hi = _band(args.band)
    values = {'band_lo_hz': lo, 'band_hi_hz': hi, 'segment_s': args.segment_s}
    SETTINGS.check(values, label=lambda n: '--band' if n.startswith('band_') else option(n))
    settings = FitSettings(**values)
    from vibtx_ros.commands import bag_config  # noqa: PLC0415

    bags = find_bags(args.bags)
    bag_config.resolve(args, bags, checked=False)
    cfg = load_config(args.config)
    names = [n.strip() for n in args.params.split(',') if n.strip()]
    # checked (and locked) before the fit, not after
    output = (SafeOutput(args.out, kind='file', inputs=[cfg['path'], *bags],
                         command='vibtx update', first_line=MARKER)
              if args.out else nullcontext())
    with output:
        bag_config.check(args, bags)
        res = identify_bags(bags, cfg, names or None, settings=settings)
        written = None
        refused = bool(args.out and res.status != 'explained' and not args.force)
        if args.out and not refused:
            notes = [f'status: {res.status}: {res.verdict}',
                     'estimates (model -> estimate, 95 % interval):']
            for p in res.parameters:
                notes.append(f'  {p.name}: ' + (
                    f'{p.model:.6g} -> {p.estimate:.6g} {p.unit} (x{p.ratio:.3f}, '
                    f'x{p.ci95[0] / p.model:.3f}..x{p.ci95[1] / p.model:.3f})'
                    + (' changed' if p.changed else '') if p.identifiable else
                    f'not identifiable ({p.reason})'))
            notes.append('explanation: ' + (', '.join(res.explanation) or 'none (no change)'))
            values = res.explanation_values
            if not values:  # --force without an explanation: the fit of every estimate
                values = {p.name: p.estimate for p in res.parameters if p.identifiable}
            write_updated_config(output.path, cfg, values,
                                 bags=[printable(b) for b in bags], notes=notes)
            output.commit()
            written = output.target
    if args.json:
        d = res.to_dict()
        d['config'] = cfg['path']
        d['out'] = str(written) if written else None
        print(dumps(d, indent=None))
    else:
        print(format_result(res, cfg['name']))
        if written:
            print(f'updated config: {printable(written)}')
    if refused:
        import sys  # noqa: PLC0415

        print(f'vibtx update: error: --out {printable(args.out)} not written: the status is '
              f'{res.status!r}, not explained; --force writes the best fit anyway',
              file=sys.stderr)
        return 2
    return 0
