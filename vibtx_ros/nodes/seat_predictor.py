# SPDX-License-Identifier: Apache-2.0
"""
seat_predictor: predicted seat acceleration from measured wheel and hitch inputs.

Thin rclpy wiring around :class:`vibtx_ros.engine.predictor.SeatPredictor`: one
subscription per input the model config declares (sensor-data QoS), samples
placed by ``header.stamp``, the predicted vertical seat acceleration published
on ``seat/accel_predicted`` (``sensor_msgs/Imu``, reliable QoS), ISO 2631-1
exposure on ``seat/exposure`` and everything health-related on ``/diagnostics``.
Each input's fields are read through its mounting (sign, scale, direction,
``gravity: orientation``: :mod:`vibtx_ros.signal.mounting`, as ``vibtx predict``
reads them); a message whose orientation that cannot use feeds nothing and makes
the input's ``/diagnostics`` entry an ERROR naming why.
Inputs are taken as raw CDR and predictions published pre-serialized
(:mod:`vibtx_ros.nodes.cdr` wiring :mod:`vibtx_ros.bagio.codec`): same values,
less CPU per message (the node benchmark, README "Benchmarks").

Diagnostics are named for aggregators and many vehicles: every status starts with the
node's fully qualified name (``/veh1/seat_predictor: stream``), an input's names its
resolved topic (``/veh1/seat_predictor: input front_wheel (/veh1/front_wheel/accel)``)
and its ``hardware_id`` is that resolved topic (the sensor's ``frame_id`` is a value:
frames repeat across vehicles, resolved topics do not). An input not heard yet is STALE
("waiting for the first message on ..."), an ERROR only once the start-up grace has
passed while other inputs arrive (or after ``input_timeout_s``); all inputs stopping
together is STALE, logged once as INFO ("inputs stopped"). The health timers run on the
steady clock, so ``use_sim_time`` set at run time cannot silence them. Incompatible QoS
(a best-effort publisher with ``input_qos: reliable``) is named in that input's status.

``publish`` says when predictions leave: ``row`` (the default) publishes each row with the
input that completes it (no latency: a controller's feed-forward); ``block`` holds a block's
rows and publishes them together when the predictor ends the block (up to ``block - 1`` rows
later, as the node before issue 27, and less CPU per message: a monitor), the same messages.
Held rows leave early when the inputs stop, or nothing was published for ``max_latency_s``
plus a block (a stopped stream: the tick), and before the subscriptions end.

The node's notion of "now" for the latency window is stamp time, not wall
time: the newest input stamp plus the wall time since it arrived. That keeps
bag replay (old stamps) and live use (current stamps) the same.
"""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node

from vibtx_ros.engine.health import (Diagnostic, HealthLog, StallWatch, Status, WindowCounter,
                              exposure_status, input_status, stream_status, values_text)
from vibtx_ros.nodes.params_files import warn_params_files
from vibtx_ros.nodes.qos_checks import endpoint_problems, other_publishers, qos_events
from vibtx_ros.nodes.rclpy_helpers import (RELIABLE_INPUT_QOS, RELIABLE_QOS, SENSOR_QOS,
                                           declare_settings, diagnostic_array, message_class,
                                           on_set_settings, spin_node, steady_timer,
                                           unknown_parameters)
from vibtx_ros.engine.predictor_settings import NODE_SETTINGS, SETTINGS, PredictorParams
from vibtx_ros.engine.rep145 import prediction_template, prediction_topics

if TYPE_CHECKING:
    from vibtx_ros.signal.iso2631 import Exposure

# The engine (vibtx_ros.engine.predictor: the model code, scipy) and the raw-CDR layer
# (vibtx_ros.nodes.cdr: rosbags' type store) are imported in _setup, after the parameters
# are declared and checked and the first line is logged: about a second of every start
# that an operator then sees explained instead of waiting in silence. So are numpy and
# sensor_msgs (whose generated classes import numpy): nothing before the first line
# imports numpy (the parameter tables are numpy-free, vibtx_ros.signal.shared_settings).

