# SPDX-License-Identifier: Apache-2.0
"""
The ``vibtx export-uff`` use-case: one substructure's receptance, written as UFF 58.

:func:`export_receptance` checks and locks the output file before any work
(:class:`~vibtx_ros.files.outputs.SafeOutput`), loads the config's substructures, refuses an
export that would not fit in memory, computes the receptance at the substructure's
interface DoFs (:func:`interface_dofs`) and writes it
(:func:`~vibtx_ros.dynamics.uff.write_uff58`). It returns the engine's
:class:`~vibtx_ros.dynamics.frf.FRF`: the data written.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from vibtx_ros.budget import check_memory
from vibtx_ros.dynamics.config import load_config, load_substructures
from vibtx_ros.dynamics.frf import FRF, receptance
from vibtx_ros.dynamics.uff import write_uff58
from vibtx_ros.errors import ConfigError
from vibtx_ros.files.outputs import SafeOutput
from vibtx_ros.resources import config_path

__all__ = ['COMMAND', 'SIGNATURE', 'export_receptance', 'interface_dofs', 'write_receptance']

COMMAND = 'vibtx export-uff'
"""The writer named in the refusals of :class:`~vibtx_ros.files.outputs.SafeOutput`."""

#: Bytes near the start of every file we write (the ID line of its first dataset).
SIGNATURE = b'vibtx_ros FRF kind='


def interface_dofs(cfg: dict, sub) -> list[str]:
    """Boundary DoFs of ``sub``, its DoFs named by couplings, inputs and output, its prescribed."""
    refs = [d for pair in cfg['couplings'] for d in pair]
    refs += [ch['dof'] for inp in cfg['inputs'] for ch in inp['channels']]
    refs.append(cfg['output']['dof'])
    refs += list(sub.prescribed)
    own = set(sub.dofs)
    return list(dict.fromkeys(list(sub.boundary) + [d for d in refs if d in own]))


def _check_memory(n_lines: int, n_sub: int, n_dofs: int, substructure: str) -> None:
    """Refuse an export that would not fit in memory, before any allocation."""
    # the receptance (complex, n x dofs x dofs), its UFF datasets (about as much again,
    # as text and doubles) and one batched solve of the substructure per line
    check_memory(n_lines * (16.0 * 4 * n_dofs ** 2 + 16.0 * n_sub * (n_sub + n_dofs)),
                 f'--n {n_lines} lines for {n_dofs} x {n_dofs} DoFs of {substructure}',
                 'ask for fewer frequency lines (--n)')


def write_receptance(config: str | Path, substructure: str, out: str | Path,
                     f_hz: np.ndarray, full: bool = False) -> FRF:
    """
    Compute the receptance of one substructure and write it to ``out`` as it is.

    Parameters
    ----------
    config : str or pathlib.Path
        The model config (name or path).
    substructure : str
        The substructure's name.
    out : str or pathlib.Path
        The file to write (:func:`export_receptance` passes a temporary file).
    f_hz : numpy.ndarray
        The frequency lines, Hz.
    full : bool
        Unreduced FE substructures.

    Returns
    -------
    FRF
        The data written.

    Raises
    ------
    ConfigError
        For an unknown substructure or one with no interface DoFs.
    """
    cfg = load_config(config)
    subs = load_substructures(cfg, reduce=not full)
    if substructure not in subs:
        raise ConfigError(f'--substructure: {substructure!r} is not one of {list(subs)} '
                          f'({cfg["path"]})')
    sub = subs[substructure]
    dofs = interface_dofs(cfg, sub)
    if not dofs:
        raise ConfigError(f'--substructure {substructure!r}: no interface DoFs to export')
    _check_memory(len(f_hz), len(sub.dofs), len(dofs), substructure)
    H = receptance(sub, f_hz, dofs, dofs)
    write_uff58(out, H)
    return H


def export_receptance(config: str | Path, substructure: str, out: str | Path,
                      f_hz: np.ndarray, full: bool = False) -> FRF:
    """
    Write the receptance of one substructure to ``out`` whole (checked and locked first).

    Parameters
    ----------
    config, substructure, f_hz, full
        As :func:`write_receptance`.
    out : str or pathlib.Path
        The ``.uff`` (or ``.unv``) file: new, or an earlier export of ours.

    Returns
    -------
    FRF
        The data written.
    """
    with SafeOutput(out, kind='file', inputs=[config_path(config).resolve()], command=COMMAND,
                    signature=SIGNATURE, suffixes=('.uff', '.unv')) as output:
        H = write_receptance(config, substructure, output.path, f_hz, full)
        output.commit()
    return H
