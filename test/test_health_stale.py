# SPDX-License-Identifier: Apache-2.0
"""
Health that tells the truth at the start and at the end of a drive (issues 24 and 28).

ROS-free: :func:`vibtx_ros.engine.health.input_status` with the cases the node meets, each
with the level REP 107 / diagnostic_msgs define (STALE: no data, nothing known wrong).
"""

import math

from vibtx_ros.engine.health import HealthLog, StallWatch, Status, input_status, value_text

NONE = {'received': 0}


def _silent(**kw):
    base = dict(window_s=1.0, ever_received=0, since_start_s=1.0, quiet_s=math.inf,
                others_arrive=False, grace_s=5.0, timeout_s=None)
    return input_status('front', '/veh1/front', NONE, **{**base, **kw})


def test_never_heard_is_stale_then_error_only_when_others_arrive_after_the_grace():
    st = _silent()
    assert st.level == 'STALE' and st.message.startswith(
        "waiting for the first message on '/veh1/front'"), st
    assert _silent(others_arrive=True, since_start_s=4.9).level == 'STALE'
    late = _silent(others_arrive=True, since_start_s=5.1)
    assert late.level == 'ERROR' and 'while other inputs arrive' in late.message
    # nobody sends for an hour: still STALE (no driver up is not this node's fault) ...
    assert _silent(since_start_s=3600.0).level == 'STALE'
    # ... unless a timeout is stated
    t = _silent(since_start_s=31.0, timeout_s=30.0)
    assert t.level == 'ERROR' and 'input_timeout_s=30 s' in t.message


def test_alive_then_silent_is_error_while_others_arrive_stale_when_all_stop():
    alive = dict(ever_received=500, quiet_s=1.2)
    one = _silent(others_arrive=True, **alive)
    assert one.level == 'ERROR' and one.message.startswith('input front is silent')
    all_ = _silent(others_arrive=False, **alive)
    assert all_.level == 'STALE' and all_.message.startswith('inputs stopped'), all_
    assert _silent(others_arrive=False, timeout_s=1.0, **alive).level == 'ERROR'
    # without the counts (older callers): silence is an ERROR, as before
    assert input_status('front', 'f', NONE, window_s=1.0).level == 'ERROR'


def test_stale_is_said_once_as_info_never_reminded_and_no_recovery_line():
    log = HealthLog(remind_s=10.0)
    st = Status('STALE', "waiting for the first message on '/f' (1 s since the start)")
    first = log.update('front', st, 0.0, subject='input front')
    assert first == [('info', f'input front: {st.message}')]
    later = Status('STALE', "waiting for the first message on '/f' (61 s since the start)")
    assert log.update('front', later, 61.0, subject='input front') == []
    assert log.update('front', Status('OK', 'ok'), 62.0, subject='input front') == []


def test_a_stall_counts_only_while_inputs_arrive():
    """Was: 'no prediction published for 0.37 s while inputs arrive' after they stopped."""
    w = StallWatch(limit_s=0.3)
    assert w.update(0.0, 0.0, None) == 0.0
    assert w.update(0.25, 0.25, None) == 0.0         # inputs arrive, 0.25 s < limit
    # the inputs stop at 0.25 s; 0.1 s later nothing arrived: no stall "while inputs arrive"
    assert w.update(0.35, 0.25, None) == 0.0
    assert w.update(0.5, 0.5, None) == 0.5            # they kept coming: a real stall


def test_values_are_numbers_or_say_why_not():
    assert value_text(-math.inf, 'no message yet') == 'n/a (no message yet)'
    assert value_text(math.nan) == 'n/a (not defined yet)'
    assert float(value_text(0.1 + 0.2)) == 0.1 + 0.2
    assert value_text(3) == '3' and value_text('x') == 'x'


