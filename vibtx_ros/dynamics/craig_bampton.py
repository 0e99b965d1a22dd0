# SPDX-License-Identifier: Apache-2.0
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

``n_modes = 0`` is Guyan (static) condensation. One factorization of
:math:`K_{ii}` serves both the constraint modes (all right-hand sides in one
solve) and the shift-invert Lanczos iteration (ARPACK, shift 0) for the
fixed-interface modes; small interiors (``DENSE_LIMIT``) use a dense
eigensolver.

The factorization is chosen by a bandwidth rule. With a reverse Cuthill-McKee
ordering :math:`P`, if the half-bandwidth of :math:`P K_{ii} P^T` is at most
``BAND_LIMIT`` (and the band fits in ``BAND_MAX_ENTRIES``), :math:`K_{ii}` is
factorized by LAPACK's banded Cholesky (``dpbtrf``, solves ``dpbtrs``); chains
and strips of beams, as every shipped linkage and trailed frame, have narrow
bands. Otherwise, or if :math:`K_{ii}` is not symmetric positive definite, a
sparse LU (SuperLU, symmetric minimum-degree ordering, no pivoting) is used.
``BAND_LIMIT`` is the crossover the reduction benchmark (:mod:`vibtx_ros.bench.reduction`,
README "Benchmarks") finds for beam grids: a banded solve reads the whole band,
SuperLU its factors plus a per-supernode overhead.

Which path serves what: the shipped models (a few hundred DoFs) take the banded
Cholesky and the dense eigensolver; SuperLU (wide bands, or a :math:`K_{ii}` that
is not SPD) and ARPACK (interiors above ``DENSE_LIMIT``) serve FE models at the
README's documented scale goal (30,000 DoFs, 50 modes).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.sparse.csgraph import reverse_cuthill_mckee

from vibtx_ros.dynamics.partition import Partition
from vibtx_ros.dynamics.system import Constraint, Substructure, as_dense
from vibtx_ros.errors import ModelError

__all__ = ['craig_bampton', 'expand', 'fixed_interface_modes']

