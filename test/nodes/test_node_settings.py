# SPDX-License-Identifier: Apache-2.0
"""
Both nodes declare exactly their settings tables: names, types, defaults, descriptions, ranges.

Real processes (the installed executables): the parameters are listed and described over
the ROS parameter services and compared with :data:`vibtx_ros.engine.predictor.NODE_SETTINGS`
and :data:`vibtx_ros.analysis.live.NODE_SETTINGS`; a parameter's name before issue 12 is taken
for it, and a read-only one refuses a change. The same processes (and a lifecycle
seat_predictor in ``/lc2``) serve the SROS2 policy's check of every endpoint they create
(test_sros2_policy.py checks the policy file itself).
"""

import fnmatch

import time

import pytest
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import DescribeParameters, GetParameters, ListParameters, SetParameters

from conftest import ProcessGroup, executable, wait_for
from rosutil import Probe
from test_sros2_policy import _allowed, _profiles, _relative
from vibtx_ros.analysis import live as analyzer
from vibtx_ros.engine import predictor

pytestmark = pytest.mark.ros

TYPES = {float: ParameterType.PARAMETER_DOUBLE, int: ParameterType.PARAMETER_INTEGER,
         str: ParameterType.PARAMETER_STRING, bool: ParameterType.PARAMETER_BOOL}
FIELD = {float: 'double_value', int: 'integer_value', str: 'string_value', bool: 'bool_value'}
NODES = {
    # node -> (table, -p arguments: names before issue 12 where the table has aliases)
    'seat_predictor': (predictor.NODE_SETTINGS,
                       ['model_config:=tractor.yaml', 'sample_rate:=250.0', 'max_gap:=0.07']),
    'transmissibility_analyzer': (analyzer.NODE_SETTINGS,
                                  ['model_config:=tractor.yaml', 'window:=30.0']),
}
GIVEN = {'seat_predictor': {'model_config': 'tractor.yaml', 'fs': 250.0, 'max_gap_s': 0.07},
         'transmissibility_analyzer': {'model_config': 'tractor.yaml', 'window_s': 30.0}}


def _call(probe, node, srv, name, request, timeout=60.0):
    cli = probe.node.create_client(srv, f'/{node}/{name}')
    assert cli.wait_for_service(timeout_sec=timeout), f'/{node}/{name} not up'
    # the service is discovered when the node is built, but answered only once it spins
    # (after its start-up work: the model, the IRs), which takes long on a loaded machine;
    # a request sent before the server has matched the client's response reader is
    # answered into the void (a DDS discovery race), so an unanswered request is sent
    # again (idempotent here: reads, and a set that a read-only parameter refuses)
    deadline = time.monotonic() + timeout
    while True:
        fut = cli.call_async(request)
        if probe.spin_until(fut.done, min(10.0, max(0.1, deadline - time.monotonic()))):
            return fut.result()
        cli.remove_pending_request(fut)
        assert time.monotonic() < deadline, f'/{node}/{name}: no answer in {timeout} s'


@pytest.fixture(scope='module')
def nodes(tmp_path_factory):
    """
    Both nodes (their names before issue 12 given) and a lifecycle seat_predictor in /lc2.

    Started once for the module: the declarations and the SROS2 endpoints are read from
    the same running processes, which no test changes (a read-only parameter's refusal).
    """
    tmp = tmp_path_factory.mktemp('nodes')
    group = ProcessGroup()
    probe = Probe('settings_probe')
    logs = {}
    try:
        for node, (_, args) in NODES.items():
            ros = [a for arg in args for a in ('-p', arg)]
            logs[node] = tmp / f'{node}.log'
            with open(logs[node], 'w') as fh:   # a file: read while the node runs
                group.start([executable(node), '--ros-args', *ros], stdout=fh)
        group.start([executable('seat_predictor_lifecycle'), '--ros-args', '-r', '__ns:=/lc2',
                     '-p', 'model_config:=tractor.yaml'])
        yield probe, logs
    finally:
        probe.close()
        group.close()


def test_declarations_are_the_tables(nodes):
    probe, logs = nodes
    for node, (table, _) in NODES.items():
        listed = _call(probe, node, ListParameters, 'list_parameters',
                       ListParameters.Request()).result.names
        assert sorted(set(listed) - {'use_sim_time', 'start_type_description_service'}) \
            == sorted(table.names), node
        desc = _call(probe, node, DescribeParameters, 'describe_parameters',
                     DescribeParameters.Request(names=table.names)).descriptors
        vals = _call(probe, node, GetParameters, 'get_parameters',
                     GetParameters.Request(names=table.names)).values
        for s, d, v in zip(table, desc, vals, strict=True):
            assert d.name == s.name and d.type == TYPES[s.kind], s.name
            assert d.description == s.help and d.read_only == (not s.runtime), s.name
            want = GIVEN[node].get(s.name, s.ros_default)
            assert getattr(v, FIELD[s.kind]) == want, s.name
            ranges = list(d.floating_point_range) + list(d.integer_range)
            if s.kind in (int, float) and s.hi is not None:
                [r] = ranges
                lo = 0 if s.optional else s.lo
                assert (r.from_value, r.to_value) == (lo, s.hi), s.name
            else:
                assert ranges == [], s.name
            if s.choices:
                assert d.additional_constraints == 'one of ' + ', '.join(s.choices)
        fixed = next(s for s in table if not s.runtime and s.kind is float)
        res = _call(probe, node, SetParameters, 'set_parameters', SetParameters.Request(
            parameters=[Parameter(name=fixed.name, value=ParameterValue(
                type=ParameterType.PARAMETER_DOUBLE, double_value=1.0))])).results[0]
        assert not res.successful and f'read-only parameter: {fixed.name}' in res.reason

    log = logs['seat_predictor']
    alias = 'parameter sample_rate is now called fs; taking sample_rate=250.0 as fs'
    assert wait_for(lambda: alias in log.read_text(), 30), log.read_text()
    out = log.read_text()
    assert 'parameter max_gap is now called max_gap_s' in out and 'unknown' not in out, out


def test_policy_names_every_endpoint_the_running_nodes_create(nodes):
    """SROS2 policy (test_sros2_policy.py): every endpoint of the running nodes is named."""
    probe, _ = nodes
    nodes = {('/', 'seat_predictor'): 'seat_predictor',
             ('/lc2', 'seat_predictor'): 'seat_predictor',
             ('/', 'transmissibility_analyzer'): 'transmissibility_analyzer'}
    g = probe.node

    def up():
        have = set(g.get_node_names_and_namespaces())
        return all((n, ns) in have for ns, n in nodes) and all(
            g.get_publisher_names_and_types_by_node(n, ns) for ns, n in nodes) and \
            len(g.get_publisher_names_and_types_by_node('seat_predictor', '/')) >= 5 and \
            g.get_subscriber_names_and_types_by_node('transmissibility_analyzer', '/')
    assert probe.spin_until(up, 90), g.get_node_names_and_namespaces()
    probe.spin(1.0)
    prof = _profiles()
    missing = []
    for (ns, node), key in nodes.items():
        p = prof[key]
        for kind, qual, found in (
                ('topics', 'publish', g.get_publisher_names_and_types_by_node(node, ns)),
                ('topics', 'subscribe', g.get_subscriber_names_and_types_by_node(node, ns)),
                ('services', 'reply', g.get_service_names_and_types_by_node(node, ns))):
            allowed = _allowed(p, kind, qual)
            for name, _types in found:
                rel = _relative(name, ns, node)
                if not any(fnmatch.fnmatchcase(rel, e) for e in allowed):
                    missing.append((ns, node, qual, name))
    assert missing == []
