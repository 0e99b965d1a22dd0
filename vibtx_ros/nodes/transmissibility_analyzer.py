"""
transmissibility_analyzer: measured versus predicted transmissibility, from bags or live topics.

Thin rclpy wiring around :mod:`vibtx_ros.analysis` (the same core as ``vibtx
analyze``):

* **bag mode** (``bag_path`` set): :func:`~vibtx_ros.analysis.analyze_bag` with the
  parameters below, the report folder written to ``output_dir`` by
  :func:`~vibtx_ros.report.write_report` (``report.json`` equal to what ``vibtx
  analyze BAG --config MODEL --report DIR`` writes with the same settings), the
  summary published once on latched (transient-local) topics, ``linger`` s for late
  subscribers, then exit 0. A bad, truncated or incomplete bag exits 2 with the
  reason (naming the file) on the log; a truncated bag still gets its partial report
  (``status: partial``, ``error`` saying how many messages over how many seconds
  were read and whether they could be analysed) and summary.
* **live mode** (``bag_path: ''``; live, or beside ``ros2 bag play``): subscribes to
  the model's input topics, the measured seat topic and (unless ``prediction:
  offline``) the seat_predictor's output, keeps the samples of the last ``window`` s
  (stamp time) in bounded ring buffers of ``window * max_rate`` rows per topic, and
  every ``update_period`` s runs :func:`~vibtx_ros.analysis.analyze_streams` on a
  copy in a worker thread (the subscriptions keep draining meanwhile) and publishes
  the estimate; without new samples it republishes the last one. At most every
  ``parameters_period`` s it also re-estimates the model's physical parameters over
  the window (:func:`vibtx_ros.updating.identify.identify`, as ``vibtx update``) and
  publishes them on ``transmissibility/parameters`` (:func:`parameters_array`: WARN
  when one departs by more than ``parameter_warn`` with its interval excluding the
  model value).

Topics (both modes, transient local, reliable, depth 1):

* ``transmissibility/summary`` (``diagnostic_msgs/DiagnosticArray``): status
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

Parameters: see ``config/transmissibility_analyzer.yaml``; all are read at start-up
(read-only afterwards); out-of-range or unknown values stop the node (exit 2) with
a message naming the parameter.
"""

from __future__ import annotations

import math
import threading
import time
from pathlib import Path

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from vibtx_ros import interrupt
from vibtx_ros.bagio.series import StampedSeries
from vibtx_ros.errors import ConfigError, SignalError, VibtxError
from vibtx_ros.nodes.common import (LATCHED_QOS, RELIABLE_INPUT_QOS, SENSOR_QOS, describe,
                                    field_getter, message_class, spin_node, stamp_to_s)
from vibtx_ros.slug import topic_slug

__all__ = ['ROWS', 'TransmissibilityAnalyzerNode', 'frf_array', 'main', 'parameters_array',
           'summary_array']

ROWS = ('f_hz', 'abs_H_measured', 'abs_H_predicted', 'abs_H_model', 'coherence')
"""Rows of the per-channel ``Float64MultiArray``, in order."""

PREDICTIONS = ('auto', 'recorded', 'offline')
INPUT_QOS = ('sensor_data', 'reliable')
SUMMARY_TOPIC = 'transmissibility/summary'
PARAMETERS_TOPIC = 'transmissibility/parameters'

# AnalysisParams field -> ROS parameter, to name the parameter in errors.
_PARAM_NAMES = {'segment_s': 'segment_length', 'overlap': 'overlap', 'fs': 'sample_rate',
                'max_gap_s': 'max_gap', 'error_db': 'error_db',
                'coherence_min': 'coherence_min', 'prediction': 'prediction',
                'exposure_s': 'exposure_time'}


def _kv(values: dict) -> list[KeyValue]:
    return [KeyValue(key=str(k), value=str(v)) for k, v in values.items()]


def _seat_coherent_fraction(result) -> float:
    r"""
    Fraction of the measured seat power the prediction explains, over the comparison range.

    :math:`\sum \gamma^2_{pm} G_{mm} / \sum G_{mm}` over the bins from ``band_lo_hz``
    to ``band_hi_hz`` (measured PSD :math:`G_{mm}`, coherence :math:`\gamma^2_{pm}` of
    predicted and measured seat): the power-weighted coherence, 1 for a perfect model
    and noise-free sensor.
    """
    seat = result.seat or {}
    coh, psd, f = seat.get('coherence_pm'), seat.get('psd_measured'), result.f
    if coh is None or psd is None or f.size == 0:
        return math.nan
    sel = ((f >= result.params.band_lo_hz) & (f <= result.params.band_hi_hz)
           & np.isfinite(coh) & np.isfinite(psd))
    total = float(np.sum(psd[sel]))
    return float(np.sum(coh[sel] * psd[sel]) / total) if total > 0 else math.nan


