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
(:class:`vibtx_ros.outputs.SafeOutput`): the config, a symbolic link or a file that
``vibtx export-uff`` did not write is refused before any work, and an earlier export
is replaced only by a whole new one.
"""

from __future__ import annotations

from vibtx_ros.commands import bag_config, help_text
from vibtx_ros.commands.frf import add_frequency_options, frequency_lines

__all__ = ['SIGNATURE', 'export', 'interface_dofs', 'register', 'run']


def register(sub) -> None:
    """Add the ``export-uff`` parser."""
    p = sub.add_parser('export-uff', help="write a substructure's receptance as UFF 58",
                       description=help_text(__doc__, 1))
    bag_config.add_config(p)
    p.add_argument('--substructure', required=True, help='substructure name')
    p.add_argument('--out', required=True, metavar='FILE.uff', help='output .uff file')
    add_frequency_options(p, fmax=250.0)
    p.set_defaults(func=run)


def interface_dofs(cfg: dict, sub) -> list[str]:
    """Boundary DoFs of ``sub``, its DoFs named by couplings, inputs and output, its prescribed."""
    refs = [d for pair in cfg['couplings'] for d in pair]
    refs += [ch['dof'] for inp in cfg['inputs'] for ch in inp['channels']]
    refs.append(cfg['output']['dof'])
    refs += list(sub.prescribed)
    own = set(sub.dofs)
    return list(dict.fromkeys(list(sub.boundary) + [d for d in refs if d in own]))


#: Bytes near the start of every file we write (the ID line of its first dataset).
SIGNATURE = b'vibtx_ros FRF kind='


def export(config: str, substructure: str, out: str, fmin: float = 0.1, fmax: float = 250.0,
           n: int = 2000, full: bool = False):
    """
    Compute and write the receptance of one substructure.

    ``out`` is written as it is: :func:`run` passes the temporary file of a
    :class:`vibtx_ros.outputs.SafeOutput`.

    Returns
    -------
    FRF
        The data written.

    Raises
    ------
    ConfigError
        For an unknown substructure or bad frequency range.
    """
    from vibtx_ros.dynamics.config import load_config, load_substructures  # noqa: PLC0415
    from vibtx_ros.dynamics.frf import receptance  # noqa: PLC0415
    from vibtx_ros.dynamics.uff import write_uff58  # noqa: PLC0415
    from vibtx_ros.errors import ConfigError  # noqa: PLC0415

    f = frequency_lines(fmin, fmax, n)
    cfg = load_config(config)
    subs = load_substructures(cfg, reduce=not full)
    if substructure not in subs:
        raise ConfigError(f'--substructure: {substructure!r} is not one of {list(subs)} '
                          f'({cfg["path"]})')
    sub = subs[substructure]
    dofs = interface_dofs(cfg, sub)
    if not dofs:
        raise ConfigError(f'--substructure {substructure!r}: no interface DoFs to export')
    from vibtx_ros.budget import check_memory  # noqa: PLC0415

    # the receptance (complex, n x dofs x dofs), its UFF datasets (about as much again,
    # as text and doubles) and one batched solve of the substructure per line
    n_sub = len(sub.dofs)
    check_memory(len(f) * (16.0 * 4 * len(dofs) ** 2 + 16.0 * n_sub * (n_sub + len(dofs))),
                 f'--n {len(f)} lines for {len(dofs)} x {len(dofs)} DoFs of {substructure}',
                 'ask for fewer frequency lines (--n)')
    H = receptance(sub, f, dofs, dofs)
    write_uff58(out, H)
    return H


def run(args) -> int:
    """Run ``vibtx export-uff``."""
    from vibtx_ros.outputs import SafeOutput  # noqa: PLC0415
    from vibtx_ros.resources import config_path  # noqa: PLC0415

    with SafeOutput(args.out, kind='file', inputs=[config_path(args.config).resolve()],
                    command='vibtx export-uff', signature=SIGNATURE,
                    suffixes=('.uff', '.unv')) as output:
        H = export(args.config, args.substructure, output.path, args.fmin, args.fmax, args.n,
                   args.full)
        output.commit()
    print(f'{args.out}: receptance {len(H.outputs)} x {len(H.inputs)} DoFs, {len(H.f_hz)} '
          f'lines {H.f_hz[0]:g}-{H.f_hz[-1]:g} Hz')
    return 0
