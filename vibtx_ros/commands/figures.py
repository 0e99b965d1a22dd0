"""
``vibtx figures --out DIR``: recompute the paper's Figures 5-10.

Writes ``fig5.png`` .. ``fig10.png`` and ``figures.json`` (peak frequencies of
every curve) into DIR; see :mod:`vibtx_ros.figures`.
"""

from __future__ import annotations

__all__ = ['register', 'run']


def register(sub) -> None:
    """Add the ``figures`` parser."""
    p = sub.add_parser('figures', help="recompute the paper's Figures 5-10 (PNG + JSON)",
                       description=__doc__.split('\n\n')[1])
    p.add_argument('--out', required=True, help='output directory')
    p.add_argument('--n', type=int, default=1200, help='points per curve')
    p.set_defaults(func=run)


def run(args) -> int:
    """Run ``vibtx figures``."""
    from vibtx_ros.errors import ConfigError  # noqa: PLC0415
    from vibtx_ros.figures import make_figures  # noqa: PLC0415

    if args.n < 10:
        raise ConfigError(f'--n: {args.n!r} must be >= 10')
    summary = make_figures(args.out, n_freq=args.n)
    for fig in summary.values():
        print(f'{args.out}/{fig["file"]}: {fig["title"]}')
    print(f'{args.out}/figures.json')
    return 0
