# SPDX-License-Identifier: Apache-2.0
"""
A QoS mismatch says what it is, not "silent" (issue 28).

A seat_predictor with ``input_qos:=reliable`` and a best-effort publisher on its front
wheel (as a bag recorded from a best-effort driver replays): that input's status names
the publisher, its BEST_EFFORT offer and the fix; the node's log has the WARN of the
``incompatible_qos`` event. A subscriber that requests TRANSIENT_LOCAL from our volatile
prediction is named in the stream status. Truth: the DDS matching rules (a reliable
reader does not match a best-effort writer; a transient-local reader does not match a
volatile writer), which the graph reports, independent of our wording.
"""

import pytest
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

from conftest import executable, wait_for
from rosutil import Imu, Probe

pytestmark = pytest.mark.ros


def test_incompatible_qos_is_named_on_the_input_and_the_output(procs, tmp_path):
    log = tmp_path / 'node.log'
    probe = Probe('qos_probe')
    try:
        with open(log, 'w') as fh:
            p = procs.start([executable('seat_predictor'), '--ros-args', '-r', '__ns:=/q',
                             '-p', 'model_config:=tractor.yaml', '-p', 'fs:=200.0',
                             '-p', 'input_qos:=reliable', '-p', 'diagnostics_period:=0.25'],
                            stdout=fh)
        probe.node.create_publisher(Imu, '/q/front_wheel/accel', qos_profile_sensor_data)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        probe.node.create_subscription(Imu, '/q/seat/accel_predicted', lambda m: None, latched)

        def named(part, words):
            for arr in reversed(probe.diagnostics[-20:]):
                for st in arr.status:
                    if st.name.startswith('/q/seat_predictor: ' + part):
                        return all(w in st.message for w in words)
            return False
        front = ('incompatible QoS', '/qos_probe', 'offers BEST_EFFORT',
                 'input_qos is reliable', 'input_qos:=sensor_data')
        assert probe.spin_until(lambda: named('input front_wheel', front), 60), \
            [st.message for arr in probe.diagnostics[-3:] for st in arr.status]
        st = next(s for s in probe.diagnostics[-1].status if 'input front_wheel' in s.name)
        assert st.level == st.ERROR            # it receives nothing: an ERROR, with the why
        assert probe.spin_until(lambda: named('stream', ('subscription /qos_probe',
                                                         'requests TRANSIENT_LOCAL')), 10)
        assert wait_for(lambda: 'incompatible QoS (reliability)' in log.read_text()
                        and 'incompatible QoS (durability)' in log.read_text(), 10), \
            log.read_text()
        assert p.poll() is None
    finally:
        probe.close()
