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
from vibtx_ros.jsonio import dumps

__all__ = ['modes', 'register', 'run']


def register(sub) -> None:
    """Add the ``modes`` parser."""
    p = sub.add_parser('modes', help='natural frequencies and damping ratios of a model',
                       description=help_text(__doc__, 1))
    bag_config.add_config(p)
    p.add_argument('--fmax', type=float, default=None, help='highest frequency listed, Hz')
    p.add_argument('--full', action='store_true', help='unreduced FE substructures')
    p.add_argument('--json', action='store_true', help='print JSON')
    p.set_defaults(func=run)


def modes(config: str, fmax: float | None = None, full: bool = False) -> list[dict]:
    """
    Natural frequencies (Hz) and damping ratios of a config's coupled model.

    Parameters
    ----------
    config : str
        Config name or path.
    fmax : float, optional
        Keep modes up to this frequency, Hz.
    full : bool
        Unreduced FE substructures.

    Returns
    -------
    list of dict
        ``{'f_hz', 'zeta'}`` in ascending frequency.
    """
    from vibtx_ros.dynamics.config import load_model  # noqa: PLC0415

    f, zeta = load_model(config, reduce=not full).modes()
    return [{'f_hz': float(fk), 'zeta': float(zk)} for fk, zk in zip(f, zeta, strict=True)
            if fmax is None or fk <= fmax]


def run(args) -> int:
    """Run ``vibtx modes``."""
    if args.fmax is not None and not args.fmax > 0:
        from vibtx_ros.errors import ConfigError  # noqa: PLC0415
        raise ConfigError(f'--fmax: {args.fmax!r} must be > 0 Hz')
    res = modes(args.config, args.fmax, args.full)
    if args.json:
        print(dumps({'modes': res}, indent=None))
        return 0
    print(f'{"mode":>4}  {"f (Hz)":>10}  {"zeta":>7}')
    for k, m in enumerate(res, 1):
        print(f'{k:>4}  {m["f_hz"]:>10.4f}  {m["zeta"]:>7.4f}')
    return 0
