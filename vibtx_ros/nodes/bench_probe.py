"""
bench_probe: load generator and meter for the node benchmark (one JSON line out).

Publishes stamped input messages on N topics (sensor-data QoS) at ``--rate``
Hz per topic, the messages of all topics sharing each stamp (synchronous
sensors), stamped on the lattice ``k / rate`` of the current wall clock
(epoch seconds) and sent when the wall clock reaches their stamp. It listens
to the node's output topics (reliable QoS) and prints one JSON line with what
it measured in the *window*: the stamps ``[warmup, warmup + duration)`` s
after the first one. Messages before the window let the node start its
stream, messages after it let the window's outputs leave.

Measured:

* ``outputs``: per output topic, the distinct lattice indices ``round(stamp *
  rate)`` inside the window that arrived; ``expected`` is the window's
  lattice size, so ``fraction = outputs / expected`` is 1.0 for a lossless node
  whose outputs are one per stamp (the echo node, and the seat_predictor with
  ``sample_rate = rate``);
* ``latency_*``: receive wall time minus output stamp, s (median, p99, max),
  over the window's outputs;
* ``cpu_s``: user + system CPU of ``--cpu-pid`` (all its threads, from
  ``/proc/<pid>/stat``) while the window's inputs were sent;
* ``received``: the seat_predictor's own per-input ``received`` counters from
  ``/diagnostics`` after the run (``--diag``), against ``sent``;
* ``send_lag_*``: how late the probe published against the stamps, s (a
  probe that cannot keep up invalidates the run: ``probe_ok`` false);
* ``samples``: up to ``--samples`` (stamp, ``linear_acceleration.z``) pairs of
  the first output topic's window outputs, evenly spaced, and ``first_stamp``,
  the first output stamp the probe heard, so a caller can check values.

The probe itself is cheap on purpose: inputs are published as pre-serialized
CDR bytes with the stamp patched in, outputs are taken as raw bytes and only
their stamp (CDR offset 4, int32 sec + uint32 nanosec) and, for the samples,
one float64 are decoded; its listener runs an ``EventsExecutor`` in a thread.

Run as ``python -m vibtx_ros.nodes.bench_probe --input front_wheel/accel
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

import numpy as np
import rclpy
from rclpy.experimental import EventsExecutor
from rclpy.serialization import serialize_message
from rclpy.task import Future

from vibtx_ros.nodes.common import RELIABLE_QOS, SENSOR_QOS, message_class

__all__ = ['main', 'parse_topic', 'proc_cpu_s', 'run_probe']

IMU = 'sensor_msgs/msg/Imu'
CLK_TCK = os.sysconf('SC_CLK_TCK')
_STAMP = struct.Struct('<iI')
_F64 = struct.Struct('<d')
_U32 = struct.Struct('<I')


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


def _set_field(msg, field: str, value: float) -> bool:
    parts = field.split('.')
    obj = msg
    for p in parts[:-1]:
        if not hasattr(obj, p):
            return False
        obj = getattr(obj, p)
    if not hasattr(obj, parts[-1]):
        return False
    setattr(obj, parts[-1], float(value))
    return True


def _template(msg_type: str, values: dict[str, float]) -> bytearray:
    """Serialize a ``msg_type`` message with ``values`` set where the type has them."""
    msg = message_class(msg_type)()
    msg.header.frame_id = 'bench'
    for field, value in values.items():
        _set_field(msg, field, value)
    return bytearray(serialize_message(msg))


def _f64_leaf(msg_type: str, field: str) -> int | None:
    """
    Return the index of a float64 field among those after the header of a message type.

    Valid for header + float64-only types (``Imu``, ``WrenchStamped``): in CDR
    their k-th float64 sits at ``4 + ((12 + L + 7) & ~7) + 8 k`` with ``L`` the
    frame_id length (uint32 at byte 12) (see :mod:`vibtx_ros.bagio`).
    """
    probe = message_class(msg_type)()
    probe.header.frame_id = 'bench'
    marker = -1.2345678901234567e-123
    if not _set_field(probe, field, marker):
        return None
    raw = serialize_message(probe)
    pos = raw.find(_F64.pack(marker))
    if pos < 0:
        return None
    return (pos - _base(raw)) // 8


def _base(raw: bytes) -> int:
    """Byte offset of the first float64 after the header in a CDR message."""
    (n,) = _U32.unpack_from(raw, 12)
    return 4 + ((12 + n + 7) & ~7)


class _Listener:
    """Raw subscriptions that record (stamp ns, receive wall time) per output message."""

    def __init__(self, node, outputs, sample_field: str):
        self.stamps = {t: [] for t, _ in outputs}
        self.recv = {t: [] for t, _ in outputs}
        self.values: list[float] = []
        self.subs = []
        self.first_ns: int | None = None
        for k, (topic, msg_type) in enumerate(outputs):
            off = _f64_leaf(msg_type, sample_field) if k == 0 else None
            self.subs.append(node.create_subscription(
                message_class(msg_type), topic, self._callback(topic, off), RELIABLE_QOS,
                raw=True))

    def _callback(self, topic, leaf):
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
            if leaf is not None:
                add_value(_F64.unpack_from(raw, _base(raw) + 8 * leaf)[0])
        return cb


class _Diagnostics:
    """Latest ``received`` counter per seat_predictor input, from /diagnostics."""

    def __init__(self, node, prefix: str):
        from diagnostic_msgs.msg import DiagnosticArray
        self.prefix = prefix
        self.received: dict[str, int] = {}
        self.n_msgs = 0
        self.sub = node.create_subscription(DiagnosticArray, '/diagnostics', self._cb,
                                            RELIABLE_QOS)

    def _cb(self, arr):
        self.n_msgs += 1
        for st in arr.status:
            if st.name.startswith(self.prefix):
                for kv in st.values:
                    if kv.key == 'received':
                        self.received[st.name[len(self.prefix):]] = int(kv.value)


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
        The measurements.
    """
    inputs = [parse_topic(s) for s in args.input]
    outputs = [parse_topic(s) for s in args.output]
    values = {}
    for spec in args.set:
        field, _, v = spec.partition('=')
        values[field] = float(v)
    rate = float(args.rate)
    rclpy.init(args=['--ros-args', '--disable-external-lib-logs'])
    node = rclpy.create_node(f'bench_probe_{os.getpid()}')
    executor = EventsExecutor()
    executor.add_node(node)
    pubs = [node.create_publisher(message_class(t), topic, SENSOR_QOS)
            for topic, t in inputs]
    bufs = [_template(t, values) for _, t in inputs]
    listener = _Listener(node, outputs, args.sample_field)
    diag = _Diagnostics(node, args.diag) if args.diag else None
    stop = Future()
    spinner = threading.Thread(target=_spin, args=(executor, stop), daemon=True)
    spinner.start()
    result: dict = {'rate_hz': rate, 'n_inputs': len(inputs),
                    'inputs': [t for t, _ in inputs], 'outputs_topics': [t for t, _ in outputs]}
    try:
        if not _wait_matched(pubs, listener, args.match_timeout):
            result['error'] = (f'no match within {args.match_timeout} s: inputs '
                               f'{[p.get_subscription_count() for p in pubs]} subscribers, '
                               f'outputs {[s.get_publisher_count() for s in listener.subs]} '
                               'publishers')
            return result
        time.sleep(args.settle)
        result.update(_publish(pubs, bufs, listener, diag, rate, args))
    finally:
        stop.set_result(True)
        spinner.join(timeout=2.0)
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return result