DENSE_LIMIT = 600  # interior DoFs up to which the dense eigensolver is used
BAND_LIMIT = 128  # RCM half-bandwidth of K_ii up to which the banded Cholesky is used
BAND_MAX_ENTRIES = 1 << 25  # band storage limit (256 MB of float64)
ARPACK_TOL = 1e-12  # relative Ritz residual; eigenvalue errors are ~ its square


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
        ``'MMD_AT_PLUS_A'`` suits symmetric FE matrices. Used when the banded
        Cholesky is not (see the module notes).

    Returns
    -------
    Substructure
        Dense reduced matrices; ``boundary``; the ``constraint`` of ``sub``
        composed with ``Gamma`` (every named DoF of the full model),
        its ``prescribed`` boundary DoFs and ``lumped`` elements; provenance
        ``meta['Gamma']`` (``(n_full, n_red)``), ``meta['full_dofs']``,
        ``meta['f_fixed_hz']`` (fixed-interface natural frequencies, Hz),
        ``meta['factorization']`` (how :math:`K_{ii}` was factorized) and the
        geometry keys of ``sub.meta``.

    Raises
    ------
    ModelError
        For unknown or repeated boundary DoFs, a bad ``n_modes`` or an interior
        that the boundary does not restrain (singular :math:`K_{ii}`).
    """
    name = sub.name if name is None else name
    part = Partition(sub, boundary, sparse=True)  # interior free, boundary prescribed
    b, i = part.g, part.f
    if int(n_modes) != n_modes or not 0 <= n_modes <= len(i):
        raise ModelError(f'craig_bampton({sub.name!r}): n_modes={n_modes!r} must be an '
                         f'integer in [0, {len(i)}] (number of interior DoFs)')
    Kii = part.Kff
    lu = _factor(Kii, sub, i, permc_spec)
    Phi_c = -lu.solve(part.Kfg)
    w2, Phi = fixed_interface_modes(Kii, part.Mff, int(n_modes), lu=lu)
    Gamma = np.zeros((sub.n, len(b) + int(n_modes)))
    Gamma[b, np.arange(len(b))] = 1.0
    Gamma[i, :len(b)] = Phi_c
    Gamma[i, len(b):] = Phi
    red = {key: _project(getattr(sub, key), Gamma) for key in ('M', 'C', 'K')}
    dofs = tuple(boundary) + tuple(f'{name}.eta{k + 1}' for k in range(int(n_modes)))
    meta = {'Gamma': Gamma, 'full_dofs': sub.dofs,
            'f_fixed_hz': np.sqrt(np.maximum(w2, 0.0)) / (2 * np.pi), 'source': sub.name,
            'factorization': lu.kind}
    for key in ('nodes', 'points', 'kind', 'pivots', 'cog_node', 'implement_on_pins'):
        if key in sub.meta:
            meta[key] = sub.meta[key]
    con = None
    if sub.constraint is not None:  # the named DoFs of the full model, through Gamma
        con = Constraint(sub.constraint.dofs, sp.csr_matrix(sub.constraint.T @ Gamma))
    kept = set(boundary)
    return Substructure(name, dofs, red['M'], red['C'], red['K'], meta, constraint=con,
                        boundary=tuple(boundary),
                        prescribed=tuple(d for d in sub.prescribed if d in kept),
                        lumped=sub.lumped)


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


def _factor(Kii: sp.csc_matrix, sub: Substructure, i: np.ndarray, permc_spec: str):
    """
    Factorize ``K_ii``; a (near-)zero pivot means an unrestrained interior.

    A banded Cholesky (:class:`_BandedCholesky`) if ``K_ii`` is symmetric
    positive definite with a small enough RCM bandwidth; otherwise a sparse
    LU. ``K_ii`` of a restrained structure is SPD, so the symmetric ordering
    is kept by factorizing without pivoting (SuperLU symmetric mode), which
    for FE matrices needs about half the fill of the default COLAMD with
    partial pivoting. If that factorization is inaccurate (an indefinite
    matrix), it is redone with pivoting.
    """
    if Kii.shape[0] == 0:
        return _EmptyLU()
    band = _BandedCholesky.build(Kii)
    if band is not None:
        return band
    try:
        lu = spla.splu(Kii, permc_spec=permc_spec, diag_pivot_thresh=0.0,
                       options={'SymmetricMode': True})
        kind = f'SuperLU ({permc_spec}, symmetric mode)'
        if not _accurate(lu, Kii):
            lu = spla.splu(Kii, permc_spec='COLAMD')
            kind = 'SuperLU (COLAMD, partial pivoting)'
    except RuntimeError as exc:
        raise ModelError(f'craig_bampton({sub.name!r}): K_ii is singular ({exc}); the '
                         f'boundary does not restrain the interior (add boundary DoFs)') from None
    d = np.abs(lu.U.diagonal())
    if d.min() <= 1e-13 * d.max():
        j = int(lu.perm_c[int(d.argmin())])
        raise ModelError(f'craig_bampton({sub.name!r}): K_ii is singular near interior DoF '
                         f'{sub.dofs[i[j]]!r}: the boundary does not restrain a mechanism '
                         f'or rigid-body motion of the interior')
    return _SuperLU(lu, kind)


class _SuperLU:
    """A SuperLU factorization and how it was made."""

    def __init__(self, lu, kind: str):
        self.lu, self.kind = lu, kind

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        return self.lu.solve(rhs)


class _BandedCholesky:
    r"""
    Banded Cholesky factor of an SPD matrix in reverse Cuthill-McKee order.

    :math:`P A P^T = U^T U` with ``U`` stored in LAPACK upper band form;
    :math:`A^{-1} b = P^T U^{-1} U^{-T} P b`.
    """

    def __init__(self, cb: np.ndarray, perm: np.ndarray):
        self.cb, self.perm = cb, perm
        self.kind = f'banded Cholesky (RCM, half-bandwidth {cb.shape[0] - 1})'

    @classmethod
    def build(cls, A: sp.spmatrix) -> _BandedCholesky | None:
        """Return the factor, or None if ``A`` is too wide, not symmetric or not SPD."""
        A = sp.csr_matrix(A)
        A.sum_duplicates()
        n = A.shape[0]
        perm = reverse_cuthill_mckee(A, symmetric_mode=True)
        Ap = A[perm][:, perm].tocoo()
        up = Ap.row <= Ap.col
        r, c = Ap.row[up], Ap.col[up]
        bw = int((c - r).max(initial=0))
        if bw > BAND_LIMIT or (bw + 1) * n > BAND_MAX_ENTRIES:
            return None
        scale = abs(A).max()
        if not scale > 0 or abs(A - A.T).max() > 1e-13 * scale:
            return None  # the band holds the upper triangle only
        ab = np.zeros((bw + 1, n))
        ab[bw + r - c, c] = Ap.data[up]
        try:
            cb = sla.cholesky_banded(ab, overwrite_ab=True, lower=False, check_finite=False)
        except np.linalg.LinAlgError:
            return None  # not positive definite: the sparse LU reports or handles it
        d = cb[bw] ** 2  # pivots
        if not np.all(np.isfinite(d)) or d.min() <= 1e-13 * d.max():
            return None
        return cls(cb, perm)

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        rhs = np.asarray(rhs)
        x = np.empty(rhs.shape, dtype=np.result_type(rhs, float))
        x[self.perm] = sla.cho_solve_banded((self.cb, False), rhs[self.perm],
                                            check_finite=False)
        return x


def _accurate(lu, A: sp.csc_matrix) -> bool:
    """Check a factorization by the residual of one solve with a random right-hand side."""
    x = np.random.default_rng(0).standard_normal(A.shape[0])
    b = A @ x
    with np.errstate(all='ignore'):
        r = A @ lu.solve(b) - b
    return bool(np.all(np.isfinite(r)) and np.abs(r).max() <= 1e-8 * np.abs(b).max())


class _EmptyLU:
    """Stand-in factorization of a 0 x 0 matrix."""

    kind = 'none (no interior DoFs)'

    def solve(self, rhs):
        return np.zeros((0,) + np.shape(rhs)[1:])


def fixed_interface_modes(Kii, Mii, m: int | None = None, *, lu=None
                          ) -> tuple[np.ndarray, np.ndarray]:
    r"""
    Return the ``m`` lowest eigenpairs of :math:`(K_{ii}, M_{ii})`, mass-normalized.

    The one eigen policy for fixed-interface modes (this reduction and the
    modal damping of :func:`~vibtx_ros.dynamics.models.building_blocks.modal_damping`):
    a dense interior (up to ``DENSE_LIMIT`` DoFs, or nearly all modes asked
    for) solves the inverted problem :math:`M\phi = \omega^{-2} K\phi`
    (:func:`_dense_modes`), which keeps the low modes accurate when
    :math:`K_{ii}` is ill-conditioned (stiff axial beam terms) and admits a
    singular :math:`M_{ii}`; a larger one uses shift-invert Lanczos (ARPACK,
    shift 0) on the factorization ``lu``.

    Parameters
    ----------
    Kii, Mii : numpy.ndarray or scipy.sparse matrix
        Interior stiffness (symmetric positive definite) and mass (symmetric
        positive semi-definite).
    m : int, optional
        Number of modes; default all of them.
    lu : object, optional
        Factorization of ``Kii`` with a ``solve`` method (:func:`_factor`);
        without it the dense eigensolver is used whatever the size.

    Returns
    -------
    w2 : numpy.ndarray
        ``(m,)`` squared circular frequencies, ascending, rad^2/s^2.
    Phi : numpy.ndarray
        ``(n, m)`` modes with :math:`\Phi^T M_{ii} \Phi = I`.

    Raises
    ------
    ModelError
        If fewer than ``m`` modes have mass.
    numpy.linalg.LinAlgError
        If the dense ``Kii`` is not positive definite.
    """
    n = Kii.shape[0]
    m = n if m is None else int(m)
    if m == 0:
        return np.zeros(0), np.zeros((n, 0))
    if lu is None or n <= DENSE_LIMIT or m >= n - 1:
        w2, Phi = _dense_modes(as_dense(Kii), as_dense(Mii), m)
    else:
        op = spla.LinearOperator((n, n), matvec=lu.solve, dtype=float)
        w2, Phi = spla.eigsh(Kii, k=m, M=Mii, sigma=0.0, which='LM', OPinv=op,
                             ncv=_ncv(m, n), tol=ARPACK_TOL)
    order = np.argsort(w2)
    w2, Phi = w2[order], Phi[:, order]
    mass = np.einsum('ik,ik->k', Phi, Mii @ Phi)
    if mass.min() <= 0.0:
        raise ModelError('fixed-interface mode with zero modal mass: M_ii is singular on the '
                         'requested modes; keep fewer modes')
    return w2, Phi / np.sqrt(mass)


def _ncv(m: int, n: int) -> int:
    """
    Lanczos basis size for ``m`` modes: ``m + max(10, 0.7 m)``, at least 20.

    ARPACK's default ``2 m + 1`` costs more orthogonalization per restart than
    it saves in restarts for ``m`` >= 20 (30,246 DoFs, 50 modes: 105 instead
    of 128 solves, 0.3 s less).
    """
    return int(min(n, max(20, m + max(10, (7 * m) // 10))))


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
