# SPDX-License-Identifier: Apache-2.0
"""
``vibtx modes CONFIG [--fmax HZ] [--json]``: natural frequencies and damping of a model.

The coupled model of CONFIG (a config name such as ``rear_mounted`` or a path),
Craig-Bampton reduced as the config says (``--full``: unreduced FE), with its
wheel contact points held. Frequencies are the undamped natural frequencies
``|lambda| / 2 pi`` (Hz) of the damped state-space roots and ``zeta`` the
damping ratios; ``--json`` prints ``{"modes": [{"f_hz": .., "zeta": ..}, ...]}``
in ascending frequency. A model with measured or exported FRF parts has no
matrices to take them from: that is refused in one line (exit 2).
"""

from __future__ import annotations

from vibtx_ros.commands import bag_config, help_text
from vibtx_ros.errors import ConfigError
from vibtx_ros.jobs.natural_modes import natural_modes
from vibtx_ros.files.jsonio import dumps

__all__ = ['register', 'run']


def register(sub) -> None:
    """Add the ``modes`` parser."""
    p = sub.add_parser('modes', help='natural frequencies and damping ratios of a model',
                       description=help_text(__doc__, 1))
    bag_config.add_config(p)
    p.add_argument('--fmax', type=float, default=None, help='highest frequency listed, Hz')
    p.add_argument('--full', action='store_true', help='unreduced FE substructures')
    p.add_argument('--json', action='store_true', help='print JSON')
    p.set_defaults(func=run)


def run(args) -> int:
    """Run ``vibtx modes``."""
    if args.fmax is not None and not args.fmax > 0:
        raise ConfigError(f'--fmax: {args.fmax!r} must be > 0 Hz')
    res = natural_modes(args.config, args.fmax, args.full)
    if args.json:
        print(dumps({'modes': [m.to_dict() for m in res]}, indent=None))
        return 0
    print(f'{"mode":>4}  {"f (Hz)":>10}  {"zeta":>7}')
    for k, m in enumerate(res, 1):
        print(f'{k:>4}  {m.f_hz:>10.4f}  {m.zeta:>7.4f}')
    return 0
