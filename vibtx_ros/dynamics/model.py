# SPDX-License-Identifier: Apache-2.0
"""
The one model interface: declared inputs, outputs, and what every command asks of a model.

The inputs are the measured signals a tractor gives us: vertical ground
accelerations under the wheels (m/s^2), accelerations of points of the machine
itself (an IMU on the front axle or the frame, m/s^2) and forces/moments on the
implement (N, N m). The first output is the vertical seat acceleration ``tractor.z1``
(m/s^2), :attr:`Model.output`, which the analysis and the exposure use; a model may
declare more (:attr:`Model.outputs`: the seat's fore-aft from the frame's pitch, the floor
under the seat), each an acceleration along an axis, of a DoF or a combination of DoFs
(:mod:`vibtx_ros.dynamics.output_quantities`), answered by :meth:`Model.output_frf`.
A ``ground_acceleration`` channel drives one of the model's ground DoFs (the wheel
contact points); a ``prescribed_acceleration`` channel prescribes the
motion of a DoF that is otherwise free (``tractor.z3``) or dependent (the frame
point ``tractor.R.z``): the model is re-partitioned with that DoF prescribed
(:func:`~vibtx_ros.dynamics.system.promote`), exactly; a ``force`` channel loads
a free DoF. Ground DoFs that no channel drives are held still, and must not reach
the output: :class:`MatrixModel` refuses a model whose output still depends on
one (a sensor layout that leaves the seat depending on an unmeasured road input).

A :class:`Model` answers

* :meth:`~Model.frf_to_output` ``(f_hz, channels)``: per channel, the FRF
  from that channel's quantity to the output acceleration, an array
  ``(n_freq, n_channels)`` (frequencies in Hz): for ground acceleration the
  displacement transmissibility ``T^d = z1 / zg`` with no force on z1
  (paper §2.3), dimensionless; for a force the inertance ``-w^2 H``, m/s^2
  per N (or per N m);
* :meth:`~Model.frf` ``(output, input, kind, f_hz)``: one FRF between named
  channels or DoFs, of a kind the model can answer (:meth:`~Model.kinds`);
* what it can and cannot do: :attr:`~Model.state_space` (the
  :class:`~vibtx_ros.dynamics.state_space.StateSpace` of a matrix model,
  None otherwise), :meth:`~Model.modes` and :meth:`~Model.decay_rates` (or a
  :class:`~vibtx_ros.errors.ModelError` that says why not), :attr:`~Model.band_hz`
  (the frequency range it has data for).

Two implementations: :class:`MatrixModel` (M, C, K with prescribed DoFs and
dependent DoFs) and :class:`~vibtx_ros.dynamics.frf_model.FRFModel`
(measured or exported receptances coupled by LM-FBS, optionally with matrix
parts, or measured FRFs to the seat).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from vibtx_ros.dynamics.frf import KINDS
from vibtx_ros.dynamics.partition import Partition
from vibtx_ros.dynamics.input_quantities import (FORCE, GROUND, INPUT_QUANTITIES, InputQuantity,
                                                 input_quantity)
from vibtx_ros.dynamics.responses import matrix_frf
from vibtx_ros.dynamics.state_space import StateSpace
from vibtx_ros.dynamics.system import Substructure, as_dense, constraint_rows, dof_row, promote
from vibtx_ros.errors import ModelError

__all__ = ['KINDS', 'MOTION', 'QUANTITIES', 'UNITS', 'Channel', 'InputSpec', 'MatrixModel',
           'Model', 'OutputSpec', 'frf_unit', 'is_rotation']

#: The input quantities (:mod:`vibtx_ros.dynamics.input_quantities`).
QUANTITIES = tuple(INPUT_QUANTITIES)
#: Quantities that prescribe a DoF's motion (their FRF to the seat is a transmissibility).
MOTION = tuple(q.name for q in INPUT_QUANTITIES.values() if q.motion)
#: Unit of each FRF kind for translational DoFs (rotations: rad and N m).
UNITS = {'receptance': 'm/N', 'mobility': '(m/s)/N', 'inertance': '(m/s^2)/N',
         'transmissibility': '-', 'force-transmissibility': '-'}


def is_rotation(dof: str) -> bool:
    """
    Whether a DoF name is a rotation (``rear_machine.O.ry``, the frame pitch ``tractor.th2``).

    Parameters
    ----------
    dof : str
        A DoF name.

    Returns
    -------
    bool
        True for a last component ``rx``, ``ry``, ``rz`` or ``th...``.
    """
    comp = str(dof).rpartition('.')[2]
    return comp in ('rx', 'ry', 'rz') or comp.startswith('th')


def frf_unit(kind: str, output_dof: str, input_dof: str) -> str:
    """
    Return the unit of an FRF between two DoFs, for translations and rotations alike.

    Parameters
    ----------
    kind : str
        One of :data:`KINDS`.
    output_dof, input_dof : str
        The DoFs (:func:`is_rotation` decides m or rad, N or N m).

    Returns
    -------
    str
        ``'(m/s^2)/N'``, ``'(m/s^2)/(N m)'`` (a torque input), ``'rad/N'``, ``'-'`` ...
    """
    r_out, r_in = is_rotation(output_dof), is_rotation(input_dof)
    motion = 'rad' if r_out else 'm'
    den = '(N m)' if r_in else 'N'
    if kind == 'receptance':
        return f'{motion}/{den}'
    if kind == 'mobility':
        return f'({motion}/s)/{den}'
    if kind == 'inertance':
        return f'({motion}/s^2)/{den}'
    if kind == 'transmissibility':
        return '-' if r_out == r_in else f'{motion}/{"rad" if r_in else "m"}'
    if kind == 'force-transmissibility':
        return '-' if r_out == r_in else f'{"N m" if r_out else "N"}/{den}'
    return UNITS.get(kind, '')


#: power of jw that turns a receptance into each kind
_POWER = {'receptance': 0, 'mobility': 1, 'inertance': 2}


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
        ``'ground_acceleration'`` (m/s^2 of a ground DoF), ``'prescribed_acceleration'``
        (m/s^2 of a DoF of the machine, prescribed by the measurement) or
        ``'force'`` (N or N m on a free DoF).

    How the value is read from its message (scale, direction, gravity) is the sensor
    layout's (:mod:`vibtx_ros.sensors.layout`), not the physics'.
    """

    name: str
    input: str
    field: str
    dof: str
    quantity: str

    @property
    def kind(self) -> InputQuantity:
        """Its quantity's registry entry (:mod:`vibtx_ros.dynamics.input_quantities`)."""
        return input_quantity(self.quantity, f'channel {self.name!r}')

    @property
    def motion(self) -> bool:
        """Whether the channel prescribes its DoF's motion (not a force)."""
        return self.kind.motion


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
        One of :data:`QUANTITIES`.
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
    One model output: an acceleration along one axis, of a DoF or a combination of DoFs.

    A model has one or more (:attr:`Model.outputs`); the first is the seat's vertical
    (``tractor.z1``), which the analysis, the exposure and :attr:`Model.output` use.

    Parameters
    ----------
    name : str
        ``'seat'``, ``'seat_fore_aft'``, ``'floor'`` ...
    dof : str
        Output DoF of a one-DoF output (``quantity: acceleration``); ``''`` for a
        combination.
    topic : str
        Topic of the prediction (``'seat/accel_predicted'``).
    measured_topic : str
        Topic of the measured acceleration (``'seat/accel'``).
    msg_type : str
        ``'sensor_msgs/msg/Imu'``.
    field : str
        ``'linear_acceleration.z'``; how the measured value is read from it (a mounting)
        and the field the prediction is published on are the sensor layout's
        (:class:`~vibtx_ros.sensors.layout.OutputSensor`).
    axis : {'x', 'y', 'z'}
        Axis of the vehicle frame (REP 103: x forward, y left, z up) the output is along.
    quantity : str
        Its entry in :data:`~vibtx_ros.dynamics.output_quantities.OUTPUT_QUANTITIES`.
    terms : tuple of (str, float)
        The output as ``sum(c * dof'')`` (DoFs or dependent DoFs); default ``((dof, 1),)``.
    std : float, optional
        1-sigma of the prediction, m/s^2 (the published covariance); None: the
        predictor's ``prediction_std``.
    """

    name: str
    dof: str
    topic: str
    measured_topic: str
    msg_type: str = 'sensor_msgs/msg/Imu'
    field: str = 'linear_acceleration.z'
    axis: str = 'z'
    quantity: str = 'acceleration'
    terms: tuple[tuple[str, float], ...] = ()
    std: float | None = None

    def __post_init__(self):
        if not self.terms:
            object.__setattr__(self, 'terms', ((self.dof, 1.0),))
        object.__setattr__(self, 'terms', tuple((str(d), float(c)) for d, c in self.terms))

    @property
    def plain(self) -> bool:
        """Whether the output is one DoF's acceleration (``terms == ((dof, 1),)``)."""
        return bool(self.dof) and self.terms == ((self.dof, 1.0),)

    def describe(self) -> str:
        """Return the output as a formula of DoF accelerations, e.g. ``'0.9 tractor.th2'``."""
        parts = [d if c == 1.0 else f'{c:g} {d}' for d, c in self.terms]
        return ' + '.join(parts).replace('+ -', '- ')


