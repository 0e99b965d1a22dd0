# SPDX-License-Identifier: Apache-2.0
"""
Runtime parameters that cannot silence or mislead, params files that follow the node.

Issue 22 ("Runtime parameters ..."), issue 28 ("Params files that follow the node"):
real processes on one domain. One seat_predictor in ``/veh4`` started with the shipped
params file (keyed ``/**/seat_predictor``) plus a file keyed ``seat_predictor:`` (the
old way: it does not reach ``/veh4``) serves the module:

* the shipped file's values apply under the namespace; the other entry is a WARN;
* ``use_sim_time:=true`` set at run time with no ``/clock``: /diagnostics keeps coming;
* ``frame_id`` of 1 MB (and of 257 characters) is refused; ``-p`` strings too;
* ``on_silent`` changed at run time: a WARN, and stated in every diagnostics message;
* a second seat_predictor on the same output topic: a WARN in both (and two analyzers);
* the analyzer names an unknown ``-p`` as the predictor does.
"""

from pathlib import Path

import pytest
import yaml
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters

from conftest import ProcessGroup, executable, wait_for
from rosutil import Probe

pytestmark = pytest.mark.ros

REPO = Path(__file__).resolve().parents[2]
NS = '/veh4'


@pytest.fixture(scope='module')
def veh9():
    """
    Start a seat_predictor with a 5000-character -p string: refused at once.

    Requested by :func:`veh4`, so that the two start-ups overlap; its test reads the output.
    """
    group = ProcessGroup()
    try:
        yield group.start([executable('seat_predictor'), '--ros-args', '-r', '__ns:=/veh9',
                           '-p', 'model_config:=' + 'a' * 5000])
    finally:
        group.close()


@pytest.fixture(scope='module')
def veh4(tmp_path_factory, veh9):
    tmp = tmp_path_factory.mktemp('params')
    shipped = yaml.safe_load((REPO / 'config' / 'seat_predictor.yaml').read_text())
    shipped['/**/seat_predictor']['ros__parameters'].update(
        model_config='tractor.yaml', fs=200.0, max_latency_s=0.4, diagnostics_period=0.25)
    good = tmp / 'good.yaml'
    good.write_text(yaml.safe_dump(shipped))
    old = tmp / 'old.yaml'
    old.write_text(yaml.safe_dump({'seat_predictor': {'ros__parameters': {'block': 64}}}))
    group = ProcessGroup()
    probe = Probe('params_probe')
    log = tmp / 'veh4.log'
    try:
        with open(log, 'w') as fh:     # a file: read while the node runs
            p = group.start([executable('seat_predictor'), '--ros-args', '-r', f'__ns:={NS}',
                             '--params-file', good, '--params-file', old], stdout=fh)
        assert probe.spin_until(lambda: _stream(probe) is not None, 60), group.stop(p)
        yield probe, log, p
    finally:
        probe.close()
        group.close()


def _stream(probe, since=0):
    for arr in reversed(probe.diagnostics[since:]):
        for st in arr.status:
            if st.name == f'{NS}/seat_predictor: stream':
                return st
    return None


def _values(st):
    return {kv.key: kv.value for kv in st.values}


def _set(probe, name, value):
    kind = {float: (ParameterType.PARAMETER_DOUBLE, 'double_value'),
            str: (ParameterType.PARAMETER_STRING, 'string_value'),
            bool: (ParameterType.PARAMETER_BOOL, 'bool_value')}[type(value)]
    pv = ParameterValue(type=kind[0], **{kind[1]: value})
    cli = probe.node.create_client(SetParameters, f'{NS}/seat_predictor/set_parameters')
    assert cli.wait_for_service(timeout_sec=20)
    fut = cli.call_async(SetParameters.Request(parameters=[Parameter(name=name, value=pv)]))
    assert probe.spin_until(fut.done, 20)
    probe.node.destroy_client(cli)
    return fut.result().results[0]


def test_params_file_follows_the_namespace_and_a_foreign_entry_is_named(veh4):
    probe, log, p = veh4
    v = _values(_stream(probe))
    assert v['max_latency_s'] == '0.4', v      # was: the default 0.25, silently
    assert v['params_entries_not_applied'] == 'seat_predictor', v


def test_sim_time_cannot_silence_diagnostics(veh4):
    probe, log, p = veh4
    assert _set(probe, 'use_sim_time', True).successful
    since = len(probe.diagnostics)
    # no /clock on this domain: a node-clock timer would never fire again
    assert probe.spin_until(lambda: len(probe.diagnostics) >= since + 4, 5), \
        len(probe.diagnostics) - since
    assert _set(probe, 'use_sim_time', False).successful


