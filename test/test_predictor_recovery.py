# SPDX-License-Identifier: Apache-2.0
"""
The predictor never stalls: after any disturbance, clean input is predicted again (issue 16).

Property (hypothesis): random sequences of stamp jumps ahead and back, gaps, NaN bursts,
reorders, stale stamps and infinite stamps on random channels, then ``CLEAN_S`` seconds of
clean input, give predictions for at least 95 % of the clean grid rows. The CI run is
bounded to a few seconds; ``test_recovery_property_at_length`` (marked ``long``, deselected
by default: ``bash .ci/test -m long``) runs many more and longer sequences. The
shipped-bag attack of the issue (one topic 100 s ahead for 0.7 s: 2496 of 10000 rows
predicted, exit 0) is re-run through ``vibtx predict``.
"""

import copy
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import REPO, bag_excerpt
from vibtx_ros.dynamics.config import load_model
from vibtx_ros.engine.predictor import PredictorParams, SeatPredictor

FS = 200.0            # grid and input rate, Hz
CLEAN_S = 8.0         # clean input after the disturbances, s
KINDS = ('ahead', 'back', 'gap', 'nan', 'reorder', 'stale', 'inf', 'all_gap')


@pytest.fixture(scope='module')
def template():
    return SeatPredictor(load_model('tractor'), PredictorParams(fs=FS))


disturbance = st.tuples(
    st.sampled_from(KINDS[:1] + KINDS),                   # jumps ahead twice as often
    st.integers(0, 1),                                    # channel
    st.floats(0.0, 3.0),                                  # start after the previous, s
    st.floats(0.005, 4.0),                                # duration, s
    st.sampled_from([0.3, 1.0, 100.0, 1e4, 1e6]),         # jump size, s
)


def _sequence(disturbances, clean_s: float, seed: int):
    """Messages ``(channel, stamp, value)`` in arrival order, and the clean interval, s."""
    rng = np.random.default_rng(seed)
    t, events = 1000.0, []
    for kind, ch, start, dur, size in disturbances:
        t += start
        events.append((kind, ch, t, t + dur, size))
        t += dur
    t_clean = t + 1.0 / FS
    n = int(round((t_clean + clean_s - 1000.0) * FS))
    true = 1000.0 + np.arange(n) / FS
    msgs = []
    for k in range(n):
        for ch in (0, 1):
            stamp, value, drop = true[k], math.sin(0.7 * true[k] + ch), False
            for kind, c, a, b, size in events:
                if not a <= true[k] < b or (c != ch and kind != 'all_gap'):
                    continue
                if kind == 'ahead':
                    stamp += size
                elif kind in ('back', 'stale'):
                    stamp -= size
                elif kind in ('gap', 'all_gap'):
                    drop = True
                elif kind == 'nan':
                    value = math.nan
                elif kind == 'inf':
                    stamp = math.inf
            if not drop:
                msgs.append((ch, stamp, value))
    for kind, c, a, b, _ in events:   # reorder: shuffle neighbours inside the window
        if kind == 'reorder':
            idx = [i for i, m in enumerate(msgs) if m[0] == c and a <= m[1] < b]
            for i in idx[:-1:2]:
                if rng.random() < 0.5:
                    msgs[i], msgs[i + 2] = msgs[i + 2], msgs[i]
    return msgs, t_clean, 1000.0 + (n - 1) / FS


def _clean_fraction(template, disturbances, clean_s, seed=0) -> float:
    pred = copy.deepcopy(template)
    msgs, a, b = _sequence(disturbances, clean_s, seed)
    stamps = []
    for ch, stamp, value in msgs:
        t, _ = pred.feed(ch, stamp, value)
        stamps.append(t)
    # No flush at the end: a row counts only if it left while the input flowed, within
    # the latency the node promises (max_latency + one block); rows younger than that
    # at the end of the record are not asked for.
    got = np.concatenate(stamps)
    p = pred.params
    lag = p.max_latency_s + p.block / p.fs + 2 / FS
    rows = np.arange(math.ceil(a * FS - 1e-6), math.floor((b - lag) * FS + 1e-6) + 1)
    done = np.isin(rows, np.round(got * FS).astype(np.int64))
    return float(done.mean())


@settings(max_examples=40, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@pytest.mark.slow(reason='40 hypothesis examples of disturbed streams through the predictor')
@given(st.lists(disturbance, min_size=1, max_size=4), st.integers(0, 2 ** 16))
def test_recovery_property(template, disturbances, seed):
    assert _clean_fraction(template, disturbances, CLEAN_S, seed) >= 0.95


@pytest.mark.long
@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(disturbance, min_size=1, max_size=8), st.integers(0, 2 ** 16))
def test_recovery_property_at_length(template, disturbances, seed):
    assert _clean_fraction(template, disturbances, 30.0, seed) >= 0.95


@pytest.mark.parametrize('jump_s, dur_s', [(100.0, 0.7), (100.0, 0.5), (1e6, 4.0)])
def test_the_issue_jumps_predict_again(template, jump_s, dur_s):
    """Was: 0 predictions in the next 30 s (100 s ahead) / for 8 s (1e6 s for 4 s)."""
    frac = _clean_fraction(template, [('ahead', 0, 2.0, dur_s, jump_s)], 30.0)
    assert frac >= 0.98, frac


def _jump_bag(src, dst, topic: str, t0: float, t1: float, jump_s: float) -> None:
    """Copy a bag with rosbags, moving ``topic``'s header stamps ``jump_s`` ahead in [t0, t1)."""
    import struct

    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    with AnyReader([src], default_typestore=store) as reader, Writer(dst, version=9) as w:
        conns = {c.id: w.add_connection(c.topic, c.msgtype, typestore=reader.typestore)
                 for c in reader.connections}
        for c, ns, raw in reader.messages():
            raw = bytearray(raw)
            sec, nsec = struct.unpack_from('<iI', raw, 4)
            t = sec + 1e-9 * nsec
            if c.topic.lstrip('/') == topic and t0 <= t < t1:
                ns_new = round((t + jump_s) * 1e9)
                struct.pack_into('<iI', raw, 4, *divmod(ns_new, 1_000_000_000))
            w.write(conns[c.id], ns, bytes(raw))


@pytest.mark.slow(reason='vibtx predict on a 20 s excerpt of a sample bag with a stamp jump')
def test_vibtx_predict_on_a_bag_with_a_stamp_jump(tmp_path, capsys):
    """Was: 2496 predictions of 10000 rows, exit 0: now all but the jump and the restarts."""
    from vibtx_ros.cli import main

    bag = tmp_path / 'jump'
    # the first 20 s (10000 rows at 500 Hz) of the sample bag, the case the issue reported
    head = bag_excerpt(REPO / 'bags' / 'rear_mounted', tmp_path / 'head', 20.0)
    _jump_bag(head, bag, 'hitch/wrench', 5.0, 5.7, 100.0)
    assert main(['predict', str(bag), '--config', 'rear_mounted.yaml', '--out',
                 str(tmp_path / 'out')]) == 0
    line = capsys.readouterr().out
    n = int(line.split(' predictions')[0].rsplit(' ', 1)[1])
    assert 0.9 * 10000 <= n <= 10000, line
