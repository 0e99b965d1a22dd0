# SPDX-License-Identifier: Apache-2.0
r"""
Time integration: exact discretization of a coupled model, and the inputs that drive it.

:func:`simulate` integrates the equations of motion of the free DoFs of a
:class:`~vibtx_ros.dynamics.model.Model` (use the *unreduced* model,
``load_model(name, reduce=False)``, for the truth) with the grounded DoFs'
motion and the force channels as inputs (:class:`InputSignal`):

.. math::

    M_{ff}\,\ddot u + C_{ff}\,\dot u + K_{ff}\,u
        = -K_{fg}\,u_g - C_{fg}\,\dot u_g - M_{fg}\,\ddot u_g + S_f\,F

as the state-space model :math:`\dot x = A x + B w` with
:math:`x = [u;\ \dot u]` and :math:`w = [u_g;\ \dot u_g;\ \ddot u_g;\ F]`.
Each input is taken piecewise linear between internal steps of length
:math:`h` (first-order hold), for which the discretization is exact:

.. math::

    x_{k+1} = e^{Ah} x_k + \Gamma_0 w_k + \Gamma_1 w_{k+1},\qquad
    \Gamma_1 = \tfrac1h\int_0^h e^{A(h-\tau)}\tau\,d\tau\,B,\quad
    \Gamma_0 + \Gamma_1 = \int_0^h e^{A\tau}d\tau\,B.

No FRF or FIR is involved. The only error is the hold of the inputs,
:math:`O(h^2)`; :func:`simulate` takes ``substeps`` internal steps per output
sample and evaluates callable inputs exactly at every internal step (arrays
are interpolated by cubic Hermite splines using their derivatives). The
sampled system comes from the model's
:class:`~vibtx_ros.dynamics.state_space.StateSpace`: small models use the
dense matrices (:meth:`~vibtx_ros.dynamics.state_space.StateSpace.foh`,
scipy's ``cont2discrete(method='foh')``); large ones its modal form
(:meth:`~vibtx_ros.dynamics.state_space.StateSpace.modal_foh`), each mode
advanced with the scalar formulas :math:`e^{\lambda h}`,
:math:`h\varphi_1(\lambda h)`, :math:`h\varphi_2(\lambda h)`, so a 400-state
FE model costs a few microseconds per step. Stiff FE modes are exact in both
forms (no stability limit). Accelerations are evaluated from the equation of
motion at each sample (:math:`\ddot u = M_{ff}^{-1}(\dots)`), never by
differencing. An FRF model has no state space: :func:`simulate` refuses it,
and :func:`fir_simulation` runs it through its impulse responses
(:func:`vibtx_ros.engine.predictor.predict_series`, ``params['method'] = 'fir'``).

Imported by the field tests (:mod:`vibtx_ros.sim.simulator`), the road inputs
(:mod:`vibtx_ros.sim.excitation`) and the tests; it imports no other module of ``sim``.

Units: SI throughout (m, m/s, m/s^2, N, N m, s).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicHermiteSpline
from scipy.signal import lfilter

from vibtx_ros.dynamics.model import Model
from vibtx_ros.dynamics.state_space import ModalFOH, StateSpace
from vibtx_ros.dynamics.system import dof_row
from vibtx_ros.errors import ModelError, SignalError

__all__ = ['InputSignal', 'fir_simulation', 'simulate']


#: Above this many states, :func:`simulate` diagonalizes A (``method='auto'``).
DENSE_MAX_STATES = 48


# --------------------------------------------------------------------------- inputs


@dataclass(frozen=True)
class InputSignal:
    """
    One input channel of a simulation, as exact functions of time or as samples.

    Build it with :meth:`ground` or :meth:`ground_motion` for a
    ground-acceleration channel (the grounded DoF's displacement, velocity
    and acceleration are all needed: m, m/s, m/s^2) and with :meth:`force`
    for a force channel (N or N m).

    Parameters
    ----------
    kind : str
        ``'ground'`` or ``'force'``.
    sample : callable
        ``sample(tau, t) -> ndarray`` of shape ``(3, len(tau))`` (ground:
        z, dz, d2z) or ``(1, len(tau))`` (force) at the internal times
        ``tau``; ``t`` are the simulation's output times (the default sample
        times of array inputs).
    """

    kind: str
    sample: Callable[[np.ndarray, np.ndarray], np.ndarray]

    @classmethod
    def ground(cls, z, dz, d2z, t: Sequence[float] | np.ndarray | None = None) -> InputSignal:
        """
        Build a prescribed ground motion from three functions or three sample arrays.

        Parameters
        ----------
        z, dz, d2z : callable or array_like
            Displacement (m), velocity (m/s) and acceleration (m/s^2):
            functions of time (evaluated exactly at every internal step) or
            samples at times ``t`` (``z`` and ``dz`` are interpolated by cubic
            Hermite splines with their derivatives, ``d2z`` linearly).
        t : array_like, optional
            Sample times of array inputs, s (default: the simulation times).

        Returns
        -------
        InputSignal
            The channel input.
        """
        if all(callable(f) for f in (z, dz, d2z)):
            return cls('ground', lambda tau, _t: np.stack([np.broadcast_to(
                np.asarray(f(tau), dtype=float), tau.shape) for f in (z, dz, d2z)]))
        if any(callable(f) for f in (z, dz, d2z)):
            raise SignalError('InputSignal.ground: give z, dz, d2z all as functions or all '
                              'as arrays')
        ys = [np.asarray(a, dtype=float) for a in (z, dz, d2z)]
        ts = None if t is None else np.asarray(t, dtype=float)

        def sample(tau, t_out):
            times = t_out if ts is None else ts
            for y, name in zip(ys, ('z', 'dz', 'd2z'), strict=True):
                _check_len(times, y, name)
            return np.stack([CubicHermiteSpline(times, ys[0], ys[1])(tau),
                             CubicHermiteSpline(times, ys[1], ys[2])(tau),
                             np.interp(tau, times, ys[2])])
        return cls('ground', sample)

    @classmethod
    def ground_motion(cls, motion: Callable[[np.ndarray], Sequence[np.ndarray]]
                      ) -> InputSignal:
        """
        Build a prescribed ground motion from one function returning all three.

        Parameters
        ----------
        motion : callable
            ``motion(t) -> (z, dz, d2z)``, m, m/s, m/s^2 (e.g. a profile seen
            by a wheel; one evaluation gives all three).

        Returns
        -------
        InputSignal
            The channel input.
        """
        return cls('ground', lambda tau, _t: np.stack([np.asarray(a, dtype=float)
                                                       for a in motion(tau)]))

    @classmethod
    def force(cls, f, t: Sequence[float] | np.ndarray | None = None) -> InputSignal:
        """
        Build a force (or moment) input on a free DoF.

        Parameters
        ----------
        f : callable or array_like
            Force, N (moment, N m): a function of time or samples at ``t``
            (linearly interpolated: a sampled force is taken piecewise linear).
        t : array_like, optional
            Sample times of an array input, s (default: the simulation times).

        Returns
        -------
        InputSignal
            The channel input.
        """
        if callable(f):
            return cls('force', lambda tau, _t: np.broadcast_to(
                np.asarray(f(tau), dtype=float), tau.shape)[None])
        y = np.asarray(f, dtype=float)
        ts = None if t is None else np.asarray(t, dtype=float)

        def sample(tau, t_out):
            times = t_out if ts is None else ts
            _check_len(times, y, 'force')
            return np.interp(tau, times, y)[None]
        return cls('force', sample)


def _check_len(t, y, name) -> None:
    if y.ndim != 1 or t.ndim != 1 or y.size != t.size:
        raise SignalError(f'input {name}: {y.shape} samples for {t.shape} times')
    if t.size < 2 or np.any(np.diff(t) <= 0):
        raise SignalError(f'input {name}: sample times must increase (got {t.size} samples)')


# --------------------------------------------------------------------------- marching


def _blocks(C_out) -> list[tuple[slice, np.ndarray]]:
    """
    Return ``(rows, C)`` per block of output rows (one matrix, or a sequence of them).

    Each block is multiplied on its own, so adding a block leaves the others' products
    bit for bit as they were (a matrix product's rounding depends on its shape).
    """
    mats = [C_out] if isinstance(C_out, np.ndarray) else list(C_out)
    out, a = [], 0
    for C in mats:
        out.append((slice(a, a + C.shape[0]), C))
        a += C.shape[0]
    return [(rows, C) for rows, C in out if C.shape[0]]


#: Steps per block of the dense march (a multiple of the output step is used).
DENSE_BLOCK = 32
#: Blocks per chunk of the dense march. Memory: the inputs' terms of a chunk (n_s x 16384
#: steps), one product's temporary and their block layout, 3 x 8 n_s x 16384 bytes: 3 MB at
#: 8 states, 19 MB at :data:`DENSE_MAX_STATES` (4 and 24 MB at most in all, measured).
DENSE_CHUNK = 512


def _march_dense(Phi, G0, G1, W, x0, every: int, C_out, block: int = DENSE_BLOCK,
                 chunk: int = DENSE_CHUNK) -> np.ndarray:
    r"""
    Return C_out x at every ``every``-th step of x_{k+1} = Phi x_k + G0 w_k + G1 w_{k+1}.

    By blocks of ``b`` steps (a multiple of ``every``) from each block's first state
    :math:`x_s`: :math:`x_{s+m} = \Phi^m x_s + \sum_{j<m} \Phi^{m-1-j} q_{s+j}`, the sums
    for every kept ``m`` of all the blocks of a chunk one matrix product, the block starts
    a recursion by :math:`\Phi^b` (no step-by-step loop).
    """
    n_steps = W.shape[1] - 1
    ns = Phi.shape[0]
    b = max(every, block - block % every)
    kept = np.arange(every, b + 1, every)                    # offsets kept in a block
    pw = [np.eye(ns)]
    for _ in range(b):
        pw.append(Phi @ pw[-1])
    T = np.zeros((kept.size * ns, b * ns))                    # sums of the kept offsets
    for r, m in enumerate(kept):
        for j in range(m):
            T[r * ns:(r + 1) * ns, j * ns:(j + 1) * ns] = pw[m - 1 - j]
    Pk = np.vstack([pw[m] for m in kept])                     # Phi^m of the kept offsets
    blocks = _blocks(C_out)
    n_out = n_steps // every + 1
    out = np.empty((sum(C.shape[0] for _, C in blocks), n_out))
    x = np.array(x0, dtype=float)
    for rows, C in blocks:
        out[rows, 0] = C @ x
    col = 1
    for a in range(0, n_steps, b * chunk):
        e = min(a + b * chunk, n_steps)
        nb = -(-(e - a) // b)
        Q = np.zeros((ns, nb * b))  # steps past the end are zero: they change no kept state
        np.matmul(G0, W[:, a:e], out=Q[:, :e - a])
        Q[:, :e - a] += G1 @ W[:, a + 1:e + 1]
        L = T @ Q.reshape(ns, nb, b).transpose(2, 0, 1).reshape(b * ns, nb)
        del Q
        starts = np.empty((ns, nb))
        for i in range(nb):
            starts[:, i] = x
            x = pw[b] @ x + L[-ns:, i]
        X = (Pk @ starts + L).reshape(kept.size, ns, nb).transpose(1, 2, 0).reshape(ns, -1)
        n = min(X.shape[1], n_out - col)
        for rows, C in blocks:
            out[rows, col:col + n] = C @ X[:, :n]
        col += n
    return out


#: Steps per span of the modal march: each mode's recursion runs over a span in one call.
MODAL_SPAN = 32768
#: Modes x steps per group of the modal march. Memory: the real products (2 G x span
#: doubles) and the modes' states (G x span complex) are 32 bytes per element, the kept
#: columns 32 / every more: 21 MB at every = 4; the inputs 16 n_w x span bytes (4.7 MB
#: at n_w = 9); 29 MB at most in all with the output for the trailed machine (measured).
MODAL_ELEMENTS = 2 ** 19


def _march_modal(md: ModalFOH, W, x0, every: int, C_out, span: int = MODAL_SPAN,
                 elements: int = MODAL_ELEMENTS) -> np.ndarray:
    """
    Return the same outputs, marching in modal coordinates (one recursion per mode).

    ``z_{k+1} = E z_k + q_k`` is run by :func:`scipy.signal.lfilter` per mode over spans
    of ``span`` steps, carrying each mode's state, for groups of modes at a time (at most
    ``elements`` modes x steps each: bounded memory, see :data:`MODAL_ELEMENTS`). The
    complex products are taken as real ones: ``[Re q; Im q] = [[Re P0, Re P1];
    [Im P0, Im P1]] [w_k; w_{k+1}]`` and ``Re(C V z) = [Re CV, -Im CV] [Re z; Im z]``.
    """
    n_steps = W.shape[1] - 1
    blocks = [(rows, C @ md.V) for rows, C in _blocks(C_out)]
    z = md.Vinv @ np.asarray(x0, dtype=complex)
    out = np.zeros((sum(Ct.shape[0] for _, Ct in blocks), n_steps // every + 1))
    for rows, Ct in blocks:
        out[rows, 0] = (Ct @ z).real
    E = md.E
    span = max(every, span - span % every)
    group = max(1, elements // span)
    groups = [slice(g, min(g + group, E.size)) for g in range(0, E.size, group)]
    P = [np.block([[md.P0[g].real, md.P1[g].real], [md.P0[g].imag, md.P1[g].imag]])
         for g in groups]
    Cg = [[(rows, np.hstack([Ct[:, g].real, -Ct[:, g].imag])) for rows, Ct in blocks]
          for g in groups]
    den = np.zeros((E.size, 2), dtype=complex)
    den[:, 0] = 1.0
    den[:, 1] = -E
    one = np.ones(1)
    for a in range(0, n_steps, span):
        b = min(a + span, n_steps)
        Wab = np.vstack([W[:, a:b], W[:, a + 1:b + 1]])
        cols = np.arange(a + 1, b + 1)
        keep = cols % every == 0
        idx = cols[keep] // every  # consecutive
        at = slice(idx[0], idx[-1] + 1) if idx.size else None
        for g, Pg, Cgg in zip(groups, P, Cg, strict=True):
            R = Pg @ Wab
            Z = np.empty((R.shape[0] // 2, b - a), dtype=complex)
            Z.real, Z.imag = R[:Z.shape[0]], R[Z.shape[0]:]
            for j, i in enumerate(range(g.start, g.stop)):
                if E[i] != 0:
                    Z[j], _ = lfilter(one, den[i], Z[j], zi=E[i:i + 1] * z[i])
            z[g] = Z[:, -1]
            if at is not None:
                Zk = Z[:, keep]
                Zri = np.concatenate([Zk.real, Zk.imag])
                for rows, C in Cgg:
                    out[rows, at] += C @ Zri
                del Zk, Zri
            del R, Z  # before the next group's are made
    return out


# --------------------------------------------------------------------------- simulate


def simulate(model: Model, inputs: Mapping[str, InputSignal],
             t: Sequence[float] | np.ndarray, *, dofs: Sequence[str] = (),
             substeps: int = 1, x0: np.ndarray | str | None = None,
             method: str = 'auto') -> dict:
    """
    Simulate a coupled model in the time domain (exact discretization).

    Parameters
    ----------
    model : Model
        The model; the unreduced one (``reduce=False``) is the truth.
    inputs : mapping of str to InputSignal
        Channel name -> input. Ground channels need :meth:`InputSignal.ground`,
        force channels :meth:`InputSignal.force`. Channels not given are zero;
        grounded DoFs without a channel are held still.
    t : array_like
        Output times, uniformly spaced, s.
    dofs : sequence of str
        Extra DoFs (free, prescribed or dependent, such as the frame point
        ``tractor.R.z``) whose displacement, velocity and acceleration to return.
    substeps : int
        Internal steps per output interval (the hold error falls as
        ``substeps**-2``).
    x0 : array_like or {'static'}, optional
        Initial state ``[u; u']`` over ``model.free``; ``None`` starts at rest
        (zero displacements and velocities); ``'static'`` starts in the static
        equilibrium of the inputs at ``t[0]`` (velocities: its derivative).
    method : {'auto', 'dense', 'modal'}
        Dense matrix exponential, or diagonalized (large models). ``'auto'``
        uses ``'dense'`` up to :data:`DENSE_MAX_STATES` states and falls back
        to it if the eigenvectors are ill-conditioned.

    Returns
    -------
    dict
        ``'t'`` the times; ``'output'`` the output DoF's acceleration, m/s^2;
        ``'outputs'``: output name -> acceleration of every model output
        (:attr:`Model.outputs`, ``sum(c * dof'')`` of its terms; their DoFs are computed
        apart, so ``'output'`` and ``dofs`` keep the values they have without them);
        ``'disp'``, ``'vel'``, ``'accel'``: DoF name -> array (m or rad and
        their rates) for the output DoF and every DoF in ``dofs``;
        ``'method'`` the method used.

    Raises
    ------
    SignalError
        Bad times, an unknown channel, or an input of the wrong kind.
    ModelError
        A model :func:`state_space` cannot handle, or an unknown DoF.
    """
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise SignalError(f'simulate: t must be 1-D with >= 2 times, got shape {t.shape}')
    dt = np.diff(t)
    if np.any(dt <= 0) or np.ptp(dt) > 1e-9 * max(1.0, abs(t).max()) + 1e-6 * dt.mean():
        raise SignalError('simulate: t must be uniformly spaced and increasing')
    if int(substeps) != substeps or substeps < 1:
        raise SignalError(f'simulate: substeps={substeps!r} must be a positive integer')
    substeps = int(substeps)
    if method not in ('auto', 'dense', 'modal'):
        raise SignalError(f"simulate: method={method!r} is not 'auto', 'dense' or 'modal'")
    ss = _state_space(model, 'simulate')
    names = {ch.name: ch for ch in model.channels}
    for key, sig in inputs.items():
        if key not in names:
            ch = model.channel(key)  # accepts an input name with one channel; raises otherwise
            names[key] = ch
        ch = names[key]
        want = 'ground' if ch.motion else 'force'
        if sig.kind != want:
            raise SignalError(f'simulate: channel {ch.name!r} is a {ch.quantity} channel; '
                              f'give InputSignal.{want}(...), not {sig.kind}')
    by_channel = {names[k].name: v for k, v in inputs.items()}
    h = float(dt.mean()) / substeps
    n_int = (t.size - 1) * substeps + 1
    tau = t[0] + h * np.arange(n_int)
    tau[-1] = t[-1]
    W = _input_matrix(ss, by_channel, tau, t)
    n = ss.n
    fi = {d: i for i, d in enumerate(ss.free)}
    want = [model.output.dof] + [d for d in dofs if d != model.output.dof]
    grounded = set(model.prescribed)
    coords = model.coordinates
    dependent = {}  # dependent DoF -> {independent DoF: coefficient}
    for d in want:
        if d not in fi and d not in grounded:
            dependent[d] = dof_row(coords, d)
    want += [d for row in dependent.values() for d in row if d not in want]
    free_want = [d for d in want if d in fi]
    # The other outputs' DoFs: a second block of rows, so that the rows above (the seat's
    # and the DoFs asked for) are the same products, bit for bit, as without them.
    more = [d for o in model.outputs[1:] for d, _ in o.terms if d not in want]
    more = list(dict.fromkeys(more))
    for d in more:
        if d not in fi and d not in grounded:
            dependent[d] = dof_row(coords, d)
    more += [d for d0 in more if d0 in dependent for d in dependent[d0]
             if d not in want and d not in more]
    want += more
    free_more = [d for d in more if d in fi]
    (C_out, D_out), (C_more, D_more) = (_output_rows(ss, fi, free_want, W.shape[0]),
                                        _output_rows(ss, fi, free_more, W.shape[0]))
    xinit = _initial_state(model, ss, W[:, 0], x0)
    used = method
    if method == 'auto':
        used = 'dense' if 2 * n <= DENSE_MAX_STATES else 'modal'
    if used == 'modal':
        try:
            Y = _march_modal(ss.modal_foh(h), W, xinit, substeps, (C_out, C_more))
        except np.linalg.LinAlgError as exc:
            if method == 'modal':
                raise ModelError(f'model {model.name!r}: cannot diagonalize the state matrix '
                                 f'({exc}); use method="dense"') from None
            used = 'dense'
    if used == 'dense':
        Phi, G0, G1 = ss.foh(h)
        Y = _march_dense(Phi, G0, G1, W, xinit, substeps, (C_out, C_more))
    for rows, D in _blocks((D_out, D_more)):
        Y[rows] = Y[rows] + D @ W[:, ::substeps]
    out = {'t': t, 'disp': {}, 'vel': {}, 'accel': {}, 'method': used}
    for k, d in enumerate(free_want + free_more):
        out['disp'][d], out['vel'][d], out['accel'][d] = Y[3 * k], Y[3 * k + 1], Y[3 * k + 2]
    gidx = {d: i for i, d in enumerate(ss.ground_dofs)}
    ng = len(ss.ground_dofs)
    for d in want:
        if d in grounded:
            if d in gidx:
                i = gidx[d]
                vals = [W[i, ::substeps], W[ng + i, ::substeps], W[2 * ng + i, ::substeps]]
            else:
                vals = [np.zeros(t.size)] * 3
            out['disp'][d], out['vel'][d], out['accel'][d] = (np.array(v) for v in vals)
    for d, row in dependent.items():
        for key in ('disp', 'vel', 'accel'):
            out[key][d] = sum(c * out[key][i] for i, c in row.items())
    out['output'] = out['accel'][model.output.dof]
    out['outputs'] = {o.name: out['output'] if k == 0 else
                      sum(c * out['accel'][d] for d, c in o.terms)
                      for k, o in enumerate(model.outputs)}
    return out


def _output_rows(ss: StateSpace, fi: dict, free: list[str], n_w: int
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Return ``C, D``: displacement, velocity and acceleration rows of free DoFs (x, w)."""
    n = ss.n
    rows = []
    for d in free:
        e = np.zeros(2 * n)
        e[fi[d]] = 1.0
        rows.append(e)
        e = np.zeros(2 * n)
        e[n + fi[d]] = 1.0
        rows.append(e)
        rows.append(ss.accel_state[fi[d]])
    C = np.array(rows).reshape(-1, 2 * n)
    D = np.zeros((C.shape[0], n_w))
    for k, d in enumerate(free):
        D[3 * k + 2] = ss.accel_input[fi[d]]
    return C, D


def _input_matrix(ss: StateSpace, inputs: Mapping[str, InputSignal], tau: np.ndarray,
                  t: np.ndarray) -> np.ndarray:
    ng, nf = len(ss.ground_dofs), len(ss.force_channels)
    W = np.zeros((3 * ng + nf, tau.size))
    for i, name in enumerate(ss.ground_channels):
        if name in inputs:
            W[[i, ng + i, 2 * ng + i]] = _evaluate(inputs[name], tau, t, name, 3)
    for k, name in enumerate(ss.force_channels):
        if name in inputs:
            W[3 * ng + k] = _evaluate(inputs[name], tau, t, name, 1)[0]
    return W


def _evaluate(sig: InputSignal, tau: np.ndarray, t: np.ndarray, name: str, q: int
              ) -> np.ndarray:
    y = np.asarray(sig.sample(tau, t), dtype=float)
    if y.shape != (q, tau.size) or not np.all(np.isfinite(y)):
        raise SignalError(f'simulate: input {name!r} gave values of shape {y.shape} (finite: '
                          f'{bool(np.all(np.isfinite(y)))}), expected ({q}, {tau.size})')
    return y


def _initial_state(model, ss: StateSpace, w0: np.ndarray, x0) -> np.ndarray:
    n = ss.n
    if x0 is None:
        return np.zeros(2 * n)
    if isinstance(x0, str):
        if x0 != 'static':
            raise SignalError(f"simulate: x0={x0!r} is not None, 'static' or an array")
        p = ss.part
        ng = len(ss.ground_dofs)
        # Static: K u = -Kfg ug + Sf F (the acceleration/velocity terms of B vanish).
        rhs = ss.B[n:].copy()
        rhs[:, ng:3 * ng] = 0.0  # drop velocity and acceleration inputs
        Ku = p.Mff @ (rhs @ w0)
        u0 = np.linalg.solve(p.Kff, Ku)
        rate = ss.B[n:, :ng] @ w0[ng:2 * ng]  # d/dt of the ground part
        v0 = np.linalg.solve(p.Kff, p.Mff @ rate)
        return np.concatenate([u0, v0])
    x0 = np.asarray(x0, dtype=float).reshape(-1)
    if x0.size != 2 * n:
        raise SignalError(f'simulate: x0 has {x0.size} values, expected 2 * {n} = {2 * n} '
                          f'([u; du] over model.free)')
    return x0


# --------------------------------------------------------------------------- fir


def fir_simulation(model: Model, fir, inputs: dict, t: np.ndarray, gdofs: list[str]) -> dict:
    """Return what :func:`simulate` does, for a model without a state space: by its FIRs."""
    from vibtx_ros.engine.predictor import (  # noqa: PLC0415 -- start-up: engine.predictor
        predict_outputs, predict_series)

    X = np.empty((t.size, len(model.channels)))
    out = {'t': t, 'disp': {}, 'vel': {}, 'accel': {}, 'method': 'fir'}
    for k, ch in enumerate(model.channels):
        y = _evaluate(inputs[ch.name], t, t, ch.name, 3 if ch.motion else 1)
        X[:, k] = y[-1]
        if ch.motion:
            out['disp'][ch.dof], out['vel'][ch.dof], out['accel'][ch.dof] = y
    out['output'] = predict_series(fir, t, X)
    out['outputs'] = {model.output.name: out['output']}
    if len(model.outputs) > 1:  # the others through their own FIRs
        Y = predict_outputs(fir, t, X)
        out['outputs'].update({o.name: Y[:, k] for k, o in enumerate(model.outputs)
                               if k > 0})
    return out


def _state_space(model: Model, what: str) -> StateSpace:
    """Return the model's state space, or refuse in one line (an FRF model has none)."""
    ss = model.state_space
    if ss is None:
        raise ModelError(model.why_not(what))
    return ss
