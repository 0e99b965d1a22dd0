# SPDX-License-Identifier: Apache-2.0
r"""
Frequency response functions of named-DoF systems.

Axis order everywhere: ``data[k, o, i]`` is the response at ``outputs[o]``
to the input ``inputs[i]`` at ``f_hz[k]`` (Hz). With the dynamic stiffness

.. math:: D(\omega) = -\omega^2 M + j\omega C + K

split into free ``f`` and grounded (prescribed, here zero unless said
otherwise) DoFs, the functions below evaluate

* receptance :math:`H = D_{ff}^{-1}` (m/N), mobility :math:`j\omega H`
  (m/s/N), inertance :math:`-\omega^2 H` (m/s^2/N);
* displacement transmissibility (paper §2.3) :math:`T^d_{ij} = x_i/x_j`
  with DoF ``j`` prescribed and no force on the others:
  :math:`x_f = -D_{ff}^{-1} D_{fj}\,x_j`;
* force transmissibility :math:`T^F_{ij} = F_i/F_j` with DoF ``i``
  blocked, ``F_j`` applied and :math:`F_i = -D_{if}\,x_f` the force the
  structure transmits into the blocking support.

Two evaluation methods give the same numbers: a batched direct solve, and
modal superposition of the first-order (state-space) eigenvectors,
computed once by :class:`~vibtx_ros.dynamics.state_space.StateSpace`,

.. math::

    \begin{bmatrix}0 & I\\ -M^{-1}K & -M^{-1}C\end{bmatrix} = V\Lambda V^{-1},
    \qquad H(\omega) = \sum_r \frac{V_{o r}\,(V^{-1}B)_{r i}}{j\omega - \lambda_r},

exact for any (non-proportional) damping; it costs
:math:`O(n_{freq}\,n_{modes}\,n_{out}\,n_{in})` after one :math:`O(n^3)`
eigen-decomposition, and is checked against a direct solve (falling back to
the direct solve if the eigenvectors are ill-conditioned).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from vibtx_ros.dynamics.state_space import StateSpace
from vibtx_ros.dynamics.system import Substructure
from vibtx_ros.errors import ModelError

__all__ = [
    'FRF',
    'KINDS',
    'displacement_transmissibility',
    'force_transmissibility',
    'receptance',
]

KINDS = ('receptance', 'mobility', 'inertance', 'transmissibility', 'force-transmissibility')
_ORDER = {'receptance': 0, 'mobility': 1, 'inertance': 2}


@dataclass(frozen=True)
class FRF:
    """
    Frequency response data with named outputs and inputs.

    Parameters
    ----------
    f_hz : numpy.ndarray
        Frequencies, Hz, ``(n_freq,)``.
    data : numpy.ndarray of complex
        ``(n_freq, n_out, n_in)``, SI units of ``kind``.
    outputs, inputs : tuple of str
        DoF names along axes 1 and 2.
    kind : str
        One of :data:`KINDS`.
    meta : dict
        Extras (method used, grounded DoFs, ...).
    """

    f_hz: np.ndarray
    data: np.ndarray
    outputs: tuple[str, ...]
    inputs: tuple[str, ...]
    kind: str = 'receptance'
    meta: dict = field(default_factory=dict, compare=False)

    def __post_init__(self):
        f = np.asarray(self.f_hz, dtype=float).ravel()
        d = np.asarray(self.data, dtype=complex)
        object.__setattr__(self, 'f_hz', f)
        object.__setattr__(self, 'data', d)
        object.__setattr__(self, 'outputs', tuple(self.outputs))
        object.__setattr__(self, 'inputs', tuple(self.inputs))
        expect = (len(f), len(self.outputs), len(self.inputs))
        if d.shape != expect:
            raise ModelError(f'FRF data shape {d.shape} != (n_freq, n_out, n_in) {expect}')
        if self.kind not in KINDS:
            raise ModelError(f'FRF kind {self.kind!r} is not one of {KINDS}')

    def convert(self, kind: str) -> FRF:
        r"""
        Convert between receptance, mobility and inertance.

        .. math:: Y = j\omega H,\qquad A = (j\omega)^2 H = -\omega^2 H

        Raises
        ------
        ModelError
            For transmissibilities or an unknown kind.
        """
        if self.kind not in _ORDER or kind not in _ORDER:
            raise ModelError(f'cannot convert FRF of kind {self.kind!r} to {kind!r}; '
                             f'only {tuple(_ORDER)} convert')
        p = _ORDER[kind] - _ORDER[self.kind]
        jw = 1j * 2 * np.pi * self.f_hz
        with np.errstate(divide='ignore', invalid='ignore'):
            data = self.data * (jw ** p)[:, None, None]
        return FRF(self.f_hz, data, self.outputs, self.inputs, kind, dict(self.meta))

    def to_receptance(self) -> FRF:
        """Return the receptance (m/N)."""
        return self.convert('receptance')

    def to_mobility(self) -> FRF:
        """Return the mobility (m/s per N)."""
        return self.convert('mobility')

    def to_inertance(self) -> FRF:
        """Return the inertance (m/s^2 per N)."""
        return self.convert('inertance')

    def select(self, outputs: Sequence[str] | None = None,
               inputs: Sequence[str] | None = None) -> FRF:
        """Return the sub-matrix for the given output and input names."""
        o = _positions(self.outputs, outputs, 'output')
        i = _positions(self.inputs, inputs, 'input')
        return FRF(self.f_hz, self.data[:, o][:, :, i], [self.outputs[k] for k in o],
                   [self.inputs[k] for k in i], self.kind, dict(self.meta))

    def get(self, output: str, input: str) -> np.ndarray:  # noqa: A002
        """Return one FRF ``(n_freq,)`` by output and input name."""
        return self.data[:, _positions(self.outputs, [output], 'output')[0],
                         _positions(self.inputs, [input], 'input')[0]]


def _positions(names: tuple[str, ...], wanted, what: str) -> list[int]:
    if wanted is None:
        return list(range(len(names)))
    pos = {n: k for k, n in enumerate(names)}
    missing = [w for w in wanted if w not in pos]
    if missing:
        raise ModelError(f'FRF has no {what} {missing}; it has {list(names)[:8]}')
    return [pos[w] for w in wanted]


# ---------------------------------------------------------------------- public functions
def receptance(sub: Substructure, f_hz, outputs: Sequence[str] | None = None,
               inputs: Sequence[str] | None = None, grounded: Sequence[str] = (),
               method: str = 'auto') -> FRF:
    """
    Receptance ``x_out / F_in`` with the ``grounded`` DoFs held at zero.

    Parameters
    ----------
    sub : Substructure
        System (dense or sparse matrices).
    f_hz : array_like
        Frequencies, Hz.
    outputs, inputs : sequence of str, optional
        DoF names; all free DoFs by default.
    grounded : sequence of str
        DoFs fixed to zero displacement.
    method : {'auto', 'direct', 'modal'}
        ``'modal'``: state-space modal superposition (needs a non-singular
        free mass matrix); ``'direct'``: batched solves; ``'auto'``: modal
        when possible and verified, else direct.

    Returns
    -------
    FRF
        Kind ``'receptance'``, m/N (rad/N m ...); ``meta['method']``.
    """
    ss = StateSpace.of(sub, grounded)
    sysm = ss.part
    outputs = sysm.free_names if outputs is None else tuple(outputs)
    inputs = sysm.free_names if inputs is None else tuple(inputs)
    o, i = sysm.free_index(outputs), sysm.free_index(inputs)
    P0 = np.zeros((sysm.n, len(i)))
    P0[i, np.arange(len(i))] = 1.0
    f = np.asarray(f_hz, dtype=float).ravel()
    data, used = ss.solve(f, o, (P0,), method)
    return FRF(f, data, outputs, inputs, 'receptance',
               {'method': used, 'grounded': tuple(grounded)})


def displacement_transmissibility(sub: Substructure, f_hz, out_dof: str | Sequence[str],
                                  base_dof: str | Sequence[str], grounded: Sequence[str] = (),
                                  method: str = 'auto') -> FRF:
    r"""
    Displacement transmissibility :math:`T^d_{ij} = x_i / x_j` (paper §2.3).

    Each base DoF ``j`` has prescribed motion, the other base and grounded
    DoFs are held still, and no force acts on the free DoFs:

    .. math:: x_f = -D_{ff}^{-1}\,(K_{fj} + j\omega C_{fj} - \omega^2 M_{fj})\,x_j

    Ratios of displacements equal ratios of accelerations, so this is also
    the ground-acceleration-to-seat-acceleration FRF.

    Parameters
    ----------
    sub : Substructure
        System including the base DoFs.
    f_hz : array_like
        Frequencies, Hz.
    out_dof : str or sequence of str
        Response DoF(s) ``i`` (free).
    base_dof : str or sequence of str
        Prescribed DoF(s) ``j``.
    grounded : sequence of str
        Further DoFs held at zero.
    method : {'auto', 'direct', 'modal'}
        See :func:`receptance`.

    Returns
    -------
    FRF
        Kind ``'transmissibility'``, dimensionless, ``(n_freq, n_out, n_base)``.
    """
    outs, bases = _names(out_dof), _names(base_dof)
    fixed = tuple(dict.fromkeys(tuple(grounded) + bases))
    ss = StateSpace.of(sub, fixed)
    sysm = ss.part
    o = sysm.free_index(outs)
    g = sysm.fixed_index(bases)
    P = tuple(-a[:, g] for a in (sysm.Kfg, sysm.Cfg, sysm.Mfg))
    f = np.asarray(f_hz, dtype=float).ravel()
    data, used = ss.solve(f, o, P, method)
    return FRF(f, data, outs, bases, 'transmissibility',
               {'method': used, 'grounded': tuple(grounded)})


def force_transmissibility(sub: Substructure, f_hz, blocked_dof: str | Sequence[str],
                           force_dof: str | Sequence[str], grounded: Sequence[str] = (),
                           method: str = 'auto') -> FRF:
    r"""
    Force transmissibility :math:`T^F_{ij} = F_i / F_j` (paper §2.3).

    DoF(s) ``i`` are blocked (:math:`x_i = 0`, with the ``grounded`` DoFs),
    a force :math:`F_j` acts on free DoF ``j``, and :math:`F_i` is the force
    transmitted into the blocking support (minus the constraint reaction on
    the structure):

    .. math:: F_i = -D_{if}\,x_f,\qquad x_f = D_{ff}^{-1} e_j F_j

    For a mass on a spring-damper this is
    :math:`(k + j\omega c)/(k - \omega^2 m + j\omega c)`, the same as the
    displacement transmissibility.

    Parameters
    ----------
    sub : Substructure
        System including the blocked DoFs.
    f_hz : array_like
        Frequencies, Hz.
    blocked_dof : str or sequence of str
        Blocked DoF(s) ``i``; their transmitted forces are the outputs.
    force_dof : str or sequence of str
        Loaded free DoF(s) ``j``.
    grounded : sequence of str
        Further DoFs held at zero (their reactions are not reported).
    method : {'auto', 'direct', 'modal'}
        See :func:`receptance`.

    Returns
    -------
    FRF
        Kind ``'force-transmissibility'``, dimensionless (N/N, N m/N ...).
    """
    blocked, forces = _names(blocked_dof), _names(force_dof)
    fixed = tuple(dict.fromkeys(tuple(grounded) + blocked))
    ss = StateSpace.of(sub, fixed)
    sysm = ss.part
    j = sysm.free_index(forces)
    g = sysm.fixed_index(blocked)
    P0 = np.zeros((sysm.n, len(j)))
    P0[j, np.arange(len(j))] = 1.0
    f = np.asarray(f_hz, dtype=float).ravel()
    X, used = ss.solve(f, np.arange(sysm.n), (P0,), method)
    w = 2 * np.pi * f
    Dgf = (sysm.Kgf[g][None] + 1j * w[:, None, None] * sysm.Cgf[g][None]
           - (w ** 2)[:, None, None] * sysm.Mgf[g][None])
    data = -(Dgf @ X)
    return FRF(f, data, blocked, forces, 'force-transmissibility',
               {'method': used, 'grounded': tuple(grounded)})


# ---------------------------------------------------------------------- internals
def _names(x) -> tuple[str, ...]:
    return (x,) if isinstance(x, str) else tuple(x)
