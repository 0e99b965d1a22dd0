# SPDX-License-Identifier: Apache-2.0
"""
Both nodes declare exactly their settings tables: names, types, defaults, descriptions, ranges.

Real processes (the installed executables): the parameters are listed and described over
the ROS parameter services and compared with :data:`vibtx_ros.predictor.NODE_SETTINGS`
and :data:`vibtx_ros.analyzer.NODE_SETTINGS`; a parameter's name before issue 12 is taken
for it, and a read-only one refuses a change.
"""

import pytest
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import DescribeParameters, GetParameters, ListParameters, SetParameters

from conftest import executable
from rosutil import Probe
from vibtx_ros import analyzer, predictor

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
    fut = cli.call_async(request)
    # the service is discovered when the node is built, but answered only once it spins
    # (after its start-up work: the model, the IRs), which takes long on a loaded machine
    assert probe.spin_until(fut.done, timeout), f'/{node}/{name}: no answer in {timeout} s'
    return fut.result()


def test_declarations_are_the_tables(procs):
    started = {}
    for node, (_, args) in NODES.items():
        ros = [a for arg in args for a in ('-p', arg)]
        started[node] = procs.start([executable(node), '--ros-args', *ros])
    probe = Probe('settings_probe')
    try:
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
    finally:
        probe.close()
    out = procs.stop(started['seat_predictor'])
    assert 'parameter sample_rate is now called fs; taking sample_rate=250.0 as fs' in out, out
    assert 'parameter max_gap is now called max_gap_s' in out and 'unknown' not in out, out
