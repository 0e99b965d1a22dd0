# SPDX-License-Identifier: Apache-2.0
"""
``vibtx figures --out DIR``: recompute the paper's Figures 5-10.

Writes ``fig5.png`` .. ``fig10.png`` and ``figures.json`` (peak frequencies of
every curve) into DIR; see :mod:`vibtx_ros.jobs.paper_figures`.
"""

from __future__ import annotations

from vibtx_ros.commands import help_text
from vibtx_ros.errors import ConfigError

__all__ = ['register', 'run']


def register(sub) -> None:
    """Add the ``figures`` parser."""
    p = sub.add_parser('figures', help="recompute the paper's Figures 5-10 (PNG + JSON)",
                       description=help_text(__doc__, 1))
    p.add_argument('--out', required=True, metavar='DIR',
                   help='output folder: new, empty or an earlier vibtx figures folder')
    p.add_argument('--n', type=int, default=1200, help='points per curve')
    p.set_defaults(func=run)


def run(args) -> int:
    """Run ``vibtx figures``."""
    from vibtx_ros.jobs.paper_figures import (  # noqa: PLC0415 -- start-up: jobs.paper_figures
        make_figures)
    from vibtx_ros.files.outputs import SafeOutput  # noqa: PLC0415 -- start-up: numpy
    from vibtx_ros.resources import config_path  # noqa: PLC0415 -- start-up: resources

    if args.n < 10:
        raise ConfigError(f'--n: {args.n!r} must be >= 10')
    inputs = [config_path(f'{n}.yaml').resolve()
              for n in ('tractor', 'rear_mounted', 'front_mounted', 'trailed')]
    with SafeOutput(args.out, inputs=inputs, command='vibtx figures') as output:
        summary = make_figures(output.path, n_freq=args.n)
        output.commit()
    for fig in summary.values():
        print(f'{args.out}/{fig["file"]}: {fig["title"]}')
    print(f'{args.out}/figures.json')
    return 0
