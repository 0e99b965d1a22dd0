# SPDX-License-Identifier: Apache-2.0
"""
What the seat_predictor logs (ROS-free policy in vibtx_ros.engine.health and the predictor).

The node test (test/nodes/test_seat_predictor_health.py) checks the lines of a real
process over DDS; these check the policy on sequences with a known answer.
"""

import pytest

from vibtx_ros.engine.health import HealthLog, Status
from vibtx_ros.engine.predictor import PredictorParams, SeatPredictor, load_predictor_model

OK = Status('OK', 'ok')
SILENT = Status('ERROR', "input rear is silent: no messages on 'rear' in the last 1 s")
NAN = Status('ERROR', "input rear sends only NaN/inf values (40 messages on 'rear' in the "
                      'last 1 s)')


def _drops(n):
    return Status('WARN', f'{n} samples dropped in the last 1 s')


def _run(log, seq, key='rear'):
    return [(t, log.update(key, st, t, subject='input rear')) for t, st in seq]


def test_a_problem_is_logged_once_then_its_recovery():
    out = _run(HealthLog(remind_s=60), [(0, OK), (1, SILENT), (2, SILENT), (3, SILENT),
                                        (4, OK), (5, OK)])
    lines = [x for _, got in out for x in got]
    assert lines == [('error', SILENT.message),
                     ('info', f'input rear recovered after 3 s (was: {SILENT.message})')]


def test_a_lasting_problem_is_reminded_and_a_new_kind_is_said():
    out = _run(HealthLog(remind_s=10), [(0, SILENT), (5, SILENT), (11, SILENT), (12, NAN),
                                        (13, OK)])
    said = {t: got for t, got in out if got}
    assert list(said) == [0, 11, 12, 13]
    assert said[11] == [('error', f'{SILENT.message} (for 11 s)')]
    assert said[12] == [('error', NAN.message)]
    assert said[13][0][1].startswith('input rear recovered after 13 s')


def test_warnings_that_come_and_go_are_throttled_and_named():
    out = _run(HealthLog(remind_s=60), [(0, _drops(3)), (1, OK), (2, _drops(5)), (3, OK),
                                        (70, _drops(2)), (71, OK)])
    said = {t: got for t, got in out if got}
    # the counts differ, the kind does not: said at 0 and again after remind_s only
    assert said == {0: [('warning', 'input rear: 3 samples dropped in the last 1 s')],
                    1: [('info', 'input rear recovered after 1 s (was: input rear: 3 '
                                 'samples dropped in the last 1 s)')],
                    70: [('warning', 'input rear: 2 samples dropped in the last 1 s')],
                    71: [('info', 'input rear recovered after 1 s (was: input rear: 2 '
                                  'samples dropped in the last 1 s)')]}


def test_an_event_burst_is_one_line_and_a_count():
    log = HealthLog(burst_s=2.0)
    got = []
    for k in range(8):      # a restart every 0.25 s (stale stamps)
        got += log.event('reset', f'reset at t={100 + k / 4:.6f} s: rear: stamp went back '
                                  f'{98 + k:.3f} s', now=k / 4)
    assert len(got) == 1 and got[0][0] == 'warning'
    assert log.flush(now=2.0) == []                 # the burst is not over yet
    done = log.flush(now=4.0)
    assert len(done) == 1 and done[0][1].startswith('7 more like this, the last: reset at '
                                                    't=101.750000 s')
    # incidents further apart than the burst are each said
    first = log.event('start', 'start at t=200.000000 s: grid started', now=10.0)
    assert first == [('info', 'start at t=200.000000 s: grid started')]   # news, no problem
    assert log.event('start', 'start at t=203.000000 s: grid started', now=13.0)


STALL = Status('ERROR', 'no prediction for 2.5 s while inputs arrive')
RESET = Status('WARN', '1 reset in the last 1 s')


def test_a_stall_is_logged_unless_an_input_already_said_why():
    log = HealthLog(remind_s=60)
    # an input goes silent at 10 s; the stall that follows is its consequence
    assert log.update('rear', SILENT, 10.0, subject='input rear')
    assert log.stream(STALL, 11.0, stalled_s=1.0, window_s=1.0) == []
    # the stream's WARNs are said by the events and the inputs, not again
    assert log.stream(RESET, 30.0, stalled_s=0.0, window_s=1.0) == []
    # a stall that starts with every input OK is said, and so is its end
    assert log.update('rear', OK, 40.0, subject='input rear')
    said = f'prediction stream: {STALL.message}'
    assert log.stream(STALL, 50.0, stalled_s=3.0, window_s=1.0) == [('error', said)]
    back = log.stream(OK, 52.0, stalled_s=0.0, window_s=1.0)
    assert back == [('info', f'prediction stream recovered after 2 s (was: {said})')]


@pytest.fixture(scope='module')
def rear_mounted():
    return SeatPredictor(load_predictor_model('rear_mounted.yaml', ''), PredictorParams())


def test_ir_line_names_the_channels_with_a_non_causal_residual(rear_mounted):
    ir = rear_mounted.ir
    line = rear_mounted.ir_summary()
    tol = rear_mounted.params.ir_tolerance
    assert f'{ir.n_taps} taps' in line and 'causal tail below ir_tolerance=1.0e-04' in line
    assert 'tolerance 1.0e-04)' not in line          # no bare comparison that reads as failing
    for name, acausal in zip(ir.channels, ir.acausal_error, strict=True):
        named = f'{name} {acausal:.1e}' in line
        assert named == (acausal > tol), (name, acausal, line)
    # the hitch force.x and torque.y inertances stay flat to fs/2: those two, not the wheels
    assert 'hitch:wrench.force.x' in line and 'front_wheel' not in line
    assert 'more taps do not reduce' in line
