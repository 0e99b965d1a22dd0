# SPDX-License-Identifier: Apache-2.0
r"""
A model config as a function of some of its parameters: FRFs and their sensitivities.

:class:`ParametricModel` builds the model of a config with named parameters
(:mod:`vibtx_ros.dynamics.parameters`) set to given values and answers
:meth:`~ParametricModel.frf` and :meth:`~ParametricModel.frf_sensitivity`
(derivatives with respect to the log-parameters) through the model interface
(``frf_to_output``). Rebuilding from the config is exact but costs a Craig-Bampton
reduction per linkage; so each parameter is first tested for entering the
coupled matrices affinely, :math:`M(\theta) = M_0 + (\theta - \theta_0)\,\partial M`
(and C, K), with rebuilds at :math:`\pm 25\,\%`: a lumped mass, spring or damper
does; such parameters are then applied by adding the matrix derivative (no
rebuild). The others (an implement mass under modal linkage damping, a hydraulic
stiffness inside a reduced linkage) are linearized about a reference the fit moves
along (:meth:`ParametricModel.relinearize`: one rebuild at the reference and one
per parameter), or, where the reduced coordinates do not vary smoothly, rebuilt
from the config at every value. Sensitivities of matrix parameters are exact
(:func:`_affine_sensitivity`). :meth:`ParametricModel.check` compares the fast
path with a full rebuild at given values.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from vibtx_ros.dynamics import parameters
from vibtx_ros.dynamics.system import as_dense
from vibtx_ros.errors import ConfigError, ModelError

__all__ = ['DEFAULT_CANDIDATES', 'ParametricModel', 'default_candidates']

#: Parameters tried when none are named, by substructure type (those present in the config).
DEFAULT_CANDIDATES = {
    'tractor': ('k1', 'c1', 'k2', 'c2', 'k4', 'c4', 'k3', 'c3', 'occupant_mass', 'occupant_k',
                'occupant_c'),
    'rear_linkage': ('implement.mass', 'lift_arm.hydraulic.oil_bulk_modulus'),
    'front_linkage': ('implement.mass', 'lift_cylinder.hydraulic.oil_bulk_modulus'),
    'trailed': ('body_mass', 'k5', 'c5'),
}
#: Relative step of the affinity test.
AFFINE_STEP = 0.25
#: Relative agreement the affinity test asks of the third build.
AFFINE_RTOL = 1e-9
#: Relative step of the rebuilds that linearize a non-affine parameter.
LINEAR_STEP = 1e-3
#: Step in log-parameter of the finite-difference sensitivities.
LOG_STEP = 1e-4


def default_candidates(config: dict) -> list[str]:
    """
    Return the default candidate parameters of a config (:data:`DEFAULT_CANDIDATES`).

    Seat stiffness and damping, rear and front tyres, front-axle suspension, the
    seated occupant's mass, stiffness and damping (when the config has one),
    implement (or trailer body) mass, trailer tyre, and a linkage's lift-hydraulic
    stiffness when the config models it.

    Parameters
    ----------
    config : dict
        A validated config.

    Returns
    -------
    list of str
        Canonical parameter names.
    """
    names = set(parameters.parameter_names(config))
    out = []
    for sub, s in config['substructures'].items():
        for key in DEFAULT_CANDIDATES.get(s['type'], ()):
            if key.startswith('occupant_') and not s['params'].get('occupant_mass', 0) > 0:
                continue  # no occupant in this config: the paper's rigid m1
            if f'{sub}.{key}' in names:
                out.append(f'{sub}.{key}')
    return out


def _matrices(model) -> tuple[np.ndarray, ...] | None:
    system = getattr(model, 'system', None)
    if system is None or not hasattr(system, 'M'):
        return None
    return tuple(as_dense(getattr(system, k)) for k in ('M', 'C', 'K'))


class ParametricModel:
    """
    The model of a config as a function of named parameters.

    Parameters
    ----------
    config : dict, str or pathlib.Path
        A validated config, or a config name or path.
    names : sequence of str
        Parameters (any name :func:`~vibtx_ros.dynamics.parameters.resolve` takes);
        their values must be positive (they are fitted on a log scale).
    reduce : bool
        Craig-Bampton reduction of FE substructures (the config's).
    n_modes : int, optional
        Fixed-interface modes (default: the config's).

    Attributes
    ----------
    params : list of Parameter
        The parameters, canonical names and config values.
    theta0 : numpy.ndarray
        Their config values, SI.
    base : Model
        The model at ``theta0``.
    affine : list of bool
        Whether each parameter enters M, C, K affinely.
    """

    def __init__(self, config, names: Sequence[str], *, reduce: bool = True,
                 n_modes: int | None = None):
        from vibtx_ros.dynamics.config import (  # noqa: PLC0415 -- start-up: dynamics.config
            load_config)

        self.config = config if isinstance(config, dict) else load_config(config)
        self.reduce, self.n_modes = reduce, n_modes
        seen, self.params = set(), []
        for name in names:
            p = parameters.resolve(self.config, name)
            if p.name in seen:
                continue
            if not p.value > 0:
                raise ConfigError(f'parameter {p.name} = {p.value!r}: only positive values '
                                  f'can be estimated (the fit works on log-parameters)')
            seen.add(p.name)
            self.params.append(p)
        self.names = [p.name for p in self.params]
        self.theta0 = np.array([p.value for p in self.params], dtype=float)
        self._builds: dict[tuple, object] = {}
        self.base = self._build({})
        self._mats0 = _matrices(self.base)
        self._d = self._affine_derivatives()
        self.affine = [d is not None for d in self._d]
        # Non-affine parameters: linearized about a reference (relinearize), when a
        # linearization holds; otherwise rebuilt from the config at every value.
        self._ref = self.theta0.copy()
        self._local: list[tuple | None] = [None] * len(self.params)
        self._linear: list[bool | None] = [None if d is None else False for d in self._d]
        self.n_builds = len(self._builds)
        # The latest model and FRF asked for: a fit asks the residual and then the
        # Jacobian at the same values, which need the same model (its eigen-decomposition
        # is cached on it) and the same FRF.
        self._last_model: tuple | None = None
        self._last_frf: tuple | None = None

    # ------------------------------------------------------------------ building
    def _build(self, values: dict):
        key = tuple(sorted(values.items()))
        if key not in self._builds:
            if len(self._builds) > 64:
                self._builds.pop(next(iter(self._builds)))
            # unchanged linkages are not reduced again: the prepared substructures are
            # kept by their content (vibtx_ros.dynamics.prepared_cache)
            self._builds[key] = parameters.load_with(self.config, values, reduce=self.reduce,
                                                     n_modes=self.n_modes)
        return self._builds[key]

    def _affine_derivatives(self) -> list[tuple | None]:
        """
        Matrix derivatives of the parameters that enter M, C, K affinely (else None).

        One rebuild per parameter at +25 % gives its derivative; the derivatives of
        one substructure's parameters are verified together by one more rebuild with
        all of them at -25 % (exact for affine ones), and one by one when that fails.
        """
        out: list[tuple | None] = [None] * len(self.params)
        if self._mats0 is None:
            return out
        groups: dict[str, list[int]] = {}
        for i, p in enumerate(self.params):
            groups.setdefault(p.substructure, []).append(i)
        for idx in groups.values():
            d = {}
            for i in idx:
                p = self.params[i]
                m = self._try_build({p.name: p.value * (1 + AFFINE_STEP)})
                if m is not None:
                    d[i] = tuple((a1 - a0) / (AFFINE_STEP * p.value)
                                 for a0, a1 in zip(self._mats0, m, strict=True))
            if not d:
                continue
            down = {self.params[i].name: self.params[i].value * (1 - AFFINE_STEP) for i in d}
            if len(d) > 1 and self._predicts(down, d):
                for i, di in d.items():
                    out[i] = di
                continue
            for i, di in d.items():
                p = self.params[i]
                if self._predicts({p.name: p.value * (1 - AFFINE_STEP)}, {i: di}):
                    out[i] = di
        return out

    def _try_build(self, values: dict) -> tuple | None:
        """Matrices of a rebuild with the same DoFs as the base, or None."""
        try:
            model = self._build(values)
        except (ConfigError, ModelError):
            return None
        m = _matrices(model)
        if m is None or model.system.dofs != self.base.system.dofs or any(
                a.shape != b.shape for a, b in zip(m, self._mats0, strict=True)):
            return None
        return m

    def _predicts(self, values: dict, d: dict) -> bool:
        """Whether the derivatives ``d`` predict the rebuild at ``values`` (affinity)."""
        m = self._try_build(values)
        if m is None:
            return False
        for k, (a0, a) in enumerate(zip(self._mats0, m, strict=True)):
            pred = a0 + sum((values[self.params[i].name] - self.params[i].value) * di[k]
                            for i, di in d.items())
            scale = max(float(np.abs(a0).max()), float(np.abs(a).max()), 1e-300)
            if np.abs(a - pred).max() > AFFINE_RTOL * scale:
                return False
        return True

    def _base_values(self, theta: np.ndarray) -> dict:
        """Config values the base model is rebuilt with for ``theta``."""
        out = {}
        for i, n in enumerate(self.names):
            if self._d[i] is not None:
                continue
            v = self._ref[i] if self._local[i] is not None else theta[i]
            if v != self.theta0[i]:
                out[n] = float(v)
        return out

    def _deltas(self, theta: np.ndarray) -> list:
        out = []
        for i in range(len(self.names)):
            if self._d[i] is not None and theta[i] != self.theta0[i]:
                out.append((self._d[i], theta[i] - self.theta0[i]))
            elif self._local[i] is not None and theta[i] != self._ref[i]:
                out.append((self._local[i], theta[i] - self._ref[i]))
        return out

    def model(self, theta: Sequence[float]):
        """
        Return the model with the parameters at ``theta`` (SI values, ``names`` order).

        Parameters
        ----------
        theta : sequence of float
            Parameter values.

        Returns
        -------
        Model
            Built from the config for the non-affine parameters (at their reference
            when linearized, :meth:`relinearize`; cached), with the affine and the
            linearized ones added as matrix derivatives.
        """
        theta = np.asarray(theta, dtype=float)
        key = theta.tobytes()
        if self._last_model is not None and self._last_model[0] == key:
            return self._last_model[1]
        base = self._build(self._base_values(theta))
        delta = self._deltas(theta)
        if delta:
            M, C, K = (np.array(a, dtype=float) for a in _matrices(base))
            for (dM, dC, dK), dv in delta:
                M += dv * dM
                C += dv * dC
                K += dv * dK
            system = dataclasses.replace(base.system, M=M, C=C, K=K)
            base = dataclasses.replace(base, system=system)
        self._last_model = (key, base)
        return base

    def relinearize(self, theta: Sequence[float]) -> None:
        """
        Linearize the non-affine parameters about ``theta`` (two rebuilds per parameter).

        Each one's matrix derivative is taken by a forward difference of rebuilds
        (step :data:`LINEAR_STEP`); the first time, a linearization that does not
        predict at least 90 % of the FRF change of a 1 % step (mode shapes that flip
        between rebuilds) marks the parameter as rebuilt at every value instead.
        """
        theta = np.asarray(theta, dtype=float)
        nonaffine = [i for i, d in enumerate(self._d)
                     if d is None and self._linear[i] is not False]
        if not nonaffine or self._mats0 is None:
            return
        self._ref = np.where([d is None for d in self._d], theta, self.theta0)
        self._local = [None] * len(self.names)
        base_vals = {self.names[i]: float(self._ref[i]) for i in nonaffine
                     if self._ref[i] != self.theta0[i]}
        base = self._build(base_vals)
        m0 = _matrices(base)
        local = {}
        for i in nonaffine:
            h = LINEAR_STEP * self._ref[i]
            up = self._build({**base_vals, self.names[i]: float(self._ref[i] + h)})
            m1 = _matrices(up)
            if m1 is None or up.system.dofs != base.system.dofs or any(
                    a.shape != b.shape for a, b in zip(m0, m1, strict=True)):
                self._linear[i] = False
                continue
            local[i] = tuple((b - a) / h for a, b in zip(m0, m1, strict=True))
        for i in nonaffine:
            if i in local and self._linear[i] is None:
                self._linear[i] = self._linearization_holds(i, base_vals, local[i])
        for i, d in local.items():
            if self._linear[i]:
                self._local[i] = d
        self._last_model = self._last_frf = None  # the same values now mean another model

    def _linearization_holds(self, i: int, base_vals: dict, d: tuple) -> bool:
        f = np.linspace(0.5, 20.0, 40)
        step = 0.01 * self._ref[i]
        base = self._build(base_vals)
        ref = base.frf_to_output(f)
        exact = self._build({**base_vals, self.names[i]: float(self._ref[i] + step)}
                            ).frf_to_output(f)
        M, C, K = (a + step * da for a, da in zip(_matrices(base), d, strict=True))
        lin = dataclasses.replace(base, system=dataclasses.replace(base.system, M=M, C=C,
                                                                   K=K)).frf_to_output(f)
        change = np.abs(exact - ref).max()
        return bool(change > 0 and np.abs(lin - exact).max() <= 0.1 * change)

    def exact(self, theta: Sequence[float]):
        """Return the model rebuilt from the config with every parameter at ``theta``."""
        return parameters.load_with(self.config, dict(zip(self.names, map(float, theta),
                                                          strict=True)),
                                    reduce=self.reduce, n_modes=self.n_modes)

    # ------------------------------------------------------------------ FRFs
    def frf(self, theta: Sequence[float], f_hz: np.ndarray,
            channels: Sequence[str] | None = None) -> np.ndarray:
        """
        FRFs of the channels to the seat, ``(n_freq, n_channels)`` (model units).

        Parameters
        ----------
        theta : sequence of float
            Parameter values.
        f_hz : numpy.ndarray
            Frequencies, Hz.
        channels : sequence of str, optional
            Channel names (all by default).
        """
        theta = np.asarray(theta, dtype=float)
        f = np.asarray(f_hz, dtype=float)
        key = (theta.tobytes(), f.tobytes(), None if channels is None else tuple(channels))
        if self._last_frf is None or self._last_frf[0] != key:
            self._last_frf = (key, self.model(theta).frf_to_output(f, channels))
        return self._last_frf[1].copy()

    def frf_sensitivity(self, theta: Sequence[float], f_hz: np.ndarray,
                        channels: Sequence[str] | None = None,
                        which: Sequence[int] | None = None
                        ) -> tuple[np.ndarray, np.ndarray]:
        r"""
        FRFs and their derivatives with respect to the log-parameters.

        Exact for the affine and the linearized parameters
        (:func:`_affine_sensitivity`), forward differences of rebuilds in
        :math:`\ln\theta` (step :data:`LOG_STEP`) for the others.

        Parameters
        ----------
        theta : sequence of float
            Parameter values.
        f_hz : numpy.ndarray
            Frequencies, Hz.
        channels : sequence of str, optional
            Channel names (all by default).
        which : sequence of int, optional
            Parameters to differentiate (all by default).

        Returns
        -------
        H : numpy.ndarray
            ``(n_freq, n_channels)``.
        dH : numpy.ndarray
            ``(n_freq, n_channels, n_which)``: :math:`\partial H / \partial \ln\theta`.
        """
        theta = np.asarray(theta, dtype=float)
        which = list(range(theta.size) if which is None else which)
        model = self.model(theta)
        H = self.frf(theta, f_hz, channels)
        dH = np.zeros(H.shape + (len(which),), dtype=complex)
        mats = [self._d[i] if self._d[i] is not None else self._local[i] for i in which]
        exact = [k for k, d in enumerate(mats) if d is not None]
        if exact:
            # d/dln(theta) = theta d/dtheta, the matrix derivatives through the model's solve
            dH[:, :, exact] = _affine_sensitivity(
                model, [mats[k] for k in exact], f_hz, channels) * theta[
                [which[k] for k in exact]]
        for k, i in enumerate(which):
            if mats[k] is None:
                t = theta.copy()
                t[i] = theta[i] * np.exp(LOG_STEP)
                dH[:, :, k] = (self.frf(t, f_hz, channels) - H) / LOG_STEP
        return H, dH

    def check(self, theta: Sequence[float], f_hz: np.ndarray,
              channels: Sequence[str] | None = None) -> float:
        """
        Largest difference of the fast path from a full rebuild at ``theta``.

        Returns
        -------
        float
            ``max |H_fast - H_exact|`` relative to each channel's peak.
        """
        a = self.frf(theta, f_hz, channels)
        b = self.exact(theta).frf_to_output(f_hz, channels)
        scale = np.abs(b).max(axis=0)
        scale[scale == 0] = 1.0
        return float(np.max(np.abs(a - b) / scale)) if a.size else 0.0


def _affine_sensitivity(model, derivatives: Sequence[tuple], f_hz: np.ndarray,
                        channels: Sequence[str] | None) -> np.ndarray:
    r"""
    Return the derivatives of a matrix model's seat FRFs for affine parameters.

    With the dynamic stiffness :math:`D = K + j\omega C - \omega^2 M` over the free
    DoFs, the channel responses :math:`u = D^{-1} b` (``b`` the channel's right-hand
    side, :meth:`~vibtx_ros.dynamics.state_space.StateSpace.channel_inputs`) and the
    output row :math:`z = D^{-1} e_o` (``D`` is symmetric),

    .. math:: \partial H = z^T (\partial b - \partial D\, u),

    both solves by the model's own state space (no second FRF path) and only at the
    DoFs some derivative touches (the rows of :math:`z`, the columns of :math:`u`: two
    for a lumped spring or damper), each parameter's product over its own DoFs.

    Parameters
    ----------
    model : MatrixModel
        The model at the current values.
    derivatives : sequence of tuple
        ``(dM, dC, dK)`` per parameter, over ``model.system.dofs``, per unit of it.
    f_hz : numpy.ndarray
        Frequencies, Hz.
    channels : sequence of str, optional
        Channel names (all by default).

    Returns
    -------
    numpy.ndarray
        ``(n_freq, n_channels, n_parameters)``: :math:`\partial H / \partial \theta`.
    """
    ss = model.state_space
    part = ss.part
    chans = model.channels if channels is None else [model.channel(c) for c in channels]
    f = np.asarray(f_hz, dtype=float).ravel()
    fi, gi = np.asarray(part.f), np.asarray(part.g)
    out = np.zeros((f.size, len(chans), len(derivatives)), dtype=complex)
    # Rows over the free DoFs, columns over the free then the prescribed DoFs.
    blocks = [[np.asarray(a)[np.ix_(fi, np.concatenate([fi, gi]))] for a in mats[::-1]]
              for mats in derivatives]  # dK, dC, dM: powers 0, 1, 2 of j omega
    used = [a for b in blocks for a in b if np.any(a)]
    if not used or f.size == 0:
        return out
    # Only the DoFs the derivatives touch enter z^T dD u: a lumped spring or damper
    # touches two, so the solves shrink to those rows (exactly, nothing truncated).
    nz = np.any(np.stack(used) != 0, axis=0)
    left = np.flatnonzero(nz.any(axis=1))                      # rows of dD: z there
    right = np.flatnonzero(nz[:, :fi.size].any(axis=0))        # free columns: u there
    ground = np.flatnonzero(nz[:, fi.size:].any(axis=0))       # prescribed columns
    e = np.zeros((part.n, 1))
    e[part.free_index([model.output.dof])[0], 0] = 1.0
    # z = D^{-1} e_o (D symmetric): its entries at `left`
    Z = ss.solve(f, left, (e,))[0][:, :, 0]                                  # (f, l)
    # u = D^{-1} b per channel at `right`, then the prescribed DoFs' unit motions
    Ur = ss.solve(f, right, ss.channel_inputs(chans))[0] if right.size else \
        np.zeros((f.size, 0, len(chans)))
    Ug = np.zeros((ground.size, len(chans)))
    for c, ch in enumerate(chans):
        if ch.motion:  # b = -(dK_fg + j w dC_fg + (j w)^2 dM_fg) e_g
            g = part.fixed_index([ch.dof])[0]
            Ug[ground == g, c] = 1.0
    U = np.concatenate([Ur, np.broadcast_to(Ug, (f.size,) + Ug.shape)], axis=1)
    cols = np.concatenate([right, fi.size + ground])
    Zs = np.stack([Z.real, Z.imag])                                  # (2, f, l), real
    jw = 2j * np.pi * f
    w, w2 = jw.imag[:, None], (jw ** 2).real[:, None]  # omega and (j omega)^2 = -omega^2
    for p, b in enumerate(blocks):
        # this parameter's own rows and columns (a spring: two DoFs), within left x cols
        sub = [a[np.ix_(left, cols)] for a in b]
        nzp = np.any(np.stack(sub) != 0, axis=0)
        lp, rp = np.flatnonzero(nzp.any(axis=1)), np.flatnonzero(nzp.any(axis=0))
        if lp.size == 0:
            continue
        # v = sum over powers of (j w)^power z^T dA: real products, the powers of j w
        # applied to the real and imaginary parts, (j w)(x + j y) = -w y + j w x and
        # (j w)^2 (x + j y) = -w^2 x - j w^2 y (the products and sums the complex ones do)
        vr, vi = np.zeros((f.size, rp.size)), np.zeros((f.size, rp.size))
        for power, a in enumerate(sub):
            if not np.any(a):
                continue
            t = Zs[:, :, lp] @ a[np.ix_(lp, rp)]                      # (2, f, r_p)
            if power == 0:
                vr += t[0]
                vi += t[1]
            elif power == 1:
                vr -= w * t[1]
                vi += w * t[0]
            else:
                vr += w2 * t[0]
                vi += w2 * t[1]
        v = vr + 1j * vi
        # dH = -z^T (dD_ff u + dD_fg e_g)
        out[:, :, p] = -np.matmul(v[:, None, :], U[:, rp, :])[:, 0]
    return out