__all__ = ['SeatPredictorNode', 'SeatPredictorWiring', 'main']

EXPOSURE_KEYS = {
    'a_w': 'frequency-weighted (Wk) r.m.s. of the predicted seat since the start, m/s^2',
    'a_w_running': 'running r.m.s. (1 s, ISO 2631-1 6.3.1), m/s^2',
    'mtvv': 'maximum transient vibration value (largest running r.m.s.), m/s^2',
    'peak': 'largest |weighted acceleration|, m/s^2',
    'crest_factor': 'peak / a_w',
    'vdv': 'vibration dose value so far, m/s^1.75',
    'a8': 'A(8): a_w projected to exposure_s, m/s^2 (Directive 2002/44/EC)',
    'vdv8': 'VDV(8): VDV projected to exposure_s, m/s^1.75',
    'duration_s': 'prediction time counted, s',
    'excluded_s': 'settling time kept out (start, resets), s',
    'n_samples': 'predictions counted',
    'exposure_s': 'daily exposure duration of the projections, s',
    'level': 'OK (below the action values), WARN (EAV), ERROR (ELV)',
}
"""The keys of ``seat/exposure`` (one ``DiagnosticStatus``, values ``str(float)``)."""


def exposure_message(ex: Exposure, fqn: str, topic: str, st, exposure_s: float,
                     axes=None) -> Diagnostic:
    """
    Build the ``seat/exposure`` status: :data:`EXPOSURE_KEYS`, numbers as numbers.

    The vertical's values, then the predicted axes' (``axes``,
    :meth:`~vibtx_ros.engine.predicted_axes.PredictedAxes.values`: ``deciding_axis``, ``a8_axes``,
    ``a8_x`` ..., ``seat_pct``, and why an axis is not predicted).
    """
    d = ex.to_dict()
    values = {k: d[k] for k in EXPOSURE_KEYS if k in d}
    values['exposure_s'] = float(exposure_s)
    if axes is not None:
        values.update(axes.values())
    return Diagnostic(f'{fqn}: ISO 2631-1 exposure (predicted seat)', topic, st.level,
                      st.message, values_text(values))

#: Settings whose change at run time changes what the node promises (a silent input
#: predicted from a held or zero value; the A(8) verdict): each change is a WARN on the
#: log and stated in every diagnostics message from then on.
WATCHED = ('on_silent', 'exposure_s')


def frame_of(raw: bytes) -> str:
    """
    Read ``header.frame_id`` of a stamped message from its CDR bytes (``''`` if none).

    CDR: a 4-byte encapsulation header (byte 1: 1 little endian), then ``Header``:
    ``stamp.sec`` (int32), ``stamp.nanosec`` (uint32), ``frame_id`` (uint32 length
    including the NUL, then the bytes).
    """
    try:
        n = int.from_bytes(raw[12:16], 'little' if raw[1] == 1 else 'big')
        return bytes(raw[16:16 + max(0, min(n, 257) - 1)]).decode('utf-8', 'replace')
    except (IndexError, TypeError, ValueError):
        return ''


