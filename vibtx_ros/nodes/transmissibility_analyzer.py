"""
transmissibility_analyzer: measured versus predicted transmissibility, from bags or live topics.

Thin rclpy wiring around :mod:`vibtx_ros.analysis` (the same core as ``vibtx
analyze``):

* with ``bag_path`` set, it analyses that bag, writes the report to
  ``output_dir``, publishes the summary on latched (transient-local) topics,
  lingers ``linger`` s for late subscribers and exits 0 (2 with the reason on
  a bad bag or config);
* without it (live, or beside ``ros2 bag play``), it subscribes to the model's
  input topics and ``seat/accel``, keeps the last ``window`` s in bounded
  buffers and republishes the estimate every ``update_period`` s.

Summary topics: ``transmissibility/summary`` (``diagnostic_msgs/DiagnosticArray``:
per input band errors, peaks, coherence; exposure measured vs predicted;
counts) and ``transmissibility/<channel>`` (``std_msgs/Float64MultiArray``,
rows ``f_hz, |T| measured, |T| model, coherence``; see ``layout``).
"""

from __future__ import annotations

import math
import time
from collections import deque
from pathlib import Path

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from vibtx_ros.errors import VibtxError
from vibtx_ros.nodes.common import (LATCHED_QOS, SENSOR_QOS, describe, field_getter,
                                    message_class, spin_node, stamp_to_s)

__all__ = ['TransmissibilityAnalyzerNode', 'main']

ROWS = ('f_hz', 'abs_T_measured', 'abs_T_model', 'coherence')


def _slug(name: str) -> str:
    return ''.join(c if c.isalnum() else '_' for c in name).strip('_')


