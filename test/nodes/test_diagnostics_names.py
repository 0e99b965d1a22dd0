# SPDX-License-Identifier: Apache-2.0
"""
Diagnostics an aggregator can use, from many vehicles on one domain (issue 28, issue 24).

Two seat_predictors in the namespaces ``/veh1`` and ``/veh2`` (real processes, one
domain; ``/veh2``'s front wheel remapped to a sensor topic): their statuses must not
collide (names from the node's fully qualified name and the input's resolved topic),
``hardware_id`` is the resolved topic, an input not heard yet is STALE (never ERROR in
the first seconds), the log says "waiting for the first message" (INFO) and, when every
input stops together, "inputs stopped" (INFO), never an ERROR; values are never the text
``nan`` / ``-inf``. The shipped aggregator config groups both by our prefixes.
"""

import re
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticStatus

from rosutil import Imu, Probe, start_predictor

pytestmark = pytest.mark.ros

REPO = Path(__file__).resolve().parents[2]
FS = 200.0
COMMON = ['-p', 'model_config:=tractor.yaml', '-p', f'fs:={FS}',
          '-p', 'diagnostics_period:=0.25', '-p', 'startup_grace_s:=3.0']
VEH2_FRONT = '/sensors/veh2/fw_imu'


@pytest.fixture(scope='module')
def fleet():
    """Two namespaced predictors and a probe; stopped after the module."""
    from conftest import ProcessGroup
    group = ProcessGroup()
    probe = Probe('fleet_probe')
    try:
        t0 = time.monotonic()
        p1 = start_predictor(group, *COMMON, '-r', '__ns:=/veh1')
        p2 = start_predictor(group, *COMMON, '-r', '__ns:=/veh2',
                             '-r', f'front_wheel/accel:={VEH2_FRONT}')
        yield probe, group, (p1, p2), t0
    finally:
        probe.close()
        group.close()


def _names(probe, since=0):
    return {st.name: st for arr in probe.diagnostics[since:] for st in arr.status}


def test_names_ids_and_stale_before_the_first_input(fleet):
    probe, group, (p1, p2), t0 = fleet
    want = {
        '/veh1/seat_predictor: input front_wheel (/veh1/front_wheel/accel)':
            '/veh1/front_wheel/accel',
        '/veh1/seat_predictor: input rear_wheel (/veh1/rear_wheel/accel)':
            '/veh1/rear_wheel/accel',
        f'/veh2/seat_predictor: input front_wheel ({VEH2_FRONT})': VEH2_FRONT,
        '/veh2/seat_predictor: input rear_wheel (/veh2/rear_wheel/accel)':
            '/veh2/rear_wheel/accel',
        '/veh1/seat_predictor: stream': '/veh1/seat/accel_predicted',
        '/veh2/seat_predictor: stream': '/veh2/seat/accel_predicted',
        '/veh1/seat_predictor: ISO 2631-1 exposure (predicted seat)':
            '/veh1/seat/accel_predicted',
        '/veh2/seat_predictor: ISO 2631-1 exposure (predicted seat)':
            '/veh2/seat/accel_predicted',
    }
    assert probe.spin_until(lambda: set(want) <= set(_names(probe)), 60), \
        sorted(_names(probe))
    seen = _names(probe)
    assert {n: seen[n].hardware_id for n in want} == want
    # before any input: every input STALE, waiting; nothing is an ERROR
    for n in want:
        if ': input ' in n:
            assert seen[n].level == DiagnosticStatus.STALE, (n, seen[n].message)
            assert 'waiting for the first message on' in seen[n].message, seen[n].message
    levels = [st.level for arr in probe.diagnostics for st in arr.status]
    assert DiagnosticStatus.ERROR not in levels
    for arr in probe.diagnostics:
        for st in arr.status:
            for kv in st.values:
                assert not re.fullmatch(r'-?(nan|inf)', kv.value.strip(), re.I), (st.name, kv)
    newest = {kv.key: kv.value for kv in seen[next(iter(want))].values}['newest_stamp']
    assert newest.startswith('n/a ('), newest