def _publish(pubs, bufs, listener, diag, rate, args) -> dict:
    n_warm = int(round(args.warmup * rate))
    n_win = int(round(args.duration * rate))
    n_tail = int(round(args.tail * rate))
    n_total = n_warm + n_win + n_tail
    k0 = math.ceil((time.time() + 0.05) * rate)  # first lattice index, just ahead of now
    ka, kb = k0 + n_warm, k0 + n_warm + n_win
    pack = _STAMP.pack_into
    pairs = list(zip(pubs, bufs, strict=True))
    lags = np.zeros(n_total)
    cpu_a = cpu_b = math.nan
    wall_a = wall_b = math.nan
    sleep, now = time.sleep, time.time
    for i in range(n_total):
        k = k0 + i
        stamp = k / rate
        if i == n_warm:
            cpu_a, wall_a = proc_cpu_s(args.cpu_pid) if args.cpu_pid else math.nan, now()
        elif i == n_warm + n_win:
            cpu_b, wall_b = proc_cpu_s(args.cpu_pid) if args.cpu_pid else math.nan, now()
        wait = stamp - now()
        if wait > 0:
            sleep(wait)
        ns = int(round(k * 1e9 / rate)) if rate != int(rate) else k * 1_000_000_000 // int(rate)
        sec, nsec = divmod(ns, 1_000_000_000)
        for pub, buf in pairs:
            pack(buf, 4, sec, nsec)
            pub.publish(bytes(buf))
        lags[i] = now() - stamp
    t_end = now()
    # Let the window's outputs (and a final diagnostics message) arrive.
    expected_last = kb - 1
    deadline = t_end + args.drain
    while now() < deadline:
        done = all(st and int(round(st[-1] * 1e-9 * rate)) >= expected_last
                   for st in listener.stamps.values())
        if done and diag is None:
            break
        sleep(0.02)
    if diag is not None:
        seen = diag.n_msgs
        end = now() + args.drain
        while diag.n_msgs < seen + 1 and now() < end:
            sleep(0.02)
    out: dict = {'expected': n_win, 'sent_per_input': n_total, 'window_stamps': [
        ka / rate, kb / rate], 'warmup_s': args.warmup, 'duration_s': args.duration}
    counts, lat_all = {}, []
    for topic, stamps in listener.stamps.items():
        st = np.asarray(list(stamps), dtype=np.int64)
        rc = np.asarray(list(listener.recv[topic]), dtype=float)
        idx = np.rint(st * 1e-9 * rate).astype(np.int64)
        inwin = (idx >= ka) & (idx < kb)
        counts[topic] = int(np.unique(idx[inwin]).size)
        out.setdefault('duplicates', {})[topic] = int(inwin.sum() - counts[topic])
        lat_all.append(rc[inwin] - st[inwin] * 1e-9)
        if listener.first_ns is None and st.size:
            listener.first_ns = int(st[0])
    lat = np.concatenate(lat_all) if lat_all else np.zeros(0)
    out['outputs'] = counts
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
    # A probe that falls behind by more than 5 % of the window sends bursts, not a rate.
    out['probe_ok'] = bool(out['send_lag_p99_s'] < max(0.05 * args.duration, 10.0 / rate))
    out['probe_cpu_s'] = float(sum(os.times()[:2]))
    if diag is not None:
        out['received'] = dict(diag.received)
    first = listener.stamps[next(iter(listener.stamps))] if listener.stamps else []
    out['first_stamp'] = first[0] * 1e-9 if first else None
    if args.samples and listener.values:
        st0 = np.asarray(list(first), dtype=np.int64)
        vals = np.asarray(list(listener.values), dtype=float)[:st0.size]
        idx = np.rint(st0 * 1e-9 * rate).astype(np.int64)
        sel = np.flatnonzero((idx >= ka) & (idx < kb))
        if sel.size:
            pick = sel[np.unique(np.linspace(0, sel.size - 1, args.samples).astype(int))]
            out['samples'] = [[float(st0[j] * 1e-9), float(vals[j])] for j in pick]
    return out


def build_parser() -> argparse.ArgumentParser:
    """Return the command-line parser."""
    p = argparse.ArgumentParser(prog='python -m vibtx_ros.nodes.bench_probe',
                                description=__doc__.split('\n\n')[0])
    p.add_argument('--input', action='append', default=[], metavar='TOPIC[=TYPE]',
                   help='input topic to publish (repeat); type sensor_msgs/msg/Imu by default')
    p.add_argument('--output', action='append', default=[], metavar='TOPIC[=TYPE]',
                   help='output topic to count (repeat)')
    p.add_argument('--rate', type=float, required=True, help='per-input rate, Hz')
    p.add_argument('--duration', type=float, default=2.0, help='measurement window, s')
    p.add_argument('--warmup', type=float, default=1.0, help='inputs before the window, s')
    p.add_argument('--tail', type=float, default=0.5, help='inputs after the window, s')
    p.add_argument('--drain', type=float, default=2.0,
                   help='longest wait for outputs/diagnostics after the inputs, s')
    p.add_argument('--settle', type=float, default=0.3, help='pause after matching, s')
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
