# SPDX-License-Identifier: Apache-2.0
"""
probe: load generator and meter for the node benchmark (one JSON line out).

Publishes stamped input messages on N topics (sensor-data QoS) at ``--rate``
Hz per topic, the messages of all topics sharing each stamp (synchronous
sensors), stamped on the lattice ``k / rate`` of the current wall clock
(epoch seconds, integer ns) and sent when the wall clock reaches their stamp.
It listens to the node's output topics (reliable QoS) and prints one JSON
line ``{'inputs', 'outputs', 'steps': [...]}`` (or with ``'error'``), one
step per rate of ``--rate r1,r2,...``, each measured in its *window*: the
stamps ``[warmup, warmup + duration)`` s after the step's first one.
Messages before the window let the node start its stream, messages after it
let the window's outputs leave.

Measured per step:

* ``outputs``: per output topic, the distinct output stamps inside the
  window; ``expected`` is the window's lattice size, so ``fraction =
  min(outputs) / expected`` is 1.0 for a lossless node whose outputs are one
  per stamp (the echo node, and the seat_predictor with ``fs = rate``);
  ``duplicates`` counts repeated stamps;
* ``latency_*``: receive wall time minus output stamp, s (median, p99, max),
  over the window's outputs;
* ``cpu_s``: user + system CPU of ``--cpu-pid`` (all its threads, from
  ``/proc/<pid>/stat``) while the window's inputs were sent, and
  ``cpu_fraction`` = ``cpu_s`` / wall time (how much of a core it got);
* ``received``: the seat_predictor's own per-input ``received`` counters
  from ``/diagnostics`` for this step (``--diag``), against
  ``sent_per_input`` (its output count alone cannot show input loss: short
  gaps are interpolated);
* ``send_lag_*``: how late the probe published against the stamps, s;
  ``probe_ok`` is false when the probe itself fell behind, i.e. sent the
  window's last message more than ``max(5 % of the window, 10 periods)``
  late (it offered less than the rate: an invalid step, not a node loss);
* ``ok``: :func:`vibtx_ros.bench.node.lossless`; ``--repeat N`` tries each rate up to N times
  until one is ok (best of N), ``--stop-on-fail`` ends the ladder at the first
  rate with no ok try; ``match_s`` (top level) is the wait for the node;
* ``samples``: up to ``--samples`` (stamp ns, ``--sample-field``) pairs of
  the first output topic's window outputs, evenly spaced, and
  ``first_stamp_ns``, the first output stamp of the step, so a caller can
  check the values.

The probe itself is cheap on purpose: inputs are published as pre-serialized
CDR bytes (:class:`vibtx_ros.bagio.codec.Template`) with the stamp patched in,
outputs are taken as raw bytes and only their stamp (CDR offset 4, int32 sec +
uint32 nanosec) and, for the samples, one field
(:class:`vibtx_ros.bagio.codec.Decoder`) are decoded; its listener runs an
``EventsExecutor`` in a thread.

Run as ``python -m vibtx_ros.bench.ros.probe --input front_wheel/accel
--output echo/front_wheel/accel --rate 500 --duration 2``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import struct
import sys
import threading
import time
from fractions import Fraction

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.experimental import EventsExecutor
from rclpy.task import Future
from rosbags.typesys import Stores, get_typestore

from vibtx_ros.bagio.codec import Decoder, Template, float64_layout
from vibtx_ros.bench.node import lossless
from vibtx_ros.nodes.rclpy_helpers import RELIABLE_QOS, SENSOR_QOS, message_class

__all__ = ['main', 'parse_topic', 'proc_cpu_s', 'run_probe']

IMU = 'sensor_msgs/msg/Imu'
CLK_TCK = os.sysconf('SC_CLK_TCK')
_STAMP = struct.Struct('<iI')


def parse_topic(spec: str) -> tuple[str, str]:
    """Split ``'topic'`` or ``'topic=pkg/msg/Type'`` into (topic, type); Imu by default."""
    topic, _, msg_type = spec.partition('=')
    return topic, msg_type or IMU


def proc_cpu_s(pid: int) -> float:
    """
    Return the user + system CPU time of a process (all its threads), s.

    Parameters
    ----------
    pid : int
        Process id.

    Returns
    -------
    float
        ``(utime + stime) / CLK_TCK`` from ``/proc/<pid>/stat`` (NaN if gone).
    """
    try:
        with open(f'/proc/{pid}/stat') as f:
            text = f.read()
    except OSError:
        return math.nan
    fields = text.rsplit(')', 1)[1].split()  # after "pid (comm)": fields 3...
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


def _template(store, msg_type: str, values: dict[str, float]) -> bytearray:
    """Serialize a ``msg_type`` message with ``values`` set where the type has them."""
    layout = float64_layout(store, msg_type) or {}
    given = {f: v for f, v in values.items() if f in layout}
    rows = Template(store, msg_type, list(given), 'bench').rows([0.0], [list(given.values())])
    return bytearray(rows[0].tobytes())


class _Listener:
    """Raw subscriptions that record (stamp ns, receive wall time) per output message."""

    def __init__(self, node, outputs, sample_field: str, store):
        self.stamps = {t: [] for t, _ in outputs}
        self.recv = {t: [] for t, _ in outputs}
        self.values: list[float] = []
        self.subs = []
        for k, (topic, msg_type) in enumerate(outputs):
            decode = Decoder(store, msg_type, [sample_field]).one if k == 0 else None
            self.subs.append(node.create_subscription(
                message_class(msg_type), topic, self._callback(topic, decode), RELIABLE_QOS,
                raw=True))

    def _callback(self, topic, decode):
        add_stamp = self.stamps[topic].append
        add_recv = self.recv[topic].append
        add_value = self.values.append
        now = time.time
        unpack = _STAMP.unpack_from

        def cb(raw: bytes):
            t = now()
            sec, nsec = unpack(raw, 4)
            add_stamp(sec * 1_000_000_000 + nsec)
            add_recv(t)
            if decode is not None:
                add_value(decode(raw)[1][0])
        return cb


class _Diagnostics:
    """Latest ``received`` counter per seat_predictor input, from /diagnostics."""

    def __init__(self, node, prefix: str):
        self.prefix = prefix
        self.received: dict[str, int] = {}
        self.n_msgs = 0
        self.sub = node.create_subscription(DiagnosticArray, '/diagnostics', self._cb,
                                            RELIABLE_QOS)

    def _cb(self, arr):
        self.n_msgs += 1
        for st in arr.status:
            # '/ns/seat_predictor: input front_wheel (/ns/front_wheel/accel)' (issue 28)
            if self.prefix in st.name:
                name = st.name.split(self.prefix, 1)[1].split(' (', 1)[0]
                for kv in st.values:
                    if kv.key == 'received':
                        self.received[name] = int(kv.value)


def _wait_matched(pubs, listener, timeout: float) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if (all(p.get_subscription_count() > 0 for p in pubs)
                and all(s.get_publisher_count() > 0 for s in listener.subs)):
            return True
        time.sleep(0.05)
    return False


def _spin(executor, stop: Future) -> None:
    # EventsExecutor.spin() without a timeout busy-waits in this rclpy (7.1.x): a thread
    # doing it would take a core and the GIL from the publisher. Bounded spins block.
    while not stop.done():
        executor.spin_until_future_complete(stop, timeout_sec=0.25)


def run_probe(args) -> dict:
    """
    Publish, listen and measure (see the module docstring); return the result.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed command line (:func:`main`).

    Returns
    -------
    dict
        ``{'inputs', 'outputs', 'steps': [one dict per rate]}`` or with ``'error'``.
    """
    t_start = time.monotonic()
    inputs = [parse_topic(s) for s in args.input]
    outputs = [parse_topic(s) for s in args.output]
    values = {}
    for spec in args.set:
        field, _, v = spec.partition('=')
        values[field] = float(v)
    rates = [float(r) for r in str(args.rate).split(',') if r]
    rclpy.init(args=['--ros-args', '--disable-external-lib-logs'])
    node = rclpy.create_node(f'bench_probe_{os.getpid()}')
    executor = EventsExecutor()
    executor.add_node(node)
    pubs = [node.create_publisher(message_class(t), topic, SENSOR_QOS)
            for topic, t in inputs]
    store = get_typestore(Stores.ROS2_JAZZY)
    bufs = [_template(store, t, values) for _, t in inputs]
    listener = _Listener(node, outputs, args.sample_field, store)
    diag = _Diagnostics(node, args.diag) if args.diag else None
    stop = Future()
    spinner = threading.Thread(target=_spin, args=(executor, stop), daemon=True)
    spinner.start()
    result: dict = {'inputs': [t for t, _ in inputs], 'outputs': [t for t, _ in outputs],
                    'steps': []}
    try:
        if not _wait_matched(pubs, listener, args.match_timeout):
            result['error'] = (f'no match within {args.match_timeout} s: inputs '
                               f'{[p.get_subscription_count() for p in pubs]} subscribers, '
                               f'outputs {[s.get_publisher_count() for s in listener.subs]} '
                               'publishers')
            return result
        time.sleep(args.settle)
        result['match_s'] = time.monotonic() - t_start
        before = dict(diag.received) if diag else {}
        for rate in rates:
            for _ in range(max(1, args.repeat)):
                if result['steps']:
                    time.sleep(args.gap)
                step = _step(pubs, bufs, listener, diag, rate, args)
                if diag is not None:
                    after = dict(diag.received)
                    step['received'] = {k: v - before.get(k, 0) for k, v in after.items()}
                    before = after
                step['ok'] = lossless(step, len(pubs) if diag else 0, args.lossless)
                result['steps'].append(step)
                if step['ok']:
                    break
            if args.stop_on_fail and not result['steps'][-1]['ok']:
                break
    finally:
        stop.set_result(True)
        spinner.join(timeout=2.0)
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return result


def _stamp_ns(k: int, rate: Fraction) -> int:
    """Stamp of lattice index ``k`` at ``rate`` Hz, integer ns (rounded)."""
    num, den = rate.numerator, rate.denominator
    return (2 * k * 1_000_000_000 * den + num) // (2 * num)


def _step(pubs, bufs, listener, diag, rate_hz: float, args) -> dict:
    """Send one rate's inputs and measure its window."""
    rate = Fraction(rate_hz).limit_denominator(1000)
    n_warm = int(round(args.warmup * rate_hz))
    n_win = int(round(args.duration * rate_hz))
    n_tail = int(round(args.tail * rate_hz))
    n_total = n_warm + n_win + n_tail
    k0 = math.ceil((time.time() + 0.02) * rate_hz)  # first lattice index, just ahead of now
    ka, kb = k0 + n_warm, k0 + n_warm + n_win
    half = _stamp_ns(1, rate) // 2
    lo_ns, hi_ns = _stamp_ns(ka, rate) - half, _stamp_ns(kb, rate) - half
    marks = {t: len(st) for t, st in listener.stamps.items()}
    pack = _STAMP.pack_into
    pairs = list(zip(pubs, bufs, strict=True))
    lags = np.zeros(n_total)
    cpu_a = cpu_b = wall_a = wall_b = math.nan
    sleep, now = time.sleep, time.time
    for i in range(n_total):
        ns = _stamp_ns(k0 + i, rate)
        if i == n_warm:
            cpu_a, wall_a = proc_cpu_s(args.cpu_pid) if args.cpu_pid else math.nan, now()
        elif i == n_warm + n_win:
            cpu_b, wall_b = proc_cpu_s(args.cpu_pid) if args.cpu_pid else math.nan, now()
        wait = ns * 1e-9 - now()
        if wait > 0:
            sleep(wait)
        sec, nsec = divmod(ns, 1_000_000_000)
        for pub, buf in pairs:
            pack(buf, 4, sec, nsec)
            pub.publish(bytes(buf))
        lags[i] = now() - ns * 1e-9
    t_end = now()
    # Let the window's outputs (and one more diagnostics message) arrive.
    deadline = t_end + args.drain
    while now() < deadline:
        if all(st and st[-1] >= hi_ns - 2 * half for st in listener.stamps.values()):
            break
        sleep(0.02)
    if diag is not None:
        seen = diag.n_msgs
        end = now() + args.drain
        while diag.n_msgs < seen + 1 and now() < end:
            sleep(0.02)
    out: dict = {'rate_hz': rate_hz, 'expected': n_win, 'sent_per_input': n_total,
                 'window_stamps_s': [lo_ns * 1e-9, hi_ns * 1e-9], 'warmup_s': args.warmup,
                 'duration_s': args.duration}
    counts, dups, lat_all = {}, {}, []
    first_topic = next(iter(listener.stamps), None)
    for topic, stamps in listener.stamps.items():
        st = np.asarray(stamps[marks[topic]:], dtype=np.int64)
        rc = np.asarray(listener.recv[topic][marks[topic]:len(st) + marks[topic]], dtype=float)
        inwin = (st >= lo_ns) & (st < hi_ns)
        counts[topic] = int(np.unique(st[inwin]).size)
        dups[topic] = int(inwin.sum() - counts[topic])
        lat_all.append(rc[inwin] - st[inwin] * 1e-9)
        if topic == first_topic:
            out['first_stamp_ns'] = int(st[0]) if st.size else None
            if args.samples and listener.values:
                vals = np.asarray(listener.values[marks[topic]:marks[topic] + st.size])
                sel = np.flatnonzero(inwin[:vals.size])
                if sel.size:
                    pick = sel[np.unique(np.linspace(0, sel.size - 1, args.samples)
                                         .astype(int))]
                    out['samples'] = [[int(st[j]), float(vals[j])] for j in pick]
    lat = np.concatenate(lat_all) if lat_all else np.zeros(0)
    out['outputs'] = counts
    out['duplicates'] = dups
    out['fraction'] = min(counts.values()) / n_win if counts and n_win else 0.0
    if lat.size:
        out.update(latency_median_s=float(np.median(lat)),
                   latency_p99_s=float(np.quantile(lat, 0.99)), latency_max_s=float(lat.max()))
    out['cpu_s'] = cpu_b - cpu_a
    out['window_wall_s'] = wall_b - wall_a
    out['cpu_fraction'] = out['cpu_s'] / out['window_wall_s'] if out['window_wall_s'] else None
    out['send_lag_median_s'] = float(np.median(lags))
    out['send_lag_p99_s'] = float(np.quantile(lags, 0.99))
    out['send_lag_max_s'] = float(lags.max())
    # The probe delivered the rate if it had sent the whole window (nearly) on time: a
    # probe starved of CPU that ends the window late has offered less than the rate.
    out['send_lag_window_end_s'] = float(lags[n_warm + n_win - 1]) if n_win else 0.0
    out['probe_ok'] = bool(out['send_lag_window_end_s']
                           <= max(0.05 * args.duration, 10.0 / rate_hz))
    out['probe_cpu_s'] = float(sum(os.times()[:2]))
    return out