class Model(ABC):
    """
    What every model answers: named channels, one output, FRFs, and its capabilities.

    Subclasses set ``name``, ``inputs`` (tuple of :class:`InputSpec`),
    ``output`` (:class:`OutputSpec`) and ``config`` (the validated config it was
    built from, or None), and implement the abstract methods.
    """

    name: str
    inputs: tuple[InputSpec, ...]
    output: OutputSpec
    config: dict | None

    @property
    def outputs(self) -> tuple[OutputSpec, ...]:
        """Every output, the seat's vertical (:attr:`output`) first."""
        extra = getattr(self, 'extra_outputs', ())
        return (self.output,) + tuple(extra)

    def output_named(self, name: str) -> OutputSpec:
        """
        Return the output called ``name``.

        Raises
        ------
        ModelError
            If there is no such output.
        """
        for o in self.outputs:
            if o.name == name:
                return o
        raise ModelError(f'model {self.name!r} has no output {name!r}; outputs: '
                         f'{[o.name for o in self.outputs]}')

    def output_frf(self, f_hz, output: OutputSpec | str,
                   channels: Sequence[str] | None = None) -> np.ndarray:
        """
        FRFs from input channels to one output's acceleration, ``(n_freq, n_channels)``.

        The first output is :meth:`frf_to_output` itself; another is the sum of its
        terms' FRFs (a term on the DoF a motion channel prescribes adds its coefficient:
        that DoF moves with the channel). Units as :meth:`frf_to_output`.

        Parameters
        ----------
        f_hz : array_like
            Frequencies, Hz.
        output : OutputSpec or str
            One of :attr:`outputs`, or its name.
        channels : sequence of str, optional
            Channel names, all by default.
        """
        out = self.output_named(output) if isinstance(output, str) else output
        if out == self.output:
            return self.frf_to_output(f_hz, channels)
        f = np.asarray(f_hz, dtype=float).ravel()
        return self._combined_frf(f, out, self._chans(channels))

    def _combined_frf(self, f: np.ndarray, out: OutputSpec, chans: list[Channel]
                      ) -> np.ndarray:
        """Return an extra output's FRFs, term by term through :meth:`_frf`."""
        res = np.zeros((len(f), len(chans)), dtype=complex)
        for j, ch in enumerate(chans):
            kind = 'transmissibility' if ch.dof in self.prescribed else 'inertance'
            for dof, c in out.terms:
                if dof == ch.dof and ch.motion:
                    res[:, j] += c
                elif dof not in self.prescribed:
                    res[:, j] += c * self._frf(dof, ch.dof, kind, f)
        return res

    @property
    def channels(self) -> tuple[Channel, ...]:
        """All scalar input channels, in input order."""
        return tuple(ch for inp in self.inputs for ch in inp.channels)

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

    def _chans(self, channels) -> list[Channel]:
        return list(self.channels) if channels is None else [self.channel(c) for c in channels]

    @abstractmethod
    def frf_to_output(self, f_hz, channels: Sequence[str] | None = None) -> np.ndarray:
        """
        FRFs from input channels to the output acceleration, ``(n_freq, n_channels)``.

        Dimensionless (displacement transmissibility) for ground-acceleration
        channels, m/s^2 per N (per N m) for force channels (inertance);
        ``channels`` are channel names, all by default.
        """

    # -- named DoFs and FRFs between them ---------------------------------------------
    @abstractmethod
    def dof_names(self) -> tuple[tuple[str, ...], tuple[str, ...]]:
        """``(independent, dependent)`` DoF names the model answers for."""

    @property
    @abstractmethod
    def prescribed(self) -> tuple[str, ...]:
        """DoFs with prescribed motion (ground inputs)."""

    def resolve(self, name: str) -> str:
        """
        Return the DoF a channel, output or DoF name refers to.

        Raises
        ------
        ModelError
            If ``name`` is neither a channel, the output, nor a (dependent) DoF.
        """
        if name == self.output.name:
            return self.output.dof
        plain = [o.dof for o in self.outputs[1:] if o.name == name and o.plain]
        if plain:
            return plain[0]
        try:
            return self.channel(name).dof
        except ModelError:
            pass
        ind, dep = self.dof_names()
        if name in ind or name in dep:
            return name
        raise ModelError(f'model {self.name!r}: {name!r} is not a channel '
                         f'{[c.name for c in self.channels]}, the output '
                         f'{self.output.name!r} or a DoF (see `vibtx dofs`)')

    def default_kind(self, input_dof: str) -> str:
        """Transmissibility for a prescribed (ground) input, inertance for a force input."""
        return 'transmissibility' if input_dof in self.prescribed else 'inertance'

    def kinds(self, input_dof: str) -> tuple[str, ...]:
        """Return the FRF kinds this model answers for an input DoF."""
        if input_dof in self.prescribed:
            return ('transmissibility',)
        return ('receptance', 'mobility', 'inertance', 'force-transmissibility')

    def frf(self, output: str, input: str, kind: str | None, f_hz  # noqa: A002
            ) -> tuple[np.ndarray, str]:
        """
        One FRF of the model between named channels, the output or DoFs.

        Parameters
        ----------
        output, input : str
            Channel, output or DoF names (:meth:`resolve`).
        kind : str or None
            One of :data:`KINDS`; None picks :meth:`default_kind`.
            ``force-transmissibility`` blocks ``output`` and reports the force
            it transmits per unit force at ``input``.
        f_hz : array_like
            Frequencies, Hz.

        Returns
        -------
        values : numpy.ndarray of complex
            ``(n_freq,)``.
        unit : str
            Unit of the values (:func:`frf_unit`: m or rad, N or N m).

        Raises
        ------
        ModelError
            For unknown names or a kind the model cannot answer for this input.
        """
        out, inp = self.resolve(output), self.resolve(input)
        kind = self.default_kind(inp) if kind is None else kind
        if kind not in KINDS:
            raise ModelError(f'FRF kind {kind!r} is not one of {KINDS}')
        if kind == 'transmissibility' and inp not in self.prescribed:
            raise ModelError(f'transmissibility needs a prescribed ground input; {inp!r} is '
                             f'free (ground DoFs: {list(self.prescribed)})')
        if kind != 'transmissibility' and inp in self.prescribed:
            raise ModelError(f'{inp!r} is a prescribed ground DoF: use --kind transmissibility')
        if kind not in self.kinds(inp):
            raise ModelError(f'model {self.name!r} cannot give the {kind} from {inp!r}: it '
                             f'answers {list(self.kinds(inp))}')
        f = np.asarray(f_hz, dtype=float).ravel()
        chans = [c for c in self.channels if c.dof == inp]
        if out == self.output.dof and chans and kind != 'force-transmissibility':
            # the one seat-FRF path: frf_to_output, converted from inertance if asked
            val = self.frf_to_output(f, [chans[0].name])[:, 0]
            if kind in _POWER:
                with np.errstate(divide='ignore', invalid='ignore'):
                    val = val * (2j * np.pi * f) ** (_POWER[kind] - 2)
            return val, frf_unit(kind, out, inp)
        return self._frf(out, inp, kind, f), frf_unit(kind, out, inp)

    @abstractmethod
    def _frf(self, out: str, inp: str, kind: str, f: np.ndarray) -> np.ndarray:
        """One FRF between resolved DoFs (the output/channel case is handled by ``frf``)."""

    # -- capabilities ---------------------------------------------------------------------
    @property
    def state_space(self) -> StateSpace | None:
        """The state-space object (matrix models), else None."""
        return None

    @property
    def band_hz(self) -> tuple[float, float] | None:
        """Frequencies the model has data for, Hz (None: any)."""
        return None

    def modes(self) -> tuple[np.ndarray, np.ndarray]:
        """
        Natural frequencies (Hz) and damping ratios of the coupled system, ascending.

        Raises
        ------
        ModelError
            If the model has no poles to give (says why and what to run instead).
        """
        ss = self.state_space
        if ss is None:
            raise ModelError(self.why_not('modes'))
        return ss.natural_modes()

    def decay_rates(self) -> np.ndarray | None:
        """Modal decay rates, 1/s (None when the model does not know its poles)."""
        ss = self.state_space
        return None if ss is None else ss.decay_rates()

    def why_not(self, what: str) -> str:
        """One line: why this model cannot do ``what`` (a command name) and what to run."""
        return f'model {self.name!r} cannot do {what}'


