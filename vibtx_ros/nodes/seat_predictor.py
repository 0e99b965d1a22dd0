"""
seat_predictor: predicted seat acceleration from measured wheel and hitch inputs.

Thin rclpy wiring around :class:`vibtx_ros.predictor.SeatPredictor`: one
subscription per input the model config declares (sensor-data QoS), samples
placed by ``header.stamp``, the predicted vertical seat acceleration published
on ``seat/accel_predicted`` (``sensor_msgs/Imu``, reliable QoS), ISO 2631-1
exposure on ``seat/exposure`` and everything health-related on ``/diagnostics``.
Inputs are taken as raw CDR and predictions published pre-serialized
(:mod:`vibtx_ros.nodes.cdr` wiring :mod:`vibtx_ros.bagio.codec`): same values,
about half the CPU per message.

The node's notion of "now" for the latency window is stamp time, not wall
time: the newest input stamp plus the wall time since it arrived. That keeps
bag replay (old stamps) and live use (current stamps) the same.
"""

from __future__ import annotations

import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from sensor_msgs.msg import Imu
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from vibtx_ros.bagio.codec import Template
from vibtx_ros.errors import VibtxError
from vibtx_ros.health import (HealthLog, StallWatch, WindowCounter, input_status,
                              stream_status, unknown_names)
from vibtx_ros.nodes.cdr import raw_decoder, typestore
from vibtx_ros.nodes.common import (RELIABLE_INPUT_QOS, RELIABLE_QOS, SENSOR_QOS, describe,
                                    message_class, spin_node)
from vibtx_ros.predictor import (RANGES, PredictorParams, SeatPredictor, check_params,
                                 load_predictor_model, prediction_template)

__all__ = ['SeatPredictorNode', 'main']

ON_SILENT = ('stop', 'hold', 'zero')
EXPOSURE_FIELDS = ('a_w_running', 'a_w', 'mtvv', 'crest_factor', 'vdv', 'a8', 'vdv8')
LEVELS = {'OK': DiagnosticStatus.OK, 'WARN': DiagnosticStatus.WARN,
          'ERROR': DiagnosticStatus.ERROR}
# Parameters that shape the impulse responses: changing them means a restart.
STRUCTURAL = ('model_config', 'frf_file', 'sample_rate', 'ir_tolerance', 'block_size',
              'dc_window')


