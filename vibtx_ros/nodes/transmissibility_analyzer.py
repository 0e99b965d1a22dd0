# SPDX-License-Identifier: Apache-2.0
"""
transmissibility_analyzer: measured versus predicted transmissibility, from bags or live topics.

Thin rclpy wiring around :mod:`vibtx_ros.analysis` (the same core as ``vibtx
analyze``) and :mod:`vibtx_ros.analysis.live` (its parameters, live ring buffers, and the
content of what it publishes):

* **bag mode** (``bag_path`` set): the job ``vibtx analyze BAG --config MODEL --report
  DIR`` runs (:mod:`vibtx_ros.jobs.bag_analysis`: the analysis with the parameters
  below, its likely causes estimated with the model the node holds, the report folder
  written once to ``output_dir``; ``report.json`` equal to the command's), the
  summary published once on latched (transient-local) topics, ``linger`` s for late
  subscribers, then exit 0. A bad, truncated or incomplete bag exits 2 with the
  reason (naming the file) on the log; a truncated bag still gets its partial report
  (``status: partial``, ``error`` saying how many messages over how many seconds
  were read and whether they could be analysed) and summary.
* **live mode** (``bag_path: ''``; live, or beside ``ros2 bag play``): subscribes to
  the model's input topics, the measured seat topic (its x, y and z) and the floor's
  (``floor/accel`` where the model has a ``floor`` output: SEAT %) and (unless ``prediction:
  offline``) the seat_predictor's output, keeps the samples of the last ``window_s`` s
  (stamp time) in bounded ring buffers of ``window_s * window_rate_hz`` rows per
  topic, and
  every ``update_period`` s runs :func:`~vibtx_ros.analysis.analyze_streams` on a
  copy in a worker thread (the subscriptions keep draining meanwhile) and publishes
  the estimate; without new samples it republishes the last one. At most every
  ``parameters_period`` s it also re-estimates the model's physical parameters over
  the window (:func:`vibtx_ros.updating.identify.identify`, as ``vibtx update``) and
  publishes them on ``transmissibility/parameters``
  (:func:`~vibtx_ros.analysis.live.parameter_diagnostics`: WARN
  when one departs by more than ``parameter_warn`` with its interval excluding the
  model value).

Topics (both modes, transient local, reliable, depth 1):

* ``transmissibility/summary`` (``diagnostic_msgs/DiagnosticArray``,
  :func:`~vibtx_ros.analysis.live.summary`): status
  ``transmissibility_analyzer: summary`` (``hardware_id`` = bag path or ``'live'``;
  level OK / WARN when bands are flagged / ERROR when partial or failed; values:
  status, error, grid and spectral settings, time-domain errors,
  ``seat_coherent_fraction`` (power-weighted coherence of predicted and measured seat
  over the comparison range), ISO 2631-1 exposure measured and predicted,
  per-topic message counts), then one status ``transmissibility_analyzer: <channel>``
  per model input channel (``hardware_id`` = input name; FRAC, estimator, peaks,
  per 1/3-octave band magnitude error and coherence). Values are ``str(float)``, so
  they parse back to the exact numbers of ``report.json``.
* ``transmissibility/<channel>`` (``std_msgs/Float64MultiArray``, channel name with
  every character other than a letter or digit replaced by ``_``): a row-major
  ``(5, n_freq)`` array. ``layout.dim[0]``: label ``'f_hz,abs_H_measured,
  abs_H_predicted,abs_H_model,coherence'``, size 5, stride ``5 * n_freq``;
  ``layout.dim[1]``: label ``'frequency'``, size and stride ``n_freq``;
  ``data_offset`` 0. Rows: frequency (Hz), magnitude of the estimate from the
  measured seat, of the same estimator applied to the predicted seat, of the model
  FRF (transmissibility, 1, for ground-acceleration inputs; inertance, (m/s^2)/N, for
  forces), and the coherence governing the estimate (ordinary for SISO, partial for
  MIMO). These are the ``f_hz, H_mag, |H_pred|, model_mag, coherence_used`` columns
  of the report's ``frf_<channel>.csv``.

Parameters: :data:`vibtx_ros.analysis.live.NODE_SETTINGS`
(``config/transmissibility_analyzer.yaml``);
all are read at start-up (read-only afterwards); out-of-range values stop the node
(exit 2) with a message naming the parameter; a ``-p`` or params-file entry the node does
not have is named in a WARN (with the closest name), as the seat_predictor does, and so
is a params-file entry keyed for another node. Its timers run on the steady clock
(``use_sim_time`` cannot stop them); an incompatible QoS on any of its endpoints and a
second publisher on its summary topic are WARNs.
"""

