"""
FRFs of a coupled model between DoFs or channels given by name.

Names may be input channel names (``'front_wheel'``, ``'hitch:wrench.force.z'``),
the output name (``'seat'``), independent DoFs of the coupled system, or
dependent DoFs (the tractor's ``'tractor.P.z'``, the implement's
``'rear_machine.E.z'``), which are linear combinations of independent ones
(``system.meta['constraint']``): a response there is :math:`t_o^T x`, a unit
force there is the generalized force :math:`t_i`. Axis order of the
underlying solvers is ``(n_freq, n_out, n_in)``; these helpers return one
``(n_freq,)`` complex curve in SI units.
"""

from __future__ import annotations

import numpy as np

from vibtx_ros.dynamics.frf import (
    KINDS,
    displacement_transmissibility,
    force_transmissibility,
    receptance,
)
from vibtx_ros.dynamics.model import CoupledModel
from vibtx_ros.dynamics.models.common import constraint_rows
from vibtx_ros.errors import ModelError

__all__ = ['UNITS', 'default_kind', 'model_frf', 'resolve']

#: Unit of each FRF kind for translational DoFs (rotations: rad and N m).
UNITS = {'receptance': 'm/N', 'mobility': '(m/s)/N', 'inertance': '(m/s^2)/N',
         'transmissibility': '-', 'force-transmissibility': '-'}


def resolve(model: CoupledModel, name: str) -> str:
    """
    Return the DoF a channel, output or DoF name refers to.

    Raises
    ------
    ModelError
        If ``name`` is neither a channel, the output, nor a (dependent) DoF.
    """
    if name == model.output.name:
        return model.output.dof
    try:
        return model.channel(name).dof
    except ModelError:
        pass
    names, _ = constraint_rows(model.system)
    if name in model.system.dofs or name in names:
        return name
    raise ModelError(f'model {model.name!r}: {name!r} is not a channel '
                     f'{[c.name for c in model.channels]}, the output '
                     f'{model.output.name!r} or a DoF (see `vibtx dofs`)')


def _row(model: CoupledModel, dof: str) -> dict[str, float]:
    """Independent DoFs and coefficients of a (dependent) DoF."""
    if dof in model.system.dofs:
        return {dof: 1.0}
    names, T = constraint_rows(model.system)
    r = T[list(names).index(dof)].toarray().ravel()
    return {model.system.dofs[k]: float(v) for k, v in enumerate(r) if abs(v) > 1e-14}


def default_kind(model: CoupledModel, input_dof: str) -> str:
    """Transmissibility for a ground (prescribed) input, inertance for a force input."""
    return 'transmissibility' if input_dof in model.grounded else 'inertance'


def model_frf(model: CoupledModel, output: str, input: str, kind: str | None,  # noqa: A002
              f_hz) -> tuple[np.ndarray, str]:
    """
    One FRF of the coupled model.

    Parameters
    ----------
    model : CoupledModel
        Loaded model.
    output, input : str
        Channel, output or DoF names (:func:`resolve`).
    kind : str or None
        One of :data:`~vibtx_ros.dynamics.frf.KINDS`; None picks
        :func:`default_kind`. ``force-transmissibility`` blocks ``output``
        and reports the force it transmits per unit force at ``input``.
    f_hz : array_like
        Frequencies, Hz.

    Returns
    -------
    values : numpy.ndarray of complex
        ``(n_freq,)``.
    unit : str
        Unit of the values (translational DoFs; rad and N m for rotations).

    Raises
    ------
    ModelError
        For unknown names or an input/kind mismatch (a ground input needs
        ``transmissibility``, a force input the other kinds).
    """
    out, inp = resolve(model, output), resolve(model, input)
    kind = default_kind(model, inp) if kind is None else kind
    if kind not in KINDS:
        raise ModelError(f'FRF kind {kind!r} is not one of {KINDS}')
    f = np.asarray(f_hz, dtype=float).ravel()
    grounded = tuple(model.grounded)
    ro = _row(model, out)
    if kind == 'transmissibility':
        if inp not in grounded:
            raise ModelError(f'transmissibility needs a prescribed ground input; {inp!r} is '
                             f'free (ground DoFs: {list(grounded)})')
        others = tuple(g for g in grounded if g != inp)
        T = displacement_transmissibility(model.system, f, list(ro), inp, grounded=others)
        return sum(c * T.get(d, inp) for d, c in ro.items()), UNITS[kind]
    if inp in grounded:
        raise ModelError(f'{inp!r} is a prescribed ground DoF: use --kind transmissibility')
    ri = _row(model, inp)
    if kind == 'force-transmissibility':
        if out not in model.system.dofs:
            raise ModelError(f'force-transmissibility blocks the output DoF; {out!r} is '
                             f'dependent: block an independent DoF')
        T = force_transmissibility(model.system, f, out, list(ri), grounded=grounded)
        return sum(c * T.get(out, d) for d, c in ri.items()), UNITS[kind]
    H = receptance(model.system, f, list(ro), list(ri), grounded=grounded).convert(kind)
    val = sum(co * ci * H.get(do, di) for do, co in ro.items() for di, ci in ri.items())
    return val, UNITS[kind]
