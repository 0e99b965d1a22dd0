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
