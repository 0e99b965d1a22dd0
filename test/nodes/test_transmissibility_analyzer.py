# SPDX-License-Identifier: Apache-2.0
"""
transmissibility_analyzer as a real process: bag mode against ``vibtx analyze``, live mode.

The node under test is the installed executable (what ``ros2 run vibtx_ros
transmissibility_analyzer`` runs); ``vibtx analyze`` runs through the ``vibtx`` console
script's entry point; probes in this
process listen (and publish) over Fast DDS on loopback with their own rclpy Context.
"""

import collections
import math
import os
import shutil
import signal
import subprocess
import threading
import time

import numpy as np
import pytest
import rclpy
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from std_msgs.msg import Float64MultiArray

from conftest import ProcessGroup, REPO, bag_excerpt, executable, loads_strict
from rosutil import Imu, Probe
from vibtx_ros import bagio
from vibtx_ros.bagio import StampedSeries
from vibtx_ros.nodes.rclpy_helpers import LATCHED_QOS, s_to_stamp, stamp_to_s
from vibtx_ros.analysis.live import ROWS

pytestmark = pytest.mark.ros

BAG = REPO / 'bags' / 'tractor'
EXCERPT_S = 30.0   # of the 120 s bag: 4 s segments, 14 Welch averages; 4x less to analyze
CHANNELS = ('front_wheel', 'rear_wheel')   # tractor.yaml: one Imu channel per wheel
SUMMARY = 'transmissibility_analyzer: summary'


class Output:
    """Collect a child's merged stdout/stderr lines in a thread (to wait for a line)."""

    def __init__(self, proc: subprocess.Popen):
        self.proc, self.lines = proc, []
        self.thread = threading.Thread(target=self._read, daemon=True)
        self.thread.start()

    def _read(self):
        for line in self.proc.stdout:
            self.lines.append(line)

    def text(self) -> str:
        return ''.join(self.lines)

    def wait_for(self, needle: str, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if needle in self.text():
                return True
            if self.proc.poll() is not None and not self.thread.is_alive():
                break
            time.sleep(0.05)
        return needle in self.text()

    def finish(self, timeout: float) -> int:
        rc = self.proc.wait(timeout=timeout)
        self.thread.join(timeout=5.0)
        return rc


class Listener:
    """Transient-local subscriber to the summary and the per-channel arrays."""

    def __init__(self, node=None):
        self.own = node is None
        if self.own:   # own participant: discovery can run ahead of the subscriptions
            self.context = rclpy.context.Context()
            rclpy.init(context=self.context)
            node = rclpy.create_node('analyzer_listener', context=self.context)
            self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
            self.executor.add_node(node)
        self.node = node
        self.summaries: list[DiagnosticArray] = []
        self.arrays: dict[str, Float64MultiArray] = {}

    def subscribe(self, channels):
        self.node.create_subscription(DiagnosticArray, 'transmissibility/summary',
                                      self.summaries.append, LATCHED_QOS)
        for ch in channels:
            self.node.create_subscription(
                Float64MultiArray, f'transmissibility/{ch}',
                lambda m, ch=ch: self.arrays.__setitem__(ch, m), LATCHED_QOS)
        return self

    def spin_until(self, pred, timeout: float, executor=None) -> bool:
        ex = executor or self.executor
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.02)
            if pred():
                return True
        return bool(pred())

    def close(self):
        if self.own:
            self.node.destroy_node()
            self.executor.shutdown()
            rclpy.try_shutdown(context=self.context)


def values(arr: DiagnosticArray, name: str) -> dict:
    """Key/values of the status called ``name`` (str values)."""
    [st] = [s for s in arr.status if s.name == name]
    return {kv.key: kv.value for kv in st.values}


def json_diff(a, b, path=''):
    """Paths where two parsed JSON documents differ (for the failure message)."""
    if type(a) is not type(b):
        return [f'{path}: {a!r} != {b!r}']
    if isinstance(a, dict):
        out = [f'{path}/{k}: only in one' for k in set(a) ^ set(b)]
        for k in set(a) & set(b):
            out += json_diff(a[k], b[k], f'{path}/{k}')
        return out
    if isinstance(a, list):
        if len(a) != len(b):
            return [f'{path}: length {len(a)} != {len(b)}']
        return [d for i, (x, y) in enumerate(zip(a, b, strict=True))
                for d in json_diff(x, y, f'{path}[{i}]')]
    return [] if a == b else [f'{path}: {a!r} != {b!r}']


