# SPDX-License-Identifier: Apache-2.0
r"""
Time-domain truth: exact discretization of a coupled model, and test scenarios.

:func:`simulate` integrates the equations of motion of the free DoFs of a
:class:`~vibtx_ros.dynamics.model.Model` (use the *unreduced* model,
``load_model(name, reduce=False)``, for the truth) with the grounded DoFs'
motion and the force channels as inputs:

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
and :func:`simulate_scenario` runs it through its impulse responses
(:func:`vibtx_ros.engine.predictor.predict_series`, ``params['method'] = 'fir'``).

:func:`simulate_scenario` drives a model over an ISO 8608 road profile
(:mod:`vibtx_ros.signal.profile`) at a travel speed, every wheel seeing the
same track delayed by its distance behind the front axle, plus random hitch
forces, and returns what the sensors of a test would record.

Units: SI throughout (m, m/s, m/s^2, N, N m, s).
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import CubicHermiteSpline
from scipy.signal import butter, lfilter, sosfiltfilt
from scipy.spatial.transform import Rotation

from vibtx_ros.bagio.series import StampedSeries
from vibtx_ros.budget import check_memory
from vibtx_ros.dynamics import parameters
from vibtx_ros.dynamics.hitch_pins import hitch_geometry, pin_forces, wrench_on_pins
from vibtx_ros.dynamics.model import Model, OutputSpec
from vibtx_ros.dynamics.parameters import plain
from vibtx_ros.dynamics.state_space import ModalFOH, StateSpace
from vibtx_ros.dynamics.system import as_dense, dof_row
from vibtx_ros.errors import ConfigError, ModelError, SignalError
from vibtx_ros.sensors.layout import sensor_layout
from vibtx_ros.settings import Setting, Table
from vibtx_ros.signal.profile import SineProfile, point_inputs
from vibtx_ros.sim.output_sensors import lateral_field, measured_output, output_topics

__all__ = [
    'SCENARIO',
    'InputSignal',
    'band_limited_noise',
    'perturbed_model',
    'simulate',
    'Scenario',
    'simulate_scenario',
    'wheel_offsets',
]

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


def _march_dense(Phi, G0, G1, W, x0, every: int, C_out) -> np.ndarray:
    """Return C_out x at every ``every``-th step of x_{k+1} = Phi x_k + G0 w_k + G1 w_{k+1}."""
    n_steps = W.shape[1] - 1
    Q = G0 @ W[:, :-1] + G1 @ W[:, 1:]
    blocks = _blocks(C_out)
    out = np.empty((sum(C.shape[0] for _, C in blocks), n_steps // every + 1))
    x = np.array(x0, dtype=float)
    for rows, C in blocks:
        out[rows, 0] = C @ x
    for k in range(n_steps):
        x = Phi @ x + Q[:, k]
        if (k + 1) % every == 0:
            for rows, C in blocks:
                out[rows, (k + 1) // every] = C @ x
    return out


def _march_modal(md: ModalFOH, W, x0, every: int, C_out, chunk: int = 2048) -> np.ndarray:
    """
    Return the same outputs, marching in modal coordinates (one recursion per mode).

    ``z_{k+1} = E z_k + q_k`` is run by :func:`scipy.signal.lfilter` per mode
    over chunks of steps (bounded memory), carrying each mode's state.
    """
    n_steps = W.shape[1] - 1
    blocks = [(rows, C @ md.V) for rows, C in _blocks(C_out)]
    z = md.Vinv @ np.asarray(x0, dtype=complex)
    out = np.empty((sum(Ct.shape[0] for _, Ct in blocks), n_steps // every + 1))
    for rows, Ct in blocks:
        out[rows, 0] = (Ct @ z).real
    E = md.E
    chunk = max(every, chunk - chunk % every)
    den = np.zeros((E.size, 2), dtype=complex)
    den[:, 0] = 1.0
    den[:, 1] = -E
    one = np.ones(1)
    for a in range(0, n_steps, chunk):
        b = min(a + chunk, n_steps)
        Q = md.P0 @ W[:, a:b] + md.P1 @ W[:, a + 1:b + 1]
        Z = np.empty_like(Q)
        for i in range(E.size):
            if E[i] == 0:
                Z[i] = Q[i]
            else:
                Z[i], _ = lfilter(one, den[i], Q[i], zi=E[i:i + 1] * z[i])
        z = Z[:, -1].copy()
        cols = np.arange(a + 1, b + 1)
        keep = cols % every == 0
        if keep.any():
            idx = cols[keep] // every
            for rows, Ct in blocks:
                out[rows, idx] = (Ct @ Z[:, keep]).real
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


# --------------------------------------------------------------------------- scenario


def band_limited_noise(t: np.ndarray, rms: float, band: tuple[float, float], *,
                       seed: int | np.random.Generator = 0, order: int = 4) -> np.ndarray:
    """
    Gaussian noise band-limited by a zero-phase Butterworth band-pass.

    The white noise is drawn over ``4 / band[0]`` s more on each side and
    trimmed after filtering, so the record carries no filter edge transients
    (stationary from its first sample).

    Parameters
    ----------
    t : numpy.ndarray
        Uniform sample times, s.
    rms : float
        RMS of the result (exact over the samples), in the caller's unit.
    band : tuple of float
        Pass band edges, Hz (below the Nyquist frequency).
    seed : int or numpy.random.Generator
        Random seed or generator.
    order : int
        Butterworth order (applied forwards and backwards).

    Returns
    -------
    numpy.ndarray
        The noise at ``t``.
    """
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    fs = 1.0 / float(np.mean(np.diff(t)))
    lo, hi = band
    if not 0 < lo < hi < fs / 2:
        raise SignalError(f'band {band} Hz must satisfy 0 < low < high < fs/2 = {fs / 2} Hz')
    pad = int(math.ceil(4.0 / lo * fs))
    white = rng.standard_normal(t.size + 2 * pad)
    if rms == 0:
        return np.zeros(t.size)
    sos = butter(order, [lo, hi], btype='bandpass', fs=fs, output='sos')
    y = sosfiltfilt(sos, white)[pad:pad + t.size]
    return y * (rms / math.sqrt(np.mean(y ** 2)))


def perturbed_model(model: Model, perturb: Mapping[str, float]) -> Model:
    """
    Rebuild a model from its config with some parameters multiplied by factors.

    The named values of the config the model was loaded from (``model.config``)
    are multiplied and the model rebuilt by
    :func:`vibtx_ros.dynamics.parameters.load_with` (same reduction and number
    of modes), so a perturbation changes the model exactly as editing the
    YAML would.

    Parameters
    ----------
    model : Model
        A model from :func:`~vibtx_ros.dynamics.config.load_model`.
    perturb : mapping of str to float
        Parameter name -> factor, any name
        :func:`vibtx_ros.dynamics.parameters.resolve` takes: an alias
        (``'seat_damping'`` scales the tractor's ``c1``),
        ``'<substructure>.<key>[.<key>]'`` (``'rear_machine.implement.mass'``)
        or a key of exactly one substructure (``'c1'``).

    Returns
    -------
    Model
        The rebuilt model; ``meta['perturb']`` records the factors.

    Raises
    ------
    ConfigError
        Unknown parameter (with the closest names) or a non-numeric value.
    ModelError
        A non-positive factor, or a model without its config.
    """
    cfg = model.config
    if not cfg or '_raw' not in cfg:
        raise ModelError(f'model {model.name!r} has no config to rebuild from; perturb needs a '
                         f'model from load_model')
    values = {}
    for key, factor in perturb.items():
        factor = float(factor)
        if not np.isfinite(factor) or factor <= 0:
            raise ModelError(f'perturb {key!r}: factor {factor!r} must be finite and > 0')
        try:
            p = parameters.resolve(cfg, key)
        except ConfigError as exc:
            raise ConfigError(f'perturb {key!r}: {exc}') from None
        values[p.name] = p.value * factor
    out = parameters.load_with(cfg, values, reduce=bool(model.reduced), n_modes=model.n_modes)
    out.meta['perturb'] = dict(perturb)
    out.meta['path'] = cfg['path']
    return out


def _config_hash(model: Model) -> str:
    """Return the SHA-256 of the merged config the model was built from ('' if none; no labels)."""
    cfg = model.config or {}
    if '_raw' not in cfg:
        return ''

    raw = plain(cfg['_raw'])
    for block in (raw.get('substructures') or {}).values():
        if isinstance(block, dict):
            block.pop('labels', None)  # words for reports, not the model
    text = json.dumps(raw, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def _model_hash(model: Model) -> str:
    """Return the SHA-256 of the model's DoF names and M, C, K (changes with the code too)."""
    system = getattr(model, 'system', None)
    h = hashlib.sha256('\n'.join(system.dofs if system is not None else ()).encode())
    for key in ('M', 'C', 'K'):
        if system is not None:
            h.update(np.ascontiguousarray(as_dense(getattr(system, key))).tobytes())
    for part in getattr(model, 'parts', {}).values():  # FRF data of an FRF model
        h.update('\n'.join(part.outputs).encode())
        h.update(np.ascontiguousarray(part.data).tobytes())
    return h.hexdigest()


def wheel_offsets(model: Model) -> dict[str, float]:
    """
    Distance of each ground channel's contact point behind the front axle, m.

    From the config: the tractor's ``zF`` is at 0 and ``zR`` at the wheelbase
    ``x_front_axle - x_rear_axle``; a trailed machine's ``zT`` is
    ``axle.behind_hitch`` behind the rear coupling point ``x_P``, a prescribed
    DoF of an FRF part its ``behind_hitch`` entry.

    Parameters
    ----------
    model : Model
        A model from :func:`~vibtx_ros.dynamics.config.load_model`.

    Returns
    -------
    dict of str to float
        Ground channel name -> offset, m.

    Raises
    ------
    ModelError
        A ground channel whose position the config does not give.
    """
    cfg = model.config or {}
    subs = cfg.get('substructures', {})
    tractor = next(((n, s['params']) for n, s in subs.items() if s['type'] == 'tractor'), None)
    pos: dict[str, float] = {}
    if tractor is not None:
        name, tp = tractor
        front = float(tp['x_front_axle'])
        pos[f'{name}.zF'] = 0.0
        pos[f'{name}.zR'] = front - float(tp['x_rear_axle'])
        for n, s in subs.items():
            if s['type'] == 'trailed':
                pos[f'{n}.zT'] = front - float(tp['x_P']) + float(
                    s['params']['axle']['behind_hitch'])
            if s['type'] == 'frf':  # prescribed DoFs of an FRF part, placed by the config
                for d, x in s['params'].get('behind_hitch', {}).items():
                    pos[d if d.startswith(f'{n}.') else f'{n}.{d}'] = (
                        front - float(tp['x_P']) + float(x))
    out = {}
    for ch in model.channels:
        if not ch.motion:
            continue
        if ch.dof not in pos:
            raise ModelError(f'model {model.name!r}: no wheel position for ground channel '
                             f'{ch.name!r} (DoF {ch.dof!r}); pass offsets={{...}}')
        out[ch.name] = pos[ch.dof]
    return out


def _fir_simulation(model: Model, fir, inputs: dict, t: np.ndarray, gdofs: list[str]) -> dict:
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


#: Default r.m.s. of the measured-only lateral seat acceleration, m/s^2 (see SCENARIO).
LATERAL_RMS = 0.2


def _lateral_band(v) -> tuple[str, str] | None:
    """Check the lateral band: in order, and below fs / 2 when there is a lateral."""
    lo, hi = v.get('lateral_lo_hz', 1.0), v.get('lateral_hi_hz', 3.0)
    if lo >= hi:
        return 'lateral_lo_hz', f'must be below lateral_hi_hz={hi:g} Hz'
    fs = v.get('fs', math.inf)
    if v.get('lateral_rms', 1.0) and hi >= fs / 2:
        return 'lateral_hi_hz', (f'must be below fs / 2 = {fs / 2:g} Hz (or set '
                                 'lateral_rms 0: no lateral)')
    return None


SCENARIO = Table('scenario', [
    Setting('profile_class', 'C', 'ISO 8608 road class', choices=tuple('ABCDEFGH'),
            aliases=('profile',)),
    Setting('speed', 2.0, 'Travel speed', 'm/s', 0.01, 100.0),
    Setting('duration', 60.0, 'Recorded time (the memory budget limits it)', 's', 0.001, 1e9),
    Setting('fs', 500.0, 'Sample rate of every topic', 'Hz', 1.0, 1e6, aliases=('rate',)),
    Setting('hitch_force_rms', 0.0, 'RMS of each hitch force channel (wrench.force.*), '
            'band-limited Gaussian noise', 'N', 0.0, 1e8, aliases=('hitch_force',)),
    Setting('hitch_torque_rms', 0.0, 'RMS of each hitch moment channel (wrench.torque.*)',
            'N m', 0.0, 1e8, aliases=('hitch_torque',)),
    Setting('seed', 0, 'Seeds the profile phases, forces and noises (independent streams)',
            '', 0, 2 ** 32 - 1),
    Setting('noise_rms', 0.0, 'White sensor noise added to every axis of the output IMUs '
            '(seat x, y, z; floor), each axis its own draw', 'm/s^2', 0.0, 1e4,
            aliases=('noise',)),
    Setting('input_noise_rms', 0.0, 'White sensor noise added to the input accelerometers',
            'm/s^2', 0.0, 1e4, aliases=('input_noise',)),
    Setting('force_noise_rms', 0.0, 'White noise on each hitch load pin channel', 'N',
            0.0, 1e8, aliases=('force_noise',)),
    Setting('start_time', 0.0, 'First header stamp', 's', 0.0, 1e10),
    Setting('substeps', 4, 'Internal integration steps per sample (simulate)', '', 1, 1000),
    Setting('gravity', 0.0, 'Added to every reported vertical acceleration (9.80665: raw '
            'accelerometers, REP 145; 0: the dynamic part only); hitch load pins then carry '
            "the implement's weight too", 'm/s^2', -100.0, 100.0),
    Setting('accel_bias', 0.0, 'Constant offset of every accelerometer axis (inputs, seat, '
            'floor)', 'm/s^2', -100.0, 100.0, aliases=('bias',)),
    Setting('lateral_rms', LATERAL_RMS, "R.m.s. of the seat's measured-only lateral "
            'acceleration (linear_acceleration.y: band-limited Gaussian noise, no model '
            'predicts it; vibtx_ros.sim.output_sensors)', 'm/s^2', 0.0, 100.0),
    Setting('lateral_lo_hz', 1.0, 'Lower band edge of the lateral acceleration', 'Hz',
            0.01, 1e5),
    Setting('lateral_hi_hz', 3.0, 'Upper band edge of the lateral acceleration (below fs / 2)',
            'Hz', 0.01, 1e5),
], rules=[_lateral_band])
"""The scalar settings of a simulated field test: :func:`simulate_scenario`'s keywords of
the same names and the ``vibtx simulate`` options."""


@dataclass(frozen=True)
class Scenario:
    """
    A simulated field test: what :func:`simulate_scenario` returns.

    Attributes
    ----------
    t : numpy.ndarray
        ``(n,)`` header stamps, s.
    inputs : dict of str to numpy.ndarray
        Channel -> measured values (ground accelerations m/s^2, forces N, moments N m).
    ground : dict of str to dict
        Ground channel -> ``{'z', 'dz', 'd2z'}`` (m, m/s, m/s^2).
    seat, seat_true : numpy.ndarray
        The measured and the noise-free output acceleration, m/s^2.
    topics : dict of str to StampedSeries
        Topic -> recorded series (receive times = stamps) for
        :func:`vibtx_ros.bagio.write_topics`.
    model : Model
        The model simulated (perturbed when asked).
    profile : SineProfile
        The track.
    params : dict
        The scenario settings, JSON-ready (the bag's metadata): ``'track_origin_time'``
        (when the front axle was at x = 0 m, the first stamp, so the recorded track does
        not depend on the warm-up), ``'config_sha256'`` (hash of the merged config
        simulated), ``'model_sha256'`` (hash of its DoFs and matrices) ...
    excitation : dict of str to numpy.ndarray
        The forces applied, by channel of the machine simulated, N (N m).
    outputs, outputs_true : dict of str to numpy.ndarray
        Every model output (:attr:`Model.outputs`), by name: as recorded (gravity on a
        vertical axis, bias, its own noise) and its dynamic acceleration, m/s^2;
        ``outputs[model.output.name]`` is :attr:`seat`.
    lateral : numpy.ndarray or None
        The seat's measured-only lateral acceleration before bias and noise, m/s^2
        (:mod:`vibtx_ros.sim.output_sensors`).
    """

    t: np.ndarray
    inputs: dict
    ground: dict
    seat: np.ndarray
    seat_true: np.ndarray
    topics: dict
    model: Model
    profile: object
    params: dict
    excitation: dict
    outputs: dict = field(default_factory=dict)
    outputs_true: dict = field(default_factory=dict)
    lateral: np.ndarray | None = None


@SCENARIO.keywords
def simulate_scenario(model_full: Model, *, profile_class: str = 'C',
                      speed: float = 2.0, duration: float = 60.0, fs: float = 500.0,
                      hitch_force_rms: float = 0.0, hitch_torque_rms: float = 0.0,
                      hitch_band: tuple[float, float] = (0.5, 30.0), seed: int = 0,
                      noise_rms: float = 0.0, input_noise_rms: float = 0.0,
                      perturb: Mapping[str, float] | None = None,
                      wheelbase: float | None = None,
                      offsets: Mapping[str, float] | None = None,
                      start_time: float = 0.0, warmup: float | None = None,
                      substeps: int = 4, gravity: float = 0.0, accel_bias: float = 0.0,
                      force_noise_rms: float = 0.0, lateral_rms: float = LATERAL_RMS,
                      lateral_lo_hz: float = 1.0, lateral_hi_hz: float = 3.0,
                      frame_ids: Mapping[str, str] | None = None,
                      orientations: Mapping[str, Sequence[float]] | None = None) -> Scenario:
    """
    Simulate a field test: a tractor (and machine) driving over an ISO 8608 track.

    Every wheel rolls over the same :class:`~vibtx_ros.signal.profile.SineProfile`
    realisation (1000 cosines, 0.01-10 cycles/m), delayed by its distance
    behind the front axle over ``speed`` (exact z, dz, d2z from
    :func:`~vibtx_ros.signal.profile.point_inputs`); force channels get
    independent band-limited Gaussian noise. The model is run from rest
    (static start) over a warm-up, which is discarded, then over ``duration``.

    A sensor layout (inputs that prescribe machine DoFs, hitch load pins) is
    recorded on the machine it measures
    (:meth:`~vibtx_ros.dynamics.model.MatrixModel.road_model`: the road under
    every wheel, the random forces at the implement's CoG): an IMU records its
    DoF's acceleration from the machine's own response, a load pin the force
    the implement puts on the linkage there (:func:`_pin_sensors`).

    Every model output is recorded on its ``measured_topic``
    (:mod:`vibtx_ros.sim.output_sensors`): outputs sharing a topic are one IMU, one message
    (the tractor's ``seat/accel``: z the seat, x its fore-aft from the pitch), the floor
    under the seat on ``floor/accel``; gravity on vertical axes only, ``accel_bias`` on
    every axis, each output's noise from its own random stream. The seat IMU's
    ``linear_acceleration.y`` carries a measured-only lateral (``lateral_rms`` in
    ``lateral_lo_hz``-``lateral_hi_hz``): no pitch-plane model predicts it. Adding
    outputs changes no value recorded before (the seat's z, the inputs: bit for bit).

    Parameters
    ----------
    model_full : Model
        The model to simulate, normally ``load_model(name, reduce=False)``.
    hitch_band : tuple of float
        Band of the hitch forces, Hz.
    perturb : mapping of str to float, optional
        Parameter factors applied by :func:`perturbed_model` (e.g.
        ``{'seat_damping': 1.5}``) before simulating: the "real" tractor
        differs from the nominal model.
    wheelbase : float, optional
        Front-to-rear axle distance, m; default from the tractor config.
    offsets : mapping of str to float, optional
        Contact point distance behind the front axle per ground channel, m
        (default :func:`wheel_offsets`, with ``wheelbase`` for the rear).
    warmup : float, optional
        Simulated time discarded before ``start_time``, s; default eight times
        the slowest decay time below the Nyquist frequency (transients fall to
        3e-4), between 2 and 60 s.
    frame_ids : mapping of str to str, optional
        ``header.frame_id`` per input/output name (default ``<name>_link``).
    orientations : mapping of str to sequence of float, optional
        Per accelerometer input or output name, the IMU's orientation: the quaternion
        ``(x, y, z, w)`` of its frame in the world frame (REP 145). That IMU records
        its three axes, the world specific force (vertical acceleration and
        ``gravity``, horizontal noise) rotated into its frame, plus ``accel_bias``
        on each axis, and the quaternion in ``orientation``. An accelerometer whose
        config mounting is not its field as it is (``scale``, ``direction``,
        ``gravity: orientation``) is recorded the same way, oriented so that what
        the mounting reads is vertical; other mounted channels (load pins) are
        written so that their mounting reads the value back
        (:func:`_mounted_fields`).

    Returns
    -------
    Scenario
        The stamps, the measured inputs and seat, the noise-free seat, the topics to
        write, the model and track simulated, the settings and the forces applied.

    Raises
    ------
    SettingError
        A setting outside :data:`SCENARIO` (naming it).
    ModelError
        A model or perturbation that cannot be simulated.
    """
    args = locals()
    SCENARIO.check({name: args[name] for name in SCENARIO.names})
    model = perturbed_model(model_full, perturb) if perturb else model_full
    # a sensor layout (IMUs on the machine, hitch pins) is measured on the machine itself,
    # driven by the road and by forces on its implement: simulate that, record the sensors
    machine = model.road_model() if hasattr(model, 'road_model') else model
    offs = _contact_offsets(machine, offsets, wheelbase)
    fir, warmup, n_warm, t_all = _time_base(model, machine, duration, fs, warmup, substeps,
                                            start_time)
    # independent streams: 0 track, 1 forces, 2 seat noise, 3 input noise, 4 pin noise,
    # 5 horizontal noise of oriented IMUs (the first six as before: the same draws), 6 the
    # other outputs' noises (one child each), 7 the lateral, 8 the lateral axis's noise
    streams = np.random.SeedSequence(seed).spawn(9)
    profile = SineProfile.iso8608(profile_class, seed=np.random.default_rng(streams[0]))
    inputs = _road_inputs(machine, profile, point_inputs, speed, start_time, offs)
    h_int = 1.0 / (fs * substeps)
    tau_all = t_all[0] + h_int * np.arange((t_all.size - 1) * substeps + 1)
    forces = _hitch_forces(machine, tau_all, n_warm, substeps, hitch_force_rms,
                           hitch_torque_rms, hitch_band, np.random.default_rng(streams[1]))
    for name, f in forces.items():
        inputs[name] = InputSignal.force(f, t=tau_all)
    pinned = getattr(model, 'pinned', {})
    gdofs = [ch.dof for ch in model.channels if ch.motion]
    cog = {comp: list(info['dofs']) for comp, info in pinned.items()}
    want = gdofs + [d for dofs in cog.values() for d in dofs]
    if fir is None:
        res = simulate(machine, inputs, t_all, substeps=substeps, x0='static', dofs=want)
    else:
        res = _fir_simulation(machine, fir, inputs, t_all, want)
    keep = slice(n_warm, None)
    t = t_all[keep]
    noise_rng = np.random.default_rng(streams[2])
    measured, ground = _measured_inputs(
        model, res, forces, _pin_sensors(model, machine, res, forces, substeps, keep, gravity),
        substeps, keep, gravity, accel_bias, input_noise_rms, force_noise_rms,
        np.random.default_rng(streams[3]), np.random.default_rng(streams[4]))
    seat_true = res['output'][keep]
    seat = seat_true + gravity + accel_bias
    if noise_rms:
        seat = seat + noise_rms * noise_rng.standard_normal(seat.size)
    turns = {k: _unit_quaternion(q, k) for k, q in (orientations or {}).items()}
    groups = output_topics(model)
    heads = [g[0].name for g in groups.values()]
    unknown = sorted(set(turns) - {i.name for i in model.inputs} - set(heads))
    if unknown:
        raise ModelError(f'orientations: {unknown} are not inputs or output IMUs of '
                         f'{model.name} ({[i.name for i in model.inputs]}, {heads})')
    rec = _Recorder(t, dict(frame_ids or {}), turns, accel_bias,
                    np.random.default_rng(streams[5]))
    layout = sensor_layout(model)
    topics = {}
    for inp in model.inputs:
        values = np.column_stack([measured[ch.name] for ch in inp.channels])
        motion = all(ch.motion for ch in inp.channels)
        topics[inp.topic] = rec(inp.name, inp.topic, inp.msg_type, layout.reading(inp),
                                values, input_noise_rms, motion)
    outputs_true = {o.name: res['outputs'][o.name][keep] for o in model.outputs}
    outputs = {model.output.name: seat}
    out_rngs = streams[6].spawn(len(model.outputs))
    for k, o in enumerate(model.outputs[1:], start=1):
        outputs[o.name] = measured_output(o, outputs_true[o.name], gravity=gravity,
                                          bias=accel_bias, noise_rms=noise_rms,
                                          rng=np.random.default_rng(out_rngs[k]))
    lateral = band_limited_noise(t, lateral_rms, (lateral_lo_hz, lateral_hi_hz),
                                 seed=np.random.default_rng(streams[7]))
    lateral_on = _output_topics(topics, rec, model, layout, groups, outputs, outputs_true,
                                lateral, gravity, accel_bias, noise_rms,
                                np.random.default_rng(streams[8]))
    params = {'model': model.name, 'profile_class': profile_class, 'speed': speed,
              'duration': duration, 'fs': fs, 'hitch_force_rms': hitch_force_rms,
              'hitch_torque_rms': hitch_torque_rms, 'hitch_band': list(hitch_band),
              'seed': seed, 'noise_rms': noise_rms, 'input_noise_rms': input_noise_rms,
              'accel_bias': accel_bias, 'force_noise_rms': force_noise_rms,
              'perturb': dict(perturb or {}), 'offsets': offs, 'start_time': start_time,
              'warmup': warmup, 'substeps': substeps, 'gravity': gravity,
              'orientations': {k: list(q) for k, q in turns.items()},
              'reduced': bool(model.reduced), 'simulated': machine.name,
              'method': res['method'], 'track_origin_time': float(start_time),
              'config_sha256': _config_hash(model), 'model_sha256': _model_hash(model),
              'lateral_rms': lateral_rms, 'lateral_lo_hz': lateral_lo_hz,
              'lateral_hi_hz': lateral_hi_hz, 'lateral_on': lateral_on,
              'output_fields': {topic: {o.field: o.name for o in group}
                                for topic, group in groups.items()}}
    return Scenario(t=t, inputs=measured, ground=ground, seat=seat, seat_true=seat_true,
                    topics=topics, model=model, profile=profile, params=params,
                    excitation={k: v[::substeps][keep] for k, v in forces.items()},
                    outputs=outputs, outputs_true=outputs_true, lateral=lateral)


def _contact_offsets(machine, offsets: Mapping[str, float] | None,
                     wheelbase: float | None) -> dict[str, float]:
    """Return each ground channel's distance behind the front axle, m."""
    offs = dict(wheel_offsets(machine) if offsets is None else offsets)
    if wheelbase is not None and offsets is None:
        for ch in machine.channels:
            if ch.dof.endswith('.zR') and ch.name in offs:
                offs[ch.name] = float(wheelbase)
    return offs


def _time_base(model, machine, duration: float, fs: float, warmup: float | None,
               substeps: int, start_time: float):
    """
    Return the FIR predictor of an FRF model (None otherwise), the warm-up and the stamps.

    ``(fir, warmup_s, n_warm, t_all)``: ``t_all`` the warm-up's and the record's stamps, s.
    Refuses (SignalError) a run whose histories would not fit in memory.
    """
    ss = machine.state_space
    fir = None
    if ss is None:  # an FRF model: through its impulse responses
        from vibtx_ros.engine.predictor import (  # noqa: PLC0415 -- start-up: engine.predictor
            PredictorParams, SeatPredictor)
        fir = SeatPredictor(machine, PredictorParams(fs=fs))
    n = int(round(duration * fs))
    if warmup is None:
        decay = ss.slowest_decay_s(fs / 2) if ss is not None else fir.ir.duration_s / 8.0
        warmup = min(60.0, max(2.0, 8.0 * decay))
    n_warm = int(math.ceil(warmup * fs))
    # Per recorded sample: the integration's input and force samples (substeps each) and
    # the state, displacement, velocity and acceleration histories.
    n_dof = len(model.dof_names()[0])
    check_memory(8.0 * (n + n_warm) * (substeps * (4 + len(model.channels)) + 6 * n_dof + 40),
                 f'simulating {duration:g} s at {fs:g} Hz ({substeps} substeps, '
                 f'{n_dof} DoFs, {warmup:.3g} s warm-up)',
                 'shorten --duration or lower --fs', SignalError)
    return fir, warmup, n_warm, start_time + (np.arange(-n_warm, n) / fs)


def _road_inputs(machine, profile, point_inputs, speed: float, start_time: float,
                 offs: dict[str, float]) -> dict[str, InputSignal]:
    """Return the ground motion under each road channel, the track delayed by its offset."""
    def motion(offset):
        def f(tau):  # the front axle is at x = 0 m at the first recorded stamp
            d = point_inputs(profile, speed, tau - start_time, {'p': offset})['p']
            return d['z'], d['zdot'], d['zddot']
        return f

    inputs: dict[str, InputSignal] = {}
    for ch in machine.channels:
        if ch.kind.simulated == 'road':
            if ch.name not in offs:
                raise ModelError(f'no offset for ground channel {ch.name!r}; offsets: '
                                 f'{sorted(offs)}')
            inputs[ch.name] = InputSignal.ground_motion(motion(offs[ch.name]))
    return inputs


def _hitch_forces(machine, tau_all: np.ndarray, n_warm: int, substeps: int,
                  force_rms: float, torque_rms: float, band: tuple[float, float],
                  rng: np.random.Generator) -> dict[str, np.ndarray]:
    """Return band-limited noise per load channel, N or N m, at its exact RMS over the record."""
    forces = {}
    for ch in machine.channels:
        if ch.kind.simulated != 'load':
            continue
        rms = torque_rms if 'torque' in ch.field else force_rms
        f = band_limited_noise(tau_all, 1.0, band, seed=rng)
        recorded = f[n_warm * substeps::substeps]
        forces[ch.name] = f * (rms / math.sqrt(np.mean(recorded ** 2)))
    return forces


def _measured_inputs(model, res: dict, forces: dict, pins: dict, substeps: int, keep: slice,
                     gravity: float, accel_bias: float, input_noise_rms: float,
                     force_noise_rms: float, in_noise_rng, pin_noise_rng) -> tuple[dict, dict]:
    """
    Return what each input channel measures and the ground motion of the moving ones.

    The motion channels' accelerometers add ``gravity`` and ``accel_bias``, m/s^2.
    """
    measured, ground = {}, {}
    for ch in model.channels:
        if not ch.motion:
            if ch.name in forces:
                measured[ch.name] = forces[ch.name][::substeps][keep].copy()
                continue
            v = pins[ch.dof]
            if force_noise_rms:
                v = v + force_noise_rms * pin_noise_rng.standard_normal(v.size)
            measured[ch.name] = v
        else:
            ground[ch.name] = {'z': res['disp'][ch.dof][keep], 'dz': res['vel'][ch.dof][keep],
                               'd2z': res['accel'][ch.dof][keep]}
            a = ground[ch.name]['d2z'] + gravity + accel_bias
            if input_noise_rms:
                a = a + input_noise_rms * in_noise_rng.standard_normal(a.size)
            measured[ch.name] = a
    return measured, ground


class _Recorder:
    """Write one sensor's values as the message fields its reading (and orientation) give."""

    def __init__(self, t: np.ndarray, frames: dict, turns: dict, accel_bias: float, flat):
        self.t, self.frames, self.turns, self.accel_bias, self.flat = (t, frames, turns,
                                                                       accel_bias, flat)

    def frame(self, name: str) -> str:
        """Return the ``header.frame_id`` of sensor ``name``."""
        return self.frames.get(name, f'{name}_link')

    def __call__(self, name, topic, msg_type, reading, values, noise, motion,
                 horizontal=None) -> StampedSeries:
        bias = self.accel_bias
        if name in self.turns or (motion and not reading.identity):
            fields, raw = _imu_fields(name, reading, values - bias, bias, noise,
                                      self.turns.get(name), self.flat, horizontal)
        elif reading.identity:
            fields, raw = reading.fields, values
        else:
            fields, raw = _mounted_fields(name, reading, values)
        return StampedSeries(topic, msg_type, fields, self.t, raw, frame_id=self.frame(name))


def _output_topics(topics: dict, rec: _Recorder, model, layout, groups: dict, outputs: dict,
                   outputs_true: dict, lateral: np.ndarray, gravity: float, bias: float,
                   noise_rms: float, lateral_rng) -> dict[str, str]:
    """
    Put one message per output topic in ``topics``; return the lateral field of each.

    Outputs sharing a topic are one IMU; the first topic's IMU also records the lateral.
    """
    lateral_on = {}
    for i, (topic, group) in enumerate(groups.items()):
        head = group[0]
        cols = {o.field: outputs[o.name] for o in group}
        if len(cols) < len(group):
            raise ModelError(f'outputs {[o.name for o in group]} of {model.name}: two record '
                             f'the same field of {topic!r}')
        lat = lateral_field(group) if i == 0 else None
        if lat:
            cols[lat] = measured_output(OutputSpec('lateral', '', '', topic, axis='y'),
                                        lateral, gravity=gravity, bias=bias,
                                        noise_rms=noise_rms, rng=lateral_rng)
            lateral_on[topic] = lat
        if head.name in rec.turns or not all(layout.output(o).reading.identity
                                             for o in group):
            if head.axis != 'z':
                raise ModelError(f'{head.name}: an oriented IMU records its first output '
                                 f'vertical; {head.name!r} is along {head.axis}')
            fore_aft = [outputs_true[o.name] for o in group[1:] if o.axis == 'x']
            horizontal = (sum(fore_aft) if fore_aft else None, lateral if lat else None)
            topics[topic] = rec(head.name, topic, head.msg_type, layout.output(head).reading,
                                outputs[head.name][:, None], noise_rms, True, horizontal)
        else:
            topics[topic] = StampedSeries(topic, head.msg_type, list(cols), rec.t,
                                          np.column_stack(list(cols.values())),
                                          frame_id=rec.frame(head.name))
    return lateral_on


def _pin_sensors(model, machine, res: dict, forces: dict, substeps: int, keep: slice,
                 gravity: float) -> dict[str, np.ndarray]:
    """
    Return what each hitch load pin records: the implement's forces on the linkage, N.

    From the implement's own motion in the simulation (its CoG accelerations),
    the wrench on it (the scenario's forces at the CoG, and its weight when
    ``gravity`` is reported) and :func:`~vibtx_ros.dynamics.hitch_pins.pin_forces`.
    """
    out: dict[str, np.ndarray] = {}
    for comp, info in getattr(model, 'pinned', {}).items():
        dofs = list(info['dofs'])
        accel = np.array([res['accel'][d][keep] for d in dofs])
        wrench = np.zeros_like(accel)
        for ch in machine.channels:
            if ch.name in forces and ch.dof in dofs:
                wrench[dofs.index(ch.dof)] += forces[ch.name][::substeps][keep]
        mass = np.asarray(info['mass'])
        wrench[2] -= mass[0] * gravity  # the weight, in what a pin records
        W = wrench_on_pins(mass[0], mass[3:], accel, wrench)
        geo = hitch_geometry(model.substructures[comp].meta['points'])
        for key, v in pin_forces(geo, W).items():
            out[f'{comp}.{key}'] = v
    return out


def _unit_quaternion(q, name: str) -> np.ndarray:
    """Return ``q`` (x, y, z, w) normalised, or raise ModelError naming ``name``."""
    q = np.asarray(q, dtype=float).reshape(-1)
    n = float(np.linalg.norm(q)) if q.size == 4 and np.isfinite(q).all() else 0.0
    if n < 1e-9:
        raise ModelError(f'orientations[{name!r}]: {q.tolist()} is not a quaternion '
                         '(x, y, z, w) of non-zero finite norm')
    return q / n


def _upright(axis: np.ndarray) -> np.ndarray:
    """Return the quaternion (x, y, z, w) of the smallest rotation taking ``axis`` to z."""
    v = np.cross(axis, [0.0, 0.0, 1.0])
    w = 1.0 + float(axis[2])
    q = np.array([1.0, 0.0, 0.0, 0.0]) if w < 1e-12 else np.append(v, w)
    return q / np.linalg.norm(q)


def _imu_fields(name: str, reading, specific: np.ndarray, bias: float, noise_rms: float,
                q: np.ndarray | None, rng, horizontal=None) -> tuple[list[str], np.ndarray]:
    """
    Record an IMU at orientation ``q``: its three axes and its orientation quaternion.

    ``specific`` is the world-vertical specific force (acceleration, gravity, vertical
    noise), m/s^2; the horizontal axes get noise of the same r.m.s. (isotropic noise,
    drawn in the world frame so the vertical share equals an upright sensor's) plus the
    world fore-aft and lateral accelerations ``horizontal = (x, y)`` (either None: none);
    the bias adds to every sensor axis. Without ``q`` the IMU is turned so that its
    mounting's axis (sign of the scale included) is vertical; a scale's magnitude
    divides what it records.
    """
    mounts = reading.mounts
    if len(mounts) != 1 or mounts[0].vector_field != 'linear_acceleration':
        raise ModelError(f'{name}: only an accelerometer read from linear_acceleration (one '
                         f'channel) can be oriented; it reads {list(reading.labels)}')
    m = mounts[0]
    if q is None:
        q = _upright(np.sign(m.scale) * np.asarray(m.axis))
    n = specific.shape[0]
    world = np.column_stack([noise_rms * rng.standard_normal(n),
                             noise_rms * rng.standard_normal(n), specific[:, 0]])
    for k, h in enumerate(horizontal or ()):
        if h is not None:
            world[:, k] += h
    sensor = Rotation.from_quat(q).inv().apply(world) / abs(m.scale) + bias
    fields = ['linear_acceleration.x', 'linear_acceleration.y', 'linear_acceleration.z',
              'orientation.x', 'orientation.y', 'orientation.z', 'orientation.w',
              'orientation_covariance[0]']  # 0: an estimate of unknown covariance
    return fields, np.column_stack([sensor, np.broadcast_to(q, (n, 4)), np.zeros(n)])


def _mounted_fields(name: str, reading, values: np.ndarray) -> tuple[list[str], np.ndarray]:
    """
    Return message fields whose mounting (the layout's ``reading``) reads ``values`` back.

    A scalar field gets value / scale; the channels on one 3-vector field get the
    smallest vector whose projections they read (the pseudo-inverse of their scaled
    axes: exact for up to three independent axes).
    """
    fields: list[str] = []
    cols: list[np.ndarray] = []
    groups: dict[str, list[int]] = {}
    for k, m in enumerate(reading.mounts):
        if m.gravity != 'none':
            raise ModelError(f'{name}: gravity: orientation on {m.field!r} needs an oriented '
                             'accelerometer of one channel to simulate')
        if m.vector_field is None:
            fields.append(m.field)
            cols.append(values[:, k] / m.scale)
        else:
            groups.setdefault(m.vector_field, []).append(k)
    for vec, ks in groups.items():
        A = np.array([reading.mounts[k].scale * np.asarray(reading.mounts[k].axis) for k in ks])
        raw = values[:, ks] @ np.linalg.pinv(A).T
        fields += [f'{vec}.{a}' for a in 'xyz']
        cols += list(raw.T)
    return fields, np.column_stack(cols)