def _stopped(quiet_s):
    """Return the status the node computes for an input when every input stopped."""
    st = input_status('rear_wheel', '/rear_wheel/accel', NONE, window_s=0.25,
                      ever_received=900, since_start_s=12.0, quiet_s=quiet_s,
                      others_arrive=False, grace_s=5.0, timeout_s=None)
    assert st.level == 'STALE' and st.message.startswith('inputs stopped'), st
    return st


OK = Status('OK', 'ok')
SILENT_RW = Status('ERROR', "input rear_wheel is silent: no messages on '/rear_wheel/accel' "
                            'in the last 0.25 s while other inputs arrive')
STAMPS = Status('ERROR', 'input rear_wheel has stale stamps: its newest is 100 s behind the '
                         'newest input (front_wheel), more than max_latency=0.25 s; its '
                         'samples cannot be used')


def _closed(lines, who='input rear_wheel'):
    """
    Check every WARN/ERROR line of ``who`` is followed by its recovery or its next problem.

    A stop's line between them ("inputs stopped ...; its ERROR ... is still open") ends
    nothing: skipped.
    """
    mine = [(sev, ln) for sev, ln in lines if who in ln and 'is still open' not in ln]
    for k, (sev, ln) in enumerate(mine):
        if sev in ('warning', 'error'):
            nxt = mine[k + 1:k + 2]
            assert nxt and (nxt[0][1].startswith(f'{who} recovered after')
                            or nxt[0][0] in ('warning', 'error')), (ln, mine)


def test_a_problem_open_when_the_inputs_stop_is_closed_by_its_recovery():
    """
    Was: ERROR, then STALE ("inputs stopped"), then OK logged nothing after the ERROR.

    The node test's flake: rear_wheel's stale stamps ERROR, a window with no input at all
    (a loaded machine), then rear_wheel OK again: the log said ERROR and never that it
    cleared. Each window's status as the node computes it, 0.25 s apart.
    """
    log = HealthLog(remind_s=60.0)
    seq = [OK] * 2 + [STAMPS] * 8 + [_stopped(0.3), _stopped(0.55)] + [OK] * 3
    lines = [ln for k, st in enumerate(seq)
             for ln in log.update('rear_wheel', st, 10.0 + 0.25 * k, subject='input rear_wheel')]
    # the stop's own line says the ERROR is open, then the recovery names it and the input
    assert [sev for sev, _ in lines] == ['error', 'info', 'info'], lines
    assert lines[0][1] == STAMPS.message
    assert lines[1][1].startswith('input rear_wheel: inputs stopped') and \
        'its ERROR (for 2 s) is still open' in lines[1][1], lines[1]
    assert lines[2][1].startswith('input rear_wheel recovered after 2.5 s (was: input '
                                  'rear_wheel has stale stamps'), lines[2]
    assert 'seen clear when the inputs resumed after a stop' in lines[2][1], lines[2]
    _closed(lines)
    assert log.open_problems(20.0) == []


def test_a_problem_that_outlasts_a_stop_is_said_once_and_named_while_open():
    """ERROR, stop, the same ERROR again: one episode (no second line), open at the stop."""
    log = HealthLog(remind_s=60.0)
    seq = ([STAMPS] * 4 + [_stopped(0.3)] + [STAMPS] * 4 + [_stopped(0.3)]
           + [SILENT_RW] * 2 + [OK])
    lines = []
    for k, st in enumerate(seq):
        if k == 4:
            assert log.open_problems(1.0) == ['rear_wheel (ERROR for 1 s)']
        lines += log.update('rear_wheel', st, 0.25 * k, subject='input rear_wheel')
    errors = [ln for sev, ln in lines if sev == 'error']
    assert errors == [STAMPS.message, SILENT_RW.message], lines  # the next problem is said
    _closed(lines)
    # the recovery after data came back (no "seen ... after a stop": it was seen after it)
    assert lines[-1][1].startswith('input rear_wheel recovered after 3 s'), lines[-1]
    assert 'after a stop' not in lines[-1][1]