from __future__ import annotations

import math
import threading
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from vibtx_ros import interrupt
from vibtx_ros.analysis import AnalysisParams, OPTIONS, aligned_streams, analyze_streams
from vibtx_ros.analysis.inputs import topics_read
from vibtx_ros.analysis.live import (
    NODE_SETTINGS,
    PARAMETERS_TOPIC,
    ROWS,
    SUMMARY_TOPIC,
    RingBuffer,
    frf_rows,
    frf_topic,
    parameter_diagnostics,
    summary,
)
from vibtx_ros.analysis.provenance import check_bag_config
from vibtx_ros.bagio.series import StampedSeries
from vibtx_ros.errors import ConfigError, VibtxError
from vibtx_ros.files.outputs import SafeOutput
from vibtx_ros.nodes.params_files import warn_params_files
from vibtx_ros.nodes.qos_checks import other_publishers, qos_events
from vibtx_ros.nodes.rclpy_helpers import (LATCHED_QOS, RELIABLE_INPUT_QOS, SENSOR_QOS,
                                           declare_settings, diagnostic_array, field_getter,
                                           message_class, spin_node, stamp_to_s, steady_timer,
                                           unknown_parameters)
from vibtx_ros.resources import config_path
from vibtx_ros.sensors.layout import sensor_layout

__all__ = ['TransmissibilityAnalyzerNode', 'frf_array', 'main']


def frf_array(f, ch) -> Float64MultiArray:
    """Pack a channel's :func:`~vibtx_ros.analysis.live.frf_rows` (layout: module docstring)."""
    data = frf_rows(f, ch)
    msg = Float64MultiArray()
    msg.layout.dim = [
        MultiArrayDimension(label=','.join(ROWS), size=len(ROWS), stride=data.size),
        MultiArrayDimension(label='frequency', size=len(f), stride=len(f))]
    msg.layout.data_offset = 0
    msg.data = data.ravel().tolist()
    return msg


