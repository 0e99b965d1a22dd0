# SPDX-License-Identifier: Apache-2.0
"""
Linear second-order systems with named degrees of freedom.

A :class:`Substructure` is ``M u'' + C u' + K u = f`` (paper eq. 1) whose
DoFs carry names such as ``'tractor.z1'`` or ``'rear_machine.O.ry'``.
Translations are in m, rotations in rad, forces in N and moments in N m.
Matrices may be dense :class:`numpy.ndarray` or :mod:`scipy.sparse`.

What the other layers rely on is typed: the dependent DoFs (:class:`Constraint`),
the Craig-Bampton ``boundary``, the ``prescribed`` (ground) DoFs and the
discrete elements added after reduction (:class:`Lumped`). ``meta`` holds
provenance only (geometry, how a matrix was made).
"""

from __future__ import annotations

from collections.abc import Sequence
import dataclasses
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from vibtx_ros.errors import ModelError

__all__ = ['Constraint', 'Lumped', 'Substructure', 'as_dense', 'check_psd', 'constraint_rows',
           'dof_row', 'promote']


def as_dense(a) -> np.ndarray:
    """
    Return ``a`` as a dense float ndarray.

    Parameters
    ----------
    a : array_like or scipy.sparse matrix
        Matrix to convert.

    Returns
    -------
    numpy.ndarray
        Dense copy (or view) of ``a``.
    """
    if sp.issparse(a):
        return np.asarray(a.toarray(), dtype=float)
    return np.asarray(a, dtype=float)



def check_psd(a: np.ndarray, name: str, *, rtol: float, hint: str = '') -> None:
    """
    Raise ModelError unless the square matrix ``a`` is symmetric positive semi-definite.

    The one PSD check of the models (matrices of a config, inertia tensors).
    Both tests are relative to ``max |a|``: an asymmetry ``|a - a^T|`` above
    ``rtol`` times it, or an eigenvalue of ``(a + a^T) / 2`` below ``-rtol``
    times it, is refused.

    Parameters
    ----------
    a : numpy.ndarray
        Square matrix.
    name : str
        What ``a`` is, as the message names it (e.g. ``'substructures.extra.K'``).
    rtol : float
        Relative tolerance of both tests.
    hint : str
        Appended to the message of an indefinite matrix.

    Raises
    ------
    ModelError
        ``'<name> is not symmetric: <name>[i][j] = x but <name>[j][i] = y'``
        (the largest asymmetry), or ``'<name> is indefinite (eigenvalue v)<hint>'``.
    """
    a = np.asarray(a, dtype=float)
    scale = max(float(np.abs(a).max(initial=0.0)), 1e-300)
    asym = np.abs(a - a.T)
    if asym.size and float(asym.max()) > rtol * scale:
        i, j = np.unravel_index(int(asym.argmax()), a.shape)
        raise ModelError(f'{name} is not symmetric: {name}[{i}][{j}] = {float(a[i, j])!r} '
                         f'but {name}[{j}][{i}] = {float(a[j, i])!r}')
    if a.size:
        ev = float(np.linalg.eigvalsh(0.5 * (a + a.T)).min())
        if ev < -rtol * scale:
            raise ModelError(f'{name} is indefinite (eigenvalue {ev:.6g}){hint}')

@dataclass(frozen=True)
class Constraint:
    """
    Dependent DoFs: every named DoF as a combination of the matrix DoFs, ``u_named = T u``.

    Parameters
    ----------
    dofs : tuple of str
        Named DoFs: the matrix DoFs and the dependent ones (rigid-link slaves,
        hinge nodes, the tractor's coupling point ``tractor.P.z``, FE nodes of a
        reduced model).
    T : scipy.sparse.csr_matrix
        ``(len(dofs), n)``.
    """

    dofs: tuple[str, ...]
    T: sp.csr_matrix

    def __post_init__(self):
        object.__setattr__(self, 'dofs', tuple(self.dofs))
        object.__setattr__(self, 'T', sp.csr_matrix(self.T))
        if self.T.shape[0] != len(self.dofs):
            raise ModelError(f'constraint: T has {self.T.shape[0]} rows for '
                             f'{len(self.dofs)} named DoFs')


@dataclass(frozen=True)
class Lumped:
    """
    Discrete DoFs, masses and spring-dampers added to a substructure after its reduction.

    Parameters
    ----------
    dofs : tuple of str
        DoFs to append (massless unless in ``masses``), e.g. a trailer's ground contact.
    springs : tuple of (str, str or None, float, float)
        ``(dof_a, dof_b, k, c)``: ``k`` (N/m) parallel to ``c`` (N s/m) on
        ``u_a - u_b`` (``dof_b`` None: to the ground).
    masses : dict, optional
        Mass per appended DoF, kg.
    prescribed : tuple of str
        Appended DoFs with prescribed motion (ground inputs).
    """

    dofs: tuple[str, ...]
    springs: tuple[tuple, ...]
    masses: dict | None = None
    prescribed: tuple[str, ...] = ()


