# SPDX-License-Identifier: Apache-2.0
"""
FRFs of a matrix system between named DoFs, dependent DoFs included.

Names may be independent DoFs of the coupled system or dependent DoFs (the
tractor's ``'tractor.P.z'``, the implement's ``'rear_machine.E.z'``), which
are linear combinations of independent ones (the system's ``constraint``): a
response there is :math:`t_o^T x`, a unit force there is the generalized force
:math:`t_i`. :meth:`vibtx_ros.dynamics.model.MatrixModel.frf` uses this for
every FRF that is not a channel to the output (those go through
``frf_to_output``). Returns one ``(n_freq,)`` complex curve in SI units.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from vibtx_ros.dynamics.frf import (
    displacement_transmissibility,
    force_transmissibility,
    receptance,
)
from vibtx_ros.dynamics.system import Substructure, dof_row
from vibtx_ros.errors import ModelError

__all__ = ['matrix_frf']


def matrix_frf(system: Substructure, grounded: Sequence[str], out: str, inp: str, kind: str,
               f: np.ndarray) -> np.ndarray:
    """
    One FRF of a system with prescribed DoFs, between (dependent) DoFs.

    Parameters
    ----------
    system : Substructure
        The system, prescribed DoFs included.
    grounded : sequence of str
        Prescribed DoFs (held, or the driven one for a transmissibility).
    out, inp : str
        Output and input DoFs (independent or dependent).
    kind : str
        ``receptance``, ``mobility``, ``inertance``, ``transmissibility``
        (``inp`` prescribed) or ``force-transmissibility`` (``out`` blocked).
    f : numpy.ndarray
        Frequencies, Hz.

    Returns
    -------
    numpy.ndarray of complex
        ``(n_freq,)``.

    Raises
    ------
    ModelError
        For a dependent DoF blocked for a force transmissibility.
    """
    grounded = tuple(grounded)
    ro = dof_row(system, out)
    if kind == 'transmissibility':
        others = tuple(g for g in grounded if g != inp)
        T = displacement_transmissibility(system, f, list(ro), inp, grounded=others)
        return sum(c * T.get(d, inp) for d, c in ro.items())
    ri = dof_row(system, inp)
    if kind == 'force-transmissibility':
        if out not in system.dofs:
            raise ModelError(f'force-transmissibility blocks the output DoF; {out!r} is '
                             f'dependent: block an independent DoF')
        T = force_transmissibility(system, f, out, list(ri), grounded=grounded)
        return sum(c * T.get(out, d) for d, c in ri.items())
    H = receptance(system, f, list(ro), list(ri), grounded=grounded).convert(kind)
    return sum(co * ci * H.get(do, di) for do, co in ro.items() for di, ci in ri.items())
