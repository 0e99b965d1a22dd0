# SPDX-License-Identifier: Apache-2.0
"""
``vibtx echo``: what a node publishes, printed without ros2cli (issue 24).

The installed ``vibtx`` runs as a process; a probe publishes known messages: an Imu
stream (reliable, volatile) and a latched DiagnosticArray (transient local, published
once before ``vibtx echo`` starts: only a transient-local subscription receives it).
Truth: the values the probe sent.
"""

import subprocess
import sys
import threading
import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from conftest import executable
from rosutil import Imu, Probe

pytestmark = pytest.mark.ros


def test_echo_prints_fields_and_latched_messages(procs):
    probe = Probe('echo_probe')
    stop = threading.Event()
    sent = []
    try:
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        summary = probe.node.create_publisher(DiagnosticArray, '/e/summary', latched)
        summary.publish(DiagnosticArray(status=[DiagnosticStatus(
            name='/e/analyzer: summary', hardware_id='live', message='3 flagged bands',
            values=[KeyValue(key='a8', value='0.4277')])]))
        imu = probe.node.create_publisher(Imu, '/e/seat/accel_predicted',
                                          QoSProfile(depth=100,
                                                     reliability=ReliabilityPolicy.RELIABLE))

        def publish():
            k = 0
            while not stop.is_set():
                msg = Imu()
                msg.linear_acceleration.z = 0.1 * k + 1e-17   # repr round-trips exactly
                sent.append(msg.linear_acceleration.z)
                imu.publish(msg)
                k += 1
                time.sleep(0.02)
        th = threading.Thread(target=publish, daemon=True)
        th.start()
        vibtx = executable('vibtx')
        # the three runs start at once (each is an interpreter start: fast on 2 cores)
        a = procs.start([vibtx, 'echo', 'e/seat/accel_predicted', '--count', '3',
                         '--field', 'linear_acceleration.z'], stderr=subprocess.PIPE)
        b = procs.start([vibtx, 'echo', '/e/summary', '--count', '1'], stderr=subprocess.PIPE)
        c = procs.start([vibtx, 'echo', '/e/seat/accel_predicted', '--field', 'nope'],
                        stderr=subprocess.PIPE)
        done = {}

        def communicate(name, proc):
            done[name] = proc.communicate(timeout=60)
        waits = [threading.Thread(target=communicate, args=x, daemon=True)
                 for x in (('a', a), ('b', b), ('c', c))]
        for w in waits:
            w.start()
        end = time.monotonic() + 90
        while any(w.is_alive() for w in waits) and time.monotonic() < end:
            probe.spin(0.1)
        for w in waits:
            w.join(timeout=5)
        out, err = done['a']
        assert a.returncode == 0, (out, err)
        values = [float(v) for v in out.split()]
        assert len(values) == 3 and all(v in sent for v in values), (values, sent[:5])
        assert '[sensor_msgs/msg/Imu]' in err and 'reliable volatile' in err, err
        out, err = done['b']
        assert b.returncode == 0, (out, err)
        assert 'name: /e/analyzer: summary' in out and 'key: a8' in out, out
        assert "value: '0.4277'" in out or 'value: 0.4277' in out, out
        assert 'transient_local' in err, err
        out, err = done['c']
        assert c.returncode == 2 and "has no field 'nope'" in err and 'Traceback' not in err
    finally:
        stop.set()
        probe.close()


def test_echo_without_a_publisher_says_so():
    r = subprocess.run([executable('vibtx'), 'echo', '/nobody/here', '--wait-s', '0.5'],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2, r
    assert 'no publisher on /nobody/here within --wait-s=0.5 s' in r.stderr
    assert 'Traceback' not in r.stderr
    assert sys.executable  # the venv's python runs the installed script
