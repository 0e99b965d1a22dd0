# SPDX-License-Identifier: Apache-2.0
r"""
Dynamic substructuring: primal assembly and LM-FBS (paper eqs 3-11).

The uncoupled DoFs :math:`u` of all components are related by the
compatibility :math:`B u = 0`, one row per pair of matching DoFs
(:math:`+1` at the first, :math:`-1` at the second; a pair whose second
DoF is ``None`` grounds the first). Primal assembly keeps a unique set
:math:`q`, :math:`u = L q` with :math:`L = \mathrm{null}(B)`, and

.. math:: \tilde M = L^T M L,\quad \tilde C = L^T C L,\quad \tilde K = L^T K L.

For a signed Boolean :math:`B` the columns of :math:`L` are built exactly by
eliminating DoFs (each group of matched DoFs keeps one representative),
not by an SVD. A pair may also name a dependent DoF of a component, one that
moves rigidly with its DoFs (its :class:`~vibtx_ros.dynamics.system.Constraint`,
:math:`u_a = t_a u`,
such as the tractor's ``tractor.P.z = z2 - x_P th2``): its row
:math:`(t_a - t_b) u = 0` is eliminated on one independent DoF, and
:math:`L` carries the rigid-body coefficients. The frequency-based dual (Lagrange-multiplier FBS,
de Klerk, Rixen & Voormeeren 2008) couples receptances directly:

.. math:: Y^{c} = Y - Y B^T (B Y B^T)^{-1} B Y,

with :math:`Y` the block-diagonal uncoupled receptance; here :math:`B` is
applied by indexing, never as a dense matrix product.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from vibtx_ros.dynamics.frf import FRF
from vibtx_ros.dynamics.system import Constraint, Substructure, as_dense, constraint_rows
from vibtx_ros.errors import ModelError

__all__ = ['block_diag_frf', 'lmfbs', 'localization', 'primal_assembly', 'signed_boolean']

Pair = tuple[str, str | None]
#: uncoupled DoFs up to which primal assembly projects dense component matrices
DENSE_LIMIT = 500


def signed_boolean(dofs: Sequence[str], pairs: Sequence[Pair]) -> sp.csr_matrix:
    """
    Signed Boolean compatibility matrix ``B`` (eq. 3).

    Parameters
    ----------
    dofs : sequence of str
        Uncoupled DoF names (columns).
    pairs : sequence of (str, str or None)
        Matching DoFs ``(a, b)``: row ``+1`` at ``a``, ``-1`` at ``b``;
        ``(a, None)`` grounds ``a``.

    Returns
    -------
    scipy.sparse.csr_matrix
        ``(n_pairs, n_dofs)``.

    Raises
    ------
    ModelError
        For unknown DoF names or a DoF paired with itself.
    """
    ia, ib = _pair_index(dofs, pairs)
    rows = np.concatenate([np.arange(len(ia)), np.flatnonzero(ib >= 0)])
    cols = np.concatenate([ia, ib[ib >= 0]])
    vals = np.concatenate([np.ones(len(ia)), -np.ones(int((ib >= 0).sum()))])
    return sp.csr_matrix((vals, (rows, cols)), shape=(len(ia), len(dofs)))


def localization(B) -> sp.csr_matrix:
    """
    Localization matrix ``L = null(B)`` (eq. 8), so that ``u = L q``.

    For a signed Boolean ``B`` (rows ``+1, -1`` or a single ``+1``), DoFs
    linked by rows form groups; each group keeps one column (the ``+1`` DoF
    of its first row), a grounded group keeps none. Other ``B`` fall back
    to an orthonormal null-space basis from the SVD.

    Parameters
    ----------
    B : array_like or scipy.sparse matrix
        ``(n_constraints, n_dofs)``.

    Returns
    -------
    scipy.sparse.csr_matrix
        ``(n_dofs, n_q)``, with ``B @ L == 0`` checked.

    Raises
    ------
    ModelError
        If the computed ``L`` does not satisfy ``B L = 0``.
    """
    B = sp.csr_matrix(B)
    exact = _boolean_localization(B)
    L = sp.csr_matrix(sla.null_space(B.toarray())) if exact is None else exact[0]
    BL = B @ L
    resid = abs(BL).max() if BL.nnz else 0.0
    if resid > 1e-12 * max(abs(B).max() if B.nnz else 0.0, 1.0):
        raise ModelError(f'localization: B L != 0 (max |B L| = {resid:.3g})')
    return L


def primal_assembly(subs: Sequence[Substructure | str], pairs: Sequence[Pair],
                    name: str = 'coupled', *, keep: Sequence[str] = ()) -> Substructure:
    r"""
    Couple substructures by primal assembly (eqs 9-11).

    Pairs of two independent DoFs (and grounding pairs) form a signed Boolean
    :math:`B` and :math:`L = \mathrm{null}(B)` exactly (:func:`localization`).
    The other pairs name a dependent DoF (:func:`constraint_rows`) or a DoF of
    ``keep``: with :math:`u_a = t_a u` each adds the row :math:`r = (t_a - t_b) L`
    of the compatibility on the coordinates so far, eliminated on one
    independent DoF :math:`j` (``dof_a`` if it can be, else ``dof_b``, never
    one of ``keep``; else the largest coefficient) by
    :math:`L \leftarrow L (I - e_j r / r_j)` without column :math:`j`. For a
    dependent side (``tractor.P.z = z2 - x_P th2``) :math:`L` carries the
    rigid-body coefficients.

    Parameters
    ----------
    subs : sequence of Substructure or str
        Components; a string is a massless DoF of that name (for example a
        wheel contact point to be grounded or driven later).
    pairs : sequence of (str, str or None)
        Matching DoFs across components, ``(dof_a, dof_b)``: ``dof_a`` joins
        ``dof_b`` (the config's ``couplings`` convention): the kept DoF of a
        matched group takes the name of the first pair's ``dof_b``, and
        ``dof_a`` is the DoF eliminated when it is an independent one;
        ``(a, None)`` clamps ``a`` (removes it).
    name : str
        Name of the coupled substructure.
    keep : sequence of str
        DoFs never eliminated (prescribed ground DoFs).

    Returns
    -------
    Substructure
        Symmetric CSR matrices over the kept DoFs (in component order);
        ``constraint`` maps every named DoF of every component (dependent
        ones included) to the coupled DoFs, ``prescribed`` are the ``keep``
        DoFs; provenance in ``meta['L']``, ``meta['uncoupled_dofs']``,
        ``meta['components']`` (component name -> its DoFs),
        ``meta['massless']`` and ``meta['pairs']``.

    Raises
    ------
    ModelError
        For repeated or unknown DoF names, a pair that is redundant with the
        others (dependent pairs), or kept DoFs with no mass, damping or
        stiffness at all (a singular coupled system).
    """
    parts = [_as_sub(s) for s in subs]
    dofs = [d for p in parts for d in p.dofs]
    dup = [d for d, k in Counter(dofs).items() if k > 1]
    if dup:
        raise ModelError(f'primal_assembly: DoF names repeated across components: {dup[:8]}')
    offsets = np.cumsum([0] + [p.n for p in parts])
    rows: dict[str, tuple[int, sp.csr_matrix, int]] = {}
    named, T_blocks = [], []
    for k, part in enumerate(parts):
        names, T = constraint_rows(part)
        for r, nm in enumerate(names):
            rows[nm] = (k, T, r)
        named.extend(names)
        T_blocks.append(T)
    index = {d: i for i, d in enumerate(dofs)}
    held = {index[d] for d in keep if d in index}
    for pr in pairs:
        if len(pr) != 2:
            raise ModelError(f'coupling pair {pr!r} must be (dof_a, dof_b or None)')
    is_boolean = [all(d is None or (d in index and index[d] not in held) for d in pr)
                  for pr in pairs]
    boolean = [pr for pr, yes in zip(pairs, is_boolean, strict=True) if yes]
    _check_not_redundant(boolean, name)
    if boolean:
        # +1 on dof_b: the representative a group keeps (see localization)
        L, cols = _boolean_localization(signed_boolean(
            dofs, [(a, None) if b is None else (b, a) for a, b in boolean]))
    else:
        L, cols = sp.identity(len(dofs), format='csc'), list(range(len(dofs)))
    for (a, b), yes in zip(pairs, is_boolean, strict=True):
        if not yes:
            L, cols = _eliminate(L, cols, (a, b), _row(rows, offsets, b, a), index, held, name)
    L = sp.csr_matrix(L)
    kept = [dofs[c] for c in cols]
    mats = _project(parts, offsets, L, dense=all(is_boolean))
    _check_not_empty(mats, kept, name)
    mats = {key: _csr(a) for key, a in mats.items()}
    if all(_is_identity(T) for T in T_blocks):
        T_all = L.copy()
    else:
        T_all = sp.csr_matrix(sp.block_diag(T_blocks, format='csr') @ L)
    meta = {'L': L, 'uncoupled_dofs': tuple(dofs), 'pairs': tuple(pairs),
            'components': {p.name: p.dofs for p in parts},
            'massless': tuple(s for s in subs if isinstance(s, str))}
    return Substructure(name, kept, mats['M'], mats['C'], mats['K'], meta,
                        constraint=Constraint(tuple(named), T_all),
                        prescribed=tuple(d for d in keep if d in set(kept)))


def lmfbs(Y, dofs: Sequence[str] | None = None, pairs: Sequence[Pair] = (),
          outputs: Sequence[str] | None = None, inputs: Sequence[str] | None = None,
          loads: np.ndarray | None = None):
    """
    Couple receptances by LM-FBS: ``Y - Y B^T (B Y B^T)^-1 B Y``.

    Parameters
    ----------
    Y : numpy.ndarray or FRF
        Block-diagonal uncoupled receptance ``(n_freq, n, n)`` (m/N), or a
        square receptance :class:`~vibtx_ros.dynamics.frf.FRF` (see
        :func:`block_diag_frf`).
    dofs : sequence of str
        Names along both axes of an ndarray ``Y``.
    pairs : sequence of (str, str or None)
        Matching DoFs; ``(a, None)`` grounds ``a``.
    outputs, inputs : sequence of str, optional
        Only this block of the coupled receptance is computed (default all).
    loads : numpy.ndarray, optional
        ``(n_freq, n, k)``: uncoupled responses of the DoFs to ``k`` further
        loads (a generalized force on a component, such as a ground motion
        acting through its springs); their coupled responses are appended
        as the last ``k`` columns (ndarray ``Y`` only).

    Returns
    -------
    numpy.ndarray or FRF
        Coupled receptance ``(n_freq, n_out, n_in [+ k])``; an FRF if ``Y`` was
        one. Both DoFs of a pair carry the same (coupled) response.

    Raises
    ------
    ModelError
        For unknown names or a singular interface matrix ``B Y B^T``.
    """
    frf = Y if isinstance(Y, FRF) else None
    if frf is not None:
        if frf.outputs != frf.inputs or frf.kind != 'receptance':
            raise ModelError('lmfbs needs a square receptance FRF (outputs == inputs)')
        if loads is not None:
            raise ModelError('lmfbs: loads need an ndarray Y')
        dofs, Y = frf.outputs, frf.data
    if dofs is None:
        raise ModelError('lmfbs: pass the DoF names of Y')
    Y = np.asarray(Y)
    dofs = tuple(dofs)
    if Y.ndim != 3 or Y.shape[1:] != (len(dofs), len(dofs)):
        raise ModelError(f'lmfbs: Y has shape {Y.shape}, expected (n_freq, {len(dofs)}, '
                         f'{len(dofs)})')
    ia, ib = _pair_index(dofs, pairs)
    o = _index(dofs, outputs, 'output')
    i = _index(dofs, inputs, 'input')
    g = ib >= 0
    ibg = ib[g]

    def rows(A):  # B A: (n_freq, n_pairs, n_c)
        out = A[:, ia]
        out[:, g] -= A[:, ibg]
        return out

    def cols(idx_rows):  # Y B^T restricted to rows idx_rows: (n_freq, n_r, n_pairs)
        out = Y[:, idx_rows][:, :, ia]
        out[:, :, g] -= Y[:, idx_rows][:, :, ibg]
        return out

    YBt_a = cols(ia)
    BYB = YBt_a.copy()
    BYB[:, g] -= cols(ibg)
    Yi = Y[:, :, i]
    if loads is not None:
        Yi = np.concatenate([Yi, np.asarray(loads)], axis=2)
    lam = _solve_interface(BYB, rows(Yi), pairs, frf)
    Yc = Yi[:, o] - cols(o) @ lam
    if frf is None:
        return Yc
    return FRF(frf.f_hz, Yc, [dofs[k] for k in o], [dofs[k] for k in i], 'receptance',
               {'method': 'lmfbs', 'pairs': tuple(pairs)})


def block_diag_frf(frfs: Sequence[FRF]) -> FRF:
    """
    Stack square receptances of uncoupled components into one block-diagonal FRF.

    Parameters
    ----------
    frfs : sequence of FRF
        Square receptances (``outputs == inputs``) on the same frequencies,
        e.g. measured or from :func:`~vibtx_ros.dynamics.frf.receptance`.

    Returns
    -------
    FRF
        ``(n_freq, N, N)`` with zero cross-component blocks.

    Raises
    ------
    ModelError
        For non-square FRFs, different frequency lines or repeated names.
    """
    if not frfs:
        raise ModelError('block_diag_frf: no FRFs given')
    f = frfs[0].f_hz
    names: list[str] = []
    for k, fr in enumerate(frfs):
        if fr.outputs != fr.inputs or fr.kind != 'receptance':
            raise ModelError(f'block_diag_frf: FRF #{k} is not a square receptance')
        if fr.f_hz.shape != f.shape or not np.allclose(fr.f_hz, f, rtol=1e-12, atol=0):
            raise ModelError(f'block_diag_frf: FRF #{k} has different frequency lines')
        names.extend(fr.outputs)
    if len(set(names)) != len(names):
        raise ModelError('block_diag_frf: DoF names repeated across FRFs')
    data = np.zeros((len(f), len(names), len(names)), dtype=complex)
    s = 0
    for fr in frfs:
        n = len(fr.outputs)
        data[:, s:s + n, s:s + n] = fr.data
        s += n
    return FRF(f, data, names, names, 'receptance', {'blocks': [fr.outputs for fr in frfs]})


# ---------------------------------------------------------------------- internals
def _as_sub(s) -> Substructure:
    if isinstance(s, Substructure):
        return s
    if isinstance(s, str):
        z = sp.csr_matrix((1, 1))
        return Substructure(s, (s,), z, z, z)
    raise ModelError(f'primal_assembly: component {s!r} is neither a Substructure nor a '
                     f'DoF name')


def _project(parts: list[Substructure], offsets: np.ndarray, L: sp.csr_matrix, dense: bool
             ) -> dict:
    r"""
    Coupled ``{'M', 'C', 'K'}``: the symmetric part of :math:`L^T \mathrm{blkdiag}(A_k) L`.

    With ``dense`` (a signed Boolean ``L``: one 1 or none per row) and up to
    :data:`DENSE_LIMIT` uncoupled DoFs, :math:`\sum_k L_k^T A_k L_k` over the
    components' rows :math:`L_k` of ``L`` is formed from dense matrices
    (products with 0/1 entries, no sparse bookkeeping) and the result is a
    dense ndarray; otherwise sparse products give CSR matrices.
    """
    mats = {}
    if not dense or offsets[-1] > DENSE_LIMIT:
        for key in ('M', 'C', 'K'):
            blk = sp.block_diag([sp.csr_matrix(getattr(p, key)) for p in parts], format='csr')
            a = L.T @ blk @ L
            mats[key] = (0.5 * (a + a.T)).tocsr()
        return mats
    Ld = L.toarray()
    rows = [(p, Ld[offsets[k]:offsets[k + 1]]) for k, p in enumerate(parts)]
    rows = [(p, Lk) for p, Lk in rows if Lk.any()]
    for key in ('M', 'C', 'K'):
        a = np.zeros((L.shape[1], L.shape[1]))
        for p, Lk in rows:
            a += Lk.T @ (as_dense(getattr(p, key)) @ Lk)
        a += a.T
        a *= 0.5
        mats[key] = a
    return mats


def _csr(a) -> sp.csr_matrix:
    """Return a CSR copy of a dense ndarray (nonzeros only) or of a sparse matrix."""
    if sp.issparse(a):
        return sp.csr_matrix(a)
    nz = a != 0
    indptr = np.zeros(a.shape[0] + 1, dtype=np.int32)
    np.cumsum(nz.sum(axis=1), out=indptr[1:])
    return sp.csr_matrix((a[nz], np.nonzero(nz)[1].astype(np.int32), indptr), shape=a.shape)


def _is_identity(T) -> bool:
    """Return whether ``T`` is a square CSR identity matrix."""
    n = T.shape[0]
    return (T.shape == (n, n) and sp.issparse(T) and T.format == 'csr' and T.nnz == n
            and np.array_equal(T.indptr, np.arange(n + 1))
            and np.array_equal(T.indices, np.arange(n)) and bool(np.all(T.data == 1.0)))


def _row(rows: dict, offsets: np.ndarray, a: str, b: str | None) -> np.ndarray:
    """Return ``t_a - t_b`` over the uncoupled DoFs (``t_b = 0`` for ``b = None``)."""
    v = np.zeros(int(offsets[-1]))
    for dof, sign in ((a, 1.0), (b, -1.0)):
        if dof is None:
            continue
        if dof not in rows:
            raise ModelError(f'coupling pair {(a, b)!r} names the unknown DoF {dof!r}; known '
                         f'DoFs are e.g. {list(rows)[:6]}')
        k, T, r = rows[dof]
        v[offsets[k]:offsets[k + 1]] += sign * T[r].toarray().ravel()
    return v


def _eliminate(L, cols: list[int], pair: Pair, t: np.ndarray, index: dict, held: set[int],
               name: str) -> tuple[sp.csc_matrix, list[int]]:
    """
    Eliminate the compatibility ``t u = 0`` of ``pair`` from ``u = L q``.

    ``cols`` names the uncoupled DoF of each column of ``L``; the new ``L``
    and ``cols`` are returned.
    """
    a, b = pair
    r = np.asarray(L.T @ t).ravel()
    scale = np.abs(r).max() if r.size else 0.0
    if scale < 1e-12:
        raise ModelError(f'primal_assembly({name!r}): pair [{a!r}, {b!r}] is redundant '
                         f'(already implied by the other pairs)')
    j = None
    for d in (a, b):
        c = index.get(d)
        if c is not None and c not in held and c in cols:
            jj = cols.index(c)
            if abs(r[jj]) > 1e-9 * scale:
                j = jj
                break
    if j is None:
        free = [i for i in range(len(cols)) if cols[i] not in held]
        j = max(free, key=lambda i: abs(r[i]), default=None)
        if j is None or not abs(r[j]) > 1e-9 * scale:
            raise ModelError(f'primal_assembly({name!r}): pair [{a!r}, {b!r}] constrains only '
                             f'DoFs that keep holds')
    # u_j = -sum_k r_k u_k / r_j: L <- L S with S = I - e_j r^T / r_j, column j dropped
    S = sp.identity(len(cols), format='lil')
    S[j, :] = S[j, :] - r[None, :] / r[j]
    S = sp.csc_matrix(S)
    keep_cols = [k for k in range(len(cols)) if k != j]
    L = (L @ S)[:, keep_cols].tocsc()
    L.eliminate_zeros()
    return L, cols[:j] + cols[j + 1:]


def _check_not_redundant(pairs: Sequence[Pair], name: str) -> None:
    """Raise on a pair of independent DoFs that the earlier pairs already imply."""
    parent: dict[str, str] = {}
    grounded: set[str] = set()

    def root(d: str) -> str:
        while parent.get(d, d) != d:
            d = parent[d]
        return d
    for a, b in pairs:
        ra = root(a)
        rb = root(b) if b is not None else None
        if (rb is None and ra in grounded) or ra == rb or (
                rb is not None and ra in grounded and rb in grounded):
            raise ModelError(f'primal_assembly({name!r}): pair [{a!r}, {b!r}] is redundant '
                             f'(already implied by the other pairs)')
        if rb is None:
            grounded.add(ra)
        else:
            parent[rb] = ra
            if rb in grounded:
                grounded.add(ra)


def _pair_index(dofs: Sequence[str], pairs: Sequence[Pair]) -> tuple[np.ndarray, np.ndarray]:
    """Return the indices of (a, b) per pair; b = -1 for a grounding pair."""
    pos = {d: k for k, d in enumerate(dofs)}
    ia, ib, unknown = [], [], []
    for pr in pairs:
        if len(pr) != 2:
            raise ModelError(f'coupling pair {pr!r} must be (dof_a, dof_b or None)')
        a, b = pr
        for d in (a, b):
            if d is not None and d not in pos:
                unknown.append(d)
        if a == b:
            raise ModelError(f'coupling pair {pr!r} pairs a DoF with itself')
        ia.append(pos.get(a, -1))
        ib.append(-1 if b is None else pos.get(b, -1))
    if unknown:
        raise ModelError(f'coupling pairs name unknown DoFs {unknown[:8]}; known DoFs are '
                         f'e.g. {list(dofs)[:6]}')
    return np.array(ia, dtype=int), np.array(ib, dtype=int)


def _index(dofs: tuple[str, ...], names, what: str) -> np.ndarray:
    if names is None:
        return np.arange(len(dofs))
    pos = {d: k for k, d in enumerate(dofs)}
    bad = [d for d in names if d not in pos]
    if bad:
        raise ModelError(f'lmfbs: unknown {what} DoFs {bad[:8]}')
    return np.array([pos[d] for d in names], dtype=int)


class _Groups:
    """Union-find over DoF indices."""

    def __init__(self, n: int):
        self.parent = np.arange(n)

    def find(self, i: int) -> int:
        p = self.parent
        root = i
        while p[root] != root:
            root = p[root]
        while p[i] != root:
            p[i], i = root, p[i]
        return int(root)

    def union(self, a: int, b: int) -> None:
        ra, rb = self.find(a), self.find(b)
        if ra != rb:
            self.parent[rb] = ra


def _boolean_localization(B: sp.csr_matrix) -> tuple[sp.csr_matrix, list[int]] | None:
    """Exact ``L`` for a signed Boolean ``B`` and the DoF naming each column, or None."""
    n = B.shape[1]
    B = B.copy()
    B.eliminate_zeros()
    groups = _Groups(n)
    rep, fixed = {}, set()
    firsts = []
    for r in range(B.shape[0]):
        cols = B.indices[B.indptr[r]:B.indptr[r + 1]]
        vals = B.data[B.indptr[r]:B.indptr[r + 1]]
        if len(cols) == 1 and vals[0] == 1.0:
            firsts.append((int(cols[0]), None))
        elif len(cols) == 2 and sorted(vals) == [-1.0, 1.0]:
            a, b = (int(cols[0]), int(cols[1])) if vals[0] > 0 else (int(cols[1]), int(cols[0]))
            firsts.append((a, b))
            groups.union(a, b)
        else:
            return None
    for a, b in firsts:  # representative: '+1' DoF of the group's first row
        root = groups.find(a)
        rep.setdefault(root, a)
        if b is None:
            fixed.add(root)
    roots = np.array([groups.find(i) for i in range(n)], dtype=int)
    keep_cols = []
    for i in range(n):
        r = roots[i]
        if r not in fixed and rep.get(r, i) == i:
            keep_cols.append(i)
    col_of = {int(roots[i]): c for c, i in enumerate(keep_cols)}
    rows = [i for i in range(n) if int(roots[i]) in col_of]
    cols = [col_of[int(roots[i])] for i in rows]
    L = sp.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, len(keep_cols)))
    return L, keep_cols


def _check_not_empty(mats: dict, dofs: list[str], name: str) -> None:
    tot = sum(np.asarray(abs(a).sum(axis=1)).ravel() for a in mats.values())
    empty = [dofs[k] for k in np.flatnonzero(tot == 0)]
    if empty:
        raise ModelError(f'coupled system {name!r} is singular: DoFs {empty[:8]} have no '
                         f'mass, damping or stiffness (couple or ground them)')


def _solve_interface(BYB: np.ndarray, BY: np.ndarray, pairs: Sequence[Pair], frf) -> np.ndarray:
    """Solve ``(B Y B^T) lam = B Y`` per frequency; name the pairs if it is singular."""
    sv = np.linalg.svd(BYB, compute_uv=False)
    bad = np.flatnonzero(sv[:, -1] <= 1e-13 * sv[:, 0])
    if bad.size:
        k = int(bad[0])
        _, _, vh = np.linalg.svd(BYB[k])
        null = np.abs(vh[-1])
        culprits = [pairs[r] for r in np.flatnonzero(null > 0.1 * null.max())]
        where = f'{frf.f_hz[k]:.6g} Hz' if frf is not None else f'frequency line {k}'
        raise ModelError(f'LM-FBS interface matrix B Y B^T is singular at {where}: pairs '
                         f'{culprits[:6]} are redundant or not restrained')
    return np.linalg.solve(BYB, BY)