def test_normal_start_no_error_then_inputs_stopped_is_info(fleet):
    probe, group, (p1, p2), t0 = fleet
    # the /veh1 wheels start one after the other (a driver up 0.5 s late): no ERROR
    pubs = {'front': probe.node.create_publisher(Imu, '/veh1/front_wheel/accel',
                                                 probe.input_qos),
            'rear': probe.node.create_publisher(Imu, '/veh1/rear_wheel/accel',
                                                probe.input_qos)}
    assert probe.spin_until(lambda: all(p.get_subscription_count() for p in pubs.values()),
                            30)
    since = len(probe.diagnostics)
    t = 10.0
    start = time.monotonic()
    for k in range(int(2.5 * FS)):
        msg = Imu()
        msg.header.stamp.sec, msg.header.stamp.nanosec = int(t), int(round((t % 1) * 1e9))
        msg.header.frame_id = 'veh1_front_wheel_imu'
        msg.linear_acceleration.z = float(np.sin(2 * np.pi * 1.3 * t))
        pubs['front'].publish(msg)
        if k >= 0.5 * FS:
            msg.header.frame_id = 'veh1_rear_wheel_imu'
            pubs['rear'].publish(msg)
        t += 1 / FS
        if k % 20 == 19:
            probe.spin(max(0.0, start + (k + 1) / FS - time.monotonic()))
    # then both stop together (the end of a bag): STALE "inputs stopped", not ERROR
    name = '/veh1/seat_predictor: input rear_wheel (/veh1/rear_wheel/accel)'

    def stopped():
        st = _names(probe, since).get(name)
        return st is not None and st.level == DiagnosticStatus.STALE and \
            st.message.startswith('inputs stopped')
    assert probe.spin_until(stopped, 10), _names(probe, since).get(name)
    veh1 = [(st.name, st.level, st.message) for arr in probe.diagnostics[since:]
            for st in arr.status if st.name.startswith('/veh1/')]
    assert not [s for s in veh1 if s[1] == DiagnosticStatus.ERROR], \
        [s for s in veh1 if s[1] == DiagnosticStatus.ERROR][:3]
    frame = {kv.key: kv.value for kv in _names(probe, since)[name].values}['frame_id']
    assert frame == 'veh1_rear_wheel_imu'
    assert p1.poll() is None
    out = group.stop(p1)
    lines = out.splitlines()
    assert not [ln for ln in lines if '[ERROR]' in ln], out
    assert any('[INFO]' in ln and 'waiting for the first message on /veh1/front_wheel/accel'
               in ln for ln in lines), out
    assert any('[INFO]' in ln and 'inputs stopped' in ln for ln in lines), out
    assert not any('while inputs arrive' in ln for ln in lines), out


def test_aggregator_config_groups_by_our_prefixes():
    """config/diagnostic_aggregator.yaml: every status of both vehicles in one group."""
    doc = yaml.safe_load((REPO / 'config' / 'diagnostic_aggregator.yaml').read_text())
    params = doc['/**/analyzers']['ros__parameters']   # the aggregator node's name
    groups = {k: v for k, v in params.items() if isinstance(v, dict)}
    names = ['/veh1/seat_predictor: stream', f'/veh2/seat_predictor: input front_wheel '
             f'({VEH2_FRONT})', '/seat_predictor: ISO 2631-1 exposure (predicted seat)']

    def group_of(name):
        hits = [k for k, g in groups.items()
                if any(c in name for c in g.get('contains', []))
                or any(name.startswith(s) for s in g.get('startswith', []))]
        return hits
    assert [len(group_of(n)) for n in names] == [1, 1, 1]
    assert group_of(names[0]) == group_of(names[1]) == group_of(names[2])
    assert not group_of('/veh1/some_driver: imu')
    for g in groups.values():
        assert g['type'] == 'diagnostic_aggregator/GenericAnalyzer'