class TransmissibilityAnalyzerNode(Node):
    """Analyse a bag (or live topics) and publish measured vs predicted transmissibility."""

    def __init__(self):
        super().__init__('transmissibility_analyzer')
        from vibtx_ros.analysis import AnalysisParams
        from vibtx_ros.dynamics.config import load_model

        p = self._declare()
        self.params = AnalysisParams(
            segment_s=p['segment_length'], overlap=p['overlap'], max_gap_s=p['max_gap'],
            error_db=p['error_db'], coherence_min=p['coherence_min'],
            prediction=p['prediction'], exposure_s=p['exposure_time'])
        self.model = load_model(p['model_config'])
        self.output_dir = Path(p['output_dir'])
        self.pub_summary = self.create_publisher(DiagnosticArray, 'transmissibility/summary',
                                                 LATCHED_QOS)
        self.pub_frf = {ch.name: self.create_publisher(
            Float64MultiArray, f'transmissibility/{_slug(ch.name)}', LATCHED_QOS)
            for ch in self.model.channels}
        self.exit_code = None
        self.done = rclpy.task.Future()
        if p['bag_path']:
            self._bag_mode(p['bag_path'], p['linger'])
        else:
            self._live_mode(p['window'], p['update_period'])

    def _declare(self) -> dict:
        decl = {
            'model_config': ('rear_mounted.yaml', describe('Coupled model config.')),
            'bag_path': ('', describe('Bag to analyse (folder or file, sqlite3 or mcap); '
                                      "'' = live mode on the topics.")),
            'output_dir': ('vibtx_report', describe('Report folder (bag mode).')),
            'segment_length': (16.0, describe('Welch segment length, s.', lo=0.5, hi=600.0)),
            'overlap': (0.5, describe('Welch overlap fraction.', lo=0.0, hi=0.9)),
            'max_gap': (0.05, describe('Longest gap bridged by interpolation, s.', lo=0.0,
                                       hi=10.0)),
            'error_db': (1.5, describe('Band magnitude error that flags a band, dB.',
                                       lo=0.01, hi=40.0)),
            'coherence_min': (0.9, describe('Coherence above which a band can be flagged.',
                                            lo=0.0, hi=0.999)),
            'prediction': ('auto', describe(
                "'auto' (recorded seat/accel_predicted if present, else offline), "
                "'recorded' or 'offline'.")),
            'exposure_time': (8 * 3600.0, describe('Daily exposure for A(8), s.', lo=1.0,
                                                   hi=86400.0)),
            'linger': (2.0, describe('Bag mode: time to stay up after publishing, s.',
                                     lo=0.0, hi=3600.0)),
            'update_period': (5.0, describe('Live mode: estimate period, s.', lo=0.1,
                                            hi=3600.0)),
            'window': (300.0, describe('Live mode: analysed history, s (bounded memory).',
                                       lo=10.0, hi=7200.0)),
        }
        for name, (default, desc) in decl.items():
            self.declare_parameter(name, default, desc)
        p = {name: self.get_parameter(name).value for name in decl}
        if p['prediction'] not in ('auto', 'recorded', 'offline'):
            raise VibtxError(f"parameter prediction={p['prediction']!r}: must be 'auto', "
                             "'recorded' or 'offline'")
        return p

    # -- bag mode ------------------------------------------------------------------------
    def _bag_mode(self, bag: str, linger: float) -> None:
        from vibtx_ros.analysis import analyze_bag
        from vibtx_ros.report import write_report

        log = self.get_logger()
        try:
            result = analyze_bag(bag, self.model, params=self.params)
        except VibtxError as exc:
            log.error(f'analysis of {bag!r} failed: {exc}')
            result = getattr(exc, 'result', None)
            self.exit_code = 2
            if result is None:
                self.done.set_result(2)
                return
        folder = write_report(result, self.output_dir)
        log.info(f'report written to {folder} ({result.status}); '
                 f'{len(result.flagged)} flagged bands')
        for w in result.warnings:
            log.warning(w)
        self._publish(result)
        if self.exit_code is None:
            self.exit_code = 0 if result.status == 'ok' else 2
        end = time.monotonic() + linger

        def finish():
            if time.monotonic() >= end and not self.done.done():
                self.done.set_result(self.exit_code)
        self.create_timer(0.05, finish)

    # -- live mode -----------------------------------------------------------------------
    def _live_mode(self, window: float, period: float) -> None:
        self.buffers = {}
        cap = int(window * 1000.0)  # samples per topic, for inputs up to 1 kHz
        topics = [(i.topic, i.msg_type, [c.field for c in i.channels])
                  for i in self.model.inputs]
        out = self.model.output
        topics.append((out.measured_topic, out.msg_type, [out.field]))
        for topic, msg_type, fields in topics:
            buf = deque(maxlen=cap)  # (stamp, receive, values) rows; bounded
            self.buffers[topic] = (msg_type, fields, buf)
            getters = [field_getter(msg_type, f) for f in fields]
            self.create_subscription(message_class(msg_type), topic,
                                     self._make_callback(buf, getters), SENSOR_QOS)
        self.create_timer(period, self._update)
        self.get_logger().info(f'live mode: {len(topics)} topics, estimate every {period} s '
                               f'over the last {window} s')

    def _make_callback(self, buf, getters):
        def callback(msg):
            buf.append((stamp_to_s(msg.header.stamp), time.monotonic(),
                        [g(msg) for g in getters]))
        return callback

    def _update(self) -> None:
        from vibtx_ros.analysis import analyze_streams

        streams = {}
        for topic, (msg_type, fields, buf) in self.buffers.items():
            rows = list(buf)
            if not rows:
                continue
            streams[topic] = (msg_type, np.array([r[0] for r in rows]),
                              np.array([r[2] for r in rows]), tuple(fields))
        try:
            result = analyze_streams(streams, self.model, params=self.params, name='live')
        except VibtxError as exc:
            self.get_logger().warning(f'no estimate yet: {exc}', throttle_duration_sec=30.0)
            return
        self._publish(result)

    # -- output --------------------------------------------------------------------------
    def _publish(self, result) -> None:
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        top = DiagnosticStatus(name='transmissibility_analyzer: summary',
                               hardware_id=str(result.bag))
        top.level = (DiagnosticStatus.OK if result.status == 'ok' and not result.flagged
                     else DiagnosticStatus.WARN if result.status == 'ok'
                     else DiagnosticStatus.ERROR)
        t = result.time or {}
        top.message = (f"{result.status}: {len(result.flagged)} flagged bands, seat r.m.s. "
                       f"error {100 * t.get('rel_rms_error', math.nan):.1f} %")
        kv = {'status': result.status, 'error': result.error,
              'rel_rms_error': t.get('rel_rms_error'), 'correlation': t.get('correlation')}
        for who in ('measured', 'predicted'):
            for k, v in (result.exposure.get(who) or {}).items():
                kv[f'{who}.{k}'] = v
        for topic, c in result.topics.items():
            for k in ('read', 'used', 'gaps'):
                kv[f'{topic}.{k}'] = c.get(k)
        top.values = [KeyValue(key=k, value=str(v)) for k, v in kv.items()]
        arr.status.append(top)
        for ch in result.channels:
            st = DiagnosticStatus(name=f'transmissibility_analyzer: {ch.name}',
                                  hardware_id=ch.input)
            st.level = DiagnosticStatus.WARN if ch.flagged else DiagnosticStatus.OK
            st.message = (f'FRAC {ch.frac:.3f}; flagged bands (Hz): '
                          f"{[round(b['fc'], 2) for b in ch.flagged]}")
            vals = {'frac': ch.frac, 'estimator': ch.estimator}
            for who, pk in (ch.peak or {}).items():
                for k, v in (pk or {}).items():
                    vals[f'peak.{who}.{k}'] = v
            for b in ch.bands:
                vals[f"band_{b['fc']:.2f}Hz.mag_error_db"] = b['mag_error_db']
                vals[f"band_{b['fc']:.2f}Hz.coherence"] = b['coherence']
            st.values = [KeyValue(key=k, value=str(v)) for k, v in vals.items()]
            arr.status.append(st)
            self._publish_frf(result.f, ch)
        self.pub_summary.publish(arr)

    def _publish_frf(self, f, ch) -> None:
        pub = self.pub_frf.get(ch.name)
        if pub is None or len(f) == 0:
            return
        data = np.vstack([f, np.abs(ch.H), np.abs(ch.H_model), ch.coherence_used])
        msg = Float64MultiArray()
        msg.layout.dim = [
            MultiArrayDimension(label=','.join(ROWS), size=len(ROWS), stride=data.size),
            MultiArrayDimension(label='frequency', size=len(f), stride=len(f))]
        msg.data = data.ravel().astype(float).tolist()
        pub.publish(msg)


def main(args=None) -> None:
    """Run the node (``ros2 run vibtx_ros transmissibility_analyzer``)."""
    raise SystemExit(spin_node(TransmissibilityAnalyzerNode, args))


if __name__ == '__main__':
    main()
