# SPDX-License-Identifier: Apache-2.0
"""
Simulated field tests: a model driven over an ISO 8608 track, recorded as a test would.

:func:`simulate_scenario` drives a model over an ISO 8608 road profile
(:mod:`vibtx_ros.signal.profile`) at a travel speed, every wheel seeing the
same track delayed by its distance behind the front axle, plus random hitch
forces, and returns what the sensors of a test would record (:class:`Scenario`);
:data:`SCENARIO` holds its scalar settings (the ``vibtx simulate`` options). The parts
live in the other modules of :mod:`vibtx_ros.sim`:

* :mod:`~vibtx_ros.sim.time_integration`: :func:`~vibtx_ros.sim.time_integration.simulate`,
  the exact discretization, and its inputs
  (:class:`~vibtx_ros.sim.time_integration.InputSignal`);
* :mod:`~vibtx_ros.sim.excitation`: the track under each wheel and the hitch forces;
* :mod:`~vibtx_ros.sim.simulated_model`: the perturbed model and the hashes naming it;
* :mod:`~vibtx_ros.sim.sensor_recording`: what each sensor's message records;
* :mod:`~vibtx_ros.sim.output_sensors`: the output IMUs and the measured-only lateral.

Imported by the jobs (:mod:`vibtx_ros.jobs.field_simulation`, the main job's demo drive),
``vibtx simulate`` (:data:`SCENARIO`), the update benchmark and the tests.

Units: SI throughout (m, m/s, m/s^2, N, N m, s).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from vibtx_ros.budget import check_memory
from vibtx_ros.dynamics.model import Model
from vibtx_ros.errors import ModelError, SignalError
from vibtx_ros.sensors.layout import sensor_layout
from vibtx_ros.settings import Setting, Table
from vibtx_ros.signal.profile import SineProfile, point_inputs
from vibtx_ros.sim.excitation import band_limited_noise, contact_offsets, hitch_forces, road_inputs
from vibtx_ros.sim.output_sensors import measured_output, output_topics
from vibtx_ros.sim.sensor_recording import (Recorder, measured_inputs, pin_sensors,
                                            record_outputs, unit_quaternion)
from vibtx_ros.sim.simulated_model import config_hash, model_hash, perturbed_model
from vibtx_ros.sim.time_integration import InputSignal, fir_simulation, simulate

__all__ = ['SCENARIO', 'Scenario', 'simulate_scenario']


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
    the implement puts on the linkage there (:func:`~vibtx_ros.sim.sensor_recording.pin_sensors`).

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
        Parameter factors applied by :func:`~vibtx_ros.sim.simulated_model.perturbed_model` (e.g.
        ``{'seat_damping': 1.5}``) before simulating: the "real" tractor
        differs from the nominal model.
    wheelbase : float, optional
        Front-to-rear axle distance, m; default from the tractor config.
    offsets : mapping of str to float, optional
        Contact point distance behind the front axle per ground channel, m
        (default :func:`~vibtx_ros.sim.excitation.wheel_offsets`, with ``wheelbase`` for the rear).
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
        (:func:`~vibtx_ros.sim.sensor_recording._mounted_fields`).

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
    offs = contact_offsets(machine, offsets, wheelbase)
    fir, warmup, n_warm, t_all = _time_base(model, machine, duration, fs, warmup, substeps,
                                            start_time)
    # independent streams: 0 track, 1 forces, 2 seat noise, 3 input noise, 4 pin noise,
    # 5 horizontal noise of oriented IMUs (the first six as before: the same draws), 6 the
    # other outputs' noises (one child each), 7 the lateral, 8 the lateral axis's noise
    streams = np.random.SeedSequence(seed).spawn(9)
    profile = SineProfile.iso8608(profile_class, seed=np.random.default_rng(streams[0]))
    inputs = road_inputs(machine, profile, point_inputs, speed, start_time, offs)
    h_int = 1.0 / (fs * substeps)
    tau_all = t_all[0] + h_int * np.arange((t_all.size - 1) * substeps + 1)
    forces = hitch_forces(machine, tau_all, n_warm, substeps, hitch_force_rms,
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
        res = fir_simulation(machine, fir, inputs, t_all, want)
    keep = slice(n_warm, None)
    t = t_all[keep]
    noise_rng = np.random.default_rng(streams[2])
    measured, ground = measured_inputs(
        model, res, forces, pin_sensors(model, machine, res, forces, substeps, keep, gravity),
        substeps, keep, gravity, accel_bias, input_noise_rms, force_noise_rms,
        np.random.default_rng(streams[3]), np.random.default_rng(streams[4]))
    seat_true = res['output'][keep]
    seat = seat_true + gravity + accel_bias
    if noise_rms:
        seat = seat + noise_rms * noise_rng.standard_normal(seat.size)
    turns = {k: unit_quaternion(q, k) for k, q in (orientations or {}).items()}
    groups = output_topics(model)
    heads = [g[0].name for g in groups.values()]
    unknown = sorted(set(turns) - {i.name for i in model.inputs} - set(heads))
    if unknown:
        raise ModelError(f'orientations: {unknown} are not inputs or output IMUs of '
                         f'{model.name} ({[i.name for i in model.inputs]}, {heads})')
    rec = Recorder(t, dict(frame_ids or {}), turns, accel_bias,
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
    lateral_on = record_outputs(topics, rec, model, layout, groups, outputs, outputs_true,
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
              'config_sha256': config_hash(model), 'model_sha256': model_hash(model),
              'lateral_rms': lateral_rms, 'lateral_lo_hz': lateral_lo_hz,
              'lateral_hi_hz': lateral_hi_hz, 'lateral_on': lateral_on,
              'output_fields': {topic: {o.field: o.name for o in group}
                                for topic, group in groups.items()}}
    return Scenario(t=t, inputs=measured, ground=ground, seat=seat, seat_true=seat_true,
                    topics=topics, model=model, profile=profile, params=params,
                    excitation={k: v[::substeps][keep] for k, v in forces.items()},
                    outputs=outputs, outputs_true=outputs_true, lateral=lateral)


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