class SeatPredictorWiring:
    """
    The seat_predictor's wiring, in the steps a lifecycle needs (a mixin for a ``Node``).

    :meth:`_setup` builds the model, the impulse responses and the publishers;
    :meth:`_start` subscribes to the inputs and starts the timers; :meth:`_stop` ends
    both; :meth:`_teardown` drops the publishers and the model.
    :class:`SeatPredictorNode` runs the four at once (``ros2 run``);
    :mod:`vibtx_ros.nodes.seat_predictor_lifecycle` runs them on the transitions.
    """

    def _make_publisher(self, cls, topic, qos, **kw):
        return self.create_publisher(cls, topic, qos, **kw)

    def _setup(self, p: dict) -> None:
        """Build the model, its impulse responses, the publishers and the health state."""
        self._build_engine(p)
        self._params_cb = on_set_settings(self, NODE_SETTINGS, self._apply)
        self.add_on_set_parameters_callback(self._params_cb)
        self._fqn = self.get_fully_qualified_name()
        self._start_values = {n: p[n] for n in WATCHED}
        self._make_publishers()
        self.frame_id = p['frame_id']
        self.startup_grace_s = p['startup_grace_s']
        self.prediction_std, self.include_gravity = p['prediction_std'], p['include_gravity']
        self.input_timeout_s = p['input_timeout_s']
        qos = SENSOR_QOS if p['input_qos'] == 'sensor_data' else RELIABLE_INPUT_QOS
        self.input_qos, self.input_qos_name = qos, p['input_qos']
        self.diagnostics_period = p['diagnostics_period']
        self.subs, self._tick_timer, self._diag_timer = [], None, None
        # publish: 'row' sends each row as it completes; 'block' holds a block's rows
        self._emit = self._publish if p['publish'] == 'row' else self._gather
        self._health_state()

    def _build_engine(self, p: dict) -> None:
        """Say what is being built, import the engine, build the predictor and its weighting."""
        self.get_logger().info(
            f"starting: building the model of {p['model_config']!r}"
            + (f" with the measured FRFs of {p['frf_file']!r}" if p['frf_file'] else '')
            + f" (FRFs, FIR filters at {p['fs']:g} Hz, the ISO 2631-1 weighting)")
        from vibtx_ros.nodes.cdr import typestore  # noqa: PLC0415 -- start-up: nodes.cdr
        from vibtx_ros.engine.predictor import (  # noqa: PLC0415 -- start-up: engine.predictor
            SeatPredictor, load_predictor_model)

        self.predictor = SeatPredictor(load_predictor_model(p['model_config'], p['frf_file']),
                                       PredictorParams(**{n: p[n] for n in SETTINGS.names}))
        self.get_logger().info(f'model {self.predictor.model_name!r}: '
                               f'{len(self.predictor.channels)} input channels, '
                               f'{self.predictor.ir_summary()}')
        # the exposure weighting is designed (scipy.signal imported) after the model's log
        # line and before the first input: the first prediction does not wait for it
        _ = self.predictor.meter.sos
        if self.predictor.weighting_note:   # fs below 200 Hz
            self.get_logger().warning(self.predictor.weighting_note)
        self._store = typestore()  # message layouts for the raw path

    def _make_publishers(self) -> None:
        """Create the prediction (one per prediction topic), exposure and diagnostics ones."""
        from sensor_msgs.msg import Imu  # noqa: PLC0415 -- start-up: sensor_msgs.msg

        self.out_topic = self.resolve_topic_name(self.predictor.output_topic)
        self._topics = prediction_topics(self.predictor.model)   # the first: output_topic
        self._pubs = [self._make_publisher(
            Imu, pt.topic, RELIABLE_QOS, event_callbacks=qos_events(
                self, f'output {self.resolve_topic_name(pt.topic)}', publisher=True))
            for pt in self._topics]
        self.pub = self._pubs[0]
        self.pub_exposure = self._make_publisher(
            DiagnosticArray, 'seat/exposure', RELIABLE_QOS,
            event_callbacks=qos_events(self, 'output seat/exposure', publisher=True))
        self.pub_diag = self._make_publisher(DiagnosticArray, '/diagnostics', RELIABLE_QOS)

    def _health_state(self) -> None:
        """Reset the counters and clocks behind /diagnostics to a fresh start."""
        self._started = time.monotonic()
        self._others: list[str] = []     # other publishers on our output topic now
        self._resolved = {inp.name: self.resolve_topic_name(inp.topic)
                          for inp in self.predictor.inputs}
        self._heard: dict[str, float] = {}   # input name -> wall time of its last message
        self._frames: dict[str, str] = {}    # input name -> frame_id of its first message
        self._last_wall = time.monotonic()
        self._last_input: float | None = None     # wall time of the newest input message
        self._last_publish: float | None = None   # wall time of the newest prediction
        self._wrong_types: dict[str, set[str]] = {}  # topic -> other types published now
        self._writer = None  # the prediction's message template (vibtx_ros.bagio.codec)
        self._held: tuple[list, list] = ([], [])  # publish 'block': the rows not yet sent
        self._blocks_seen = 0  # publish 'block': the predictor's blocks_ended last sent
        self._undecodable: dict[str, int] = {}  # input name -> messages that failed to decode
        self._bad_orientation: dict[str, int] = {}  # input name -> messages refused for it
        self._orientation_problem: dict[str, str] = {}  # input name -> the newest reason
        self._window = WindowCounter()
        self._health_log = HealthLog()
        self._stall = StallWatch(self._stall_limit())
        self._stalled_s = 0.0
        self._said_stopped = False

    def _start(self) -> None:
        """Subscribe to every input and start the tick and diagnostics timers."""
        self._started = time.monotonic()
        self.subs = [self._subscribe(inp, self.input_qos) for inp in self.predictor.inputs]
        for inp in self.predictor.inputs:
            self.get_logger().info(f'input {inp.name}: waiting for the first message on '
                                   f'{self._resolved[inp.name]} ({inp.msg_type}, '
                                   f'{self.input_qos_name} QoS)')
        # steady clock: use_sim_time (settable by anyone on the domain) cannot stop these
        self._tick_timer = steady_timer(self, 0.05, self._tick)
        self._diag_timer = steady_timer(self, self.diagnostics_period, self._diagnostics)

    def _stop(self) -> None:
        """Destroy the subscriptions and timers (no input is heard, nothing published)."""
        self._send_held()
        for sub in self.subs:
            self.destroy_subscription(sub)
        self.subs = []
        for timer in (self._tick_timer, self._diag_timer):
            if timer is not None:
                self.destroy_timer(timer)
        self._tick_timer = self._diag_timer = None

    def _teardown(self) -> None:
        """Destroy the publishers and drop the model (the state before :meth:`_setup`)."""
        self._stop()
        for pub in (*self._pubs, self.pub_exposure, self.pub_diag):
            self.destroy_publisher(pub)
        self.remove_on_set_parameters_callback(self._params_cb)
        self.predictor = None
        self._writer = None

    # -- parameters ---------------------------------------------------------------------
    def _declare(self, table=NODE_SETTINGS) -> dict:
        """Declare :data:`~vibtx_ros.engine.predictor.NODE_SETTINGS` and return the values."""
        p = declare_settings(self, table)
        self.unknown_parameters = unknown_parameters(self, NODE_SETTINGS)
        if self.unknown_parameters:
            self.get_logger().warning(
                'unknown parameters ignored: ' + ', '.join(self.unknown_parameters))
        self.foreign_params = warn_params_files(self)
        return p

    def _apply(self, changes: dict) -> None:
        """Apply accepted run-time changes (the settings marked ``runtime``)."""
        engine = {k: v for k, v in changes.items() if k in SETTINGS}
        watched = [n for n in WATCHED
                   if n in changes and changes[n] != getattr(self.predictor.params, n)]
        if engine:
            self.predictor.configure(**engine)
            self._stall.limit_s = self._stall_limit()
        for name in watched:
            back = changes[name] == self._start_values[name]
            self.get_logger().warning(
                f'parameter {name} changed at run time to {changes[name]!r} (started with '
                f'{self._start_values[name]!r}): {self._watch_words(name)}; '
                + ('back to its start value' if back else
                   'stated in every /diagnostics message from now on'))
        self.frame_id = changes.get('frame_id', self.frame_id)
        period = changes.get('diagnostics_period', self.diagnostics_period)
        if period != self.diagnostics_period:
            self.diagnostics_period = period
            if self._diag_timer is not None:   # running (a lifecycle node may be inactive)
                self.destroy_timer(self._diag_timer)
                self._diag_timer = steady_timer(self, self.diagnostics_period,
                                                self._diagnostics)

    @staticmethod
    def _watch_words(name: str) -> str:
        if name == 'on_silent':
            return ("'hold'/'zero' publish predictions while an input is silent, from a "
                    "held or zero value; 'stop' publishes none")
        return 'the A(8) and VDV(8) projections and their verdict use the new duration'

    def _notice(self) -> str:
        """Say the run-time changes of :data:`WATCHED` settings, for every diagnostics message."""
        p = self.predictor.params
        changed = [f'{n}={getattr(p, n)!r} set at run time (started with '
                   f'{self._start_values[n]!r})' for n in WATCHED
                   if getattr(p, n) != self._start_values[n]]
        return '; '.join(changed)

    def _log(self, severity: str, line: str) -> None:
        # one call per severity: rclpy refuses two severities from one call site
        log = self.get_logger()
        if severity == 'error':
            log.error(line)
        elif severity == 'warning':
            log.warning(line)
        else:
            log.info(line)

    def _stall_limit(self) -> float:
        """Longest wait for a prediction while inputs arrive: max_latency + one block, s."""
        p = self.predictor.params
        return p.max_latency_s + p.block / p.fs

    # -- data path ----------------------------------------------------------------------
    def _subscribe(self, inp, qos):
        """Subscribe to one input as raw CDR; the decoder reads stamp and fields."""
        ks = [self.predictor.channel_index(ch.name) for ch in inp.channels]
        from vibtx_ros.nodes.cdr import raw_decoder  # noqa: PLC0415 -- start-up: nodes.cdr
        from vibtx_ros.sensors.layout import sensor_layout  # noqa: PLC0415 -- start-up: dynamics

        reading = sensor_layout(self.predictor.model).reading(inp)  # fields and mounting

        decode = raw_decoder(inp.msg_type, reading.fields, self._store)
        mounted = not reading.identity
        feed, publish, monotonic = self.predictor.feed_rows, self._emit, time.monotonic
        heard, frames, name = self._heard, self._frames, inp.name

        def callback(raw: bytes):
            heard[name] = monotonic()
            if name not in frames:
                frames[name] = frame_of(raw)
            try:
                t, values = decode(raw)
            except Exception as exc:  # noqa: BLE001 - a malformed message must not stop us
                self._undecodable[inp.name] = self._undecodable.get(inp.name, 0) + 1
                if self._undecodable[inp.name] == 1:
                    self.get_logger().error(f'input {inp.name} on {inp.topic!r}: undecodable '
                                            f'message ({type(exc).__name__}: {exc}); dropped '
                                            'and counted in /diagnostics')
                return
            if mounted:
                why = reading.problem(values)
                if why:
                    self._refuse(inp, t, why)
                    return
                values = reading.one(values)
            for k, v in zip(ks, values, strict=True):
                publish(*feed(k, t, v))
            self._last_wall = self._last_input = monotonic()
        what = f'input {inp.name} on {self.resolve_topic_name(inp.topic)}'
        return self.create_subscription(message_class(inp.msg_type), inp.topic, callback, qos,
                                        raw=True,
                                        event_callbacks=qos_events(self, what, publisher=False))

    def _refuse(self, inp, stamp_s: float, why: str) -> None:
        """Count a message whose orientation gravity: orientation cannot use (no sample)."""
        n = self._bad_orientation.get(inp.name, 0) + 1
        self._bad_orientation[inp.name] = n
        self._orientation_problem[inp.name] = f'{why}, stamp {stamp_s:.9f} s'
        if n == 1:
            self.get_logger().error(f'input {inp.name} on {inp.topic!r}: {why} at stamp '
                                    f'{stamp_s:.9f} s; gravity: orientation cannot use the '
                                    'message: dropped, counted in /diagnostics (ERROR)')

    def _now(self) -> float:
        """Stamp-clock time: the newest input stamp plus the wall time since it arrived."""
        latest = self.predictor.latest_stamp
        return (latest + (time.monotonic() - self._last_wall) if latest > -math.inf
                else -math.inf)

    def _tick(self):
        # While messages flow, feed() polls; this only catches inputs that all went quiet.
        quiet = time.monotonic() - self._last_wall > 0.5 * self.predictor.params.max_latency_s
        if quiet:
            self._emit(*self.predictor.poll_rows(self._now()))
        if self._held[0] and (quiet or time.monotonic() - (self._last_publish or self._started)
                              > self._stall.limit_s):
            self._send_held()  # publish 'block': the inputs stopped, or the stream, in a block
        now = time.monotonic()
        for event in self.predictor.events():
            if quiet and event.kind == 'silent':
                continue    # every input went quiet together: "inputs stopped" (diagnostics)
            for severity, line in self._health_log.event(event.kind, str(event), now):
                self._log(severity, line)
        for severity, line in self._health_log.flush(now):
            self._log(severity, line)
        self._stalled_s = max(self._stalled_s, self._stall.update(
            time.monotonic(), self._all_heard_input(), self._last_publish))

    def _all_heard_input(self) -> float | None:
        """Return the newest input's wall time once every input was heard (the stall clock)."""
        return self._last_input if len(self._heard) == len(self.predictor.inputs) else None

    def _publish(self, stamps, rows):
        """Publish rows (Python floats, every output's) as a message per row on each topic."""
        if not stamps:
            return
        self._last_publish = time.monotonic()
        w = self._writer
        if w is None or w[0] is not self.frame_id or w[1] is not self.include_gravity:
            w = self._writer = (self.frame_id, self.include_gravity, self._row_writers())
        for write, pub in zip(w[2], self._pubs, strict=True):
            publish = pub.publish
            for raw in write(stamps, rows):
                publish(raw)

    def _gather(self, stamps, rows):
        """Hold rows until the predictor ends a block, then publish them (``publish`` block)."""
        held = self._held
        if stamps:
            held[0].extend(stamps)
            held[1].extend(rows)
        ended = self.predictor.blocks_ended
        if ended != self._blocks_seen:
            self._blocks_seen = ended
            self._send_held()

    def _send_held(self) -> None:
        """Publish the rows :meth:`_gather` holds (none: nothing)."""
        stamps, rows = self._held
        if stamps:
            self._held = ([], [])
            self._publish(stamps, rows)

    def _row_writers(self) -> list:
        """One :func:`~vibtx_ros.nodes.cdr.row_writer` per prediction topic (REP 145)."""
        from vibtx_ros.nodes.cdr import row_writer  # noqa: PLC0415 -- start-up: nodes.cdr
        return [row_writer(prediction_template(self.predictor.model, self._store, self.frame_id,
                                               topic=pt.topic,
                                               prediction_std=self.prediction_std),
                           pt.columns, pt.vertical, self.include_gravity)
                for pt in self._topics]

    # -- diagnostics --------------------------------------------------------------------
    def _diagnostics(self):
        """Publish /diagnostics and seat/exposure; levels from the last window only."""
        self._check_types()
        now, window, notice = time.monotonic(), self.diagnostics_period, self._notice()
        ex, axes = self.predictor.exposure(), self.predictor.seat_axes()
        st_ex = exposure_status(ex, settling=self.predictor.settling, axes=axes)
        nums = {k: v for k, v in ex.to_dict().items() if isinstance(v, (int, float))}
        entries = [Diagnostic(f'{self._fqn}: ISO 2631-1 exposure (predicted seat)',
                              self.out_topic, st_ex.level, _join(st_ex.message, notice),
                              dict(values_text(nums, dict.fromkeys(nums, 'no prediction yet')),
                                   **values_text(axes.values()),
                                   model=self.predictor.model_name))]
        counts, windows, ahead = self._input_counts()
        arriving = {n for n, w in windows.items()
                    if w['received'] or w['undecodable'] or w.get('bad_orientation')}
        stopped = []
        for inp in self.predictor.inputs:
            st = self._input_status(inp, counts[inp.name], windows[inp.name], ahead=ahead,
                                    arriving=arriving, now=now, window=window)
            lines = self._health_log.update(inp.name, st, now, subject=f'input {inp.name}')
            if st.message.startswith('inputs stopped'):
                stopped.append(self._resolved[inp.name])   # said once for all, below
            else:
                for severity, line in lines:
                    self._log(severity, line)
            entries.append(self._input_entry(inp, counts[inp.name], st, notice))
        self._say_stopped(stopped, arriving, window)
        received = sum(w['received'] for w in windows.values())
        entries.append(self._stream_status(now, received, window, notice))
        self.pub_diag.publish(diagnostic_array(entries, self.get_clock().now().to_msg()))
        if ex.n_samples > 0:  # no data, no numbers (never a NaN crest factor)
            self.pub_exposure.publish(diagnostic_array(
                [exposure_message(ex, self._fqn, self.out_topic, st_ex,
                                  self.predictor.params.exposure_s, axes)],
                self.get_clock().now().to_msg()))

    def _input_counts(self) -> tuple[dict, dict, str]:
        """Each input's counters, their change over the last window, and the newest input."""
        health = self.predictor.health(self._now())
        ahead = max(health, key=lambda n: health[n]['newest_stamp'], default='')
        counts, windows = {}, {}
        for inp in self.predictor.inputs:
            h = dict(health[inp.name], undecodable=self._undecodable.get(inp.name, 0))
            if inp.name in self._bad_orientation:
                h['bad_orientation'] = self._bad_orientation[inp.name]
                h['orientation_problem'] = self._orientation_problem[inp.name]
            counts[inp.name] = h
            windows[inp.name] = self._window.delta(inp.name, h)
        return counts, windows, ahead

    def _input_status(self, inp, h: dict, w: dict, *, ahead: str, arriving: set, now: float,
                      window: float) -> Status:
        """One input's level and words, with the QoS problems of its topic."""
        topic = self._resolved[inp.name]
        qos = endpoint_problems(self, topic, self.input_qos, we_publish=False)
        st = input_status(inp.name, topic, w, window_s=window,
                          stamp_lag_s=h['stamp_lag_s'],
                          max_latency_s=self.predictor.params.max_latency_s,
                          newest_input=ahead if ahead != inp.name else '',
                          n_channels=len(inp.channels),
                          wrong_types=self._wrong_types.get(inp.topic, ()),
                          msg_type=inp.msg_type,
                          ever_received=(h['received'] + h['undecodable']
                                         + h.get('bad_orientation', 0)),
                          since_start_s=now - self._started,
                          quiet_s=now - self._heard.get(inp.name, self._started),
                          others_arrive=bool(arriving - {inp.name}),
                          grace_s=self.startup_grace_s, timeout_s=self.input_timeout_s)
        if qos:
            words = (f'incompatible QoS, {"; ".join(qos)} (input_qos is '
                     f'{self.input_qos_name}: input_qos:=sensor_data receives from '
                     'reliable and best-effort publishers alike)')
            st = Status('ERROR' if inp.name not in arriving else 'WARN',
                        _join(words, st.message if st.level != 'OK' else ''))
        return st

    def _input_entry(self, inp, h: dict, st: Status, notice: str) -> Diagnostic:
        """One input's /diagnostics status: its level, words and counters."""
        topic = self._resolved[inp.name]
        values = dict(values_text(h, {'newest_stamp': 'no finite sample yet'}),
                      frame_id=self._frames.get(inp.name, 'n/a (no message yet)'),
                      topic=inp.topic, msg_type=inp.msg_type,
                      qos_incompatible_events=self.qos_incompatible.get(
                          f'input {inp.name} on {topic}', 0))
        return Diagnostic(f'{self._fqn}: input {inp.name} ({topic})', topic, st.level,
                          _join(st.message, notice), values)

    def _say_stopped(self, stopped: list[str], arriving: set, window: float) -> None:
        """Log "inputs stopped" once when every input went quiet together."""
        if stopped and len(stopped) == len(self.predictor.inputs) and not self._said_stopped:
            self._said_stopped = True
            # a problem logged before the stop is not over: say so (its recovery follows)
            still = self._health_log.open_problems(time.monotonic())
            self.get_logger().info(f'inputs stopped: no message on {", ".join(stopped)} for '
                                   f'{window:g} s (the end of a bag, or the drivers stopped); '
                                   f'{self.predictor.published} predictions published'
                                   + (f'; still open, not seen to clear: {", ".join(still)}'
                                      if still else ''))
        elif arriving:
            self._said_stopped = False

    def _stream_status(self, now: float, received: int, window: float,
                       notice: str = '') -> Diagnostic:
        stats = self.predictor.stream_stats()
        w = self._window.delta('stream', {k: v for k, v in stats.items()
                                          if k in ('published', 'resets')})
        stalled, self._stalled_s = self._stalled_s, 0.0
        stalled = max(stalled, self._stall.update(now, self._all_heard_input(),
                                                  self._last_publish))
        st = stream_status(published=w['published'], received=received, stalled_s=stalled,
                           limit_s=self._stall.limit_s,
                           why=self.predictor.waiting_for() if stalled else '',
                           resets=w['resets'], last_reset=stats['last_reset'],
                           window_s=window,
                           settle_until=stats['settle_until'] if stats['settling'] else None,
                           excluded_s=stats['excluded_s'], started=self._last_input is not None,
                           never_heard=[self._resolved[i.name] for i in self.predictor.inputs
                                        if i.name not in self._heard],
                           grace_over=now - self._started > self.startup_grace_s)
        for severity, line in self._health_log.stream(st, now, stalled_s=stalled,
                                                      window_s=window):
            self._log(severity, line)
        graph = list(endpoint_problems(self, self.out_topic, RELIABLE_QOS, we_publish=True))
        if self._others:
            graph.insert(0, f'another publisher on {self.out_topic}: {", ".join(self._others)}'
                         ' (subscribers hear both: every prediction doubled)')
        if graph:
            st = Status('ERROR' if st.level == 'ERROR' else 'WARN',
                        _join(*graph, st.message))
        p = self.predictor.params
        values = dict(values_text(stats, {'settle_until': 'not settling'}),
                      stalled_s=round(stalled, 3),
                      **{s.name: getattr(p, s.name) for s in SETTINGS if s.runtime},
                      diagnostics_period=self.diagnostics_period, frame_id=self.frame_id,
                      model=self.predictor.model_name, input_qos=self.input_qos_name,
                      other_publishers=', '.join(self._others),
                      unknown_parameters=', '.join(self.unknown_parameters),
                      params_entries_not_applied=', '.join(self.foreign_params))
        return Diagnostic(f'{self._fqn}: stream', self.out_topic, st.level,
                          _join(st.message, notice), values)

    def _check_types(self):
        """Note topics where a publisher offers another type now (DDS will not match them)."""
        for inp in self.predictor.inputs:
            infos = self.get_publishers_info_by_topic(self.resolve_topic_name(inp.topic))
            now = {i.topic_type for i in infos if i.topic_type != inp.msg_type}
            for t in sorted(now - self._wrong_types.get(inp.topic, set())):
                self.get_logger().error(f'topic {inp.topic!r} has a publisher of {t}; '
                                        f'{inp.name} expects {inp.msg_type}: ignoring it')
            self._wrong_types[inp.topic] = now
        others = other_publishers(self, self.out_topic)
        for who in sorted(set(others) - set(self._others)):
            self.get_logger().warning(
                f'another publisher on our output {self.out_topic}: {who} (a second '
                'seat_predictor on this domain and namespace?); subscribers hear both, every '
                'prediction doubled: give each its own namespace')
        self._others = others


class SeatPredictorNode(SeatPredictorWiring, Node):
    """Host the coupled model and publish the predicted seat acceleration."""

    def __init__(self):
        super().__init__('seat_predictor')
        self._setup(self._declare())
        self._start()


def _join(*parts: str) -> str:
    return '; '.join(p for p in parts if p)


def main(args=None) -> None:
    """Run the seat_predictor node (``ros2 run vibtx_ros seat_predictor``)."""
    raise SystemExit(spin_node(SeatPredictorNode, args))


if __name__ == '__main__':
    main()