@dataclass(frozen=True)
class Substructure:
    """
    Linear substructure ``M u'' + C u' + K u = f`` with named DoFs.

    Parameters
    ----------
    name : str
        Substructure name, the prefix of its DoF names (``'tractor'``).
    dofs : tuple of str
        One name per DoF, in matrix order.
    M, C, K : ndarray or scipy.sparse matrix
        Mass (kg, kg m^2), damping (N s/m ...) and stiffness (N/m ...)
        matrices, ``(n, n)``.
    meta : dict
        Provenance: node coordinates, geometry, the reduction basis ``Gamma``
        of a reduced model, how a matrix was factorized ...
    constraint : Constraint, optional
        Dependent DoFs (keyword); None: only the matrix DoFs are named.
    boundary : tuple of str
        DoFs a Craig-Bampton reduction keeps (keyword).
    prescribed : tuple of str
        DoFs with prescribed motion (wheel contact points; keyword).
    lumped : Lumped, optional
        Elements to add after reduction (keyword).
    """

    name: str
    dofs: tuple[str, ...]
    M: object
    C: object
    K: object
    meta: dict = field(default_factory=dict, compare=False)
    constraint: Constraint | None = field(default=None, kw_only=True, compare=False)
    boundary: tuple[str, ...] = field(default=(), kw_only=True)
    prescribed: tuple[str, ...] = field(default=(), kw_only=True)
    lumped: Lumped | None = field(default=None, kw_only=True, compare=False)

    def __post_init__(self):
        dofs = tuple(self.dofs)
        object.__setattr__(self, 'dofs', dofs)
        object.__setattr__(self, 'boundary', tuple(self.boundary))
        object.__setattr__(self, 'prescribed', tuple(self.prescribed))
        n = len(dofs)
        if len(set(dofs)) != n:
            seen, dup = set(), []
            for d in dofs:
                if d in seen:
                    dup.append(d)
                seen.add(d)
            raise ModelError(f'substructure {self.name!r}: duplicate DoF names {dup}')
        for key in ('M', 'C', 'K'):
            shape = getattr(self, key).shape
            if shape != (n, n):
                raise ModelError(
                    f'substructure {self.name!r}: {key} has shape {shape}, '
                    f'expected ({n}, {n}) for {n} DoFs')
        if self.constraint is not None and self.constraint.T.shape[1] != n:
            raise ModelError(f'substructure {self.name!r}: constraint T has '
                             f'{self.constraint.T.shape[1]} columns for {n} DoFs')
        bad = [d for d in self.prescribed if d not in self._lookup()]
        if bad:
            raise ModelError(f'substructure {self.name!r}: prescribed DoFs {bad} are not '
                             f'among its DoFs')

    @property
    def n(self) -> int:
        """Number of DoFs."""
        return len(self.dofs)

    def index(self, names: Sequence[str] | str) -> np.ndarray:
        """
        Return the matrix indices of DoFs given by name.

        Parameters
        ----------
        names : str or sequence of str
            DoF names.

        Returns
        -------
        numpy.ndarray of int
            Indices in ``dofs`` order of ``names``.

        Raises
        ------
        ModelError
            If a name is not a DoF of this substructure.
        """
        if isinstance(names, str):
            names = [names]
        lookup = self._lookup()
        try:
            return np.array([lookup[n] for n in names], dtype=int)
        except KeyError as exc:
            raise ModelError(
                f'substructure {self.name!r} has no DoF {exc.args[0]!r}; '
                f'it has {len(self.dofs)} DoFs, e.g. {list(self.dofs[:6])}') from None

    def _lookup(self) -> dict[str, int]:
        cache = self.__dict__.get('_index')
        if cache is None:
            cache = {d: i for i, d in enumerate(self.dofs)}
            object.__setattr__(self, '_index', cache)
        return cache

    def replace(self, **changes) -> Substructure:
        """Return a copy with some fields changed (``dataclasses.replace``)."""
        return dataclasses.replace(self, **changes)

    def dense(self) -> Substructure:
        """Return a copy with dense matrices."""
        return self.replace(M=as_dense(self.M), C=as_dense(self.C), K=as_dense(self.K),
                            meta=dict(self.meta))


