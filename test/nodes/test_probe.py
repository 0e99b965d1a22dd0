# SPDX-License-Identifier: Apache-2.0
"""
The test probe itself: every listener is heard, however many messages another has queued.

Two probes in this process, each its own participant, over Fast DDS on loopback; no node
process. Was: with predictions queued up, the probe's /diagnostics listener starved for
15 s and more (test_seat_predictor_health under a load of 7, 3 runs in 6).
"""

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.duration import Duration

from rosutil import Probe
from vibtx_ros.nodes.rclpy_helpers import RELIABLE_QOS

pytestmark = pytest.mark.ros


def test_queued_predictions_do_not_starve_the_diagnostics_listener():
    """A status sent after 2000 predictions is taken among the first of them, not after all."""
    n = 2000
    with Probe() as probe, Probe('sender', reliable=True) as sender:
        seat = sender.publisher('seat/accel_predicted')
        diag = sender.node.create_publisher(DiagnosticArray, '/diagnostics', RELIABLE_QOS)
        assert probe.spin_until(lambda: seat.get_subscription_count() > 1
                                and diag.get_subscription_count() > 1, 20)
        for i in range(n):
            sender.send('seat/accel_predicted', 1.0 + i / 200.0, 0.0)
        diag.publish(DiagnosticArray())
        # every message is in the probe's reader queues before it takes any
        assert seat.wait_for_all_acked(Duration(seconds=20))
        assert diag.wait_for_all_acked(Duration(seconds=20))
        # short spins, as a probe's between its sends (test_seat_predictor_health._play)
        while not probe.diagnostics and len(probe.seat) < n:
            probe.spin(0.002)
        # one wait's ready callbacks all run: the status comes second (was: after all n)
        assert probe.diagnostics, len(probe.seat)
        assert len(probe.seat) < 10, len(probe.seat)