@dataclass(eq=False)
class MatrixModel(Model):
    """
    A matrix model: the coupled M, C, K with prescribed DoFs, inputs and an output.

    Parameters
    ----------
    system : Substructure
        The assembled machine in its (possibly reduced) coordinates, ground
        DoFs included, with its dependent DoFs (``constraint``).
    grounded : tuple of str
        Ground DoFs (wheel contact points, ...): prescribed, driven by a
        ``ground_acceleration`` channel or held still.
    inputs : tuple of InputSpec
        Input topics and their channels.
    output : OutputSpec
        The output DoF.
    name : str
        Model name (the config's ``name``).
    config : dict, optional
        The validated config the model was built from
        (:func:`~vibtx_ros.dynamics.config.load_config`).
    substructures : dict
        Component name -> the :class:`Substructure` that was coupled.
    reduced : bool
        Whether the FE components were Craig-Bampton reduced.
    n_modes : int, optional
        Fixed-interface modes per FE component.
    meta : dict
        Provenance (``'path'``, ``'perturb'`` ...).
    extra_outputs : tuple of OutputSpec
        The outputs after the first (:attr:`Model.outputs`), any combination of DoFs
        and dependent DoFs of :attr:`coordinates`.

    Raises
    ------
    ModelError
        For channels on unknown DoFs or of the wrong kind, a DoF prescribed twice
        or held, and ground DoFs with no channel that the output still depends on.
    """

    system: Substructure
    grounded: tuple[str, ...]
    inputs: tuple[InputSpec, ...]
    output: OutputSpec
    name: str = 'model'
    config: dict | None = None
    substructures: dict = field(default_factory=dict)
    reduced: bool = False
    n_modes: int | None = None
    meta: dict = field(default_factory=dict)
    extra_outputs: tuple[OutputSpec, ...] = ()

    def __post_init__(self):
        self.grounded = tuple(self.grounded)
        self.inputs = tuple(self.inputs)
        self.extra_outputs = tuple(self.extra_outputs)
        self.system.index(list(self.grounded) + [self.output.dof])
        if self.output.dof in self.grounded:
            raise ModelError(f'output DoF {self.output.dof!r} is grounded')
        seen: dict[str, str] = {}
        for ch in self.channels:
            kind = ch.kind  # an unknown quantity raises here, naming the channel
            if ch.motion and ch.dof in seen:
                raise ModelError(f'channels {seen[ch.dof]!r} and {ch.name!r} both prescribe '
                                 f'{ch.dof!r}')
            if ch.motion:
                seen[ch.dof] = ch.name
            if kind.acts_on == 'machine':
                if ch.dof in self.grounded:
                    raise ModelError(f'channel {ch.name!r}: {ch.dof!r} is a ground DoF; use '
                                     f'quantity ground_acceleration')
                if ch.dof == self.output.dof:
                    raise ModelError(f'channel {ch.name!r}: {ch.dof!r} is the output')
                continue
            if not kind.motion:
                dof_row(self.system, ch.dof)  # a DoF or a dependent DoF (a hitch point)
            else:
                self.system.index(ch.dof)
            if kind.grounded != (ch.dof in self.grounded):
                raise ModelError(
                    f'channel {ch.name!r}: a {ch.quantity} input must drive a '
                    f'{"grounded" if kind.grounded else "free"} '
                    f'DoF, and {ch.dof!r} is not')
        force = [ch for ch in self.channels if not ch.motion and ch.dof in seen]
        if force:
            raise ModelError(f'channel {force[0].name!r}: {force[0].dof!r} is prescribed by '
                             f'{seen[force[0].dof]!r}; a force there does nothing')
        self._check_measured()
        for out in self.extra_outputs:
            self._check_extra(out)

    @property
    def prescribed(self) -> tuple[str, ...]:
        """Prescribed DoFs: ``grounded``, then the DoFs that inputs prescribe."""
        extra = tuple(ch.dof for ch in self.channels if ch.kind.acts_on == 'machine')
        return self.grounded + extra

    @cached_property
    def coordinates(self) -> Substructure:
        """
        The system in coordinates where every prescribed DoF is independent.

        ``system`` itself unless an input prescribes a dependent DoF (a frame
        point), which then replaces one of the DoFs it depends on
        (:func:`~vibtx_ros.dynamics.system.promote`).
        """
        forces = tuple(ch.dof for ch in self.channels if not ch.motion)
        return promote(self.system, self.prescribed,
                       keep=self.grounded + (self.output.dof,) + forces)

    @property
    def free(self) -> tuple[str, ...]:
        """DoFs that are not prescribed."""
        return self.state_space.free

    @cached_property
    def state_space(self) -> StateSpace:
        """The state-space object over the free DoFs, built once (on first use)."""
        return StateSpace(Partition(self.coordinates, self.prescribed), self.channels,
                          self.output.dof, self.name)

    def _check_measured(self) -> None:
        """Refuse ground DoFs without a channel that still reach the output."""
        driven = {ch.dof for ch in self.channels if ch.motion}
        idle = [g for g in self.grounded if g not in driven]
        if not idle:
            return
        part = Partition(self.coordinates, self.prescribed)
        if self.output.dof not in part.free_names:
            raise ModelError(f'output DoF {self.output.dof!r} is prescribed')
        reach = part.reaching(self.output.dof)
        bad = [g for g in idle if g in reach]
        if bad and not self.channels:
            raise ModelError(f'model {self.name!r} declares no inputs (inputs: []): nothing '
                             f'drives {", ".join(bad)}; declare its input topics')
        if bad:
            raise ModelError(
                f'model {self.name!r}: the output {self.output.dof} still depends on the '
                f'unmeasured ground input{"s" if len(bad) > 1 else ""} {", ".join(bad)} (no '
                f'input drives {"them" if len(bad) > 1 else "it"}): add a '
                f'ground_acceleration input there, or prescribe the DoFs between it and the '
                f'output')

    def _output_row(self, out: OutputSpec) -> tuple[np.ndarray, dict[str, float]]:
        """Return an output's row over the free DoFs (``(n_free,)``) and the prescribed ones."""
        part = self.state_space.part
        free = set(part.free_names)
        R = np.zeros(part.n)
        fixed: dict[str, float] = {}
        for dof, c in out.terms:
            for d, v in dof_row(self.coordinates, dof).items():
                if d in free:
                    R[int(part.free_index([d])[0])] += c * v
                else:
                    fixed[d] = fixed.get(d, 0.0) + c * v
        return R, fixed

    def _check_extra(self, out: OutputSpec) -> None:
        """Refuse an extra output on unknown DoFs or reached by an unmeasured ground DoF."""
        try:
            R, fixed = self._output_row(out)
        except ModelError as exc:
            raise ModelError(f'output {out.name!r}: {exc}') from None
        driven = {ch.dof for ch in self.channels if ch.motion}
        idle = [g for g in self.grounded if g not in driven]
        part = self.state_space.part
        reach = part.reaching([d for d in part.free_names
                               if R[int(part.free_index([d])[0])] != 0.0])
        bad = [g for g in idle if g in reach or fixed.get(g)]
        if bad:
            raise ModelError(f'model {self.name!r}: output {out.name!r} ({out.describe()}) '
                             f'depends on the unmeasured ground input {", ".join(bad)}: add a '
                             'ground_acceleration input there')

    def _combined_frf(self, f: np.ndarray, out: OutputSpec, chans: list[Channel]
                      ) -> np.ndarray:
        """Return an extra output's FRFs: one state-space solve with its row."""
        ss = self.state_space
        R, fixed = self._output_row(out)
        X, _ = ss.solve(f, R[None, :], ss.channel_inputs(chans), 'auto', check='column')
        H = np.array(X[:, 0, :])
        for j, ch in enumerate(chans):
            if ch.motion and fixed.get(ch.dof):
                H[:, j] += fixed[ch.dof]
        return H

    @property
    def pinned(self) -> dict[str, dict]:
        """Components whose implement load pins measure (``implement.model: pins``)."""
        return {n: s.meta['implement_on_pins'] for n, s in self.substructures.items()
                if 'implement_on_pins' in s.meta}

    def road_model(self) -> MatrixModel:
        """
        Return the machine itself, driven by the road and by forces on its implements.

        What :func:`vibtx_ros.sim.simulator.simulate_scenario` runs for a sensor
        layout: every ground DoF gets a ``ground_acceleration`` channel (the
        model's own when it has one, else ``'road:<dof>'``); the accelerations
        that inputs prescribe are outputs of the simulation (what the IMUs
        record). An implement on load pins gets its mass and inertia back
        (:func:`~vibtx_ros.dynamics.models.building_blocks.implement_on_pins`) and a
        wrench at its CoG (``'<component>:wrench.force.z'``, ``force.x``,
        ``torque.y``) instead of the pin forces, which then follow from its
        motion (:mod:`vibtx_ros.dynamics.hitch_pins`). ``self`` when there is
        nothing to change.
        """
        pinned = self.pinned
        if not pinned and all(ch.kind.acts_on != 'machine' for ch in self.channels):
            return self
        have = {ch.dof: inp for inp in self.inputs for ch in inp.channels
                if ch.kind.grounded}
        inputs = []
        for g in self.grounded:
            if g in have:
                if have[g] not in inputs:
                    inputs.append(have[g])
                continue
            ch = Channel(f'road:{g}', f'road:{g}', 'linear_acceleration.z', g, GROUND.name)
            inputs.append(InputSpec(ch.name, '', 'sensor_msgs/msg/Imu', ch.quantity, (ch,)))
        pins = {f'{n}.{k}' for n in pinned for k in ('HL', 'HR', 'HU')}
        inputs += [inp for inp in self.inputs if not input_quantity(inp.quantity).motion
                   and not any(ch.dof.rsplit('.', 1)[0] in pins for ch in inp.channels)]
        system = self.system
        for comp, info in pinned.items():
            node = info['dofs'][0].rsplit('.', 1)[0]
            chans = tuple(Channel(f'{comp}:{f}', comp, f, f'{node}.{c}', FORCE.name)
                          for f, c in (('wrench.force.z', 'z'), ('wrench.force.x', 'x'),
                                       ('wrench.torque.y', 'ry')))
            inputs.append(InputSpec(comp, '', 'geometry_msgs/msg/WrenchStamped', FORCE.name,
                                    chans))
            M = np.array(as_dense(system.M), copy=True)
            idx = system.index(list(info['dofs']))
            M[idx, idx] += np.asarray(info['mass'])
            system = system.replace(M=M)
        return MatrixModel(system, self.grounded, tuple(inputs), self.output,
                           f'{self.name} (road)', self.config, self.substructures,
                           self.reduced, self.n_modes, dict(self.meta), self.extra_outputs)

    def frf_to_output(self, f_hz, channels: Sequence[str] | None = None, *,
                      method: str = 'auto') -> np.ndarray:
        """
        FRFs from input channels to the output acceleration, ``(n_freq, n_channels)``.

        ``method`` as :meth:`~vibtx_ros.dynamics.state_space.StateSpace.solve`:
        ``'modal'`` (state-space modal superposition, O(n) per line and
        channel), ``'direct'`` (one complex solve per line) or ``'auto'``.
        See :meth:`Model.frf_to_output` for units.
        """
        return self.state_space.frequency_response(f_hz, self._chans(channels), method)

    def dof_names(self) -> tuple[tuple[str, ...], tuple[str, ...]]:
        """Return the DoFs (prescribed ones independent) and the dependent DoFs."""
        sub = self.coordinates
        own = set(sub.dofs)
        return sub.dofs, tuple(d for d in constraint_rows(sub)[0] if d not in own)

    def _frf(self, out: str, inp: str, kind: str, f: np.ndarray) -> np.ndarray:
        return matrix_frf(self.coordinates, self.prescribed, out, inp, kind, f)
