# SPDX-License-Identifier: Apache-2.0
"""
Test-side ROS helpers: a probe node in the test process that talks to real node processes.

No mocks: the node under test is a separate process started from its installed
executable; this probe publishes inputs and listens over Fast DDS on loopback.
"""

import functools
import time

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from rclpy.executors import TimeoutObject
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import Imu

from conftest import executable, wait_for
from vibtx_ros.nodes.rclpy_helpers import RELIABLE_QOS, s_to_stamp


@functools.cache
def _paths(fields: tuple) -> tuple:
    """Split field paths (``'orientation.w'``, ``'orientation_covariance[0]'``) once."""
    out = []
    for path in fields:
        *parents, leaf = path.split('.')
        name, _, idx = leaf.partition('[')
        out.append((tuple(parents), name, int(idx.rstrip(']')) if idx else None))
    return tuple(out)


class Probe:
    """A node in the test process with publishers for the inputs and output listeners."""

    def __init__(self, name='probe', reliable=False, namespace=''):
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(name, context=self.context, namespace=namespace)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._timeout = TimeoutObject(0.0)   # the one every wait of this probe is given
        self.pubs = {}
        self._msgs = {}       # (topic, type, fields) -> the message send() reuses
        # reliable: a KEEP_LAST writer overwrites unacknowledged samples past its depth,
        # so a deep one, as ros2 bag play has, keeps every sample for a slow reader
        self.input_qos = (QoSProfile(depth=100000, reliability=ReliabilityPolicy.RELIABLE)
                          if reliable else qos_profile_sensor_data)
        self.seat = []        # (stamp_s, value)
        self.seat_x = []      # the same messages' linear_acceleration.x (the fore-aft)
        self.floor = []       # (stamp_s, value) of floor/accel_predicted
        self.diagnostics = []  # DiagnosticArray messages
        # A deep reader history: DDS keeps every prediction until Python takes it.
        deep = QoSProfile(depth=100000, reliability=ReliabilityPolicy.RELIABLE)
        self.node.create_subscription(Imu, 'seat/accel_predicted', self._on_seat, deep)
        self.node.create_subscription(Imu, 'floor/accel_predicted', self._on_floor, deep)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics,
                                      RELIABLE_QOS)
        self._taken = 0       # messages the listeners above took (spin_ready)

    def _on_diagnostics(self, msg):
        self._taken += 1
        self.diagnostics.append(msg)

    def _on_seat(self, msg):
        self._taken += 1
        st = msg.header.stamp
        self.seat.append((st.sec + 1e-9 * st.nanosec, msg.linear_acceleration.z))
        self.seat_x.append(msg.linear_acceleration.x)

    def _on_floor(self, msg):
        self._taken += 1
        st = msg.header.stamp
        self.floor.append((st.sec + 1e-9 * st.nanosec, msg.linear_acceleration.z))

    def publisher(self, topic, cls=Imu):
        key = (topic, cls)
        if key not in self.pubs:
            self.pubs[key] = self.node.create_publisher(cls, topic, self.input_qos)
        return self.pubs[key]

    def _spin_once(self, timeout_s: float) -> None:
        """
        Run one ready callback, waiting at most ``timeout_s`` for one.

        Always with the same timeout object, its value set for this call: rclpy's executor
        runs a wait's ready callbacks one per ``spin_once`` and keeps the others for the
        next call only if its arguments are the same. A float unlike the call before's
        (``spin``'s shrinking last wait; ``spin``, ``spin_ready`` and ``spin_until`` one
        after the other) made a new wait whose first ready callback ran: the predictions'
        (the first listener) while they queued up. The other listeners starved: 3
        /diagnostics taken in 15 s under a load of 7, the newest 24 s older than the node's,
        while an independent listener had every one within 18 ms
        (test_seat_predictor_health's wrong-type phases, 3 runs in 6 failed). Now every
        ready callback of a wait runs before the next wait.
        """
        self._timeout.timeout = max(0.0, timeout_s)
        self.executor.spin_once(timeout_sec=self._timeout)

    def spin(self, seconds=0.0):
        """
        Handle callbacks for ``seconds`` (at least one pass), as fast as they come.

        Each wait returns as soon as a callback is ready; with none, it wakes every 50 ms
        (never past ``seconds``). Waits of 0.5 ms kept 72 % of a core busy while idle
        (measured: 1.44 s CPU in 2 s idle), of 5 ms 12 % (0.25 s): CPU the node under test
        and the other xdist worker need. The ready callbacks of a wait all run before the
        next wait (:meth:`_spin_once`).
        """
        end = time.monotonic() + seconds
        while True:
            self._spin_once(min(0.05, end - time.monotonic()))
            if time.monotonic() >= end:
                break

    def spin_ready(self, max_s=0.02):
        """
        Take the predictions and diagnostics ready now, without waiting for more.

        For a sender behind its clock: one ``spin(0)`` takes one message, so a probe that
        sends faster than it takes falls ever further behind on what the node says.
        Stops at the first pass that took none of them, or after ``max_s`` seconds.
        """
        end = time.monotonic() + max_s
        while time.monotonic() < end:
            before = self._taken
            self._spin_once(0.0)
            if self._taken == before:
                break

    def spin_until(self, pred, timeout):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self._spin_once(0.02)
            if pred():
                return True
        return bool(pred())

    def wait_matched(self, topics, timeout=30.0):
        """Wait until every input publisher and the seat listener see the node."""
        pubs = [self.publisher(t, c) for t, c in topics]

        def ready():
            return (all(p.get_subscription_count() > 0 for p in pubs)
                    and self.node.count_publishers('seat/accel_predicted') > 0)
        return self.spin_until(ready, timeout)

    def send(self, topic, stamp_s, value, cls=Imu):
        """
        Publish one input sample (Imu: linear_acceleration.z; Wrench: force.z).

        A mapping ``{field path: value}`` sets those fields (``'orientation.w'``,
        ``'orientation_covariance[0]'``); the others keep the message defaults.
        """
        # one message object per topic, type and set of fields, reused: publish serializes
        # it at once, and each send sets the same fields (the others keep their defaults)
        fields = tuple(value) if isinstance(value, dict) else None
        msg = self._msgs.get((topic, cls, fields))
        if msg is None:
            msg = self._msgs[(topic, cls, fields)] = cls()
        s_to_stamp(stamp_s, msg.header.stamp)
        if isinstance(value, dict):
            for (parents, name, idx), v in zip(_paths(fields), value.values(), strict=True):
                obj = msg
                for part in parents:
                    obj = getattr(obj, part)
                if idx is None:
                    setattr(obj, name, float(v))
                else:
                    getattr(obj, name)[idx] = float(v)
        elif cls is Imu:
            msg.linear_acceleration.z = float(value)
        else:
            fz, fx, my = (value if np.ndim(value) else (value, 0.0, 0.0))
            msg.wrench.force.z, msg.wrench.force.x, msg.wrench.torque.y = fz, fx, my
        self.publisher(topic, cls).publish(msg)

    def stream(self, series, rate_msgs_per_s=4000.0):
        """
        Publish several topics interleaved in stamp order, paced, spinning between.

        ``series`` maps topic -> (cls, stamps, values).
        """
        events = []
        for topic, (cls, stamps, values) in series.items():
            for i, t in enumerate(stamps):
                events.append((t, topic, cls, values[i]))
        events.sort(key=lambda e: e[0])
        t0 = time.monotonic()
        for i, (t, topic, cls, v) in enumerate(events):
            self.send(topic, t, v, cls)
            if i % 50 == 49:
                lag = t0 + (i + 1) / rate_msgs_per_s - time.monotonic()
                self.spin(max(lag, 0.003))  # always drain what the node sent back

    def drain(self, quiet_s=2.0):
        """
        Spin until no prediction has arrived for ``quiet_s``: the node has sent them all.

        The test's own Python receiver may miss some under load (the node's count is in
        its diagnostics); every value heard carries its stamp.
        """
        last = -1
        while len(self.seat) != last:
            last = len(self.seat)
            self.spin(quiet_s)

    def diag_status(self, name_part):
        """Return the latest diagnostic status whose name contains ``name_part``."""
        for arr in reversed(self.diagnostics):
            for st in arr.status:
                if name_part in st.name:
                    return st
        return None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self):
        self.node.destroy_node()
        self.executor.shutdown()
        rclpy.try_shutdown(context=self.context)


def start_predictor(procs, *ros_args):
    """Start the installed seat_predictor executable with ``--ros-args`` ``ros_args``."""
    return procs.start([executable('seat_predictor'), '--ros-args', *ros_args])


__all__ = ['Probe', 'WrenchStamped', 'Imu', 'start_predictor', 'wait_for']
