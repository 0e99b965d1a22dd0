"""
A coupled model with declared inputs and one output: what the nodes consume.

The inputs are the measured signals a tractor gives us: vertical ground
accelerations under the wheels (m/s^2) and forces/moments on the implement
(N, N m). The output is the vertical seat acceleration ``tractor.z1`` (m/s^2).
A ground-acceleration channel drives a *grounded* DoF (zero mass, prescribed
motion); a force channel loads a free DoF.

:meth:`CoupledModel.frf_to_output` returns, per channel, the FRF from that
channel's quantity to the output acceleration:

* ground acceleration -> seat acceleration: the displacement transmissibility
  ``T^d = z1 / zg`` with no force on z1 (paper §2.3), dimensionless;
* force -> seat acceleration: the inertance ``-w^2 H``, m/s^2 per N (or per N m).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from vibtx_ros.dynamics import frf as frf_mod
from vibtx_ros.dynamics.system import Substructure, as_dense
from vibtx_ros.errors import ModelError

__all__ = ['Channel', 'CoupledModel', 'InputSpec', 'OutputSpec']

QUANTITIES = ('ground_acceleration', 'force')


@dataclass(frozen=True)
class Channel:
    """
    One scalar input signal: a message field driving one model DoF.

    Parameters
    ----------
    name : str
        ``'<input>'`` for single-channel inputs, ``'<input>:<field>'`` otherwise.
    input : str
        Name of the :class:`InputSpec` it belongs to.
    field : str
        Dotted message field, e.g. ``'linear_acceleration.z'``.
    dof : str
        Model DoF it drives.
    quantity : str
        ``'ground_acceleration'`` (m/s^2 of a grounded DoF) or ``'force'``
        (N or N m on a free DoF).
    """

    name: str
    input: str
    field: str
    dof: str
    quantity: str


@dataclass(frozen=True)
class InputSpec:
    """
    One input topic of the model, with one or more scalar channels.

    Parameters
    ----------
    name : str
        ``'front_wheel'``, ``'rear_wheel'``, ``'trailer_wheel'``, ``'hitch'`` ...
    topic : str
        Default ROS topic (relative, remappable).
    msg_type : str
        ROS message type, e.g. ``'sensor_msgs/msg/Imu'``.
    quantity : str
        One of ``'ground_acceleration'``, ``'force'``.
    channels : tuple of Channel
        The scalar signals taken from each message.
    """

    name: str
    topic: str
    msg_type: str
    quantity: str
    channels: tuple[Channel, ...]


@dataclass(frozen=True)
class OutputSpec:
    """
    The model output: acceleration of one DoF (the seat, ``tractor.z1``).

    Parameters
    ----------
    name : str
        ``'seat'``.
    dof : str
        Output DoF.
    topic : str
        Topic of the prediction (``'seat/accel_predicted'``).
    measured_topic : str
        Topic of the measured acceleration (``'seat/accel'``).
    msg_type : str
        ``'sensor_msgs/msg/Imu'``.
    field : str
        ``'linear_acceleration.z'``.
    """

    name: str
    dof: str
    topic: str
    measured_topic: str
    msg_type: str = 'sensor_msgs/msg/Imu'
    field: str = 'linear_acceleration.z'


@dataclass
class CoupledModel:
    """
    An assembled linear model with grounded DoFs, inputs and an output.

    Parameters
    ----------
    system : Substructure
        The assembled system in its (possibly reduced) coordinates,
        grounded DoFs included.
    grounded : tuple of str
        DoFs with prescribed motion (wheel contact points, ...).
    inputs : tuple of InputSpec
        Input topics and their channels.
    output : OutputSpec
        The output DoF.
    name : str
        Model name (the config's ``name``).
    meta : dict
        Extras (component substructures, config, ...).
    """

    system: Substructure
    grounded: tuple[str, ...]
    inputs: tuple[InputSpec, ...]
    output: OutputSpec
    name: str = 'model'
    meta: dict | None = None

    def __post_init__(self):
        self.grounded = tuple(self.grounded)
        self.inputs = tuple(self.inputs)
        self.system.index(list(self.grounded) + [self.output.dof])
        if self.output.dof in self.grounded:
            raise ModelError(f'output DoF {self.output.dof!r} is grounded')
        for ch in self.channels:
            self.system.index(ch.dof)
            if ch.quantity not in QUANTITIES:
                raise ModelError(f'channel {ch.name!r}: quantity {ch.quantity!r} '
                                 f'is not one of {QUANTITIES}')
            if (ch.quantity == 'ground_acceleration') != (ch.dof in self.grounded):
                raise ModelError(
                    f'channel {ch.name!r}: a {ch.quantity} input must drive a '
                    f'{"grounded" if ch.quantity == "ground_acceleration" else "free"} '
                    f'DoF, and {ch.dof!r} is not')
        self.meta = {} if self.meta is None else self.meta
        self._modal = None  # (partition, modal decomposition), built on first use

    @property
    def channels(self) -> tuple[Channel, ...]:
        """All scalar input channels, in input order."""
        return tuple(ch for inp in self.inputs for ch in inp.channels)

    @property
    def free(self) -> tuple[str, ...]:
        """DoFs that are not grounded."""
        g = set(self.grounded)
        return tuple(d for d in self.system.dofs if d not in g)

    def partition(self):
        """
        Return the free and grounded blocks of M, C, K.

        Returns
        -------
        dict
            Keys ``'Mff', 'Cff', 'Kff', 'Mfg', 'Cfg', 'Kfg'`` (dense arrays),
            ``'free'`` and ``'grounded'`` (index arrays into ``system.dofs``).
        """
        s = self.system
        f = s.index(self.free)
        g = s.index(self.grounded) if self.grounded else np.zeros(0, int)
        out = {'free': f, 'grounded': g}
        for key in ('M', 'C', 'K'):
            a = as_dense(getattr(s, key))
            out[key + 'ff'] = a[np.ix_(f, f)]
            out[key + 'fg'] = a[np.ix_(f, g)]
        return out

    def frf_to_output(self, f_hz: Sequence[float] | np.ndarray,
                      channels: Sequence[str] | None = None, *,
                      method: str = 'auto') -> np.ndarray:
        r"""
        FRFs from each input channel to the output acceleration.

        Parameters
        ----------
        f_hz : array_like
            Frequencies, Hz, shape ``(n_freq,)``.
        channels : sequence of str, optional
            Channel names; all channels by default.
        method : {'auto', 'modal', 'direct'}
            ``'direct'``: one complex solve of the dynamic stiffness per line
            (:math:`O(n^3)` per line). ``'modal'``: state-space modal
            superposition (one real eigen-decomposition, then a residue sum:
            O(n) per line and channel; exact for any viscous damping).
            ``'auto'`` (default): modal, checked against the direct solve at
            three of the lines (difference below 1e-9 of each channel's peak), else
            direct.

        Returns
        -------
        numpy.ndarray of complex
            ``(n_freq, n_channels)``: dimensionless for ground-acceleration
            channels (displacement transmissibility), m/s^2 per N (per N m)
            for force channels (inertance).

        Notes
        -----
        With the free/grounded partition the output row of
        :math:`x_f = D_{ff}^{-1}(F - D_{fg} x_g)` is wanted; both kinds of
        channel are a polynomial in :math:`j\omega` on the right-hand side,
        :math:`-(K_{fg} + j\omega C_{fg} + (j\omega)^2 M_{fg}) e_g` for a ground
        displacement (its transmissibility equals the acceleration ratio) and
        :math:`(j\omega)^2 e_j` for a force (inertance), so one residue sum gives
        every channel.
        """
        if method not in ('auto', 'modal', 'direct'):
            raise ModelError(f"method={method!r}: must be 'auto', 'modal' or 'direct'")
        chans = self.channels if channels is None else [self.channel(c) for c in channels]
        f = np.asarray(f_hz, dtype=float).ravel()
        if method == 'direct':
            return self._frf_direct(f, chans)
        out = self._frf_modal(f, chans)
        if method == 'modal':
            if out is None:
                raise ModelError(f'model {self.name!r}: no modal decomposition (singular '
                                 "mass matrix or defective modes); use method='direct'")
            return out
        if out is None or f.size == 0:
            return self._frf_direct(f, chans)
        pick = np.unique([0, f.size // 2, f.size - 1])
        ref = self._frf_direct(f[pick], chans)
        scale = np.abs(out).max(axis=0)  # relative to each channel's peak over all lines
        scale[scale == 0] = 1.0
        if np.max(np.abs(out[pick] - ref) / scale) > 1e-9:
            return self._frf_direct(f, chans)
        return out

    def _frf_modal(self, f: np.ndarray, chans) -> np.ndarray | None:
        if self._modal is None:
            part = frf_mod._Partitioned(self.system, self.grounded)
            self._modal = (part, frf_mod._Modal.build(part) if part.n else None)
        part, modal = self._modal
        if modal is None:
            return None
        gpos = {d: k for k, d in enumerate(part.fixed_names)}
        P = [np.zeros((part.n, len(chans))) for _ in range(3)]
        for c, ch in enumerate(chans):
            if ch.quantity == 'force':
                P[2][part.free_index([ch.dof])[0], c] = 1.0
            else:
                g = gpos[ch.dof]
                P[0][:, c] = -as_dense(part.Kfg)[:, g]
                P[1][:, c] = -as_dense(part.Cfg)[:, g]
                P[2][:, c] = -as_dense(part.Mfg)[:, g]
        o = part.free_index([self.output.dof])
        return np.asarray(modal.response(f, o, tuple(P)))[:, 0, :]

    def _frf_direct(self, f: np.ndarray, chans) -> np.ndarray:
        p = self.partition()
        free = self.free
        fi = {d: i for i, d in enumerate(free)}
        gi = {d: i for i, d in enumerate(self.grounded)}
        w = 2 * np.pi * f
        jw = 1j * w[:, None, None]
        D = -(w[:, None, None] ** 2) * p['Mff'] + jw * p['Cff'] + p['Kff']
        # Dynamic stiffness is symmetric: solve once for the output row.
        e = np.zeros(len(free))
        e[fi[self.output.dof]] = 1.0
        y = np.linalg.solve(D, np.broadcast_to(e, (len(w), len(free)))[..., None])[..., 0]
        out = np.empty((len(w), len(chans)), dtype=complex)
        for k, ch in enumerate(chans):
            if ch.quantity == 'force':
                out[:, k] = -(w ** 2) * y[:, fi[ch.dof]]
            else:
                g = gi[ch.dof]
                rhs = -(-(w[:, None] ** 2) * p['Mfg'][:, g] + 1j * w[:, None] * p['Cfg'][:, g]
                        + p['Kfg'][:, g])
                out[:, k] = np.einsum('fi,fi->f', y, rhs)
        return out

    def channel(self, name: str) -> Channel:
        """
        Return the channel called ``name`` (or the only channel of input ``name``).

        Raises
        ------
        ModelError
            If there is no such channel.
        """
        for ch in self.channels:
            if ch.name == name:
                return ch
        matches = [ch for ch in self.channels if ch.input == name]
        if len(matches) == 1:
            return matches[0]
        raise ModelError(f'model {self.name!r} has no input channel {name!r}; '
                         f'channels: {[c.name for c in self.channels]}')
