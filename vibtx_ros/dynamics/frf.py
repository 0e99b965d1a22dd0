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
computed once,

.. math::

    \begin{bmatrix}0 & I\\ -M^{-1}K & -M^{-1}C\end{bmatrix} = V\Lambda V^{-1},
    \qquad H(\omega) = \sum_r \frac{V_{o r}\,(V^{-1}B)_{r i}}{j\omega - \lambda_r},

exact for any (non-proportional) damping; it costs
:math:`O(n_{freq}\,n_{modes}\,n_{out}\,n_{in})` after one :math:`O(n^3)`
eigen-decomposition, and is checked against a direct solve at one frequency
(falling back to the direct solve if the eigenvectors are ill-conditioned).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from vibtx_ros.dynamics.system import Substructure, as_dense
from vibtx_ros.errors import ModelError

__all__ = [
    'FRF',
    'KINDS',
    'displacement_transmissibility',
    'force_transmissibility',
    'natural_modes',
    'receptance',
]

KINDS = ('receptance', 'mobility', 'inertance', 'transmissibility', 'force-transmissibility')
_ORDER = {'receptance': 0, 'mobility': 1, 'inertance': 2}
SPARSE_LIMIT = 3000  # free DoFs above which the direct solve factorizes sparse matrices
MODAL_LIMIT = 1500  # free DoFs above which 'auto' does not try modal superposition
CHUNK_BYTES = 2 ** 26  # memory per batch of dense dynamic-stiffness matrices
MODAL_CHUNK = 256  # frequency lines per block of the modal residue sum (cache-sized buffers)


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
    sysm = _Partitioned(sub, grounded)
    outputs = sysm.free_names if outputs is None else tuple(outputs)
    inputs = sysm.free_names if inputs is None else tuple(inputs)
    o, i = sysm.free_index(outputs), sysm.free_index(inputs)
    P0 = np.zeros((sysm.n, len(i)))
    P0[i, np.arange(len(i))] = 1.0
    f = np.asarray(f_hz, dtype=float).ravel()
    data, used = _response(sysm, f, o, (P0,), method)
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
    sysm = _Partitioned(sub, fixed)
    o = sysm.free_index(outs)
    g = sysm.fixed_index(bases)
    P = tuple(-a[:, g] for a in (sysm.Kfg, sysm.Cfg, sysm.Mfg))
    f = np.asarray(f_hz, dtype=float).ravel()
    data, used = _response(sysm, f, o, P, method)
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
    sysm = _Partitioned(sub, fixed)
    j = sysm.free_index(forces)
    g = sysm.fixed_index(blocked)
    P0 = np.zeros((sysm.n, len(j)))
    P0[j, np.arange(len(j))] = 1.0
    f = np.asarray(f_hz, dtype=float).ravel()
    X, used = _response(sysm, f, np.arange(sysm.n), (P0,), method)
    w = 2 * np.pi * f
    Dgf = (sysm.Kgf[g][None] + 1j * w[:, None, None] * sysm.Cgf[g][None]
           - (w ** 2)[:, None, None] * sysm.Mgf[g][None])
    data = -(Dgf @ X)
    return FRF(f, data, blocked, forces, 'force-transmissibility',
               {'method': used, 'grounded': tuple(grounded)})


def natural_modes(sub: Substructure, grounded: Sequence[str] = ()
                  ) -> tuple[np.ndarray, np.ndarray]:
    r"""
    Damped natural frequencies and damping ratios from the state-space roots.

    The roots of :math:`\det(\lambda^2 M + \lambda C + K) = 0` are found from
    the pencil :math:`\lambda\,\mathrm{diag}(I, M)\,y =
    \begin{bmatrix}0 & I\\ -K & -C\end{bmatrix} y` (massless DoFs give
    infinite roots, which are dropped). For each underdamped pair
    :math:`\lambda = -\zeta\omega_n \pm j\omega_n\sqrt{1-\zeta^2}`,

    .. math:: f = \frac{\lvert\lambda\rvert}{2\pi},\qquad
              \zeta = -\frac{\mathrm{Re}\,\lambda}{\lvert\lambda\rvert}.

    Rigid-body and overdamped (real) roots are omitted. Dense: reduce large
    models first.

    Parameters
    ----------
    sub : Substructure
        System.
    grounded : sequence of str
        DoFs held at zero.

    Returns
    -------
    f_hz, zeta : numpy.ndarray
        Undamped natural frequencies (Hz) and damping ratios, ascending in f.
    """
    sysm = _Partitioned(sub, grounded)
    n = sysm.n
    Z, eye = np.zeros((n, n)), np.eye(n)
    A = np.block([[Z, eye], [-as_dense(sysm.Kff), -as_dense(sysm.Cff)]])
    E = np.block([[eye, Z], [Z, as_dense(sysm.Mff)]])
    lam = sla.eig(A, E, right=False)
    lam = lam[np.isfinite(lam)]
    mag = np.abs(lam)
    scale = mag.max() if mag.size else 1.0
    keep = (lam.imag > 1e-9 * mag) & (mag > 1e-12 * scale)
    lam, mag = lam[keep], mag[keep]
    order = np.argsort(mag)
    return mag[order] / (2 * np.pi), -lam.real[order] / mag[order]