def constraint_rows(sub: Substructure) -> tuple[tuple[str, ...], sp.csr_matrix]:
    """
    Return ``(names, T)`` with ``u_named = T @ u`` for every named DoF of ``sub``.

    ``names`` are the substructure's own DoFs plus the dependent ones of its
    :class:`Constraint`; without one, the identity over its DoFs.
    """
    if sub.constraint is None:
        return sub.dofs, sp.identity(sub.n, format='csr')
    return sub.constraint.dofs, sub.constraint.T


def dof_row(sub: Substructure, dof: str) -> dict[str, float]:
    """
    Independent DoFs and coefficients of a DoF: ``{dof: 1}`` or its constraint row.

    Raises
    ------
    ModelError
        If ``dof`` is neither a DoF nor a dependent DoF of ``sub``.
    """
    if dof in sub._lookup():
        return {dof: 1.0}
    names, T = constraint_rows(sub)
    try:
        k = list(names).index(dof)
    except ValueError:
        raise ModelError(f'{sub.name!r} has no DoF {dof!r} (see `vibtx dofs --all`)') from None
    r = T[k].toarray().ravel()
    return {sub.dofs[i]: float(v) for i, v in enumerate(r) if v != 0.0}


def promote(sub: Substructure, dofs: Sequence[str], *, keep: Sequence[str] = ()
            ) -> Substructure:
    r"""
    Return ``sub`` in coordinates where the dependent DoFs ``dofs`` are independent.

    A dependent DoF :math:`d = c^T u` (a frame point, ``tractor.R.z = z2 -
    x_R th2``) replaces one independent DoF :math:`u_j` it depends on, the
    first in ``sub.dofs`` order with :math:`c_j \ne 0` that is not in ``keep``
    and not promoted before (so ``tractor.R.z`` replaces ``tractor.z2``, and
    ``tractor.F.z`` then replaces ``tractor.th2``). With
    :math:`u = S q`, :math:`u_j = (d - \sum_{i \ne j} c_i u_i) / c_j`,

    .. math:: M_q = S^T M S,\quad C_q = S^T C S,\quad K_q = S^T K S,

    an exact change of coordinates: prescribing ``d`` on the result is the
    same mechanics as constraining ``c^T u`` on ``sub``. The replaced DoF stays
    named, as a dependent DoF (``constraint`` becomes :math:`T S`).

    Parameters
    ----------
    sub : Substructure
        Substructure with a ``constraint`` naming the dependent DoFs.
    dofs : sequence of str
        DoFs to make independent, in order; independent ones are left as they are.
    keep : sequence of str
        Independent DoFs that must not be replaced (the output, prescribed DoFs).

    Returns
    -------
    Substructure
        Same physics, DoFs ``sub.dofs`` with each replaced DoF renamed to the
        promoted one; ``meta['promoted']`` maps promoted -> replaced DoF.

    Raises
    ------
    ModelError
        For a name that is not a DoF, a DoF held at zero (no independent DoF
        moves it), or one the kept and earlier promoted DoFs already determine.
    """
    names, T = constraint_rows(sub)
    pos = {d: k for k, d in enumerate(names)}
    current = list(sub.dofs)
    fixed = set(keep)
    S = sp.identity(sub.n, format='csr')
    promoted: dict[str, str] = dict(sub.meta.get('promoted', {}))
    for d in dofs:
        if d in current:
            continue
        if d not in pos:
            raise ModelError(f'{sub.name!r} has no DoF {d!r} (see `vibtx dofs --all`)')
        c = (T[pos[d]] @ S).toarray().ravel()
        scale = float(np.abs(c).max())
        if scale == 0.0:
            raise ModelError(f'{d!r} is held (grounded) in {sub.name!r}: nothing moves it')
        cand = [k for k in np.flatnonzero(np.abs(c) > 1e-12 * scale)
                if current[k] not in fixed]
        if not cand:
            given = sorted(current[k] for k in np.flatnonzero(c))
            raise ModelError(f'{d!r} is determined by {given}, which are prescribed already: '
                             f'it cannot be prescribed too')
        j = int(cand[0])
        row = -c / c[j]
        row[j] = 1.0 / c[j]
        step = sp.identity(sub.n, format='lil')
        step[j, :] = row
        S = (S @ step.tocsr()).tocsr()
        promoted[d] = current[j]
        current[j] = d
        fixed.add(d)
    if current == list(sub.dofs):
        return sub
    mats = {}
    for key in ('M', 'C', 'K'):
        a = getattr(sub, key)
        out = S.T @ a @ S
        mats[key] = out.tocsr() if sp.issparse(a) else np.asarray(out, dtype=float)
    con = Constraint(names, (T @ S).tocsr())
    return sub.replace(dofs=tuple(current), meta=dict(sub.meta, promoted=promoted),
                       constraint=con, **mats)