def build_parser() -> argparse.ArgumentParser:
    """Return the command-line parser."""
    p = argparse.ArgumentParser(prog='python -m vibtx_ros.bench.ros.probe',
                                description=__doc__.split('\n\n')[0])
    p.add_argument('--input', action='append', default=[], metavar='TOPIC[=TYPE]',
                   help='input topic to publish (repeat); type sensor_msgs/msg/Imu by default')
    p.add_argument('--output', action='append', default=[], metavar='TOPIC[=TYPE]',
                   help='output topic to count (repeat)')
    p.add_argument('--rate', required=True,
                   help='per-input rate, Hz; a comma-separated list runs one step per rate')
    p.add_argument('--duration', type=float, default=2.0, help='measurement window, s')
    p.add_argument('--warmup', type=float, default=1.0, help='inputs before the window, s')
    p.add_argument('--tail', type=float, default=0.5, help='inputs after the window, s')
    p.add_argument('--drain', type=float, default=2.0,
                   help='longest wait for outputs/diagnostics after the inputs, s')
    p.add_argument('--settle', type=float, default=0.3, help='pause after matching, s')
    p.add_argument('--gap', type=float, default=0.5, help='pause between steps, s')
    p.add_argument('--lossless', type=float, default=0.995,
                   help='least output (and received) fraction of a lossless step')
    p.add_argument('--repeat', type=int, default=1,
                   help='tries per rate, until one is lossless (best of N)')
    p.add_argument('--stop-on-fail', action='store_true',
                   help='skip the higher rates after a rate failed all its tries')
    p.add_argument('--match-timeout', type=float, default=60.0,
                   help='longest wait for the node to appear, s')
    p.add_argument('--cpu-pid', type=int, default=0, help='process whose CPU to measure')
    p.add_argument('--diag', default='',
                   help="diagnostic status name prefix whose 'received' values to report "
                        "(e.g. 'seat_predictor: input ')")
    p.add_argument('--set', action='append', default=[], metavar='FIELD=VALUE',
                   help='input field value, where the type has the field (repeat)')
    p.add_argument('--sample-field', default='linear_acceleration.z',
                   help='float64 field of the first output reported in samples')
    p.add_argument('--samples', type=int, default=0, help='output samples to report')
    return p


def main(argv=None) -> None:
    """Run the probe and print its JSON result line."""
    args = build_parser().parse_args(argv)
    res = run_probe(args)
    print(json.dumps(res), flush=True)
    raise SystemExit(0 if 'error' not in res else 3)


if __name__ == '__main__':
    main(sys.argv[1:])