# ---------------------------------------------------------------------- internals
def _names(x) -> tuple[str, ...]:
    return (x,) if isinstance(x, str) else tuple(x)


class _Partitioned:
    """Free/fixed partition of a substructure's matrices (dense free block)."""

    def __init__(self, sub: Substructure, fixed: Sequence[str]):
        fixed = tuple(fixed)
        g = sub.index(list(fixed)) if fixed else np.zeros(0, dtype=int)
        mask = np.ones(sub.n, dtype=bool)
        mask[g] = False
        f = np.flatnonzero(mask)
        self.sub, self.f, self.g = sub, f, g
        self.free_names = tuple(sub.dofs[k] for k in f)
        self.fixed_names = fixed
        self.n = len(f)
        self.sparse = self.n > SPARSE_LIMIT and sp.issparse(sub.K)
        for key in ('M', 'C', 'K'):
            a = getattr(sub, key)
            if self.sparse:
                a = sp.csr_matrix(a)
                setattr(self, key + 'ff', a[f][:, f].tocsc())
                setattr(self, key + 'fg', as_dense(a[f][:, g]))
                setattr(self, key + 'gf', as_dense(a[g][:, f]))
            else:
                a = as_dense(a)
                setattr(self, key + 'ff', a[np.ix_(f, f)])
                setattr(self, key + 'fg', a[np.ix_(f, g)])
                setattr(self, key + 'gf', a[np.ix_(g, f)])
        self._lookup = {d: k for k, d in enumerate(self.free_names)}

    def free_index(self, names: Sequence[str]) -> np.ndarray:
        bad = [d for d in names if d not in self._lookup]
        if bad:
            fixed = [d for d in bad if d in self.fixed_names]
            if fixed:
                raise ModelError(f'DoFs {fixed} are grounded/prescribed and cannot be '
                                 f'used as free outputs or force inputs')
            self.sub.index(bad)  # raises with the substructure's message
        return np.array([self._lookup[d] for d in names], dtype=int)

    def fixed_index(self, names: Sequence[str]) -> np.ndarray:
        pos = {d: k for k, d in enumerate(self.fixed_names)}
        return np.array([pos[d] for d in names], dtype=int)


def _response(sysm: _Partitioned, f: np.ndarray, out: np.ndarray, P: tuple, method: str
              ) -> tuple[np.ndarray, str]:
    """
    Return ``X[k] = D_ff(w_k)^{-1} sum_p (j w_k)^p P[p]`` at rows ``out``, and the method.

    ``P`` are ``(n_free, n_in)`` input matrices, coefficients of powers of jw.
    """
    if method not in ('auto', 'direct', 'modal'):
        raise ModelError(f"FRF method {method!r} is not 'auto', 'direct' or 'modal'")
    if sysm.n == 0:
        raise ModelError(f'substructure {sysm.sub.name!r} has no free DoFs')
    if method != 'direct' and not sysm.sparse and (method == 'modal' or sysm.n <= MODAL_LIMIT):
        modal = _Modal.build(sysm)
        if modal is not None and len(f):
            with np.errstate(divide='ignore', invalid='ignore'):
                X = modal.response(f, out, P)
            if not np.all(np.isfinite(X)):  # a pole on a frequency line (0 Hz rigid body)
                return _direct(sysm, f, out, P), 'direct'
            k = len(f) // 2
            ref = _direct(sysm, f[k:k + 1], out, P)
            scale = np.abs(ref).max()
            if np.abs(X[k:k + 1] - ref).max() <= 1e-9 * max(scale, 1e-300):
                return X, 'modal'
        if method == 'modal':
            raise ModelError(f'modal superposition is not usable for {sysm.sub.name!r} '
                             f'(singular mass matrix or ill-conditioned eigenvectors: '
                             f'rigid-body or defective modes); use method="direct"')
    return _direct(sysm, f, out, P), 'direct'


