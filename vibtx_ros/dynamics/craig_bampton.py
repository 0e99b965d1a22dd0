r"""
Craig-Bampton reduction of a substructure (paper eqs 14-17).

The DoFs are split into boundary ``b`` (kept, physical) and interior ``i``.
The interior displacement is spanned by static constraint modes and ``m``
fixed-interface modes,

.. math::

    \Phi^c_i = -K_{ii}^{-1} K_{ib},\qquad
    (K_{ii} - \omega_k^2 M_{ii})\,\phi_k = 0,\quad \phi_k^T M_{ii}\phi_k = 1,

    u = \begin{Bmatrix} u_b \\ u_i \end{Bmatrix}
      = \begin{bmatrix} I_b & 0 \\ \Phi^c_i & \Phi_i \end{bmatrix}
        \begin{Bmatrix} u_b \\ p_m \end{Bmatrix} = \Gamma p,
    \qquad \hat M = \Gamma^T M \Gamma,\ \hat C = \Gamma^T C \Gamma,\
    \hat K = \Gamma^T K \Gamma.

``n_modes = 0`` is Guyan (static) condensation. One sparse LU factorization
of :math:`K_{ii}` (symmetric minimum-degree ordering, no pivoting) serves both
the constraint modes and the shift-invert Lanczos iteration (ARPACK, shift
0) for the fixed-interface modes; small interiors use a dense solver.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from vibtx_ros.dynamics.system import Substructure
from vibtx_ros.errors import ModelError

__all__ = ['craig_bampton', 'expand']

DENSE_LIMIT = 600  # interior DoFs up to which the dense eigensolver is used


def craig_bampton(sub: Substructure, boundary: Sequence[str], n_modes: int, *,
                  name: str | None = None, permc_spec: str = 'MMD_AT_PLUS_A') -> Substructure:
    """
    Reduce ``sub`` to its boundary DoFs plus ``n_modes`` fixed-interface modes.

    Parameters
    ----------
    sub : Substructure
        Full model (dense or sparse matrices).
    boundary : sequence of str
        Boundary DoF names (kept physical, in this order): coupling points,
        input and output DoFs.
    n_modes : int
        Number of fixed-interface modes ``m`` (0: Guyan).
    name : str, optional
        Name of the reduced substructure and prefix of its modal coordinates
        ``'<name>.eta1' .. '<name>.eta<m>'``; default ``sub.name``.
    permc_spec : str
        Column ordering of :func:`scipy.sparse.linalg.splu` (fill reduction);
        ``'MMD_AT_PLUS_A'`` suits symmetric FE matrices.

    Returns
    -------
    Substructure
        Dense reduced matrices; ``meta['Gamma']`` (``(n_full, n_red)``),
        ``meta['full_dofs']``, ``meta['boundary']``, ``meta['f_fixed_hz']``
        (fixed-interface natural frequencies, Hz) and ``meta['nodes']`` if
        ``sub`` had them.

    Raises
    ------
    ModelError
        For unknown or repeated boundary DoFs, a bad ``n_modes`` or an interior
        that the boundary does not restrain (singular :math:`K_{ii}`).
    """
    name = sub.name if name is None else name
    b, i = _partition(sub, boundary)
    if int(n_modes) != n_modes or not 0 <= n_modes <= len(i):
        raise ModelError(f'craig_bampton({sub.name!r}): n_modes={n_modes!r} must be an '
                         f'integer in [0, {len(i)}] (number of interior DoFs)')
    K, M = sp.csr_matrix(sub.K), sp.csr_matrix(sub.M)
    Kii = K[i][:, i].tocsc()
    lu = _factor(Kii, sub, i, permc_spec)
    Phi_c = -lu.solve(K[i][:, b].toarray())
    w2, Phi = _fixed_interface_modes(Kii, M[i][:, i].tocsc(), lu, int(n_modes))
    Gamma = np.zeros((sub.n, len(b) + int(n_modes)))
    Gamma[b, np.arange(len(b))] = 1.0
    Gamma[i, :len(b)] = Phi_c
    Gamma[i, len(b):] = Phi
    red = {key: _project(getattr(sub, key), Gamma) for key in ('M', 'C', 'K')}
    dofs = tuple(boundary) + tuple(f'{name}.eta{k + 1}' for k in range(int(n_modes)))
    meta = {'Gamma': Gamma, 'full_dofs': sub.dofs, 'boundary': tuple(boundary),
            'f_fixed_hz': np.sqrt(np.maximum(w2, 0.0)) / (2 * np.pi), 'source': sub.name}
    if 'nodes' in sub.meta:
        meta['nodes'] = sub.meta['nodes']
    return Substructure(name, dofs, red['M'], red['C'], red['K'], meta)


def expand(reduced: Substructure, p: np.ndarray, dofs: Sequence[str] | None = None
           ) -> np.ndarray:
    r"""
    Recover the full physical displacements from reduced coordinates (eq. 16).

    .. math:: u = \Gamma p

    Parameters
    ----------
    reduced : Substructure
        Output of :func:`craig_bampton`.
    p : array_like
        Reduced coordinates along axis 0 for a 1-D/2-D array, or along
        axis -2 for frequency data ``(n_freq, n_dof, n_in)``.
    dofs : sequence of str, optional
        Names along that axis if it is not exactly ``reduced.dofs`` (for
        example the DoFs of a coupled system that contains this component).

    Returns
    -------
    numpy.ndarray
        ``u`` in the order of ``reduced.meta['full_dofs']``.

    Raises
    ------
    ModelError
        If ``reduced`` has no ``Gamma`` or ``p`` has the wrong size.
    """
    Gamma = reduced.meta.get('Gamma')
    if Gamma is None:
        raise ModelError(f'substructure {reduced.name!r} is not a Craig-Bampton reduction '
                         f'(no meta["Gamma"])')
    p = np.asarray(p)
    axis = 0 if p.ndim <= 2 else p.ndim - 2
    if dofs is not None:
        pos = {d: k for k, d in enumerate(dofs)}
        missing = [d for d in reduced.dofs if d not in pos]
        if missing:
            raise ModelError(f'expand({reduced.name!r}): DoFs {missing[:6]} not among dofs')
        p = np.take(p, [pos[d] for d in reduced.dofs], axis=axis)
    if p.shape[axis] != Gamma.shape[1]:
        raise ModelError(f'expand({reduced.name!r}): p has {p.shape[axis]} rows along axis '
                         f'{axis}, expected {Gamma.shape[1]} reduced DoFs')
    return Gamma @ p


def _partition(sub: Substructure, boundary: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    if isinstance(boundary, str):
        raise ModelError(f'boundary must be a sequence of DoF names, got the string '
                         f'{boundary!r}')
    b = sub.index(list(boundary))
    if len(set(b.tolist())) != len(b):
        raise ModelError(f'craig_bampton({sub.name!r}): repeated boundary DoFs in '
                         f'{list(boundary)}')
    mask = np.ones(sub.n, dtype=bool)
    mask[b] = False
    return b, np.flatnonzero(mask)


def _factor(Kii: sp.csc_matrix, sub: Substructure, i: np.ndarray, permc_spec: str):
    """
    Sparse LU of ``K_ii``; a (near-)zero pivot means an unrestrained interior.

    ``K_ii`` of a restrained structure is SPD, so the symmetric ordering is
    kept by factorizing without pivoting (SuperLU symmetric mode), which
    for FE matrices needs about half the fill of the default COLAMD with
    partial pivoting. If that factorization is inaccurate (an indefinite
    matrix), it is redone with pivoting.
    """
    if Kii.shape[0] == 0:
        return _EmptyLU()
    try:
        lu = spla.splu(Kii, permc_spec=permc_spec, diag_pivot_thresh=0.0,
                       options={'SymmetricMode': True})
        if not _accurate(lu, Kii):
            lu = spla.splu(Kii, permc_spec='COLAMD')
    except RuntimeError as exc:
        raise ModelError(f'craig_bampton({sub.name!r}): K_ii is singular ({exc}); the '
                         f'boundary does not restrain the interior (add boundary DoFs)') from None
    d = np.abs(lu.U.diagonal())
    if d.min() <= 1e-13 * d.max():
        j = int(lu.perm_c[int(d.argmin())])
        raise ModelError(f'craig_bampton({sub.name!r}): K_ii is singular near interior DoF '
                         f'{sub.dofs[i[j]]!r}: the boundary does not restrain a mechanism '
                         f'or rigid-body motion of the interior')
    return lu


def _accurate(lu, A: sp.csc_matrix) -> bool:
    """Check a factorization by the residual of one solve with a random right-hand side."""
    x = np.random.default_rng(0).standard_normal(A.shape[0])
    b = A @ x
    with np.errstate(all='ignore'):
        r = A @ lu.solve(b) - b
    return bool(np.all(np.isfinite(r)) and np.abs(r).max() <= 1e-8 * np.abs(b).max())


class _EmptyLU:
    """Stand-in factorization of a 0 x 0 matrix."""

    def solve(self, rhs):
        return np.zeros((0,) + np.shape(rhs)[1:])


def _fixed_interface_modes(Kii, Mii, lu, m: int) -> tuple[np.ndarray, np.ndarray]:
    """Return the ``m`` lowest eigenpairs of (K_ii, M_ii), mass-normalized."""
    n = Kii.shape[0]
    if m == 0:
        return np.zeros(0), np.zeros((n, 0))
    if n <= DENSE_LIMIT or m >= n - 1:
        w2, Phi = _dense_modes(Kii.toarray(), Mii.toarray(), m)
    else:
        op = spla.LinearOperator((n, n), matvec=lu.solve, dtype=float)
        w2, Phi = spla.eigsh(Kii, k=m, M=Mii, sigma=0.0, which='LM', OPinv=op)
    order = np.argsort(w2)
    w2, Phi = w2[order], Phi[:, order]
    mass = np.einsum('ik,ik->k', Phi, Mii @ Phi)
    if mass.min() <= 0.0:
        raise ModelError('fixed-interface mode with zero modal mass: M_ii is singular on the '
                         'requested modes; keep fewer modes')
    return w2, Phi / np.sqrt(mass)


def _dense_modes(K: np.ndarray, M: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray]:
    """
    Lowest ``m`` eigenpairs from the inverted dense problem ``M phi = (1/w2) K phi``.

    Inverting keeps the low modes accurate when ``K`` is ill-conditioned (stiff
    axial terms) and admits a singular ``M`` (massless interior DoFs).
    """
    n = K.shape[0]
    theta, Phi = sla.eigh(M, K, subset_by_index=[n - m, n - 1])
    if theta.min() <= 0.0:
        raise ModelError(f'only {int((theta > 0).sum())} fixed-interface modes have mass; '
                         f'asked for {m}')
    return 1.0 / theta, Phi


def _project(A, Gamma: np.ndarray) -> np.ndarray:
    """Return ``Gamma^T A Gamma`` as a dense array (symmetrized if ``A`` is symmetric)."""
    R = Gamma.T @ np.asarray(A @ Gamma)
    asym = abs(A - A.T).max() if sp.issparse(A) else np.abs(A - A.T).max()
    if asym <= 1e-13 * max(abs(A).max(), 1e-300):
        R = 0.5 * (R + R.T)
    return R