class TransmissibilityAnalyzerNode(Node):
    """Analyse a bag (or live topics) and publish measured vs predicted transmissibility."""

    def __init__(self):
        super().__init__('transmissibility_analyzer')
        p = declare_settings(self, NODE_SETTINGS)
        self.unknown_parameters = unknown_parameters(self, NODE_SETTINGS)
        if self.unknown_parameters:
            self.get_logger().warning(
                'unknown parameters ignored: ' + ', '.join(self.unknown_parameters))
        warn_params_files(self)
        # The model's code is imported after the parameter checks: bad parameters fail fast.
        from vibtx_ros.dynamics.config import (  # noqa: PLC0415 -- start-up: dynamics.config
            load_model)

        try:
            self.model = load_model(p['model_config'])
            sensor_layout(self.model)  # its mountings, checked at load
        except VibtxError as exc:
            raise ConfigError(f"parameter model_config={p['model_config']!r}: {exc}") from None

        self.params = AnalysisParams(**{n: p[n] for n in OPTIONS.names})  # checked: declare
        self.p = p
        self.pub_summary = self.create_publisher(
            DiagnosticArray, SUMMARY_TOPIC, LATCHED_QOS,
            event_callbacks=qos_events(self, f'output {SUMMARY_TOPIC}', publisher=True))
        self.pub_frf = {ch.name: self.create_publisher(
            Float64MultiArray, frf_topic(ch.name), LATCHED_QOS,
            event_callbacks=qos_events(self, f'output {frf_topic(ch.name)}', publisher=True))
            for ch in self.model.channels}
        self._others: list[str] = []
        steady_timer(self, 1.0, self._check_graph)
        self.exit_code = None
        self.done = rclpy.task.Future()
        if p['bag_path']:
            self._bag_mode(p['bag_path'])
        else:
            self._live_mode()

    # -- bag mode ------------------------------------------------------------------------
    def _bag_mode(self, bag: str) -> None:
        """Analyse the bag into ``output_dir`` (the job ``vibtx analyze`` runs), publish, exit."""
        self.exit_code = 0
        # The report folder is checked and locked before any work, written aside and
        # renamed into place only when complete (a failed run keeps the earlier one).
        output = SafeOutput(self.p['output_dir'], option='parameter output_dir',
                            inputs=[bag, config_path(self.p['model_config']).resolve()],
                            command='transmissibility_analyzer')
        with output:
            run = self._analyse(bag)
            if run.result.status != 'ok':
                self.exit_code = 2
            interrupt.check()
            self._write(run, output)
        interrupt.check()
        self._publish_then_exit(run.result)

    def _analyse(self, bag: str):
        """Analyse the bag and estimate its likely causes with the model held (no writing)."""
        from vibtx_ros.jobs.bag_analysis import (  # noqa: PLC0415 -- start-up: jobs.bag_analysis
            analyze_one_bag, failed_analysis)

        log = self.get_logger()
        try:
            notes = check_bag_config(bag, self.model.config, option='model_config:=',
                                     accept='accept_mismatch:=true',
                                     accept_mismatch=self.p['accept_mismatch'])
            for w in notes:
                log.warning(w)
            run = analyze_one_bag(bag, self.model, self.params, notes=notes)  # checked once
        except VibtxError as exc:
            log.error(f'analysis of bag {bag!r} failed: {exc}')
            return failed_analysis(bag, self.model, self.params, exc)
        if run.problem:
            log.error(f'bag {bag!r} read only in part: {run.problem}')
        return run

    def _write(self, run, output) -> None:
        """Write the report folder once and commit it; say what was written, or why not."""
        from vibtx_ros.jobs.bag_analysis import (  # noqa: PLC0415 -- start-up: jobs.bag_analysis
            write_bag_folder)

        log, result = self.get_logger(), run.result
        try:
            run = write_bag_folder(run, output.path, config=self.model.config,
                                   plots=self.p['plots'])  # as vibtx analyze does
            log.info(run.report['verdict'])  # the log opens with the verdict, then the evidence
            for w in result.warnings:
                log.warning(w)
            if output.commit(replace=result.status == 'ok'):
                log.info(f'report written to {output.target} ({result.status}); '
                         f'{_flags(result)}'
                         + (f'; likely causes: {run.causes.status}: {run.causes.verdict}'
                            if run.causes else ''))
            else:
                log.error(f'report not written: the earlier report in {output.target} '
                          f'is kept ({result.status})')
        except OSError as exc:
            log.error(f"cannot write the report to output_dir={self.p['output_dir']!r}: "
                      f'{exc.strerror or exc}')
            for w in result.warnings:
                log.warning(w)
            self.exit_code = 2

    def _publish_then_exit(self, result) -> None:
        """Publish the summary and channel arrays (latched), then exit after ``linger`` s."""
        n = self._publish(result)
        linger = float(self.p['linger'])
        self.get_logger().info(f'published summary on {SUMMARY_TOPIC} and {n} channel arrays '
                               f'(transient local); exiting {self.exit_code} in {linger:g} s')
        end = time.monotonic() + linger

        def finish():
            if time.monotonic() >= end and not self.done.done():
                self.done.set_result(self.exit_code)
        steady_timer(self, min(0.05, max(linger, 0.001)), finish)

    # -- live mode -----------------------------------------------------------------------
    def _live_mode(self) -> None:
        p = self.p
        self.window = float(p['window_s'])
        cap = int(math.ceil(self.window * p['window_rate_hz'])) + 1
        qos = SENSOR_QOS if p['input_qos'] == 'sensor_data' else RELIABLE_INPUT_QOS
        fields, types = topics_read(self.model, p['prediction'])  # the seat's axes, the floor
        topics = [(t, types[t], f) for t, f in fields.items()]
        self.lock = threading.Lock()
        self.buffers = {}   # topic -> (msg_type, fields, ring)
        for topic, msg_type, fields in topics:
            ring = RingBuffer(cap, len(fields))
            self.buffers[topic] = (msg_type, tuple(fields), ring)
            getters = [field_getter(msg_type, f) for f in fields]
            self.create_subscription(message_class(msg_type), topic,
                                     self._make_callback(ring, getters), qos,
                                     event_callbacks=qos_events(self, f'input {topic}',
                                                                publisher=False))
        self.worker = None
        self.pub_parameters = self.create_publisher(
            DiagnosticArray, PARAMETERS_TOPIC, LATCHED_QOS,
            event_callbacks=qos_events(self, f'output {PARAMETERS_TOPIC}', publisher=True))
        self.t_parameters = -math.inf   # monotonic time of the last parameter estimate
        self._said: dict[str, float] = {}   # what -> monotonic time its failure was last logged
        self.n_analysed = -1      # total samples at the last estimate
        self.last = None          # (summary, {channel: array}) of the last estimate
        self.skipped = 0
        self.n_estimates = 0
        steady_timer(self, float(p['update_period']), self._update)
        self.get_logger().info(
            f"live mode: {len(topics)} topics ({p['input_qos']} QoS), estimate every "
            f"{p['update_period']:g} s over the last {self.window:g} s, {cap} rows per topic")

    def _check_graph(self) -> None:
        """WARN when another node publishes on our summary topic (two analyzers, one name)."""
        topic = self.resolve_topic_name(SUMMARY_TOPIC)
        others = other_publishers(self, topic)
        for who in sorted(set(others) - set(self._others)):
            self.get_logger().warning(
                f'another publisher on our output {topic}: {who} (a second '
                'transmissibility_analyzer on this domain and namespace?); subscribers hear '
                'both: give each its own namespace')
        self._others = others

    def _make_callback(self, ring: RingBuffer, getters):
        lock = self.lock

        def callback(msg):
            row = [g(msg) for g in getters]
            with lock:
                ring.append(stamp_to_s(msg.header.stamp), row)
        return callback

    def _update(self) -> None:
        if self.worker is not None and self.worker.is_alive():
            self.skipped += 1
            return
        with self.lock:
            total = sum(ring.n for _, _, ring in self.buffers.values())
            if total == self.n_analysed:
                if self.last is not None:
                    self._send(*self.last)
                return
            streams = {}
            for topic, (msg_type, fields, ring) in self.buffers.items():
                if ring.n:
                    s, v = ring.snapshot(self.window)
                    streams[topic] = StampedSeries(topic, msg_type, fields, s, v)
            extra = {'window_s': self.window, 'skipped_updates': self.skipped}
            for topic, (_, _, ring) in self.buffers.items():
                extra[f'{topic}.received'] = ring.n
                extra[f'{topic}.overwritten'] = ring.overwritten
        self.n_analysed = total
        self.worker = threading.Thread(target=self._estimate, args=(streams, extra),
                                       name='transmissibility_estimate', daemon=True)
        self.worker.start()

    def _estimate(self, streams: dict, extra: dict) -> None:
        log = self.get_logger()
        t0 = time.monotonic()
        result = self._attempt('estimate', lambda: analyze_streams(
            streams, self.model, params=self.params, name='live'))
        if result is None:
            return
        extra['analysis_s'] = time.monotonic() - t0
        summary_msg = diagnostic_array(summary(result, extra), self.get_clock().now().to_msg())
        arrays = {ch.name: frf_array(result.f, ch) for ch in result.channels
                  if result.f.size}
        self.last = (summary_msg, arrays)
        self.n_estimates += 1
        try:
            self._send(summary_msg, arrays)
        except Exception:  # noqa: BLE001 - shutting down
            return
        period = float(self.p['parameters_period'])
        if period > 0 and time.monotonic() - self.t_parameters >= period:
            self._estimate_parameters(streams, extra)
        span = result.grid.duration_s if result.grid else 0.0
        log.info(f'estimate {self.n_estimates}: {span:.1f} s, {_flags(result)}, FRAC '
                 + ', '.join(f'{c.name} {c.frac:.3f}' for c in result.channels)
                 + f' ({extra["analysis_s"]:.2f} s)', throttle_duration_sec=30.0)

    def _attempt(self, what: str, fn):
        """
        Return ``fn()``, or None with the reason logged (the node keeps running).

        Each ``what`` is throttled on its own (once per 30 s): rclpy's throttle is per
        call site, so the start-up "no estimate yet" would hide a failing parameter
        estimate for 30 s.
        """
        log = self.get_logger()
        try:
            return fn()
        except Exception as exc:  # noqa: BLE001 - keep the node alive, say why
            now = time.monotonic()
            if now - self._said.get(what, -math.inf) >= 30.0:
                self._said[what] = now
                if isinstance(exc, VibtxError):
                    log.warning(f'no {what} yet: {exc}')
                else:
                    log.error(f'{what} failed: {type(exc).__name__}: {exc}')
        return None

    def _estimate_parameters(self, streams: dict, extra: dict) -> None:
        """Re-estimate the physical parameters over the window and publish them."""
        from vibtx_ros.updating.identify import (  # noqa: PLC0415 -- start-up: updating.identify
            identify)

        log = self.get_logger()
        t0 = time.monotonic()
        record = self._attempt('parameter estimate', lambda: aligned_streams(
            streams, self.model, params=self.params, name='live'))
        res = None if record is None else self._attempt(
            'parameter estimate', lambda: identify([record], self.model.config))
        if res is None:
            return
        self.t_parameters = time.monotonic()
        info = {'window_s': self.window, 'rows': int(record.t.size),
                'estimate_s': self.t_parameters - t0}
        info.update({k: v for k, v in extra.items() if k.endswith('.received')})
        msg = diagnostic_array(parameter_diagnostics(res, float(self.p['parameter_warn']), info),
                               self.get_clock().now().to_msg())
        try:
            self.pub_parameters.publish(msg)
        except Exception:  # noqa: BLE001 - shutting down
            return
        if res.status in ('partly explained', 'not explained by the candidates'):
            log.warning(f'parameters: {msg.status[0].message} ({info["estimate_s"]:.1f} s)',
                        throttle_duration_sec=30.0)
        else:
            log.info(f'parameters: {msg.status[0].message} ({info["estimate_s"]:.1f} s)',
                     throttle_duration_sec=30.0)

    # -- output --------------------------------------------------------------------------
    def _send(self, summary: DiagnosticArray, arrays: dict) -> None:
        for name, msg in arrays.items():
            pub = self.pub_frf.get(name)
            if pub is not None:
                pub.publish(msg)
        self.pub_summary.publish(summary)

    def _publish(self, result) -> int:
        arrays = {ch.name: frf_array(result.f, ch) for ch in result.channels
                  if result.f.size}
        self._send(diagnostic_array(summary(result), self.get_clock().now().to_msg()), arrays)
        return len(arrays)

    def destroy_node(self):
        """Wait (briefly) for a running estimate, then destroy the node."""
        worker = getattr(self, 'worker', None)
        if worker is not None:
            worker.join(timeout=5.0)
        return super().destroy_node()


def _flags(result) -> str:
    """Count the flagged 1/3-octave bands as the console does: seat level, then channels."""
    seat = result.seat.flagged_bands_hz if result.seat is not None else []
    n = len(result.seat.bands) if result.seat is not None else 0
    return (f'seat level: {len(seat)} of {n} bands flagged; input channels: '
            f'{len(result.flagged)} flagged bands')


def main(args=None) -> None:
    """Run the node (``ros2 run vibtx_ros transmissibility_analyzer``)."""
    raise SystemExit(spin_node(TransmissibilityAnalyzerNode, args))


if __name__ == '__main__':
    main()