def _poly_rhs(P: tuple, jw: np.ndarray) -> np.ndarray:
    """Return ``sum_p (jw)^p P[p]`` as ``(n_freq, n, n_in)``."""
    return sum((jw ** p)[:, None, None] * np.asarray(Pp)[None] for p, Pp in enumerate(P))


def _direct(sysm: _Partitioned, f: np.ndarray, out: np.ndarray, P: tuple) -> np.ndarray:
    w = 2 * np.pi * f
    n = sysm.n
    if sysm.sparse:
        res = []
        for wk in w:
            D = (sysm.Kff + 1j * wk * sysm.Cff - wk * wk * sysm.Mff).tocsc()
            rhs = _poly_rhs(P, np.array([1j * wk]))[0]
            res.append(_solve_or_raise(lambda D=D, rhs=rhs: spla.splu(D).solve(rhs),
                                       sysm, wk)[out])
        return np.array(res).reshape(len(w), len(out), -1)
    chunk = max(1, int(CHUNK_BYTES // (16 * n * n)))
    res = []
    for s in range(0, len(w), chunk):
        wc = w[s:s + chunk]
        D = (sysm.Kff[None] + 1j * wc[:, None, None] * sysm.Cff[None]
             - (wc ** 2)[:, None, None] * sysm.Mff[None])
        rhs = _poly_rhs(P, 1j * wc)
        res.append(_solve_or_raise(lambda D=D, rhs=rhs: np.linalg.solve(D, rhs),
                                   sysm, wc)[:, out])
    return np.concatenate(res, axis=0) if res else np.zeros((0, len(out), P[0].shape[1]),
                                                            dtype=complex)


def _solve_or_raise(fn, sysm: _Partitioned, w):
    try:
        out = fn()
        if not np.all(np.isfinite(out)):
            raise np.linalg.LinAlgError
        return out
    except (np.linalg.LinAlgError, RuntimeError):
        f = np.atleast_1d(w) / (2 * np.pi)
        raise ModelError(f'dynamic stiffness of {sysm.sub.name!r} is singular between '
                         f'{f.min():.6g} and {f.max():.6g} Hz (unrestrained rigid-body '
                         f'motion at 0 Hz, or DoFs with no mass, damping or stiffness: '
                         f'{_empty_dofs(sysm)[:6]})') from None


def _empty_dofs(sysm: _Partitioned) -> list[str]:
    tot = np.zeros(sysm.n)
    for key in ('Mff', 'Cff', 'Kff'):
        a = getattr(sysm, key)
        tot += np.asarray(abs(a).sum(axis=1)).ravel()
    return [sysm.free_names[k] for k in np.flatnonzero(tot == 0)]


@dataclass
class _Modal:
    r"""
    State-space eigen-decomposition of a free system, in balanced modal coordinates.

    With the undamped modes :math:`\Phi^T M \Phi = I`, :math:`\Phi^T K \Phi = \Omega^2`
    and :math:`C' = \Phi^T C \Phi`, the state :math:`z = [\Omega q;\ \dot q]`
    obeys :math:`\dot z = A z + [0;\ \Phi^T f]` with
    :math:`A = \begin{bmatrix}0 & \Omega\\ -\Omega & -C'\end{bmatrix}`, nearly
    skew-symmetric for light damping, so its eigenvectors are well conditioned.

    ``A`` is real: its poles are real or conjugate pairs with conjugate
    eigenvectors and residues, so only the poles with :math:`\mathrm{Im}\,\lambda
    \ge 0` are kept (``lam``: the ``n_pairs`` upper ones first, then the real
    ones) and each pair is summed as one real-coefficient term,

    .. math::

        \frac{\rho}{j\omega - \lambda} + \frac{\bar\rho}{j\omega - \bar\lambda}
        = \frac{2\,\mathrm{Re}\,\rho\; j\omega - 2\,\mathrm{Re}(\rho\bar\lambda)}
               {\lvert\lambda\rvert^2 - \omega^2 - 2j\omega\,\mathrm{Re}\,\lambda}.

    The rows of :math:`V^{-1}` needed for the residues (``left``, kept rows,
    the columns acting on :math:`\Phi^T f`) come without inverting :math:`V`
    when no mode is rigid: then :math:`S A` is symmetric for
    :math:`S = \mathrm{diag}(\Omega^2 / s^2, -I)` (:math:`s = \Omega`), so
    :math:`S v_r` is a left eigenvector and, for distinct poles,
    :math:`(V^{-1})_{r\cdot} = v_r^T S / (v_r^T S v_r)`. That
    :math:`S`-orthogonality is checked on a random probe vector; if it does
    not hold (repeated poles) or a mode is rigid, :math:`V` is LU-factorized.
    """

    lam: np.ndarray
    n_pairs: int
    top: np.ndarray
    left: np.ndarray
    Phi: np.ndarray
    s: np.ndarray

    @classmethod
    def build(cls, sysm: _Partitioned) -> _Modal | None:
        try:
            w2, Phi = sla.eigh(sysm.Kff, sysm.Mff)
        except (np.linalg.LinAlgError, ValueError):
            return None  # singular mass matrix
        n = sysm.n
        om = np.sqrt(np.maximum(w2, 0.0))
        s = np.where(om > 1e-8 * max(om.max(), 1e-300), om, 1.0)
        A = np.zeros((2 * n, 2 * n), order='F')
        A[:n, n:] = np.diag(s)
        A[n:, :n] = -np.diag(w2 / s)
        A[n:, n:] = -(Phi.T @ sysm.Cff @ Phi)
        lwork = int(sla.lapack.dgeev_lwork(2 * n, compute_vl=0, compute_vr=1)[0].real)
        wr, wi, _, vr, info = sla.lapack.dgeev(A, compute_vl=0, compute_vr=1, lwork=lwork,
                                               overwrite_a=1)
        up, real = np.flatnonzero(wi > 0), np.flatnonzero(wi == 0)
        if (info != 0 or 2 * len(up) + len(real) != 2 * n
                or np.any(up + 1 >= 2 * n) or np.any(wi[np.minimum(up + 1, 2 * n - 1)] >= 0)):
            return None
        lam = np.concatenate([wr[up] + 1j * wi[up], wr[real]])
        Vk = np.concatenate([vr[:, up] + 1j * vr[:, up + 1], vr[:, real]], axis=1)
        left = None
        if np.all(s == om):  # no rigid mode: left eigenvectors S v (class docstring)
            left = _left_by_symmetry(Vk, len(up), (w2 / s) / s)
        if left is None:
            V = np.empty((2 * n, 2 * n), dtype=complex)
            V[:, up], V[:, real] = Vk[:, :len(up)], vr[:, real]
            V[:, up + 1] = Vk[:, :len(up)].conj()
            lu = sla.lu_factor(V, check_finite=False)
            if not np.all(np.isfinite(lu[0])) or np.abs(np.diag(lu[0])).min() == 0.0:
                return None
            E = np.zeros((2 * n, n))
            E[n:] = np.eye(n)
            left = sla.lu_solve(lu, E, check_finite=False)[np.concatenate([up, real])]
        return cls(lam, len(up), Vk[:n], left, Phi, s)

    def response(self, f: np.ndarray, out: np.ndarray, P: tuple) -> np.ndarray:
        r"""
        Return ``sum_p (jw)^p H(w) P[p]`` at rows ``out``: ``(n_freq, n_out, n_in)``.

        Residues :math:`\rho_r = L_{\cdot r} R_{r\cdot}` of the kept poles, with
        :math:`L = \Phi_{out} s^{-1} V_{top}` and :math:`R = V^{-1}[0;\ \Phi^T P_p]`;
        the pole factors of every line and every power of :math:`j\omega`
        go through one real matrix product, then a Horner sum in :math:`j\omega`.
        """
        m, lam = self.n_pairs, self.lam
        n_modes, n_f, n_p = len(lam), len(f), len(P)
        L = (self.Phi[out] / self.s) @ self.top  # (n_out, n_modes)
        n_in = P[0].shape[1]
        k = len(out) * n_in
        # coefficient of (jw)^c in the numerators: column block c of Mc
        Mc = np.zeros((n_modes, (n_p + 1) * k))
        for p, Pp in enumerate(P):
            R = self.left @ (self.Phi.T @ Pp)  # (n_modes, n_in)
            res = (L.T[:, :, None] * R[:, None, :]).reshape(n_modes, k)
            Mc[:m, (p + 1) * k:(p + 2) * k] += 2.0 * res[:m].real
            Mc[:m, p * k:(p + 1) * k] -= 2.0 * (res[:m] * lam[:m].conj()[:, None]).real
            Mc[m:, p * k:(p + 1) * k] += res[m:].real
        w = 2 * np.pi * f
        X = np.empty((n_f, k), dtype=complex)
        step = max(1, min(n_f, MODAL_CHUNK))  # lines per block: small, reused buffers
        G = np.empty((2, step, n_modes))
        den = np.empty((step, n_modes))
        Y = np.empty((2 * step, (n_p + 1) * k))
        mag2 = lam[:m].real ** 2 + lam[:m].imag ** 2
        two_re = 2.0 * lam[:m].real
        for a in range(0, n_f, step):
            wc = w[a:a + step]
            nc = len(wc)
            _pole_factors(wc, mag2, two_re, lam[m:].real, G[:, :nc], den[:nc])
            Yc = np.matmul(G[:, :nc].reshape(2 * nc, n_modes), Mc, out=Y[:2 * nc])
            Yc = Yc.reshape(2, nc, n_p + 1, k)
            jw = (1j * wc)[:, None]
            Xc = Yc[0, :, n_p] + 1j * Yc[1, :, n_p]
            for c in range(n_p - 1, -1, -1):
                Xc *= jw
                Xc += Yc[0, :, c]
                Xc += 1j * Yc[1, :, c]
            X[a:a + nc] = Xc
        return X.reshape(n_f, len(out), n_in)


def _pole_factors(w: np.ndarray, mag2: np.ndarray, two_re: np.ndarray, mu: np.ndarray,
                  G: np.ndarray, den: np.ndarray) -> None:
    r"""
    Fill ``G[0] + j G[1]`` with the pole factors at ``w`` (rad/s), ``(len(w), n_modes)``.

    Pairs: :math:`1/(\lvert\lambda\rvert^2 - \omega^2 - 2j\omega\,\mathrm{Re}\,\lambda)`
    (``mag2``, ``two_re``); real poles :math:`\mu`:
    :math:`1/(j\omega - \mu) = (-\mu - j\omega)/(\mu^2 + \omega^2)`. ``den`` is scratch.
    """
    m = len(mag2)
    np.subtract(mag2[None], (w ** 2)[:, None], out=G[0, :, :m])
    np.multiply(w[:, None], two_re[None], out=G[1, :, :m])
    np.negative(mu[None], out=G[0, :, m:])
    np.negative(np.broadcast_to(w[:, None], (len(w), len(mu))), out=G[1, :, m:])
    np.multiply(G[0], G[0], out=den)
    den += G[1] * G[1]
    np.reciprocal(den, out=den)
    G *= den[None]


def _left_by_symmetry(Vk: np.ndarray, m: int, x: np.ndarray, tol: float = 1e-11
                      ) -> np.ndarray | None:
    r"""
    Kept rows of :math:`V^{-1}[:, n:]` from :math:`S`-orthogonality, or None.

    ``Vk`` are the kept eigenvectors (``m`` upper-half-plane ones first, then
    the real ones), :math:`S = \mathrm{diag}(x, -I)`. All eigenvectors
    :math:`W = [V_k,\ \bar V_{k,:m}]` must satisfy :math:`W^T S W = D`
    diagonal; checked as :math:`\lVert W^T S W z - D z\rVert_\infty \le
    \mathrm{tol}\,\min\lvert D\rvert` on a random unit-modulus ``z``.
    """
    n = len(x)
    top, bot = Vk[:n], Vk[n:]
    d = np.einsum('ir,i,ir->r', top, x, top) - np.einsum('ir,ir->r', bot, bot)
    dmin = np.abs(d).min() if d.size else 0.0
    if not dmin > 0.0:
        return None
    W = np.concatenate([Vk, Vk[:, :m].conj()], axis=1)
    D = np.concatenate([d, d[:m].conj()])
    z = np.exp(2j * np.pi * np.random.default_rng(0).random(W.shape[1]))
    y = W @ z
    y[:n] *= x
    y[n:] *= -1.0
    if np.abs(W.T @ y - D * z).max() > tol * dmin:
        return None
    return -(bot.T / d[:, None])