def start_analyzer(procs, *ros_args, **kw):
    return procs.start([executable('transmissibility_analyzer'), '--ros-args', *ros_args], **kw)


def test_bag_mode_report_equals_cli_and_summary_is_latched(procs, tmp_path, background):
    t0 = time.monotonic()
    bag, counts = background['excerpt']
    node_dir, cli_dir = tmp_path / 'node', tmp_path / 'cli'
    p = start_analyzer(procs, '-p', f'bag_path:={bag}', '-p', f'output_dir:={node_dir}',
                       '-p', 'segment_s:=4.0', '-p', 'model_config:=tractor.yaml',
                       '-p', 'plots:=false', '-p', 'linger:=3.0')
    out = Output(p)
    listener = Listener()   # a participant of its own, no subscriptions yet
    # `vibtx analyze` (the console script's entry point, run in this process to spare a
    # second interpreter on 2 shared cores), same bag and settings, meanwhile.
    from vibtx_ros.cli import main as vibtx_main
    assert vibtx_main(['analyze', str(bag), '--config', 'tractor.yaml', '--report',
                       str(cli_dir), '--segment', '4', '--no-plots']) == 0
    assert out.wait_for('published summary', 90), out.text()
    t_published = time.monotonic()
    # Subscribe only now, after the node published: transient local must deliver.
    listener.subscribe(CHANNELS)
    try:
        got = listener.spin_until(lambda: listener.summaries and len(listener.arrays) == 2, 20)
    finally:
        listener.close()
    t_received = time.monotonic()
    assert got, (listener.summaries, list(listener.arrays), out.text())
    rc = out.finish(timeout=30)
    assert rc == 0, out.text()

    # report.json: the same document, number for number. Nothing is ignored: the report
    # holds no wall times, and both were given the same bag path (the only field that
    # could differ) and no plots (so the same 'files' list).
    node_doc = loads_strict((node_dir / 'report.json').read_text())
    cli_doc = loads_strict((cli_dir / 'report.json').read_text())
    assert node_doc['status'] == 'ok' and node_doc['bag'] == str(bag)
    assert node_doc == cli_doc, json_diff(node_doc, cli_doc)[:20]
    # the log opens its findings with the verdict, the warnings after it (issue 24)
    log = out.text()
    assert node_doc['verdict'] in log, log[-3000:]
    assert all(log.index(node_doc['verdict']) < log.index(w) for w in node_doc['warnings']
               if w in log), log[-3000:]
    assert sorted(p.name for p in node_dir.iterdir()) == sorted(p.name for p in cli_dir.iterdir())

    # Summary: the report's numbers (str(float) parses back exactly).
    [arr] = listener.summaries
    top = values(arr, SUMMARY)
    assert top['status'] == 'ok'
    assert float(top['rel_rms_error']) == node_doc['time']['rel_rms_error']
    # every topic read is counted: the model's, and the floor (an axis, SEAT %) beside them
    assert sorted(node_doc['topics']) == sorted(t.lstrip('/') for t in counts)
    assert node_doc['topics']['floor/accel']['role'] == 'axis'
    assert node_doc['axes']['seat_pct']['floor'] == 'floor/accel linear_acceleration.z'
    assert float(top['seat_pct.measured']) == node_doc['axes']['seat_pct']['measured']['seat_pct']
    for topic, c in node_doc['topics'].items():   # the excerpt's messages, counted by bagio
        assert int(top[f'{topic}.read']) == c['read'] == counts['/' + topic] == \
            round(EXCERPT_S * 250), (topic, c)   # 250 Hz
    for ch in node_doc['channels']:
        assert float(values(arr, f"transmissibility_analyzer: {ch['name']}")['frac']) == \
            ch['frac']

    # Per-channel arrays: documented layout, the columns of the report's frf_<ch>.csv.
    for name in CHANNELS:
        msg = listener.arrays[name]
        d0, d1 = msg.layout.dim
        n = d1.size
        assert (d0.label, d0.size, d0.stride) == (','.join(ROWS), 5, 5 * n)
        assert (d1.label, d1.stride, msg.layout.data_offset) == ('frequency', n, 0)
        data = np.asarray(msg.data).reshape(5, n)
        csv = np.genfromtxt(node_dir / f'frf_{name}.csv', delimiter=',', names=True,
                            skip_header=1)
        expect = [csv['f_hz'], csv['H_mag'], np.hypot(csv['H_pred_re'], csv['H_pred_im']),
                  csv['model_mag'], csv['coherence_used']]
        for row, col, label in zip(data, expect, ROWS, strict=True):
            np.testing.assert_allclose(row, col, rtol=2e-8, atol=1e-300, equal_nan=True,
                                       err_msg=label)   # CSV: 9 significant digits
        coh = data[4][np.isfinite(data[4])]
        assert coh.size > 0 and np.all((coh >= 0) & (coh <= 1 + 1e-12))
    print(f'bag mode: published after {t_published - t0:.1f} s, late subscriber served in '
          f'{t_received - t_published:.1f} s, total {time.monotonic() - t0:.1f} s')


