"""
Linear second-order systems with named degrees of freedom.

A :class:`Substructure` is ``M u'' + C u' + K u = f`` (paper eq. 1) whose
DoFs carry names such as ``'tractor.z1'`` or ``'rear_machine.O.ry'``.
Translations are in m, rotations in rad, forces in N and moments in N m.
Matrices may be dense :class:`numpy.ndarray` or :mod:`scipy.sparse`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from vibtx_ros.errors import ModelError

__all__ = ['Substructure', 'as_dense']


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
        Free-form extras (node coordinates, expansion matrix ``Gamma`` of a
        reduced model, ...).
    """

    name: str
    dofs: tuple[str, ...]
    M: object
    C: object
    K: object
    meta: dict = field(default_factory=dict, compare=False)

    def __post_init__(self):
        dofs = tuple(self.dofs)
        object.__setattr__(self, 'dofs', dofs)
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
        cache = self.meta.get('_lookup')
        if cache is None:
            cache = {d: i for i, d in enumerate(self.dofs)}
            self.meta['_lookup'] = cache
        return cache

    def dense(self) -> Substructure:
        """Return a copy with dense matrices."""
        return Substructure(self.name, self.dofs, as_dense(self.M), as_dense(self.C),
                            as_dense(self.K), dict(self.meta))
