# SPDX-License-Identifier: Apache-2.0
"""
``vibtx export-uff CONFIG --substructure NAME --out FILE.uff``: a substructure's receptance.

Writes the receptance matrix (m/N, rad/N m ...) of one substructure of
CONFIG, uncoupled, at its interface DoFs: the Craig-Bampton boundary of an
FE substructure (coupling node and implement CoG) plus every DoF of it that
the config's couplings, inputs or output name, as binary UFF 58. Its
prescribed ground DoFs (a trailer's wheel contact ``zT``) are exported free,
so that the file can be driven there. Such a file can replace the
substructure in a config (``type: frf``, with ``prescribed`` naming those
DoFs), coupled by LM-FBS.

``--out`` is written aside and renamed into place when complete
(:class:`vibtx_ros.files.outputs.SafeOutput`): the config, a symbolic link or a file that
``vibtx export-uff`` did not write is refused before any work, and an earlier export
is replaced only by a whole new one. The use-case is
:func:`vibtx_ros.jobs.receptance_export.export_receptance`.
"""

from __future__ import annotations

from vibtx_ros.commands import bag_config, help_text
from vibtx_ros.commands.frf import add_frequency_options, frequency_lines
from vibtx_ros.jobs.receptance_export import export_receptance

__all__ = ['register', 'run']


def register(sub) -> None:
    """Add the ``export-uff`` parser."""
    p = sub.add_parser('export-uff', help="write a substructure's receptance as UFF 58",
                       description=help_text(__doc__, 1))
    bag_config.add_config(p)
    p.add_argument('--substructure', required=True, help='substructure name')
    p.add_argument('--out', required=True, metavar='FILE.uff', help='output .uff file')
    add_frequency_options(p, fmax=250.0)
    p.set_defaults(func=run)


def run(args) -> int:
    """Run ``vibtx export-uff``."""
    f_hz = frequency_lines(args.fmin, args.fmax, args.n)
    H = export_receptance(args.config, args.substructure, args.out, f_hz, args.full)
    print(f'{args.out}: receptance {len(H.outputs)} x {len(H.inputs)} DoFs, {len(H.f_hz)} '
          f'lines {H.f_hz[0]:g}-{H.f_hz[-1]:g} Hz')
    return 0