class SeatPredictorNode(Node):
    """Host the coupled model and publish the predicted seat acceleration."""

    def __init__(self):
        super().__init__('seat_predictor')
        p = self._declare()
        self.predictor = SeatPredictor(load_predictor_model(p['model_config'], p['frf_file']),
                                       self._params(p))
        self.get_logger().info(f'model {self.predictor.model_name!r}: '
                               f'{len(self.predictor.channels)} input channels, '
                               f'{self.predictor.ir_summary()}')
        self.add_on_set_parameters_callback(self._on_set)
        self.pub = self.create_publisher(Imu, self.predictor.output_topic, RELIABLE_QOS)
        self.pub_exposure = self.create_publisher(Float64MultiArray, 'seat/exposure',
                                                  RELIABLE_QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', RELIABLE_QOS)
        self.frame_id = p['frame_id']
        self._last_wall = time.monotonic()
        self._last_input: float | None = None     # wall time of the newest input message
        self._last_publish: float | None = None   # wall time of the newest prediction
        self._wrong_types: dict[str, set[str]] = {}  # topic -> other types published now
        self._store = typestore()  # message layouts for the raw path
        self._writer: Template | None = None
        self._undecodable: dict[str, int] = {}  # input name -> messages that failed to decode
        self._window = WindowCounter()
        self._health_log = HealthLog()
        self._trouble_at = -np.inf    # wall time of the last window with an input not OK
        self._stall = StallWatch(self._stall_limit())
        self._stalled_s = 0.0
        qos = SENSOR_QOS if p['input_qos'] == 'sensor_data' else RELIABLE_INPUT_QOS
        self.subs = [self._subscribe(inp, qos) for inp in self.predictor.inputs]
        self.create_timer(0.05, self._tick)
        self.diagnostics_period = p['diagnostics_period']
        self._diag_timer = self.create_timer(self.diagnostics_period, self._diagnostics)
        self._warn_unknown_parameters()

    # -- parameters ---------------------------------------------------------------------
    def _declare(self) -> dict:
        decl = {
            'model_config': ('rear_mounted.yaml', describe(
                'Coupled model config: a file in the package config/ or a path.',
                read_only=False)),
            'frf_file': ('', describe(
                'Measured FRFs (UFF 58) from each input to the seat, used instead of '
                'model_config when set.')),
            'sample_rate': (500.0, describe('Uniform processing grid, Hz.',
                                            **_range('sample_rate'))),
            'ir_tolerance': (1e-4, describe(
                'Impulse-response truncation tolerance: bound on the relative tail energy.',
                **_range('ir_tolerance'))),
            'block_size': (32, describe(
                'Convolution block, samples: latency versus CPU.', integer=True,
                **_range('block'))),
            'max_latency': (0.25, describe(
                'Longest wait for all inputs before an input counts as silent, s.',
                **_range('max_latency_s'))),
            'max_gap': (0.05, describe(
                'Longest input gap bridged by interpolation, s; longer gaps reset.',
                **_range('max_gap_s'))),
            'on_silent': ('stop', describe(
                "What a silent input does: 'stop' (no prediction, ERROR diagnostic), "
                "'hold' (hold its last value) or 'zero' (treat as zero).")),
            'exposure_time': (8.0 * 3600.0, describe(
                'Daily exposure duration for A(8) and VDV(8) projections, s.',
                **_range('exposure_s'))),
            'diagnostics_period': (1.0, describe('Diagnostics period, s.', lo=0.05,
                                                 hi=60.0)),
            'dc_window': (PredictorParams.dc_window_s, describe(
                'Averaging length of the DC blocker on every input channel, s: removes '
                'gravity, bias and static loads (0: off).', **_range('dc_window_s'))),
            'frame_id': ('seat', describe('frame_id of the published messages.')),
            'input_qos': ('sensor_data', describe(
                "Input subscriptions: 'sensor_data' (best effort, REP 2003) or 'reliable' "
                "(lossless from reliable publishers such as ros2 bag play).",
                read_only=True)),
        }
        for name, (default, desc) in decl.items():
            self.declare_parameter(name, default, desc)
        p = {name: self.get_parameter(name).value for name in decl}
        problem = self._check(p)
        if problem:
            raise VibtxError(problem)
        return p

    def _warn_unknown_parameters(self) -> None:
        """Name ``-p`` / params-file entries this node does not have (they do nothing)."""
        given = getattr(self, '_parameter_overrides', {})  # rclpy: overrides for this node
        unknown = unknown_names(given, self.list_parameters([], 0).names)
        if unknown:
            self.unknown_parameters = unknown
            self.get_logger().warning(
                'unknown parameters ignored: ' + ', '.join(unknown))
        else:
            self.unknown_parameters = []

    @classmethod
    def _check(cls, p: dict) -> str | None:
        if p['on_silent'] not in ON_SILENT:
            return f"parameter on_silent={p['on_silent']!r}: must be one of {ON_SILENT}"
        if p.get('input_qos', 'sensor_data') not in ('sensor_data', 'reliable'):
            return (f"parameter input_qos={p['input_qos']!r}: must be 'sensor_data' or "
                    "'reliable'")
        if not p['model_config'] and not p['frf_file']:
            return 'parameters model_config and frf_file are both empty: set one'
        try:
            check_params(cls._params(p), PARAMETER_OF)
        except VibtxError as exc:
            return f'parameter {exc}'
        return None

    @staticmethod
    def _params(p: dict) -> PredictorParams:
        return PredictorParams(
            sample_rate=p['sample_rate'], ir_tolerance=p['ir_tolerance'],
            block=int(p['block_size']), max_latency_s=p['max_latency'],
            max_gap_s=p['max_gap'], on_silent=p['on_silent'],
            exposure_s=p['exposure_time'], dc_window_s=p['dc_window'])

    def _on_set(self, params) -> SetParametersResult:
        new = {name: self.get_parameter(name).value for name in (
            'model_config', 'frf_file', 'sample_rate', 'ir_tolerance', 'block_size',
            'dc_window',
            'max_latency', 'max_gap', 'on_silent', 'exposure_time', 'diagnostics_period',
            'frame_id')}
        for prm in params:
            if prm.name in STRUCTURAL and prm.value != new[prm.name]:
                return SetParametersResult(successful=False, reason=(
                    f'parameter {prm.name} shapes the impulse responses; restart the node '
                    f'to change it (value {prm.value!r} not applied)'))
            new[prm.name] = prm.value
        problem = self._check(new)
        if problem:
            return SetParametersResult(successful=False, reason=problem)
        self.predictor.configure(max_latency_s=new['max_latency'], max_gap_s=new['max_gap'],
                                 on_silent=new['on_silent'], exposure_s=new['exposure_time'])
        self._stall.limit_s = self._stall_limit()
        self.frame_id = new['frame_id']
        if new['diagnostics_period'] != self.diagnostics_period:
            self.diagnostics_period = new['diagnostics_period']
            self.destroy_timer(self._diag_timer)
            self._diag_timer = self.create_timer(self.diagnostics_period, self._diagnostics)
        return SetParametersResult(successful=True)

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
        return p.max_latency_s + p.block / p.sample_rate

    # -- data path ----------------------------------------------------------------------
    def _subscribe(self, inp, qos):
        """Subscribe to one input as raw CDR; the decoder reads stamp and fields."""
        ks = [self.predictor.channel_index(ch.name) for ch in inp.channels]
        decode = raw_decoder(inp.msg_type, [ch.field for ch in inp.channels], self._store)
        feed, publish, monotonic = self.predictor.feed, self._publish, time.monotonic

        def callback(raw: bytes):
            try:
                t, values = decode(raw)
            except Exception as exc:  # noqa: BLE001 - a malformed message must not stop us
                self._undecodable[inp.name] = self._undecodable.get(inp.name, 0) + 1
                if self._undecodable[inp.name] == 1:
                    self.get_logger().error(f'input {inp.name} on {inp.topic!r}: undecodable '
                                            f'message ({type(exc).__name__}: {exc}); dropped '
                                            'and counted in /diagnostics')
                return
            for k, v in zip(ks, values, strict=True):
                publish(feed(k, t, v))
            self._last_wall = self._last_input = monotonic()
        return self.create_subscription(message_class(inp.msg_type), inp.topic, callback, qos,
                                        raw=True)

    def _now(self) -> float:
        """Stamp-clock time: the newest input stamp plus the wall time since it arrived."""
        latest = self.predictor.latest_stamp
        return latest + (time.monotonic() - self._last_wall) if latest > -np.inf else -np.inf

    def _tick(self):
        # While messages flow, feed() polls; this only catches inputs that all went quiet.
        if time.monotonic() - self._last_wall > 0.5 * self.predictor.params.max_latency_s:
            self._publish(self.predictor.poll(self._now()))
        now = time.monotonic()
        for event in self.predictor.events():
            for severity, line in self._health_log.event(event.kind, str(event), now):
                self._log(severity, line)
        for severity, line in self._health_log.flush(now):
            self._log(severity, line)
        self._stalled_s = max(self._stalled_s, self._stall.update(
            time.monotonic(), self._last_input, self._last_publish))

    def _publish(self, ready):
        t, y = ready
        if len(t) == 0:
            return
        self._last_publish = time.monotonic()
        if self._writer is None or self._writer.frame_id != self.frame_id:
            self._writer = prediction_template(self.predictor.model, self._store, self.frame_id)
        publish = self.pub.publish
        for raw in self._writer.messages(t.tolist(), y.tolist()):
            publish(raw)

    # -- diagnostics --------------------------------------------------------------------
    def _diagnostics(self):
        """Publish /diagnostics and seat/exposure; levels from the last window only."""
        self._check_types()
        now = time.monotonic()
        window = self.diagnostics_period
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status.append(self._exposure_status())
        health = self.predictor.health(self._now())
        ahead = max(health, key=lambda n: health[n]['newest_stamp'], default='')
        received = 0
        for inp in self.predictor.inputs:
            h = dict(health[inp.name], undecodable=self._undecodable.get(inp.name, 0))
            w = self._window.delta(inp.name, h)
            received += w['received']
            st = input_status(inp.name, inp.topic, w, window_s=window,
                              stamp_lag_s=h['stamp_lag_s'],
                              max_latency_s=self.predictor.params.max_latency_s,
                              newest_input=ahead if ahead != inp.name else '',
                              n_channels=len(inp.channels),
                              wrong_types=self._wrong_types.get(inp.topic, ()),
                              msg_type=inp.msg_type)
            if st.level != 'OK':
                self._trouble_at = now
            for severity, line in self._health_log.update(inp.name, st, now,
                                                          subject=f'input {inp.name}'):
                self._log(severity, line)
            s = DiagnosticStatus(name=f'seat_predictor: input {inp.name}',
                                 hardware_id=inp.topic, level=LEVELS[st.level],
                                 message=st.message)
            s.values = [KeyValue(key=k, value=str(v)) for k, v in h.items()]
            arr.status.append(s)
        arr.status.append(self._stream_status(now, received, window))
        self.pub_diag.publish(arr)
        ex = self.predictor.exposure()
        if ex['n_samples'] > 0:  # no data, no numbers (never a NaN crest factor)
            out = Float64MultiArray()
            out.layout.dim = [MultiArrayDimension(label=','.join(EXPOSURE_FIELDS),
                                                  size=len(EXPOSURE_FIELDS),
                                                  stride=len(EXPOSURE_FIELDS))]
            out.data = [float(ex[k]) for k in EXPOSURE_FIELDS]
            self.pub_exposure.publish(out)

    def _exposure_status(self) -> DiagnosticStatus:
        ex = self.predictor.exposure()
        st = DiagnosticStatus(name='seat_predictor: ISO 2631-1 exposure (predicted seat)',
                              hardware_id=self.predictor.model_name)
        if ex['n_samples'] == 0:
            st.level, st.message = DiagnosticStatus.OK, 'no prediction yet'
            return st
        st.level = LEVELS[ex['level']]
        st.message = (f"A(8)={ex['a8']:.3f} m/s^2, VDV(8)={ex['vdv8']:.2f} m/s^1.75 "
                      f"({ex['level']}) over {ex['duration_s']:.1f} s; {ex['excluded_s']:.1f} s "
                      f"of settling after start/resets excluded"
                      + (' (settling now)' if self.predictor.settling else ''))
        st.values = [KeyValue(key=k, value=f'{v:.6g}') for k, v in ex.items()
                     if isinstance(v, float) and np.isfinite(v)]
        return st

    def _stream_status(self, now: float, received: int, window: float) -> DiagnosticStatus:
        stats = self.predictor.stream_stats()
        w = self._window.delta('stream', {k: v for k, v in stats.items()
                                          if k in ('published', 'resets')})
        stalled, self._stalled_s = self._stalled_s, 0.0
        stalled = max(stalled, self._stall.update(now, self._last_input, self._last_publish))
        st = stream_status(published=w['published'], received=received, stalled_s=stalled,
                           limit_s=self._stall.limit_s,
                           why=self.predictor.waiting_for() if stalled else '',
                           resets=w['resets'], last_reset=stats['last_reset'],
                           window_s=window,
                           settle_until=stats['settle_until'] if stats['settling'] else None,
                           excluded_s=stats['excluded_s'])
        # A stall is logged when it starts and when predictions flow again, unless it
        # began while an input was in trouble (its own line says why: silent, NaN only
        # ...); its WARNs (resets, no input at all) are the stream events and the inputs'.
        explained = now - stalled <= self._trouble_at + window
        if st.level == 'OK' or (st.level == 'ERROR' and not explained):
            for severity, line in self._health_log.update('stream', st, now,
                                                          subject='prediction stream'):
                self._log(severity, line)
        core = DiagnosticStatus(name='seat_predictor: stream',
                                hardware_id=self.predictor.model_name,
                                level=LEVELS[st.level], message=st.message)
        p = self.predictor.params
        values = dict(stats, stalled_s=round(stalled, 3), max_latency=p.max_latency_s,
                      max_gap=p.max_gap_s, on_silent=p.on_silent, exposure_time=p.exposure_s,
                      diagnostics_period=self.diagnostics_period, frame_id=self.frame_id,
                      unknown_parameters=', '.join(self.unknown_parameters))
        core.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        return core

    def _check_types(self):
        """Note topics where a publisher offers another type now (DDS will not match them)."""
        for inp in self.predictor.inputs:
            infos = self.get_publishers_info_by_topic(self.resolve_topic_name(inp.topic))
            now = {i.topic_type for i in infos if i.topic_type != inp.msg_type}
            for t in sorted(now - self._wrong_types.get(inp.topic, set())):
                self.get_logger().error(f'topic {inp.topic!r} has a publisher of {t}; '
                                        f'{inp.name} expects {inp.msg_type}: ignoring it')
            self._wrong_types[inp.topic] = now


def _range(field: str) -> dict:
    lo, hi, _unit = RANGES[field]
    return {'lo': lo, 'hi': hi}


#: PredictorParams field -> the node parameter that sets it (named in messages).
PARAMETER_OF = {'sample_rate': 'sample_rate', 'ir_tolerance': 'ir_tolerance',
                'block': 'block_size', 'max_latency_s': 'max_latency', 'max_gap_s': 'max_gap',
                'exposure_s': 'exposure_time', 'dc_window_s': 'dc_window'}


def main(args=None) -> None:
    """Run the seat_predictor node (``ros2 run vibtx_ros seat_predictor``)."""
    raise SystemExit(spin_node(SeatPredictorNode, args))


if __name__ == '__main__':
    main()
