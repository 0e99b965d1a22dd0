# SPDX-License-Identifier: Apache-2.0
"""
The lifecycle seat_predictor, driven by a small lifecycle client (issue 28).

The installed ``seat_predictor_lifecycle`` process; this test is the manager: it calls
``lifecycle_msgs/srv/ChangeState`` and ``GetState`` as Nav2's lifecycle manager does.
configure -> activate -> deactivate -> cleanup, with wheel inputs published all along:
predictions come only while active (none before activate, none after deactivate), the
states are the ones ``lifecycle_msgs/msg/State`` defines, and a bad model fails
configure without ending the node. The plain ``seat_predictor`` (``ros2 run`` without a
manager) is covered by every other node test.
"""

import time

import numpy as np
import pytest
from lifecycle_msgs.msg import State, Transition
from lifecycle_msgs.srv import ChangeState, GetState
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters

from conftest import executable
from rosutil import Imu, Probe

pytestmark = pytest.mark.ros

FS = 200.0
NODE = '/lc/seat_predictor'


class Manager:
    """The lifecycle client: ChangeState / GetState on the node's services."""

    def __init__(self, probe):
        self.probe = probe
        self.change = probe.node.create_client(ChangeState, f'{NODE}/change_state')
        self.get = probe.node.create_client(GetState, f'{NODE}/get_state')
        assert self.change.wait_for_service(timeout_sec=60)
        assert self.get.wait_for_service(timeout_sec=60)

    def _call(self, cli, req, timeout=60.0):
        fut = cli.call_async(req)
        assert self.probe.spin_until(fut.done, timeout), 'no answer'
        return fut.result()

    def state(self) -> int:
        return self._call(self.get, GetState.Request()).current_state.id

    def transition(self, tid: int) -> bool:
        return self._call(self.change, ChangeState.Request(
            transition=Transition(id=tid))).success


def _feed(probe, t0, seconds):
    """Publish both wheels at FS, in real time; return the next stamp."""
    t = t0 + np.arange(int(seconds * FS)) / FS
    start = time.monotonic()
    for k, tk in enumerate(t):
        for topic in ('/lc/front_wheel/accel', '/lc/rear_wheel/accel'):
            probe.send(topic, float(tk), float(np.sin(2 * np.pi * 1.5 * tk)))
        if k % 10 == 9:
            probe.spin(max(0.0, start + (k + 1) / FS - time.monotonic()))
    return float(t[-1]) + 1 / FS


def _set_model(probe, value):
    cli = probe.node.create_client(SetParameters, f'{NODE}/set_parameters')
    assert cli.wait_for_service(timeout_sec=30)
    pv = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value)
    fut = cli.call_async(SetParameters.Request(
        parameters=[Parameter(name='model_config', value=pv)]))
    assert probe.spin_until(fut.done, 30)
    return fut.result().results[0].successful


@pytest.mark.slow(reason='a lifecycle node process through every transition')
def test_configure_activate_deactivate_cleanup(procs):
    probe = Probe('lifecycle_manager')
    seat = []
    probe.node.create_subscription(Imu, '/lc/seat/accel_predicted', seat.append, 1000)
    try:
        p = procs.start([executable('seat_predictor_lifecycle'), '--ros-args',
                         '-r', '__ns:=/lc', '-p', 'model_config:=no_such_model.yaml',
                         '-p', f'fs:={FS}', '-p', 'diagnostics_period:=0.25'])
        m = Manager(probe)
        assert m.state() == State.PRIMARY_STATE_UNCONFIGURED
        # a model that does not exist: configure fails, the node stays up, unconfigured
        assert not m.transition(Transition.TRANSITION_CONFIGURE)
        assert m.state() == State.PRIMARY_STATE_UNCONFIGURED and p.poll() is None
        assert _set_model(probe, 'tractor.yaml')
        assert m.transition(Transition.TRANSITION_CONFIGURE)
        assert m.state() == State.PRIMARY_STATE_INACTIVE
        # inactive: no subscription, so inputs are not even heard
        assert probe.node.count_subscribers('/lc/front_wheel/accel') == 0
        t = _feed(probe, 1.0, 0.5)
        probe.spin(0.3)
        assert seat == []

        assert m.transition(Transition.TRANSITION_ACTIVATE)
        assert m.state() == State.PRIMARY_STATE_ACTIVE
        assert probe.spin_until(
            lambda: probe.node.count_subscribers('/lc/front_wheel/accel') == 1, 20)
        probe.spin(0.5)      # the best-effort subscription matches from both sides
        t = _feed(probe, t, 1.0)   # 200 samples per wheel
        assert probe.spin_until(lambda: len(seat) > 100, 10), len(seat)

        assert m.transition(Transition.TRANSITION_DEACTIVATE)
        assert m.state() == State.PRIMARY_STATE_INACTIVE
        probe.spin(0.5)
        n = len(seat)
        t = _feed(probe, t, 0.5)
        probe.spin(0.5)
        assert len(seat) == n, 'published while inactive'
        assert probe.node.count_subscribers('/lc/front_wheel/accel') == 0

        assert m.transition(Transition.TRANSITION_CLEANUP), procs.stop(p)[-3000:]
        assert m.state() == State.PRIMARY_STATE_UNCONFIGURED
        assert probe.spin_until(
            lambda: probe.node.count_publishers('/lc/seat/accel_predicted') == 0, 10)
        # and around again: configure + activate on the cleaned-up node predicts again
        assert m.transition(Transition.TRANSITION_CONFIGURE)
        assert m.transition(Transition.TRANSITION_ACTIVATE)
        probe.spin(0.8)
        t = _feed(probe, t + 5.0, 1.0)
        assert probe.spin_until(lambda: len(seat) > n + 50, 10), (len(seat), n)
        assert p.poll() is None
        out = procs.stop(p)
        assert 'Traceback' not in out, out
        assert 'configure failed: ' in out and 'no_such_model' in out, out
    finally:
        probe.close()