LIVE_ARGS = ('-p', 'model_config:=tractor.yaml', '-p', 'input_qos:=reliable',
             '-p', 'update_period:=3.0', '-p', 'segment_s:=4.0', '-p', 'window_s:=60.0',
             '-p', 'parameters_period:=0.5')


@pytest.fixture(scope='module', autouse=True)
def background(tmp_path_factory):
    """
    Cut the bag excerpt; start the truncated-bag run and the live-mode node at once.

    They start up beside the bag-mode test (the file must stay fast on 2 shared cores).
    The truncated run has its own ROS domain, so its summary never reaches the other
    tests' listeners; the live node publishes nothing before it gets samples.
    """
    excerpt = bag_excerpt(BAG, tmp_path_factory.mktemp('excerpt') / 'tractor', EXCERPT_S)
    counts = collections.Counter(c.topic for c, _, _ in bagio.messages(excerpt))
    tmp = tmp_path_factory.mktemp('truncated')
    bag = tmp / 'tractor'
    shutil.copytree(excerpt, bag)
    [mcap] = bag.glob('*.mcap')
    os.truncate(mcap, mcap.stat().st_size * 6 // 10)
    out_dir = tmp / 'report'
    env = dict(os.environ, ROS_DOMAIN_ID=str(1 + (int(os.environ['ROS_DOMAIN_ID']) + 100) % 200))
    group = ProcessGroup()
    try:
        trunc = group.start([executable('transmissibility_analyzer'), '--ros-args',
                             '-p', f'bag_path:={bag}', '-p', f'output_dir:={out_dir}',
                             '-p', 'segment_s:=4.0', '-p', 'model_config:=tractor.yaml',
                             '-p', 'plots:=false', '-p', 'linger:=0.0'], env=env)
        live = group.start([executable('transmissibility_analyzer'), '--ros-args', *LIVE_ARGS])
        yield {'truncated': (trunc, out_dir, counts), 'live': Output(live),
               'excerpt': (excerpt, counts)}
    finally:
        group.close()


def test_truncated_bag_exits_nonzero_with_partial_report(background):
    p, out_dir, counts = background['truncated']
    text = p.communicate(timeout=120)[0]
    assert p.returncode == 2, text
    assert 'tractor_0.mcap' in text and 'read only in part' in text, text
    assert 'published summary' in text, text   # the partial result is published too
    assert 'Traceback' not in text, text
    doc = loads_strict((out_dir / 'report.json').read_text())
    assert doc['status'] == 'partial'
    assert 'tractor_0.mcap' in doc['error']
    for topic in ('front_wheel/accel', 'rear_wheel/accel', 'seat/accel'):
        c = doc['topics'][topic]
        assert 1000 < c['read'] < counts['/' + topic], c    # some, not all of the excerpt
        assert f"{topic!r}: {c['read']} messages" in doc['error']
        # bags/README.md: stamps k / 250 s from 0, so the read prefix spans (read - 1) / 250
        assert c['duration_s'] == pytest.approx((c['read'] - 1) / 250.0, rel=1e-9)
        assert c['t_start'] == 0.0


def test_bad_parameters_are_named(procs, tmp_path):
    """Each run exits 2 with one line naming the culprit; all started at once (fast)."""
    cases = {
        'prediction': ('--params-file', REPO / 'config' / 'transmissibility_analyzer.yaml',
                       '-p', 'prediction:=banana'),
        'parameter segment_s=0.1: is outside 0.5..600 s': ('-p', 'segment_s:=0.1'),
        # the name before issue 12: taken, said, and checked as segment_s
        'parameter segment_length is now called segment_s': ('-p', 'segment_length:=0.2'),
        'no_such_model.yaml': ('-p', 'model_config:=no_such_model.yaml'),
    }
    runs = {name: start_analyzer(procs, *args, cwd=tmp_path) for name, args in cases.items()}
    for name, p in runs.items():
        text = p.communicate(timeout=120)[0]
        assert p.returncode == 2, (name, text)
        assert name in text and 'Traceback' not in text, (name, text)


def _stamps_via_header(t: np.ndarray) -> np.ndarray:
    """Stamps as the node sees them: written to a header (ns) and read back."""
    msg = Time()
    out = np.empty_like(t)
    for i, x in enumerate(t):
        s_to_stamp(float(x), msg)
        out[i] = stamp_to_s(msg)
    return out


@pytest.mark.slow(reason='live analysis over DDS needs a window of streamed data (wall clock)')
def test_live_mode_estimates_from_reliable_topics(background):
    """The node started without bag_path (LIVE_ARGS), fed a simulated run over DDS."""
    t0 = time.monotonic()
    from vibtx_ros.analysis import AnalysisParams, analyze_streams
    from vibtx_ros.dynamics.config import load_model
    from vibtx_ros.sim.simulator import simulate_scenario

    out = background['live']
    p = out.proc
    # 4 s segments: 8 averages after settling (~5 s); below 24 s the front wheel's FRAC is
    # undefined. 100 Hz, not 200: what is proven here (lossless buffering, the estimate,
    # axes, parameters) is in seconds, not samples, and each message costs ~0.2 ms of CPU
    # to publish reliably and as much to take in the node (at 100 Hz the Wk band ends at
    # 50 Hz, which the analysis says in a warning; FRAC, parameters and status unchanged)
    fs, duration = 100.0, 24.0
    sim = simulate_scenario(load_model('tractor', reduce=False), duration=duration, fs=fs,
                            seed=11, noise_rms=0.02, start_time=100.0)
    n = int(round(duration * fs))
    # every field the simulator records: the seat's z, x, y (issue 26) and the floor's z
    series = {topic: (Imu, s.stamps, [dict(zip(s.fields, row, strict=True))
                                      for row in s.values]) for topic, s in sim.topics.items()}
    assert sorted(series) == ['floor/accel', 'front_wheel/accel', 'rear_wheel/accel',
                              'seat/accel']
    model_topics = ('front_wheel/accel', 'rear_wheel/accel', 'seat/accel')
    probe = Probe('live_probe', reliable=True)   # RELIABLE publishers, depth 1000
    listener = Listener(node=probe.node).subscribe(CHANNELS)
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from vibtx_ros.nodes.rclpy_helpers import LATCHED_QOS

    params_msgs = []
    probe.node.create_subscription(DiagnosticArray, 'transmissibility/parameters',
                                   params_msgs.append, LATCHED_QOS)
    try:
        pubs = [probe.publisher(t) for t in series]
        assert probe.spin_until(lambda: all(q.get_subscription_count() > 0 for q in pubs),
                                60), out.text()
        t_pub = time.monotonic()
        probe.stream(series, rate_msgs_per_s=4000.0)   # ~7x faster than real time
        t_sent = time.monotonic()

        def complete():   # an estimate over every sample sent
            return any(all(values(a, SUMMARY).get(f'{t}.read') == str(n) for t in model_topics)
                       and values(a, SUMMARY).get('floor/accel.received') == str(n)
                       for a in listener.summaries)
        assert listener.spin_until(complete, 60, probe.executor), (
            [values(a, SUMMARY) for a in listener.summaries[-1:]], out.text())
        t_done = time.monotonic()
        arr = next(a for a in reversed(listener.summaries)
                   if values(a, SUMMARY).get('front_wheel/accel.read') == str(n)
                   and values(a, SUMMARY).get('floor/accel.received') == str(n))
        top = values(arr, SUMMARY)
        assert top['status'] == 'ok', top
        for t in series:
            assert top[f'{t}.received'] == str(n) and top[f'{t}.overwritten'] == '0', top
        assert listener.spin_until(lambda: len(listener.arrays) == 2, 10, probe.executor)

        def all_samples():   # a parameter estimate over every sample sent
            return any(values(m, 'transmissibility_analyzer: parameters').get(
                'front_wheel/accel.received') == str(n) for m in params_msgs)
        # the identification over the whole window takes 2-3 s on an idle core, several
        # times that on a loaded CI machine (once over 60 s) and more under coverage
        # tracing beside a loaded machine (over 120 s once): a wait, not a pause
        assert listener.spin_until(all_samples, 300, probe.executor), out.text()
    finally:
        probe.close()
    assert p.poll() is None, out.text()

    # Sane estimate: the node's model is the simulated tractor.
    # Measured seat power explained by the prediction (0.02 m/s^2 sensor noise only).
    assert 0.99 < float(top['seat_coherent_fraction']) <= 1.0, top
    fracs = {}
    for name in CHANNELS:
        fracs[name] = float(values(arr, f'transmissibility_analyzer: {name}')['frac'])
        assert math.isfinite(fracs[name]) and fracs[name] > 0.95, fracs
        coh = np.asarray(listener.arrays[name].data).reshape(5, -1)[4]
        coh = coh[np.isfinite(coh)]
        assert coh.size > 0 and np.all((coh >= 0) & (coh <= 1 + 1e-12))
    # Lossless, ordered buffering: the same analysis of the samples sent, in this process.
    ref = analyze_streams(
        {t: StampedSeries(t, 'sensor_msgs/msg/Imu', s.fields, _stamps_via_header(s.stamps),
                          s.values) for t, s in sim.topics.items()},
        load_model('tractor.yaml'), params=AnalysisParams(segment_s=4.0), name='live')
    for ch in ref.channels:
        assert fracs[ch.name] == pytest.approx(ch.frac, rel=1e-9)
    assert float(top['rel_rms_error']) == pytest.approx(ref.time.rel_rms_error, rel=1e-9)
    # the seat's three axes and the floor were buffered: measured axes and SEAT % (issue 26)
    ax = ref.axes
    assert top['axes.measured.deciding_axis'] == ax.measured.deciding_axis, top
    assert float(top['axes.measured.a8']) == pytest.approx(ax.measured.a8, rel=1e-9)
    for a in 'xyz':
        assert float(top[f'axes.{a}.a_w']) == pytest.approx(ax.axis(a).measured.a_w, rel=1e-9)
    assert float(top['seat_pct.measured']) == pytest.approx(ax.seat_pct.measured.seat_pct,
                                                            rel=1e-9)
    # The physical parameters of the simulated (nominal) tractor: none departs.
    msg = next(m for m in reversed(params_msgs) if values(
        m, 'transmissibility_analyzer: parameters').get('front_wheel/accel.received') == str(n))
    head = next(s for s in msg.status if s.name == 'transmissibility_analyzer: parameters')
    ok = DiagnosticStatus.OK
    assert head.level == ok and values(msg, head.name)['departing'] == '', head
    per = {s.name.rsplit(' ', 1)[-1]: s for s in msg.status[1:]}
    assert set(per) == {f'tractor.{k}' for k in ('k1', 'c1', 'k2', 'c2', 'k3', 'c3', 'k4',
                                                  'c4')}
    for name, st in per.items():
        v = values(msg, st.name)
        assert st.level == ok, (name, st.message)
        if v['identifiable'] == 'True':
            assert float(v['ci95_low']) <= float(v['model']) <= float(v['ci95_high']) or \
                abs(float(v['ratio']) - 1) < 0.1, (name, v)
    os.killpg(p.pid, signal.SIGINT)   # a clean stop on Ctrl-C
    assert out.finish(timeout=20) == 0, out.text()
    print(f'live mode: {len(series) * n} messages sent in {t_sent - t_pub:.1f} s, complete '
          f'estimate {t_done - t_sent:.1f} s later, total {time.monotonic() - t0:.1f} s')
    assert 'Traceback' not in out.text(), out.text()