def summary_array(result, stamp, extra: dict | None = None) -> DiagnosticArray:
    """
    Build the ``transmissibility/summary`` message of an analysis result.

    Parameters
    ----------
    result : vibtx_ros.analysis.AnalysisResult
        Complete, partial or failed result.
    stamp : builtin_interfaces.msg.Time
        Header stamp.
    extra : dict, optional
        More key/values for the summary status (live-mode buffer accounting).

    Returns
    -------
    diagnostic_msgs.msg.DiagnosticArray
        The summary status and one status per channel.
    """
    arr = DiagnosticArray()
    arr.header.stamp = stamp
    top = DiagnosticStatus(name='transmissibility_analyzer: summary',
                           hardware_id=str(result.bag))
    flagged = result.flagged
    top.level = (DiagnosticStatus.ERROR if result.status != 'ok'
                 else DiagnosticStatus.WARN if flagged else DiagnosticStatus.OK)
    t = result.time or {}
    rel = t.get('rel_rms_error')
    if result.status == 'error':
        top.message = f'error: {result.error}'
    else:
        err = f'{100 * rel:.1f} %' if rel is not None and math.isfinite(rel) else 'n/a'
        top.message = (f'{result.status}: {len(flagged)} flagged bands, seat r.m.s. error '
                       f'{err}' + (f'; {result.error}' if result.error else ''))
    g, sp = result.grid or {}, result.spectral or {}
    kv = {'status': result.status, 'error': result.error, 'model': result.model,
          'prediction': (result.prediction or {}).get('source', ''),
          'duration_s': g.get('duration_s'), 'compared_s': g.get('compared_s'),
          'fs_hz': g.get('fs'), 'df_hz': sp.get('df'), 'n_averages': sp.get('n_avg'),
          'segment_s': (sp['nperseg'] / g['fs'] if sp.get('nperseg') and g.get('fs')
                        else None)}
    for k in ('rms_measured', 'rms_predicted', 'rms_error', 'rel_rms_error', 'correlation'):
        kv[k] = t.get(k)
    kv['seat_coherent_fraction'] = _seat_coherent_fraction(result)
    for who in ('measured', 'predicted'):
        for k, v in ((result.exposure or {}).get(who) or {}).items():
            kv[f'exposure.{who}.{k}'] = v
    for topic, c in result.topics.items():
        for k in ('read', 'used', 'dropped_total', 'gaps'):
            kv[f'{topic}.{k}'] = c.get(k)
    kv['flagged'] = [f"{b['channel']}@{b['fc']:.3g}Hz" for b in flagged]
    kv['n_warnings'] = len(result.warnings)
    kv.update(extra or {})
    top.values = _kv(kv)
    arr.status.append(top)
    for ch in result.channels:
        st = DiagnosticStatus(name=f'transmissibility_analyzer: {ch.name}',
                              hardware_id=ch.input)
        st.level = DiagnosticStatus.WARN if ch.flagged else DiagnosticStatus.OK
        st.message = (f'FRAC {ch.frac:.4f}; flagged bands (Hz): '
                      f"{[round(b['fc'], 2) for b in ch.flagged]}")
        vals = {'frac': ch.frac, 'estimator': ch.estimator, 'unit': ch.unit,
                'topic': f'transmissibility/{topic_slug(ch.name)}'}
        for who, pk in (ch.peak or {}).items():
            for k, v in (pk or {}).items():
                vals[f'peak.{who}.{k}'] = v
        for b in ch.bands:
            vals[f"band_{b['fc']:.3g}Hz.mag_error_db"] = b['mag_error_db']
            vals[f"band_{b['fc']:.3g}Hz.coherence"] = b['coherence']
            vals[f"band_{b['fc']:.3g}Hz.flagged"] = b['flagged']
        st.values = _kv(vals)
        arr.status.append(st)
    return arr