def test_string_parameters_are_bounded(veh4, veh9):
    probe, log, p = veh4
    huge = _set(probe, 'frame_id', 'x' * 1_000_000)
    assert not huge.successful and 'more than 256' in huge.reason, huge.reason[:200]
    assert not _set(probe, 'frame_id', 'x' * 257).successful
    assert _set(probe, 'frame_id', 'seat_veh4').successful
    bad = veh9
    out, _ = bad.communicate(timeout=60)
    assert bad.returncode == 2, out
    assert 'parameter model_config=' in out and 'more than 4096' in out, out
    assert 'Traceback' not in out


def _latest_with(probe, key, value, timeout=10.0):
    """Return the newest DiagnosticArray whose stream status has ``key == value``."""
    def ok():
        st = _stream(probe)
        return st is not None and _values(st).get(key) == value
    assert probe.spin_until(ok, timeout), _values(_stream(probe))
    return next(arr for arr in reversed(probe.diagnostics)
                if any(st.name == f'{NS}/seat_predictor: stream' for st in arr.status))


def test_on_silent_change_is_warned_and_stated_in_every_message(veh4):
    probe, log, p = veh4
    assert _set(probe, 'on_silent', 'hold').successful
    arr = _latest_with(probe, 'on_silent', 'hold')
    assert arr.status and all("on_silent='hold' set at run time (started with 'stop')"
                              in st.message for st in arr.status), \
        [st.message for st in arr.status]
    assert _set(probe, 'on_silent', 'stop').successful
    arr = _latest_with(probe, 'on_silent', 'stop')
    assert not any('set at run time' in st.message for st in arr.status)


def test_second_publisher_on_our_output_is_a_warn_in_both(veh4, procs, tmp_path):
    probe, log, p = veh4
    log_b = tmp_path / 'b.log'
    with open(log_b, 'w') as fh:
        second = procs.start([executable('seat_predictor'), '--ros-args', '-r', f'__ns:={NS}',
                              '-r', '__node:=seat_predictor_b', '-p', 'model_config:=tractor.yaml',
                              '-p', 'fs:=200.0', '-p', 'diagnostics_period:=0.25'], stdout=fh)

    def warned():
        st = _stream(probe)
        return st is not None and 'another publisher on /veh4/seat/accel_predicted: ' \
            '/veh4/seat_predictor_b' in st.message
    assert probe.spin_until(warned, 60), _stream(probe).message
    assert _values(_stream(probe))['other_publishers'] == '/veh4/seat_predictor_b'
    assert wait_for(lambda: 'another publisher on our output /veh4/seat/accel_predicted: '
                    '/veh4/seat_predictor' in log_b.read_text(), 30), log_b.read_text()
    procs.stop(second)
    # and the first said it in its log
    assert p.poll() is None
    assert wait_for(lambda: 'another publisher on our output /veh4/seat/accel_predicted: '
                    '/veh4/seat_predictor_b' in log.read_text(), 10), log.read_text()


def test_foreign_entry_and_run_time_changes_are_warned_in_the_log(veh4):
    probe, log, p = veh4
    assert _set(probe, 'exposure_s', 3600.0).successful
    assert wait_for(lambda: 'parameter exposure_s changed at run time' in log.read_text(),
                    10), log.read_text()
    out = log.read_text()
    warn = [ln for ln in out.splitlines() if "the entry 'seat_predictor' is not for" in ln]
    assert warn and '[WARN]' in warn[0] and '/**/seat_predictor' in warn[0], out
    assert _set(probe, 'exposure_s', 28800.0).successful


def test_two_analyzers_on_one_summary_topic_warn_in_both(procs, tmp_path):
    """Both say the other publishes on their summary; the first names an unknown -p too."""
    logs = [tmp_path / 'a.log', tmp_path / 'b.log']
    extra = [['-p', 'window_ss:=30.0'], []]   # a misspelled -p, named as the predictor does
    for i, log in enumerate(logs):
        with open(log, 'w') as fh:
            procs.start([executable('transmissibility_analyzer'), '--ros-args',
                         '-r', '__ns:=/ta', '-r', f'__node:=analyzer_{i}',
                         '-p', 'model_config:=tractor.yaml', *extra[i]], stdout=fh)
    words = 'another publisher on our output /ta/transmissibility/summary: /ta/analyzer_'
    assert wait_for(lambda: all(words in log.read_text() for log in logs), 90), \
        [log.read_text()[-800:] for log in logs]
    assert '/ta/analyzer_1' in logs[0].read_text() and '/ta/analyzer_0' in logs[1].read_text()
    unknown = "unknown parameters ignored: 'window_ss' (did you mean 'window_s'?)"
    assert wait_for(lambda: unknown in logs[0].read_text(), 30), logs[0].read_text()
    assert 'unknown parameters' not in logs[1].read_text(), logs[1].read_text()
