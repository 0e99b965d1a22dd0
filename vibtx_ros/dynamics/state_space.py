# SPDX-License-Identifier: Apache-2.0
r"""
The state-space object of a matrix model: poles, modes, frequency responses, FOH sampling.

For the free DoFs of a :class:`~vibtx_ros.dynamics.partition.Partition`
(prescribed DoFs driven or held) ``M u'' + C u' + K u = f`` has the
first-order form, with :math:`x = [u;\ \dot u]`,

.. math::

    \dot x = A x + B w,\qquad
    A = \begin{bmatrix}0 & I\\ -M^{-1}K & -M^{-1}C\end{bmatrix},\qquad
    w = [u_g;\ \dot u_g;\ \ddot u_g;\ F],

``w`` stacking the driven prescribed DoFs' motion (ground channels) and
the force channels. Everything that needs the eigen-decomposition of this
pencil asks the one :class:`StateSpace` (python-control's ``LTI`` has the
same shape: ``poles()``, ``damp()``, ``frequency_response()``):

* :meth:`StateSpace.poles`, :meth:`~StateSpace.damp`,
  :meth:`~StateSpace.natural_modes` (undamped natural frequency
  :math:`|\lambda|/2\pi` and :math:`\zeta = -\mathrm{Re}\,\lambda/|\lambda|`
  of each underdamped pair), :meth:`~StateSpace.decay_rates`;
* :meth:`~StateSpace.solve` (responses :math:`D_{ff}^{-1}\sum_p (j\omega)^p P_p`,
  by modal superposition checked against a direct solve, or directly) and
  :meth:`~StateSpace.frequency_response` (every channel to the output
  acceleration);
* :meth:`~StateSpace.foh` and :meth:`~StateSpace.modal_foh`, the system
  sampled with a first-order hold for :func:`vibtx_ros.sim.time_integration.simulate`.

The eigen-decomposition (:class:`_Modal`) is computed once, in balanced
modal coordinates, and cached; a singular mass matrix (massless free DoFs)
has none, and its poles come from the generalized pencil instead.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.linalg as sla
import scipy.sparse.linalg as spla

from vibtx_ros.dynamics.partition import Partition
from vibtx_ros.dynamics.system import Substructure, dof_row
from vibtx_ros.errors import ModelError

__all__ = ['MAX_MODAL_COND', 'MODAL_LIMIT', 'StateSpace']

MODAL_LIMIT = 1500  # free DoFs above which 'auto' does not try modal superposition
CHUNK_BYTES = 2 ** 26  # memory per batch of dense dynamic-stiffness matrices
MODAL_CHUNK_BYTES = 2 ** 21  # memory per block of lines of the modal residue sum (cache)
#: Largest eigenvector condition number accepted for marching in modal coordinates.
MAX_MODAL_COND = 1e10
#: Relative agreement with the direct solve that a modal answer must show.
MODAL_CHECK = 1e-9


class StateSpace:
    """
    First-order form of a partition's free DoFs, with named input channels and one output.

    Parameters
    ----------
    part : Partition
        Free and prescribed DoFs (ground DoFs prescribed).
    channels : sequence of Channel, optional
        Input channels (``quantity`` ``'ground_acceleration'`` on a prescribed
        DoF, ``'force'`` on a free one), the inputs of :meth:`frequency_response`
        and the columns of :attr:`B`.
    output : str, optional
        Output DoF (free) of :meth:`frequency_response`.
    name : str
        For messages.
    """

    def __init__(self, part: Partition, channels: Sequence = (), output: str | None = None,
                 name: str = ''):
        self.part = part
        self.channels = tuple(channels)
        self.output = output
        self.name = name or part.sub.name

    @classmethod
    def of(cls, sub: Substructure, prescribed: Sequence[str] = ()) -> StateSpace:
        """Return the state space of ``sub`` with ``prescribed`` DoFs held."""
        return cls(Partition(sub, prescribed))

    @property
    def n(self) -> int:
        """Number of free DoFs (half the number of states)."""
        return self.part.n

    @property
    def free(self) -> tuple[str, ...]:
        """Free DoFs: the order of ``u`` in the state ``x = [u; u']``."""
        return self.part.free_names

    # ------------------------------------------------------------------ poles
    @cached_property
    def modal(self) -> _Modal | None:
        """The eigen-decomposition in balanced modal coordinates (None if there is none)."""
        if self.part.sparse or self.n == 0:
            return None
        return _Modal.build(self.part)

    def poles(self) -> np.ndarray:
        r"""
        Finite roots of :math:`\det(\lambda^2 M + \lambda C + K) = 0`, rad/s (complex).

        Conjugate pairs appear twice; massless DoFs' infinite roots are dropped.
        """
        return self._poles

    @cached_property
    def _poles(self) -> np.ndarray:
        md = self.modal
        if md is not None:
            m = md.n_pairs
            return np.concatenate([md.lam, md.lam[:m].conj()])
        # no modal form (singular mass matrix): the generalized pencil
        # lambda diag(I, M) y = [[0, I], [-K, -C]] y, whose infinite roots are dropped
        p, n = self.part, self.n
        Z, eye = np.zeros((n, n)), np.eye(n)
        dense = (np.asarray(a.toarray() if hasattr(a, 'toarray') else a)
                 for a in (p.Kff, p.Cff, p.Mff))
        K, C, M = dense
        lam = sla.eig(np.block([[Z, eye], [-K, -C]]), np.block([[eye, Z], [Z, M]]),
                      right=False)
        return lam[np.isfinite(lam)]

    def damp(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        r"""
        Natural frequencies, damping ratios and poles (python-control's ``damp``).

        Returns
        -------
        wn : numpy.ndarray
            :math:`|\lambda|`, rad/s.
        zeta : numpy.ndarray
            :math:`-\mathrm{Re}\,\lambda / |\lambda|`.
        poles : numpy.ndarray
            The poles, rad/s (order of :meth:`poles`).
        """
        lam = self.poles()
        wn = np.abs(lam)
        with np.errstate(invalid='ignore', divide='ignore'):
            zeta = np.where(wn > 0, -lam.real / np.where(wn > 0, wn, 1.0), -1.0)
        return wn, zeta, lam

    def natural_modes(self) -> tuple[np.ndarray, np.ndarray]:
        """
        Undamped natural frequencies (Hz) and damping ratios of the underdamped modes.

        One entry per conjugate pair, ascending in frequency; rigid-body and
        overdamped (real) roots are omitted.
        """
        wn, zeta, lam = self.damp()
        scale = wn.max() if wn.size else 1.0
        keep = (lam.imag > 1e-9 * wn) & (wn > 1e-12 * scale)
        order = np.argsort(wn[keep])
        return wn[keep][order] / (2 * np.pi), zeta[keep][order]

    def decay_rates(self) -> np.ndarray:
        r"""Sorted :math:`\sigma = -\mathrm{Re}\,\lambda`, 1/s, one per pole."""
        return np.sort(-self.poles().real)

    def slowest_decay_s(self, fmax_hz: float) -> float:
        """Time constant of the slowest-decaying pole below ``fmax_hz`` (Hz), s (0 if none)."""
        lam = self.poles()
        lam = lam[np.abs(lam) < 2 * np.pi * fmax_hz]
        return float(1.0 / np.min(-lam.real)) if lam.size else 0.0

    # ------------------------------------------------------------------ responses
    def solve(self, f_hz, rows, P: tuple, method: str = 'auto', check: str = 'line'
              ) -> tuple[np.ndarray, str]:
        r"""
        Responses :math:`X(\omega) = R\,D_{ff}(\omega)^{-1} \sum_p (j\omega)^p P_p`.

        Parameters
        ----------
        f_hz : array_like
            Frequencies, Hz.
        rows : array_like
            Free-DoF positions ``(n_out,)`` or an output matrix ``R``
            ``(n_out, n_free)`` (dependent DoFs).
        P : tuple of numpy.ndarray
            ``(n_free, n_in)`` input matrices, coefficients of powers of :math:`j\omega`.
        method : {'auto', 'direct', 'modal'}
            ``'modal'``: modal superposition (a non-singular free mass matrix);
            ``'direct'``: batched solves; ``'auto'``: modal when it agrees with
            the direct solve to :data:`MODAL_CHECK`, else direct.
        check : {'line', 'column'}
            How ``'auto'`` checks: on the middle line relative to its largest
            response (matrices of FRFs), or on the first, middle and last lines
            relative to each column's peak over all lines (channel FRFs, whose
            columns span decades).

        Returns
        -------
        X : numpy.ndarray of complex
            ``(n_freq, n_out, n_in)``.
        method : str
            ``'modal'`` or ``'direct'``.

        Raises
        ------
        ModelError
            For a bad method, no free DoFs, ``'modal'`` without a modal form, or a
            singular dynamic stiffness.
        """
        if method not in ('auto', 'direct', 'modal'):
            raise ModelError(f"FRF method={method!r}: must be 'auto', 'direct' or 'modal'")
        if self.n == 0:
            raise ModelError(f'substructure {self.part.sub.name!r} has no free DoFs')
        f = np.asarray(f_hz, dtype=float).ravel()
        rows = np.asarray(rows)
        try_modal = method == 'modal' or (method == 'auto' and self.n <= MODAL_LIMIT)
        md = self.modal if try_modal else None
        if md is not None and len(f):
            with np.errstate(divide='ignore', invalid='ignore', over='ignore'):
                X = md.response(f, rows, P)
            if not np.all(np.isfinite(X)):  # a pole on a line (a 0 Hz rigid body)
                return self._direct(f, rows, P), 'direct'
            if method == 'modal':  # asked for: not checked
                return X, 'modal'
            if check == 'line':  # the middle line, relative to its largest response
                pick = np.array([len(f) // 2])
                ref = self._direct(f[pick], rows, P)
                scale = max(np.abs(ref).max(), 1e-300)
            else:  # three lines, relative to each column's peak over all lines
                pick = np.unique([0, len(f) // 2, len(f) - 1])
                ref = self._direct(f[pick], rows, P)
                scale = np.abs(X).max(axis=0)
                scale[scale == 0] = 1.0
            if np.max(np.abs(X[pick] - ref) / scale) <= MODAL_CHECK:
                return X, 'modal'
        if method == 'modal':
            raise ModelError(f'modal superposition is not usable for {self.name!r} (singular '
                             f'mass matrix or ill-conditioned eigenvectors: rigid-body or '
                             f"defective modes); use method='direct'")
        return self._direct(f, rows, P), 'direct'

    def _direct(self, f: np.ndarray, rows: np.ndarray, P: tuple) -> np.ndarray:
        part = self.part
        w = 2 * np.pi * f
        n = part.n
        pick = (lambda X: X[..., rows, :]) if rows.ndim == 1 else (lambda X: rows @ X)
        if part.sparse:
            res = []
            for wk in w:
                D = (part.Kff + 1j * wk * part.Cff - wk * wk * part.Mff).tocsc()
                rhs = _poly_rhs(P, np.array([1j * wk]))[0]
                res.append(pick(self._checked(lambda D=D, rhs=rhs: spla.splu(D).solve(rhs),
                                              wk)))
            return np.array(res).reshape(len(w), -1, P[0].shape[1])
        chunk = max(1, int(CHUNK_BYTES // (16 * n * n)))
        res = []
        for s in range(0, len(w), chunk):
            wc = w[s:s + chunk]
            D = (part.Kff[None] + 1j * wc[:, None, None] * part.Cff[None]
                 - (wc ** 2)[:, None, None] * part.Mff[None])
            rhs = _poly_rhs(P, 1j * wc)
            res.append(pick(self._checked(lambda D=D, rhs=rhs: np.linalg.solve(D, rhs), wc)))
        n_out = len(rows)
        return np.concatenate(res, axis=0) if res else np.zeros((0, n_out, P[0].shape[1]),
                                                                dtype=complex)

    def _checked(self, fn, w):
        try:
            out = fn()
            if not np.all(np.isfinite(out)):
                raise np.linalg.LinAlgError
            return out
        except (np.linalg.LinAlgError, RuntimeError):
            f = np.atleast_1d(w) / (2 * np.pi)
            raise ModelError(f'dynamic stiffness of {self.name!r} is singular between '
                             f'{f.min():.6g} and {f.max():.6g} Hz (unrestrained rigid-body '
                             f'motion at 0 Hz, or DoFs with no mass, damping or stiffness: '
                             f'{self.part.empty_dofs()[:6]})') from None

    def channel_inputs(self, channels: Sequence) -> tuple[np.ndarray, ...]:
        r"""
        Input matrices of channels for :meth:`solve`: seat acceleration per unit input.

        A ground channel on prescribed DoF ``g`` gives the right-hand side
        :math:`-(K_{fg} + j\omega C_{fg} + (j\omega)^2 M_{fg}) e_g` of a unit
        displacement (its transmissibility equals the acceleration ratio); a
        force channel :math:`(j\omega)^2 e_j`, so the response is the inertance.
        """
        part = self.part
        P = [np.zeros((part.n, len(channels))) for _ in range(3)]
        for c, ch in enumerate(channels):
            if not ch.motion:
                P[2][:, c] = self.force_vector(ch.dof)
            else:
                g = part.fixed_index([ch.dof])[0]
                P[0][:, c] = -part.Kfg[:, g]
                P[1][:, c] = -part.Cfg[:, g]
                P[2][:, c] = -part.Mfg[:, g]
        return tuple(P)

    def force_vector(self, dof: str) -> np.ndarray:
        """
        Generalized force on the free DoFs of a unit force at ``dof``, ``(n,)``.

        A free DoF gets a unit vector; a dependent DoF :math:`d = t^T u` (a hitch
        point, rigid slave of the implement's CoG) its row :math:`t` over the free
        DoFs (virtual work); what acts on prescribed DoFs goes to their supports.

        Raises
        ------
        ModelError
            For a prescribed DoF or a DoF no free DoF moves.
        """
        part = self.part
        row = dof_row(part.sub, dof)
        if dof in part.fixed_names:
            part.free_index([dof])  # raises: prescribed
        v = np.zeros(part.n)
        for d, c in row.items():
            if d in part.free_names:
                v[part.free_index([d])[0]] = c
        if not np.any(v):
            raise ModelError(f'a force at {dof!r} moves no free DoF of {self.name!r} (it acts '
                             f'on prescribed DoFs only)')
        return v

    def frequency_response(self, f_hz, channels: Sequence | None = None,
                           method: str = 'auto') -> np.ndarray:
        """
        FRFs from input channels to the output acceleration, ``(n_freq, n_channels)``.

        Dimensionless (displacement transmissibility) for ground channels, m/s^2
        per N (per N m) for force channels; see :meth:`solve` for ``method``.
        """
        chans = self.channels if channels is None else tuple(channels)
        if self.output is None:
            raise ModelError(f'state space of {self.name!r} has no output')
        o = self.part.free_index([self.output])
        X, _ = self.solve(f_hz, o, self.channel_inputs(chans), method, check='column')
        return X[:, 0, :]

    # ------------------------------------------------------------------ time domain
    @cached_property
    def _AB(self) -> tuple[np.ndarray, np.ndarray, tuple, tuple, tuple]:  # noqa: N802
        part = self.part
        M, C, K = part.Mff, part.Cff, part.Kff
        n, free = self.n, self.free
        try:
            Lc = sla.cho_factor(M)
        except np.linalg.LinAlgError:
            diag = np.diag(M)
            light = [free[i] for i in np.flatnonzero(diag <= 1e-12 * max(diag.max(), 1.0))]
            raise ModelError(f'model {self.name!r}: the free mass matrix is not positive '
                             f'definite (massless free DoFs, e.g. {light[:6]}); simulate needs '
                             f'mass on every free DoF') from None
        ground, gch, forces = [], [], []
        for ch in self.channels:
            if not ch.motion:
                forces.append(ch)
            else:
                if ch.dof in ground:
                    raise ModelError(f'model {self.name!r}: grounded DoF {ch.dof!r} is driven '
                                     f'by two channels')
                ground.append(ch.dof)
                gch.append(ch.name)
        g = part.fixed_index(ground) if ground else np.zeros(0, dtype=int)
        Sf = np.zeros((n, len(forces)))
        for k, ch in enumerate(forces):
            Sf[:, k] = self.force_vector(ch.dof)
        Ax = -sla.cho_solve(Lc, np.hstack([K, C]))
        Bw = -sla.cho_solve(Lc, np.hstack([part.Kfg[:, g], part.Cfg[:, g], part.Mfg[:, g],
                                           -Sf]))
        A = np.zeros((2 * n, 2 * n))
        A[:n, n:] = np.eye(n)
        A[n:] = Ax
        B = np.zeros((2 * n, Bw.shape[1]))
        B[n:] = Bw
        return A, B, tuple(ground), tuple(gch), tuple(ch.name for ch in forces)

    @property
    def A(self) -> np.ndarray:  # noqa: N802
        """State matrix ``(2n, 2n)``."""
        return self._AB[0]

    @property
    def B(self) -> np.ndarray:  # noqa: N802
        """Input matrix ``(2n, m)`` over ``w = [u_g; u_g'; u_g''; F]``."""
        return self._AB[1]

    @property
    def ground_dofs(self) -> tuple[str, ...]:
        """Prescribed DoFs driven by ground channels, the order of ``u_g`` in ``w``."""
        return self._AB[2]

    @property
    def ground_channels(self) -> tuple[str, ...]:
        """Ground channel names, one per :attr:`ground_dofs` entry."""
        return self._AB[3]

    @property
    def force_channels(self) -> tuple[str, ...]:
        """Force channel names, the last columns of :attr:`B`."""
        return self._AB[4]

    @property
    def accel_state(self) -> np.ndarray:
        """Acceleration of the free DoFs from the state, ``(n, 2n)``."""
        return self.A[self.n:]

    @property
    def accel_input(self) -> np.ndarray:
        """Acceleration of the free DoFs from the inputs, ``(n, m)``."""
        return self.B[self.n:]

    def foh(self, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        r"""
        Sample the system with a first-order hold of the inputs, step ``h`` (s).

        :math:`x_{k+1} = \Phi x_k + \Gamma_0 w_k + \Gamma_1 w_{k+1}`, exact for
        inputs linear over each step: the block matrix exponential of
        :func:`scipy.signal.cont2discrete` (``method='foh'``), computed as it does
        (one :func:`scipy.linalg.expm`, the same operations: the same bits) without
        importing :mod:`scipy.signal`, whose import costs 0.5 s of every start. Its
        state is :math:`\xi = x - \Gamma_1 w`: :math:`\Gamma_1 = D_d` with ``C = I``,
        :math:`\Gamma_0 = B_d - \Phi\Gamma_1`.

        Returns
        -------
        Phi, G0, G1 : numpy.ndarray
            ``(2n, 2n)``, ``(2n, m)``, ``(2n, m)``.
        """
        A, B = self.A, self.B
        n, m = B.shape
        em = np.zeros((n + 2 * m, n + 2 * m))
        em[:n, :n + m] = np.block([A, B]) * h
        em[n:n + m, n + m:] = np.eye(m)
        ms = sla.expm(em)
        Ad, ms12, Dd = ms[:n, :n], ms[:n, n:n + m], ms[:n, n + m:]
        Bd = ms12 - Dd + Ad @ Dd
        return Ad, Bd - Ad @ Dd, Dd

    def modal_foh(self, h: float) -> ModalFOH:
        """
        Sample the system with a FOH in modal coordinates (one scalar recursion per mode).

        Raises
        ------
        numpy.linalg.LinAlgError
            Without a modal form, or eigenvectors conditioned worse than
            :data:`MAX_MODAL_COND`.
        """
        md = self.modal
        if md is None:
            raise np.linalg.LinAlgError('no modal decomposition (singular mass matrix or '
                                        'defective modes)')
        return ModalFOH.build(md, self.B, h)


# ---------------------------------------------------------------------- internals
def _poly_rhs(P: tuple, jw: np.ndarray) -> np.ndarray:
    """Return ``sum_p (jw)^p P[p]`` as ``(n_freq, n, n_in)``."""
    return sum((jw ** p)[:, None, None] * np.asarray(Pp)[None] for p, Pp in enumerate(P))


@dataclass
class _Modal:
    r"""
    State-space eigen-decomposition of a free system, in energy or balanced modal coordinates.

    The state is mapped to :math:`z = [T_u^{-1} u;\ T_v^{-1} \dot u]` in which
    :math:`\dot z = A z + [0;\ B_v f]` with

    .. math:: A = \begin{bmatrix}0 & G^T\\ -G & -C_z\end{bmatrix},

    nearly skew-symmetric for light damping, so its eigenvectors are well
    conditioned (:math:`\lVert z\rVert^2` is twice the energy):

    * energy coordinates (``K`` and ``M`` positive definite, the rule):
      :math:`K = L_K L_K^T`, :math:`M = L_M L_M^T`, :math:`T_u = L_K^{-T}`,
      :math:`T_v = L_M^{-T}`, :math:`G = L_M^{-1} L_K`,
      :math:`C_z = L_M^{-1} C L_M^{-T}`, :math:`B_v = L_M^{-1}`. The eigenvalue
      errors scale with :math:`\omega_{max}`, not :math:`\omega_{max}^2`, which
      keeps stiff FE models accurate;
    * balanced modal coordinates (a rigid-body mode, ``K`` singular): the
      undamped modes :math:`\Phi^T M \Phi = I`, :math:`\Phi^T K \Phi = \Omega^2`,
      :math:`z = [s q;\ \dot q]` (:math:`u = \Phi q`, :math:`s = \Omega`, 1 for
      a rigid mode), :math:`A = [[0, s], [-\Omega^2/s, -\Phi^T C \Phi]]`,
      :math:`B_v = \Phi^T`.

    ``A`` is real: its poles are real or conjugate pairs with conjugate
    eigenvectors and residues, so only the poles with :math:`\mathrm{Im}\,\lambda
    \ge 0` are kept (``lam``: the ``n_pairs`` upper ones first, then the real
    ones) and each pair is summed as one real-coefficient term,

    .. math::

        \frac{\rho}{j\omega - \lambda} + \frac{\bar\rho}{j\omega - \bar\lambda}
        = \frac{2\,\mathrm{Re}\,\rho\; j\omega - 2\,\mathrm{Re}(\rho\bar\lambda)}
               {\lvert\lambda\rvert^2 - \omega^2 - 2j\omega\,\mathrm{Re}\,\lambda}.

    The rows of :math:`V^{-1}` for the kept poles come without inverting
    :math:`V` when ``A`` has the symmetric structure above (no rigid mode):
    :math:`S A` is symmetric for :math:`S = \mathrm{diag}(x, -I)` (``x`` = 1,
    or :math:`\Omega^2/s^2`), so :math:`S v_r` is a left eigenvector and, for
    distinct poles, :math:`(V^{-1})_{r\cdot} = v_r^T S / (v_r^T S v_r)`. That
    :math:`S`-orthogonality is checked on a random probe vector; if it does
    not hold (repeated poles) or a mode is rigid, :math:`V` is LU-factorized.
    ``left`` holds the columns acting on :math:`B_v f` (the lower half).
    """

    lam: np.ndarray
    n_pairs: int
    Vk: np.ndarray
    left: np.ndarray
    Tu: np.ndarray
    Bv: np.ndarray
    coords: tuple
    lu: tuple | None = None
    kept: np.ndarray | None = None
    x: np.ndarray | None = None

    @property
    def top(self) -> np.ndarray:
        """Upper half of the kept eigenvectors, ``(n, n_modes)``."""
        return self.Vk[:self.Tu.shape[0]]

    @classmethod
    def build(cls, part: Partition) -> _Modal | None:
        n = part.n
        K, M, C = (np.asarray(a) for a in (part.Kff, part.Mff, part.Cff))
        try:
            LM = sla.cholesky(M, lower=True, check_finite=False)
        except (np.linalg.LinAlgError, ValueError):
            return None  # singular mass matrix
        try:
            LK = sla.cholesky(K, lower=True, check_finite=False)
            d = np.abs(np.diag(LK))
            if not d.min() > 1e-7 * d.max():  # (nearly) singular K: a rigid-body mode
                LK = None
        except (np.linalg.LinAlgError, ValueError):
            LK = None
        A = np.zeros((2 * n, 2 * n), order='F')
        if LK is not None:  # energy coordinates
            G = sla.solve_triangular(LM, LK, lower=True, check_finite=False)
            Bv = sla.solve_triangular(LM, np.eye(n), lower=True, check_finite=False)
            A[:n, n:] = G.T
            A[n:, :n] = -G
            A[n:, n:] = -(Bv @ C @ Bv.T)
            Tu = sla.solve_triangular(LK, np.eye(n), lower=True, check_finite=False).T
            x, coords, rigid = np.ones(n), ('energy', LK, LM), False
        else:  # balanced modal coordinates (a rigid-body mode)
            try:
                w2, Phi = sla.eigh(K, M)
            except (np.linalg.LinAlgError, ValueError):
                return None
            om = np.sqrt(np.maximum(w2, 0.0))
            s = np.where(om > 1e-8 * max(om.max(), 1e-300), om, 1.0)
            A[:n, n:] = np.diag(s)
            A[n:, :n] = -np.diag(w2 / s)
            A[n:, n:] = -(Phi.T @ C @ Phi)
            Tu, Bv = Phi / s, Phi.T
            x, coords, rigid = (w2 / s) / s, ('balanced', Phi, s, M), not np.all(s == om)
        lwork = int(sla.lapack.dgeev_lwork(2 * n, compute_vl=0, compute_vr=1)[0].real)
        wr, wi, _, vr, info = sla.lapack.dgeev(A, compute_vl=0, compute_vr=1, lwork=lwork,
                                               overwrite_a=1)
        up, real = np.flatnonzero(wi > 0), np.flatnonzero(wi == 0)
        if (info != 0 or 2 * len(up) + len(real) != 2 * n
                or np.any(up + 1 >= 2 * n) or np.any(wi[np.minimum(up + 1, 2 * n - 1)] >= 0)):
            return None
        lam = np.concatenate([wr[up] + 1j * wi[up], wr[real]])
        Vk = np.concatenate([vr[:, up] + 1j * vr[:, up + 1], vr[:, real]], axis=1)
        if not rigid:  # left eigenvectors S v (class docstring)
            left = _left_by_symmetry(Vk, len(up), x)
            if left is not None:
                return cls(lam, len(up), Vk, left, Tu, Bv, coords, x=x)
        V = np.empty((2 * n, 2 * n), dtype=complex)
        V[:, up], V[:, real] = Vk[:, :len(up)], vr[:, real]
        V[:, up + 1] = Vk[:, :len(up)].conj()
        lu = sla.lu_factor(V, check_finite=False)
        if not np.all(np.isfinite(lu[0])) or np.abs(np.diag(lu[0])).min() == 0.0:
            return None
        kept = np.concatenate([up, real])
        E = np.zeros((2 * n, n))
        E[n:] = np.eye(n)
        left = sla.lu_solve(lu, E, check_finite=False)[kept]
        return cls(lam, len(up), Vk, left, Tu, Bv, coords, lu=lu, kept=kept)

    def left_full(self) -> np.ndarray:
        """Kept rows of :math:`V^{-1}`, all ``2n`` columns."""
        n = self.Tu.shape[0]
        if self.lu is None:  # S-orthogonality: the upper columns are v_top x / d
            top, bot = self.Vk[:n], self.Vk[n:]
            d = np.einsum('ir,i,ir->r', top, self.x, top) - np.einsum('ir,ir->r', bot, bot)
            return np.concatenate([(top * self.x[:, None]).T / d[:, None], self.left], axis=1)
        return sla.lu_solve(self.lu, np.eye(2 * n), check_finite=False)[self.kept]

    def to_state(self) -> tuple[np.ndarray, np.ndarray]:
        r"""``(T, T^{-1})``: plain state :math:`x = [u; \dot u] = T z` and back."""
        if self.coords[0] == 'energy':
            _, LK, LM = self.coords
            n = LK.shape[0]
            Tv = sla.solve_triangular(LM, np.eye(n), lower=True, check_finite=False).T
            return sla.block_diag(self.Tu, Tv), sla.block_diag(LK.T, LM.T)
        _, Phi, s, M = self.coords
        PM = Phi.T @ M
        return sla.block_diag(Phi / s, Phi), sla.block_diag(s[:, None] * PM, PM)

    def response(self, f: np.ndarray, out: np.ndarray, P: tuple) -> np.ndarray:
        r"""
        Return ``R sum_p (jw)^p H(w) P[p]``: ``(n_freq, n_out, n_in)``.

        ``out`` are free-DoF positions or an output matrix ``R``. Residues
        :math:`\rho_r = L_{\cdot r} R_{r\cdot}` of the kept poles, with
        :math:`L = R \Phi s^{-1} V_{top}` and :math:`R = V^{-1}[0;\ \Phi^T P_p]`;
        the numerator coefficient of :math:`(j\omega)^c` is block ``c`` of ``Mc``.
        With the pole factors :math:`g = g_0 + j g_1` of a line,
        :math:`X = \sum_c (j\omega)^c\, g\, Mc_c`: for few outputs a Horner sum over
        the products :math:`g\,Mc_c`; for many (sensitivities over many DoFs), since
        :math:`j^c (g_0 + j g_1)` only permutes and negates :math:`g_0, g_1`, one real
        matrix product of :math:`[\omega^c \cdot \pm g_{0|1}]_c` with the stacked blocks
        for the real part and one for the imaginary part (no passes over the outputs).
        Lines go in blocks of about :data:`MODAL_CHUNK_BYTES`.
        """
        m, lam = self.n_pairs, self.lam
        n_modes, n_f, n_p = len(lam), len(f), len(P)
        rows = self.Tu[out] if out.ndim == 1 else out @ self.Tu
        L = rows @ self.top  # (n_out, n_modes)
        n_in = P[0].shape[1]
        k = L.shape[0] * n_in
        # coefficient of (jw)^c in the numerators: row block c of Mc
        Mc = np.zeros((n_p + 1, n_modes, k))
        for p, Pp in enumerate(P):
            R = self.left @ (self.Bv @ Pp)  # (n_modes, n_in)
            res = (L.T[:, :, None] * R[:, None, :]).reshape(n_modes, k)
            Mc[p + 1, :m] += 2.0 * res[:m].real
            Mc[p, :m] -= 2.0 * (res[:m] * lam[:m].conj()[:, None]).real
            Mc[p, m:] += res[m:].real
        w = 2 * np.pi * f
        X = np.empty((n_f, k), dtype=complex)
        # Few outputs: a Horner sum over the products g Mc_c is cheaper than scaling g
        # per power; many outputs: one product with the scaled g (no passes over X).
        horner = k <= 2 * n_modes
        per_line = 16 * ((n_p + 1) * (k if horner else n_modes) + k)
        step = max(1, min(n_f, MODAL_CHUNK_BYTES // per_line))  # lines per block
        G = np.empty((2, step, n_modes))
        den = np.empty((step, n_modes))
        if horner:
            Mc = np.moveaxis(Mc, 0, 1).reshape(n_modes, (n_p + 1) * k)
            Y = np.empty((2 * step, (n_p + 1) * k))
        else:
            Mc = Mc.reshape((n_p + 1) * n_modes, k)
            Wl = np.empty((2, step, n_p + 1, n_modes))
            Y = np.empty((2 * step, k))
        mag2 = lam[:m].real ** 2 + lam[:m].imag ** 2
        two_re = 2.0 * lam[:m].real
        # j^c (g0 + j g1): (part of g, sign) of the real and of the imaginary part
        turn = (((0, 1.0), (1, 1.0)), ((1, -1.0), (0, 1.0)), ((0, -1.0), (1, -1.0)),
                ((1, 1.0), (0, -1.0)))
        for a in range(0, n_f, step):
            wc = w[a:a + step]
            nc = len(wc)
            _pole_factors(wc, mag2, two_re, lam[m:].real, G[:, :nc], den[:nc])
            if horner:
                Yc = np.matmul(G[:, :nc].reshape(2 * nc, n_modes), Mc, out=Y[:2 * nc])
                Yc = Yc.reshape(2, nc, n_p + 1, k)
                jw = (1j * wc)[:, None]
                Xc = Yc[0, :, n_p] + 1j * Yc[1, :, n_p]
                for c in range(n_p - 1, -1, -1):
                    Xc *= jw
                    Xc += Yc[0, :, c]
                    Xc += 1j * Yc[1, :, c]
                X[a:a + nc] = Xc
                continue
            wp = np.ones(nc)
            for c in range(n_p + 1):
                for part, (src, sign) in enumerate(turn[c % 4]):
                    np.multiply(G[src, :nc], (sign * wp)[:, None], out=Wl[part, :nc, c])
                wp = wp * wc
            Yc = np.matmul(Wl[:, :nc].reshape(2 * nc, (n_p + 1) * n_modes), Mc,
                           out=Y[:2 * nc])
            X.real[a:a + nc] = Yc[:nc]
            X.imag[a:a + nc] = Yc[nc:]
        return X.reshape(n_f, L.shape[0], n_in)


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


def _phi12(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return phi1(z) = (e^z - 1)/z and phi2(z) = (e^z - 1 - z)/z^2, accurate for all z."""
    z = np.asarray(z, dtype=complex)
    small = np.abs(z) < 0.5
    zs = np.where(small, z, 0.0)
    p1s = np.zeros_like(z)
    p2s = np.zeros_like(z)
    power = np.ones_like(z)
    for j in range(20):  # Taylor: sum z^j/(j+1)!, z^j/(j+2)!; 0.5^20/21! ~ 2e-26
        p1s += power / math.factorial(j + 1)
        p2s += power / math.factorial(j + 2)
        power = power * zs
    zb = np.where(small, 1.0, z)
    em1 = np.expm1(zb)
    return np.where(small, p1s, em1 / zb), np.where(small, p2s, (em1 - zb) / (zb * zb))


@dataclass
class ModalFOH:
    r"""
    The FOH-sampled system in modal coordinates: per mode :math:`\eta_{k+1} = E\eta_k + q_k`.

    With the kept modes of :class:`_Modal` (one of each conjugate pair, weight
    2, and the real ones), :math:`x = \mathrm{Re}(V\eta)`, :math:`\eta =
    V^{-1} x`, and the exact FOH scalars :math:`e^{\lambda h}`,
    :math:`h(\varphi_1 - \varphi_2)(\lambda h)`, :math:`h\varphi_2(\lambda h)`
    (:math:`\varphi_1(z) = (e^z-1)/z`, :math:`\varphi_2(z) = (e^z-1-z)/z^2`):
    :math:`q_k = P_0 w_k + P_1 w_{k+1}`. Stiff modes are exact too (no
    stability limit).
    """

    lam: np.ndarray
    V: np.ndarray
    Vinv: np.ndarray
    E: np.ndarray
    P0: np.ndarray
    P1: np.ndarray
    cond: float

    @classmethod
    def build(cls, md: _Modal, B: np.ndarray, h: float) -> ModalFOH:
        m = md.n_pairs
        Tinv, T = md.to_state()  # x = Tinv z, z = T x
        left = md.left_full()
        weight = np.where(np.arange(len(md.lam)) < m, 2.0, 1.0)
        # condition number of the full eigenvector matrix (1-norm), conjugates included
        Vn = np.linalg.norm(md.Vk, axis=0)
        cond = float(np.abs(md.Vk / Vn).sum(axis=0).max()
                     * (np.abs(left * Vn[:, None]) * weight[:, None]).sum(axis=0).max())
        if not np.isfinite(cond) or cond > MAX_MODAL_COND:
            raise np.linalg.LinAlgError(f'eigenvector condition number {cond:.3g}')
        V = (Tinv @ md.Vk) * weight
        Vinv = left @ T
        VB = Vinv @ B
        p1, p2 = _phi12(md.lam * h)
        E = np.exp(md.lam * h)
        # Stiff modes forget their state within a step; exact zeros also keep the march
        # out of subnormal numbers (which are ~100x slower).
        E[np.abs(E) < 1e-20] = 0.0
        return cls(md.lam, V, Vinv, E, (h * (p1 - p2))[:, None] * VB,
                   (h * p2)[:, None] * VB, cond)