def parameters_array(result, stamp, warn_fraction: float,
                     extra: dict | None = None) -> DiagnosticArray:
    """
    Build the parameter estimates' ``DiagnosticArray`` (``transmissibility/parameters``).

    One status ``transmissibility_analyzer: parameters`` (WARN when a parameter departs:
    :meth:`~vibtx_ros.updating.identify.Estimate.departs`; values: explanation, changed,
    ``extra``), then one ``transmissibility_analyzer: parameter <name>`` per candidate
    (WARN when it departs; values: model, estimate, ratio, ci95_low, ci95_high, unit,
    identifiable, reason, changed).
    """
    msg = DiagnosticArray()
    msg.header.stamp = stamp
    departing = [p.name for p in result.parameters if p.departs(warn_fraction)]
    top = DiagnosticStatus(name='transmissibility_analyzer: parameters', hardware_id='live')
    top.level = DiagnosticStatus.WARN if departing else DiagnosticStatus.OK
    top.message = (f'departs from the model: {", ".join(departing)}' if departing else
                   'no parameter departs from the model')
    top.values = _kv({'explanation': ','.join(result.explanation),
                      'changed': ','.join(result.changed), 'departing': ','.join(departing),
                      'warn_fraction': warn_fraction, **(extra or {})})
    msg.status.append(top)
    for p in result.parameters:
        st = DiagnosticStatus(name=f'transmissibility_analyzer: parameter {p.name}',
                              hardware_id=p.name)
        st.level = DiagnosticStatus.WARN if p.name in departing else DiagnosticStatus.OK
        lo, hi = p.ci95 if p.ci95 is not None else (math.nan, math.nan)
        st.message = (f'x{p.ratio:.3f} ({lo / p.model:.3f}..{hi / p.model:.3f}, 95 %)'
                      if p.identifiable else f'not identifiable: {p.reason}')
        st.values = _kv({'model': p.model, 'estimate': p.estimate if p.identifiable
                         else math.nan, 'ratio': p.ratio if p.identifiable else math.nan,
                         'ci95_low': lo, 'ci95_high': hi, 'unit': p.unit,
                         'identifiable': p.identifiable, 'reason': p.reason,
                         'changed': p.changed})
        msg.status.append(st)
    return msg


def frf_array(f: np.ndarray, ch) -> Float64MultiArray:
    """
    Build the ``transmissibility/<channel>`` message (layout in the module docstring).

    Parameters
    ----------
    f : numpy.ndarray
        Frequencies, Hz ``(n_freq,)``.
    ch : vibtx_ros.analysis.ChannelResult
        The channel.

    Returns
    -------
    std_msgs.msg.Float64MultiArray
        Row-major ``(len(ROWS), n_freq)``.
    """
    data = np.vstack([f, np.abs(ch.H), np.abs(ch.H_pred), np.abs(ch.H_model),
                      ch.coherence_used]).astype(float)
    msg = Float64MultiArray()
    msg.layout.dim = [
        MultiArrayDimension(label=','.join(ROWS), size=len(ROWS), stride=data.size),
        MultiArrayDimension(label='frequency', size=len(f), stride=len(f))]
    msg.layout.data_offset = 0
    msg.data = data.ravel().tolist()
    return msg


class _Ring:
    """Bounded ring buffer of ``(stamp, values)`` rows (oldest overwritten)."""

    def __init__(self, capacity: int, n_fields: int):
        self.stamps = np.zeros(capacity)
        self.values = np.zeros((capacity, n_fields))
        self.n = 0            # rows ever appended
        self.capacity = capacity

    def append(self, stamp: float, values) -> None:
        i = self.n % self.capacity
        self.stamps[i] = stamp
        self.values[i] = values
        self.n += 1

    @property
    def overwritten(self) -> int:
        """Rows lost to the capacity (oldest first)."""
        return max(0, self.n - self.capacity)

    def snapshot(self, window: float) -> tuple[np.ndarray, np.ndarray]:
        """
        Copy the rows within ``window`` s of the newest finite stamp, in arrival order.

        Non-finite stamps are kept: the analysis counts them.
        """
        k = min(self.n, self.capacity)
        idx = (np.arange(self.n - k, self.n)) % self.capacity
        s, v = self.stamps[idx], self.values[idx]
        fin = np.isfinite(s)
        if fin.any():
            keep = ~fin | (s >= s[fin].max() - window)
            s, v = s[keep], v[keep]
        return s, v


