# SPDX-License-Identifier: Apache-2.0
"""
``vibtx whatif BAG --config CONFIG [--compare OTHER.yaml] [--set NAME=VALUE]``: what if.

Replays the bag's measured ground inputs (and the hitch forces, where a
configuration has the same input) through the bag's own config and each other
configuration (:func:`vibtx_ros.updating.whatif.replay`) and prints the seat's
ISO 2631-1 a_w, A(8), VDV, VDV(8) and MTVV per configuration, with the change of
A(8) and VDV(8) against the bag's own config. Each ``--set`` is one
configuration: CONFIG with ``NAME=VALUE[,NAME=VALUE...]`` applied (VALUE an SI
value, ``x1.3`` or ``+30%``). ``--plot`` draws the seat PSDs and exposures. A
configuration whose ground inputs the bag does not hold is refused (exit 2). The line
after the first says ``replay complete``, or ``replay partial: <why>`` when dead
stretches left out or data dropped reach 10 % of the drive (as ``vibtx analyze``):
exit 3.

The use-case is :func:`vibtx_ros.jobs.whatif_replay.replay_bag`; this module parses the
options, calls it and formats its result.
"""

from __future__ import annotations

import math

from vibtx_ros.analysis.drops import exit_code
from vibtx_ros.commands import bag_config, help_text
from vibtx_ros.jobs.whatif_replay import WhatifRun, replay_bag
from vibtx_ros.files.jsonio import dumps
from vibtx_ros.settings import Table
from vibtx_ros.signal.iso2631 import EXPOSURE_S

__all__ = ['format_replay', 'register', 'replay_words', 'run']

OPTIONS = Table('vibtx whatif', [EXPOSURE_S])
"""The settings ``vibtx whatif`` takes as options."""


def register(sub) -> None:
    """Add the ``whatif`` parser."""
    p = sub.add_parser('whatif', help='replay a drive through other machine configurations',
                       description=help_text(__doc__, 1))
    p.add_argument('bag', metavar='BAG', help='rosbag2 bag (folder or file)')
    bag_config.add_options(p, what="the bag's model config ('rear_mounted')")
    p.add_argument('--compare', nargs='+', default=[], metavar='OTHER.yaml',
                   help='other model configs to replay the drive through')
    p.add_argument('--set', action='append', default=[], metavar='NAME=VALUE[,...]',
                   help='one configuration: CONFIG with these values (repeatable)')
    p.add_argument('--json', action='store_true', help='print one JSON object')
    p.add_argument('--plot', metavar='FILE.png', help='seat PSD and exposure per configuration')
    OPTIONS.add_options(p)
    p.set_defaults(func=run)


def _pct(a: float, b: float) -> str:
    return f'{100 * (a / b - 1):+.1f} %' if b > 0 and math.isfinite(a / b) else '-'


def format_replay(res) -> str:
    """
    Format the human-readable what-if table.

    Parameters
    ----------
    res : ReplayResult
        The replay.

    Returns
    -------
    str
        Lines of text.
    """
    w = max([len('measured')] + [len(r['label']) for r in res.rows])
    out = [f'bag {res.bag}: exposure over the {res.compared_s:.1f} s replayed (valid inputs '
           'and seat, after the settle time: every configuration over the same stretch)',
           replay_words(res),
           f'{"seat":{w}s}  {"a_w":>7s}  {"A(8)":>7s}  {"VDV":>7s}  {"VDV(8)":>7s}  '
           f'{"MTVV":>7s}  (m/s^2, m/s^1.75)']

    def line(label, d, extra=''):
        if d.get('no_measurement'):      # a dead seat: no row of zeros
            return f'{label:{w}s}  no measurement ({d["no_measurement"]})'
        return (f'{label:{w}s}  {d["a_w"]:7.3f}  {d["a8"]:7.3f}  {d["vdv"]:7.3f}  '
                f'{d["vdv8"]:7.3f}  {d["mtvv"]:7.3f}{extra}')
    out.append(line('measured', res.measured))
    ref = res.rows[0]
    for r in res.rows:
        extra = '' if r is ref else (f'  A(8) {_pct(r["a8"], ref["a8"])}, '
                                     f'VDV(8) {_pct(r["vdv8"], ref["vdv8"])}')
        out.append(line(r['label'], r, extra))
    for r in res.rows[1:]:
        out.append(f'{r["label"]}: A(8) {ref["a8"]:.3f} -> {r["a8"]:.3f} m/s^2, VDV(8) '
                   f'{ref["vdv8"]:.2f} -> {r["vdv8"]:.2f} m/s^1.75')
        out += [f'  note: {n}' for n in r['notes']]
    out += _axes_lines(res)
    out += [f'warning: {x}' for x in res.warnings]
    return '\n'.join(out)


def replay_words(res) -> str:
    """
    Say whether the replay is of the whole record: ``replay complete`` or ``replay partial``.

    Parameters
    ----------
    res : ReplayResult
        The replay (its ``status`` and ``reason``; none: complete).

    Returns
    -------
    str
        ``'replay complete'``, or ``'replay partial: <why>'``.
    """
    if getattr(res, 'status', 'ok') == 'ok':
        return 'replay complete'
    return f'replay {res.status}: {res.reason}'


def _axes_lines(res) -> list[str]:
    """One line per configuration: its predicted deciding axis, A(8), a_v and SEAT %."""
    out = []
    for r in res.rows:
        a = r.get('axes') or {}
        if not a.get('deciding_axis'):
            continue
        pct = (f'{a["seat_pct"]:.0f} % (VDV {a["seat_vdv_pct"]:.0f} %)'
               if a.get('seat_pct') is not None else 'n/a (no floor output)')
        aw = ', '.join(f'{ax} {v:.3f}' for ax, v in a['a_w'].items())
        out.append(f'{r["label"]}: predicted axes: deciding axis {a["deciding_axis"]} '
                   f'({a["deciding_metric"]}), A(8) {a["a8"]:.3f} m/s^2 ({a["a8_axis"]}), '
                   f'a_v {a["a_v"]:.3f} m/s^2, a_w {aw} m/s^2; SEAT % {pct}')
    return out


def run(args) -> int:
    """Replay, print (or JSON), plot; return the exit code."""
    exposure_s = OPTIONS.from_args(args)['exposure_s']
    bag_config.resolve(args, [args.bag], checked=False)
    done = replay_bag(args.bag, args.config, compare=args.compare, settings=args.set,
                      exposure_s=exposure_s, plot=args.plot,
                      check_inputs=lambda cfg: bag_config.check(args, [args.bag], cfg))
    _print(done, args)
    return exit_code(done.result)   # the analysis' mapping: ok 0, partial 3


def _print(done: WhatifRun, args) -> None:
    if args.json:
        print(dumps(done.to_dict(), indent=None))
        return
    print(format_replay(done.result))
    if done.plot:
        print(f'plot: {args.plot}')
