# SPDX-License-Identifier: Apache-2.0
r"""
The free/prescribed partition of a substructure: one helper for solves, eigenproblems, reduction.

The DoFs of ``M u'' + C u' + K u = f`` are split into free ``f`` (in the
substructure's order) and prescribed ``g`` DoFs (held, driven, or kept as a
Craig-Bampton boundary, in the order given):

.. math::

    \begin{bmatrix} D_{ff} & D_{fg} \\ D_{gf} & D_{gg} \end{bmatrix}
    \begin{Bmatrix} u_f \\ u_g \end{Bmatrix} = \begin{Bmatrix} f_f \\ f_g \end{Bmatrix},
    \qquad u_f = D_{ff}^{-1} (f_f - D_{fg} u_g),

with :math:`D = K + j\omega C - \omega^2 M`; scikit-fem's ``condense`` plays
the same part. Blocks are built on first use (``Kff``, ``Cfg``, ``Mgf`` ...):
dense arrays, or with ``sparse`` a CSC ``ff`` block and dense coupling
blocks. Prescribing a further DoF is :meth:`Partition.prescribe`, a new
partition of the same substructure.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.sparse as sp

from vibtx_ros.dynamics.system import Substructure, as_dense
from vibtx_ros.errors import ModelError

__all__ = ['DENSE_LINKS', 'SPARSE_LIMIT', 'Partition']

#: free DoFs above which a sparse substructure keeps a sparse ``ff`` block
SPARSE_LIMIT = 3000
#: DoFs up to which a dense substructure's links are a boolean matrix (:meth:`Partition.reaching`)
DENSE_LINKS = 200
_BLOCKS = {f'{m}{a}{b}': (m, a, b) for m in 'MCK' for a, b in ('ff', 'fg', 'gf')}


class Partition:
    """
    Free and prescribed DoFs of a substructure and its matrix blocks.

    Parameters
    ----------
    sub : Substructure
        The substructure (dense or sparse matrices).
    prescribed : sequence of str
        Prescribed DoFs, in this order (the columns of the ``fg`` blocks).
    sparse : bool, optional
        Keep the ``ff`` blocks sparse (CSC). Default: for a sparse
        substructure with more than :data:`SPARSE_LIMIT` free DoFs.

    Raises
    ------
    ModelError
        For unknown or repeated prescribed DoFs, or a string instead of a list.
    """

    def __init__(self, sub: Substructure, prescribed: Sequence[str] = (), *,
                 sparse: bool | None = None):
        if isinstance(prescribed, str):
            raise ModelError(f'prescribed DoFs must be a sequence of DoF names, got the '
                             f'string {prescribed!r}')
        prescribed = tuple(prescribed)
        g = sub.index(list(prescribed)) if prescribed else np.zeros(0, dtype=int)
        if len(set(g.tolist())) != len(g):
            raise ModelError(f'substructure {sub.name!r}: repeated prescribed DoFs in '
                             f'{list(prescribed)}')
        mask = np.ones(sub.n, dtype=bool)
        mask[g] = False
        self.sub = sub
        self.f = np.flatnonzero(mask)
        self.g = g
        self.free_names = tuple(sub.dofs[k] for k in self.f)
        self.fixed_names = prescribed
        self.n = len(self.f)
        self.sparse = (self.n > SPARSE_LIMIT and sp.issparse(sub.K)) if sparse is None \
            else bool(sparse)
        self._lookup = {d: k for k, d in enumerate(self.free_names)}
        self._blocks: dict[str, object] = {}
        self._full: dict[str, object] = {}
        self._graphs: dict[float, tuple] = {}

    def __getattr__(self, key: str):
        # Mff, Cfg, Kgf ...: built on first use
        if key not in _BLOCKS:
            raise AttributeError(key)
        blocks = self.__dict__['_blocks']
        if key not in blocks:
            blocks[key] = self._block(*_BLOCKS[key])
        return blocks[key]

    def _block(self, m: str, a: str, b: str):
        rows, cols = (self.f if a == 'f' else self.g), (self.f if b == 'f' else self.g)
        if m not in self._full:
            mat = getattr(self.sub, m)
            self._full[m] = sp.csr_matrix(mat) if self.sparse else as_dense(mat)
        if self.sparse:
            blk = self._full[m][rows][:, cols]
            return blk.tocsc() if a == b == 'f' else as_dense(blk)
        return self._full[m][np.ix_(rows, cols)]

    def prescribe(self, more: Sequence[str]) -> Partition:
        """Return the partition with the DoFs ``more`` prescribed as well (after these)."""
        extra = tuple(d for d in more if d not in self.fixed_names)
        return Partition(self.sub, self.fixed_names + extra)

    def free_index(self, names: Sequence[str]) -> np.ndarray:
        """
        Positions of free DoFs among :attr:`free_names`.

        Raises
        ------
        ModelError
            For prescribed or unknown DoFs.
        """
        bad = [d for d in names if d not in self._lookup]
        if bad:
            fixed = [d for d in bad if d in self.fixed_names]
            if fixed:
                raise ModelError(f'DoFs {fixed} are grounded/prescribed and cannot be '
                                 f'used as free outputs or force inputs')
            self.sub.index(bad)  # raises with the substructure's message
        return np.array([self._lookup[d] for d in names], dtype=int)

    def fixed_index(self, names: Sequence[str]) -> np.ndarray:
        """Positions of prescribed DoFs among :attr:`fixed_names`."""
        pos = {d: k for k, d in enumerate(self.fixed_names)}
        bad = [d for d in names if d not in pos]
        if bad:
            raise ModelError(f'DoFs {bad} are not prescribed (prescribed: '
                             f'{list(self.fixed_names)[:8]})')
        return np.array([pos[d] for d in names], dtype=int)

    def _links(self, rtol: float):
        """
        Return the link graph over all DoFs and the connected group of each (built once).

        Groups are those of the links among free DoFs only (a prescribed DoF is a group of
        its own): what a breadth-first search from a free DoF visits. A small dense
        substructure (up to :data:`DENSE_LINKS` DoFs) gives a boolean matrix and no
        groups (:meth:`_dense_links`); a larger one a sparse graph and its labels.
        """
        from scipy.sparse.csgraph import (  # noqa: PLC0415 -- start-up: scipy.sparse.csgraph
            connected_components)

        if rtol in self._graphs:
            return self._graphs[rtol]
        if self.sub.n <= DENSE_LINKS and not any(
                sp.issparse(getattr(self.sub, m)) for m in 'MCK'):
            self._graphs[rtol] = self._dense_links(rtol), None
            return self._graphs[rtol]
        where = np.full(self.sub.n, -1)
        where[self.f] = np.arange(self.n)
        rows, cols = [], []
        for m in 'MCK':
            a = sp.coo_matrix(getattr(self.sub, m))
            d = np.sqrt(np.abs(a.diagonal()))
            keep = np.abs(a.data) > rtol * d[a.row] * d[a.col]
            rows.append(a.row[keep])
            cols.append(a.col[keep])
        r, c = np.concatenate(rows), np.concatenate(cols)
        n = self.sub.n
        graph = sp.csr_matrix((np.ones(r.size), (r, c)), shape=(n, n))
        # links among free DoFs only: a prescribed DoF does not carry motion onwards
        free = sp.diags((where >= 0).astype(float))
        inner = (free @ graph @ free).tocsr()
        inner.eliminate_zeros()
        _, labels = connected_components(inner, directed=False)
        self._graphs[rtol] = graph, labels
        return graph, labels

    def _dense_links(self, rtol: float) -> np.ndarray:
        """
        Return the links of :meth:`_links` as a dense boolean matrix (row links column).

        The same test on the same entries: a stored entry of the sparse graph is a
        nonzero ``A[i, j]`` with ``|A[i, j]| > rtol * d[i] * d[j]``, and an exact zero never
        passes it (without the sparse matrices' fixed cost per model, which the fit's many
        rebuilt models paid).
        """
        n = self.sub.n
        link = np.zeros((n, n), dtype=bool)
        for m in 'MCK':
            a = np.asarray(getattr(self.sub, m), dtype=float)
            d = np.sqrt(np.abs(np.diagonal(a)))
            link |= np.abs(a) > rtol * d[:, None] * d[None, :]
        return link

    def reaching(self, output: str | Sequence[str], rtol: float = 1e-9) -> set[str]:
        r"""
        Prescribed DoFs whose motion reaches the free DoF ``output``, structurally.

        Free DoFs are linked where any of :math:`M, C, K` couples them,
        :math:`|A_{ij}| > \mathrm{rtol}\sqrt{A_{ii} A_{jj}}` (for the positive
        semi-definite matrices :math:`|A_{ij}| \le \sqrt{A_{ii} A_{jj}}`, so
        round-off of an exact zero stays far below); a prescribed DoF reaches
        ``output`` when it is linked to a free DoF of ``output``'s connected
        group. One that does not has no path to ``output`` at any frequency.

        Parameters
        ----------
        output : str or sequence of str
            A free DoF, or several: the union of what reaches each.
        rtol : float
            Coupling below which two DoFs count as unlinked.

        Returns
        -------
        set of str
            Names among :attr:`fixed_names`.
        """
        names = [output] if isinstance(output, str) else list(output)
        if not names:
            return set()
        graph, labels = self._links(rtol)
        o = self.f[self.free_index(names)]
        if labels is None:  # dense links: the free DoFs' group by a breadth-first search
            free = np.zeros(self.sub.n, dtype=bool)
            free[self.f] = True
            inner = (graph | graph.T) & free[:, None] & free[None, :]
            seen = np.zeros(self.sub.n, dtype=bool)
            seen[o] = True
            front = seen.copy()
            while front.any():
                front = inner[front].any(axis=0) & ~seen
                seen |= front
            touched = graph[seen].any(axis=0)
        else:
            group = np.flatnonzero(np.isin(labels, labels[o]))
            touched = np.asarray(graph[group].sum(axis=0)).ravel() > 0
        return {d for d, k in zip(self.fixed_names, self.g, strict=True) if touched[k]}

    def empty_dofs(self) -> list[str]:
        """Free DoFs with no mass, damping or stiffness at all."""
        tot = np.zeros(self.n)
        for key in ('Mff', 'Cff', 'Kff'):
            tot += np.asarray(abs(getattr(self, key)).sum(axis=1)).ravel()
        return [self.free_names[k] for k in np.flatnonzero(tot == 0)]