class TransmissibilityAnalyzerNode(Node):
    """Analyse a bag (or live topics) and publish measured vs predicted transmissibility."""

    def __init__(self):
        super().__init__('transmissibility_analyzer')
        p = self._declare()
        # Imports after the checks, the model before the analysis (scipy.signal takes
        # seconds to import): bad parameters fail fast.
        from vibtx_ros.dynamics.config import load_model  # noqa: PLC0415

        try:
            self.model = load_model(p['model_config'])
        except VibtxError as exc:
            raise ConfigError(f"parameter model_config={p['model_config']!r}: {exc}") from None
        from vibtx_ros.analysis import AnalysisParams  # noqa: PLC0415

        try:
            self.params = AnalysisParams(
                segment_s=p['segment_length'], overlap=p['overlap'],
                fs=p['sample_rate'] or None, max_gap_s=p['max_gap'], error_db=p['error_db'],
                coherence_min=p['coherence_min'], prediction=p['prediction'],
                exposure_s=p['exposure_time'])
        except SignalError as exc:
            names = [ros for field, ros in _PARAM_NAMES.items() if f' {field}=' in str(exc)]
            raise ConfigError(f'parameter {names[0] if names else "?"}: {exc}') from None
        self.p = p
        self.pub_summary = self.create_publisher(DiagnosticArray, SUMMARY_TOPIC, LATCHED_QOS)
        self.pub_frf = {ch.name: self.create_publisher(
            Float64MultiArray, f'transmissibility/{topic_slug(ch.name)}', LATCHED_QOS)
            for ch in self.model.channels}
        self.exit_code = None
        self.done = rclpy.task.Future()
        if p['bag_path']:
            self._bag_mode(p['bag_path'])
        else:
            self._live_mode()

    # -- parameters ----------------------------------------------------------------------
    def _declare(self) -> dict:
        def d(text, **kw):
            return describe(text, read_only=True, **kw)

        decl = {
            'model_config': ('rear_mounted.yaml', d(
                'Coupled model config (a file in the package config/ or a path); its '
                'inputs/output blocks name the topics and fields.')),
            'bag_path': ('', d("Bag to analyse (folder or .mcap/.db3 file); '' = live mode "
                               'on the topics.')),
            'output_dir': ('vibtx_report', d('Bag mode: report folder.')),
            'plots': (True, d('Bag mode: also write the PNGs.')),
            'segment_length': (16.0, d('Welch segment length, s.', lo=0.5, hi=600.0)),
            'overlap': (0.5, d('Welch overlap fraction.', lo=0.0, hi=0.9)),
            'sample_rate': (0.0, d('Analysis grid rate, Hz; 0 = the rate of the measured '
                                   'seat topic.', lo=0.0, hi=100000.0)),
            'max_gap': (0.05, d('Longest stamp gap bridged by interpolation, s.', lo=0.0,
                                hi=10.0)),
            'error_db': (1.5, d('Band magnitude error that flags a band, dB.', lo=0.01,
                                hi=40.0)),
            'coherence_min': (0.9, d('Coherence above which a band can be flagged.',
                                     lo=0.0, hi=0.999)),
            'prediction': ('auto', d(
                "'auto' (recorded seat/accel_predicted if present, else offline), "
                "'recorded' or 'offline'.")),
            'exposure_time': (8 * 3600.0, d('Daily exposure for A(8) and VDV(8), s.',
                                            lo=1.0, hi=86400.0)),
            'linger': (2.0, d('Bag mode: time to stay up after publishing, s.', lo=0.0,
                              hi=3600.0)),
            'update_period': (5.0, d('Live mode: estimate period, s.', lo=0.1, hi=3600.0)),
            'window': (300.0, d('Live mode: analysed history (stamp time), s.', lo=1.0,
                                hi=7200.0)),
            'max_rate': (1000.0, d('Live mode: highest input rate buffered over the whole '
                                   'window, Hz (ring buffers of window * max_rate rows '
                                   'per topic).', lo=1.0, hi=100000.0)),
            'parameters_period': (60.0, d(
                'Live mode: re-estimate the physical parameters (vibtx update) over the '
                'window at most this often, s; 0 = never.', lo=0.0, hi=86400.0)),
            'parameter_warn': (0.1, d(
                'Live mode: WARN on transmissibility/parameters when a parameter departs '
                'from the model by more than this fraction with its 95 % interval '
                'excluding the model value.', lo=0.0, hi=10.0)),
            'input_qos': ('sensor_data', d(
                "Live mode subscriptions: 'sensor_data' (best effort, REP 2003) or "
                "'reliable' (lossless from reliable publishers such as ros2 bag play; a "
                '4096-deep reader queue).')),
        }
        for name, (default, desc) in decl.items():
            self.declare_parameter(name, default, desc)
        p = {name: self.get_parameter(name).value for name in decl}
        for name, allowed in (('prediction', PREDICTIONS), ('input_qos', INPUT_QOS)):
            if p[name] not in allowed:
                raise ConfigError(f'parameter {name}={p[name]!r}: must be one of {allowed}')
        for name in ('model_config', 'output_dir'):
            if not str(p[name]).strip():
                raise ConfigError(f'parameter {name} is empty')
        if not p['bag_path'] and p['window'] * p['max_rate'] > 5e7:
            raise ConfigError(f"parameters window={p['window']} s and max_rate="
                              f"{p['max_rate']} Hz ask for more than 5e7 buffered rows per "
                              'topic')
        return p

    # -- bag mode ------------------------------------------------------------------------
    def _bag_mode(self, bag: str) -> None:
        from vibtx_ros.analysis import (AnalysisResult, PartialAnalysisError,  # noqa: PLC0415
                                        analyze_bag)
        from vibtx_ros.outputs import SafeOutput  # noqa: PLC0415
        from vibtx_ros.report import add_likely_causes, write_report  # noqa: PLC0415
        from vibtx_ros.resources import config_path  # noqa: PLC0415

        log = self.get_logger()
        self.exit_code = 0
        # The report folder is checked and locked before any work, written aside and
        # renamed into place only when complete (a failed run keeps the earlier one).
        output = SafeOutput(self.p['output_dir'], option='parameter output_dir',
                            inputs=[bag, config_path(self.p['model_config']).resolve()],
                            command='transmissibility_analyzer')
        with output:
            try:
                result = analyze_bag(bag, self.model, params=self.params)
            except PartialAnalysisError as exc:
                log.error(f'bag {bag!r} read only in part: {exc}')
                result = exc.result
            except VibtxError as exc:
                log.error(f'analysis of bag {bag!r} failed: {exc}')
                result = AnalysisResult(bag=str(Path(bag)), model=self.model.name,
                                        status='error', error=str(exc), params=self.params)
            if result.status != 'ok':
                self.exit_code = 2
            for w in result.warnings:
                log.warning(w)
            interrupt.check()
            try:
                write_report(result, output.path, plots=self.p['plots'])
                causes = add_likely_causes(result, bag, self.p['model_config'], output.path,
                                           plots=self.p['plots'])  # as vibtx analyze does
                if output.commit(replace=result.status == 'ok'):
                    log.info(f'report written to {output.target} ({result.status}); '
                             f'{len(result.flagged)} flagged bands'
                             + (f'; likely causes {causes.explanation}' if causes else ''))
                else:
                    log.error(f'report not written: the earlier report in {output.target} '
                              f'is kept ({result.status})')
            except OSError as exc:
                log.error(f"cannot write the report to output_dir={self.p['output_dir']!r}: "
                          f'{exc.strerror or exc}')
                self.exit_code = 2
        interrupt.check()
        n = self._publish(result)
        linger = float(self.p['linger'])
        log.info(f'published summary on {SUMMARY_TOPIC} and {n} channel arrays '
                 f'(transient local); exiting {self.exit_code} in {linger:g} s')
        end = time.monotonic() + linger

        def finish():
            if time.monotonic() >= end and not self.done.done():
                self.done.set_result(self.exit_code)
        self.create_timer(min(0.05, max(linger, 0.001)), finish)

    # -- live mode -----------------------------------------------------------------------
    def _live_mode(self) -> None:
        p = self.p
        self.window = float(p['window'])
        cap = int(math.ceil(self.window * p['max_rate'])) + 1
        qos = SENSOR_QOS if p['input_qos'] == 'sensor_data' else RELIABLE_INPUT_QOS
        out = self.model.output
        topics = [(i.topic, i.msg_type, [c.field for c in i.channels])
                  for i in self.model.inputs]
        topics.append((out.measured_topic, out.msg_type, [out.field]))
        if p['prediction'] != 'offline' and out.topic and out.topic not in (
                t for t, _, _ in topics):
            topics.append((out.topic, out.msg_type, [out.field]))
        self.lock = threading.Lock()
        self.buffers = {}   # topic -> (msg_type, fields, ring)
        for topic, msg_type, fields in topics:
            ring = _Ring(cap, len(fields))
            self.buffers[topic] = (msg_type, tuple(fields), ring)
            getters = [field_getter(msg_type, f) for f in fields]
            self.create_subscription(message_class(msg_type), topic,
                                     self._make_callback(ring, getters), qos)
        self.worker = None
        self.pub_parameters = self.create_publisher(DiagnosticArray, PARAMETERS_TOPIC,
                                                    LATCHED_QOS)
        self.t_parameters = -math.inf   # monotonic time of the last parameter estimate
        self.n_analysed = -1      # total samples at the last estimate
        self.last = None          # (summary, {channel: array}) of the last estimate
        self.skipped = 0
        self.n_estimates = 0
        self.create_timer(float(p['update_period']), self._update)
        self.get_logger().info(
            f"live mode: {len(topics)} topics ({p['input_qos']} QoS), estimate every "
            f"{p['update_period']:g} s over the last {self.window:g} s, {cap} rows per topic")

    def _make_callback(self, ring: _Ring, getters):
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
        from vibtx_ros.analysis import analyze_streams  # noqa: PLC0415

        log = self.get_logger()
        t0 = time.monotonic()
        result = self._attempt('estimate', lambda: analyze_streams(
            streams, self.model, params=self.params, name='live'))
        if result is None:
            return
        extra['analysis_s'] = time.monotonic() - t0
        summary = summary_array(result, self.get_clock().now().to_msg(), extra)
        arrays = {ch.name: frf_array(result.f, ch) for ch in result.channels
                  if result.f.size}
        self.last = (summary, arrays)
        self.n_estimates += 1
        try:
            self._send(summary, arrays)
        except Exception:  # noqa: BLE001 - shutting down
            return
        period = float(self.p['parameters_period'])
        if period > 0 and time.monotonic() - self.t_parameters >= period:
            self._estimate_parameters(streams, extra)
        log.info(f'estimate {self.n_estimates}: {result.grid.get("duration_s", 0):.1f} s, '
                 f'{len(result.flagged)} flagged bands, FRAC '
                 + ', '.join(f'{c.name} {c.frac:.3f}' for c in result.channels)
                 + f' ({extra["analysis_s"]:.2f} s)', throttle_duration_sec=30.0)

    def _attempt(self, what: str, fn):
        """Return ``fn()``, or None with the reason logged (the node keeps running)."""
        log = self.get_logger()
        try:
            return fn()
        except VibtxError as exc:
            log.warning(f'no {what} yet: {exc}', throttle_duration_sec=30.0)
        except Exception as exc:  # noqa: BLE001 - keep the node alive, say why
            log.error(f'{what} failed: {type(exc).__name__}: {exc}', throttle_duration_sec=30.0)
        return None

    def _estimate_parameters(self, streams: dict, extra: dict) -> None:
        """Re-estimate the physical parameters over the window and publish them."""
        from vibtx_ros.analysis import aligned_streams  # noqa: PLC0415
        from vibtx_ros.updating.identify import identify  # noqa: PLC0415

        log = self.get_logger()
        t0 = time.monotonic()
        record = self._attempt('parameter estimate', lambda: aligned_streams(
            streams, self.model, params=self.params, name='live'))
        res = None if record is None else self._attempt(
            'parameter estimate', lambda: identify([record], self.p['model_config']))
        if res is None:
            return
        self.t_parameters = time.monotonic()
        info = {'window_s': self.window, 'rows': int(record.t.size),
                'estimate_s': self.t_parameters - t0}
        info.update({k: v for k, v in extra.items() if k.endswith('.received')})
        msg = parameters_array(res, self.get_clock().now().to_msg(),
                               float(self.p['parameter_warn']), info)
        try:
            self.pub_parameters.publish(msg)
        except Exception:  # noqa: BLE001 - shutting down
            return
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
        self._send(summary_array(result, self.get_clock().now().to_msg()), arrays)
        return len(arrays)

    def destroy_node(self):
        """Wait (briefly) for a running estimate, then destroy the node."""
        worker = getattr(self, 'worker', None)
        if worker is not None:
            worker.join(timeout=5.0)
        return super().destroy_node()


def main(args=None) -> None:
    """Run the node (``ros2 run vibtx_ros transmissibility_analyzer``)."""
    raise SystemExit(spin_node(TransmissibilityAnalyzerNode, args))


if __name__ == '__main__':
    main()
