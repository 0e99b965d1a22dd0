# SPDX-License-Identifier: Apache-2.0
"""Streaming and offline alignment of stamped channels on a uniform grid."""

import math
import statistics
from dataclasses import replace

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from vibtx_ros.errors import SignalError
from vibtx_ros.signal.aligner_state import MIN_INTERVALS, N_INTERVALS
from vibtx_ros.signal.cleaning import clean_samples
from vibtx_ros.signal.gridding import align, grid
from vibtx_ros.signal.stream_aligner import StreamAligner

FS = 200.0  # Hz, grid
RATES = (100.0, 333.0, 50.0)  # Hz, channel rates
FREQS = (0.7, 1.1, 0.3)  # Hz, test sinusoids
T_END = 6.0  # s


def _jittered(rate, freq, rng, t_end=T_END, jitter=0.15, offset=0.003):
    """Stamps at ``rate`` with +-``jitter`` interval jitter, values of a sinusoid."""
    n = int(t_end * rate)
    t = np.arange(n) / rate + rng.uniform(-jitter, jitter, n) / rate + offset
    return t, np.sin(2 * np.pi * freq * t)


def _channels(seed=0):
    rng = np.random.default_rng(seed)
    return [_jittered(r, f, rng) for r, f in zip(RATES, FREQS, strict=True)]


def _push(aligner, k, stamps, values):
    for ti, xi in zip(np.asarray(stamps, float).tolist(), np.asarray(values, float).tolist(),
                      strict=True):
        aligner.push(k, ti, xi)


def _stream(chs, aligner, chunk_s, *, rng=None):
    """Feed ``chs`` in time chunks (random durations up to ``chunk_s``); collect rows."""
    ts, xs = [], []
    # a sample arrives with the newest finite stamp so far (late ones arrive late)
    arrival = [np.fmax.accumulate(np.where(np.isfinite(t), t, np.nan)) for t, _ in chs]
    t_hi_all = max(np.nanmax(a) for a in arrival) + 1.0
    lo = -1.0
    while lo < t_hi_all:
        hi = lo + (chunk_s if rng is None else rng.uniform(0.002, chunk_s))
        for k, (t, x) in enumerate(chs):
            m = (arrival[k] >= lo) & (arrival[k] < hi)
            _push(aligner, k, t[m], x[m])
        tt, xx = aligner.pop_ready(hi)
        ts.append(tt)
        xs.append(xx)
        lo = hi
    return np.concatenate(ts), np.concatenate(xs)


def _aligner(**kw):
    kw.setdefault('max_latency_s', 0.2)
    kw.setdefault('max_gap_s', 0.1)
    n = kw.pop('n', 3)
    return StreamAligner(n, FS, **kw)


# -- reconstruction and equivalence --------------------------------------------------------
def test_jittered_channels_reconstruct_known_signal():
    """Linear interpolation error stays within the bound h^2/8 * max|x''|."""
    chs = _channels()
    off = align([t for t, _ in chs], [x for _, x in chs], FS, max_gap_s=0.1)
    t_s, x_s = _stream(chs, _aligner(), 0.05)
    assert off.valid_mask.all()
    assert_allclose(np.diff(off.t), 1 / FS, rtol=1e-9)
    assert_allclose(off.t * FS, np.round(off.t * FS), atol=1e-6)  # on the k/fs lattice
    for k, (t, _) in enumerate(chs):
        truth = np.sin(2 * np.pi * FREQS[k] * off.t)
        bound = np.diff(t).max() ** 2 / 8 * (2 * np.pi * FREQS[k]) ** 2
        assert np.abs(off.X[:, k] - truth).max() <= bound * (1 + 1e-9)
        truth_s = np.sin(2 * np.pi * FREQS[k] * t_s)
        assert np.abs(x_s[:, k] - truth_s).max() <= bound * (1 + 1e-9)
    # the grid spans exactly the common support
    assert off.t[0] >= max(t[0] for t, _ in chs) and off.t[0] - 1 / FS < max(
        t[0] for t, _ in chs)
    assert off.t[-1] <= min(t[-1] for t, _ in chs)


@pytest.mark.parametrize('seed', [1, 2, 3])
def test_streaming_over_chunkings_equals_offline(seed):
    chs = _channels(seed)
    off = align([t for t, _ in chs], [x for _, x in chs], FS, max_gap_s=0.1)
    rng = np.random.default_rng(seed)
    t_s, x_s = _stream(chs, _aligner(), 0.15, rng=rng)
    # streaming stops at the end of the shortest channel, as offline does
    assert_array_equal(t_s, off.t)
    assert_allclose(x_s, off.X, rtol=1e-12, atol=1e-15)


# -- bad input ---------------------------------------------------------------------------
def test_nonfinite_samples_dropped_and_counted():
    chs = _channels(5)
    t0, x0 = chs[0]
    t_bad, x_bad = t0.copy(), x0.copy()
    x_bad[[50, 51, 300]] = [np.nan, np.inf, -np.inf]
    t_bad[[120, 400]] = [np.nan, np.inf]
    bad = [(t_bad, x_bad)] + chs[1:]
    keep = np.isfinite(t_bad) & np.isfinite(x_bad)
    clean = [(t0[keep], x0[keep])] + chs[1:]
    truth = align([t for t, _ in clean], [x for _, x in clean], FS, max_gap_s=0.1)
    off = align([t for t, _ in bad], [x for _, x in bad], FS, max_gap_s=0.1)
    a = _aligner()
    t_s, x_s = _stream(bad, a, 0.05)
    for t, x, st in ((off.t, off.X, off.stats), (t_s, x_s, a.stats)):
        assert np.isfinite(x).all()
        assert_array_equal(t, truth.t)
        assert_allclose(x, truth.X, rtol=1e-12)
        assert st.channels[0].nonfinite == 5
        assert st.channels[0].dropped == 5
        assert st.channels[1].nonfinite == 0


def test_out_of_order_within_latency_reordered():
    chs = _channels(6)
    t0, x0 = chs[1]
    order = np.arange(t0.size)
    swaps = np.arange(100, 1500, 37)
    order[swaps], order[swaps + 1] = swaps + 1, swaps  # adjacent pairs arrive swapped
    shuffled = [chs[0], (t0[order], x0[order]), chs[2]]
    truth = align([t for t, _ in chs], [x for _, x in chs], FS, max_gap_s=0.1)
    a = _aligner()
    t_s, x_s = _stream(shuffled, a, 0.05)
    assert_array_equal(t_s, truth.t)
    assert_allclose(x_s, truth.X, rtol=1e-12)
    st = a.stats.channels[1]
    assert st.reordered == swaps.size
    assert st.late == 0
    off = align([t for t, _ in shuffled], [x for _, x in shuffled], FS, max_gap_s=0.1)
    assert off.stats.channels[1].reordered == swaps.size
    assert_allclose(off.X, truth.X, rtol=1e-12)


def test_sample_older_than_emitted_rows_dropped():
    a = StreamAligner(2, 100.0, max_latency_s=0.5, max_gap_s=0.1)
    t = np.arange(0, 1, 0.01)
    _push(a, 0, t, t)
    _push(a, 1, t, 2 * t)
    t_out, x_out = a.pop_ready(1.0)
    assert t_out[-1] == pytest.approx(0.99)
    a.push(1, 0.955, 123.0)  # within the latency window but already emitted
    a.push(0, 1.0, 1.0)
    a.push(1, 1.0, 2.0)
    t2, x2 = a.pop_ready(1.0)
    assert_allclose(t2, [1.0])
    assert_allclose(x2, [[1.0, 2.0]])
    st = a.stats.channels[1]
    assert st.late == 1 and st.dropped == 1
    assert a.stats.resets == 0


def test_duplicated_stamps_collapsed():
    t = np.arange(0, 1, 0.01)
    td = np.insert(t, [11, 21, 21], [t[10], t[20], t[20]])  # 3 repeats, arriving second
    xd = np.insert(t, [11, 21, 21], [9.0, 9.0, 9.0])  # repeats carry other values
    off = align([td, t], [xd, t], 100.0, max_gap_s=0.1)
    assert off.stats.channels[0].duplicates == 3
    assert_allclose(off.X[:, 0], off.t, atol=1e-12)  # first sample kept
    a = StreamAligner(2, 100.0, max_latency_s=0.3, max_gap_s=0.1)
    for ti, xi in zip(td, xd, strict=True):
        a.push(0, ti, xi)
    _push(a, 1, t, t)
    t_s, x_s = a.pop_ready(1.0)
    assert a.stats.channels[0].duplicates == 3
    assert_allclose(x_s[:, 0], t_s, atol=1e-12)


def test_short_gap_bridged_and_counted():
    """A 50 ms gap (4 lost samples at 100 Hz) under max_gap is interpolated, exactly for a ramp."""
    t = np.arange(0, 3, 0.01) + 0.001
    lost = np.arange(150, 154)
    tg = np.delete(t, lost)
    chs = [(tg, 3.0 * tg - 1.0), (t, -t)]
    off = align([c[0] for c in chs], [c[1] for c in chs], FS, max_gap_s=0.08)
    a = _aligner(n=2, max_gap_s=0.08)
    t_s, x_s = _stream(chs, a, 0.04)
    for tt, xx, st in ((off.t, off.X, off.stats), (t_s, x_s, a.stats)):
        assert st.channels[0].gaps == 1 and st.channels[0].long_gaps == 0
        assert st.channels[1].gaps == 0
        assert_allclose(xx[:, 0], 3.0 * tt - 1.0, rtol=1e-12, atol=1e-12)
        inside = (tt > tg[149]) & (tt < tg[150])
        assert inside.sum() == 10
    assert off.valid_mask.all()
    assert a.stats.resets == 0


def test_long_gap_resets_stream_and_is_not_bridged_offline():
    t = np.arange(0, 4, 0.01) + 0.001
    gap = (t > 1.5) & (t < 1.8)  # 0.3 s gap > max_gap 0.1 s
    tg = t[~gap]
    chs = [(tg, np.sin(tg)), (t, np.cos(t))]
    off = align([c[0] for c in chs], [c[1] for c in chs], FS, max_gap_s=0.1)
    inside = (off.t > tg[tg < 1.5][-1]) & (off.t < tg[tg > 1.8][0])
    assert_array_equal(off.valid_mask, ~inside)
    assert np.isnan(off.X[inside, 0]).all() and np.isfinite(off.X[inside, 1]).all()
    assert off.stats.channels[0].long_gaps == 1 and off.stats.rows == (~inside).sum()

    a = _aligner(n=2, max_latency_s=0.5)
    t_s, x_s = _stream(chs, a, 0.02)
    assert a.stats.resets == 1 and a.stats.channels[0].long_gaps == 1
    ev = a.events()
    resets = [e for e in ev if e.kind == 'reset']
    assert len(resets) == 1 and 'gap of' in resets[0].reason and resets[0].channel == 0
    assert [e.kind for e in ev].count('start') == 2
    # never a row inside the gap, rows before and after on the same lattice and correct
    in_gap = (t_s > tg[tg < 1.5][-1]) & (t_s < tg[tg > 1.8][0])
    assert not in_gap.any()
    assert_allclose(t_s * FS, np.round(t_s * FS), atol=1e-6)
    assert_allclose(x_s[:, 0], np.sin(t_s), atol=1e-4)
    assert_allclose(x_s[:, 1], np.cos(t_s), atol=1e-4)
    assert t_s[-1] > 3.9


def test_backwards_jump_resets_bag_loop():
    t = np.arange(0, 2, 0.01)
    loop = np.concatenate([t, t])  # a bag played twice: stamps jump back by 2 s
    chs = [(loop, np.sin(loop)), (loop, np.cos(loop))]
    a = _aligner(n=2)
    rows = []
    for i in range(loop.size):
        a.push(0, loop[i], chs[0][1][i])
        a.push(1, loop[i], chs[1][1][i])
        rows.append(a.pop_ready(loop[i]))
    t_s = np.concatenate([r[0] for r in rows])
    x_s = np.concatenate([r[1] for r in rows])
    assert a.stats.resets == 1
    assert a.stats.channels[0].backwards == 1
    reset = [e for e in a.events() if e.kind == 'reset'][0]
    assert 'went back' in reset.reason and reset.channel == 0
    grid = np.arange(0, 399) / FS  # 0 .. 1.99 s on each pass
    assert_allclose(t_s, np.concatenate([grid, grid]), atol=1e-12)
    assert_allclose(x_s[:, 0], np.sin(t_s), atol=2e-5)
    # offline, the second pass (a backwards jump: its stamps never pass 1.99 s again) is
    # dropped and counted, not sorted into the first
    off = align([c[0] for c in chs], [c[1] for c in chs], FS, max_gap_s=0.1)
    st = off.stats.channels[0]
    assert st.backwards == 1 and st.backwards_dropped == t.size and st.duplicates == 0
    assert st.dropped == t.size and st.accepted == t.size
    assert_allclose(off.t, grid, atol=1e-12)
    assert_allclose(off.X[:, 0], np.sin(grid), atol=2e-5)


def test_clean_samples_drops_a_message_with_any_bad_field():
    """A message's fields are one sample: NaN or an absurd value in one drops them all."""
    t = np.arange(0, 1, 0.01)
    V = np.column_stack([t, 2 * t, 3 * t])
    V[10, 1], V[20, 2], V[30, 0] = np.nan, 1e300, np.inf
    t[40] = np.nan
    cs = clean_samples(t, V, max_gap_s=0.1, name="topic 'hitch/wrench'")
    assert cs.stats.nonfinite == 4 and cs.stats.accepted == t.size - 4
    assert cs.values.shape == (t.size - 4, 3)
    assert_allclose(cs.values, cs.stamps[:, None] * [1, 2, 3])
    assert cs.stats.gaps == 4 and cs.longest_gap_s == pytest.approx(0.02)
    assert cs.gap_s == pytest.approx(4 * 0.01)       # each hole is one interval too long
    g = grid([cs], 100.0, max_gap_s=0.1)
    assert g.X.shape[1] == 3 and len(g.stats.channels) == 3 and g.valid_mask.all()


def test_a_grid_with_an_output_is_a_record_of_its_inputs_and_output():
    """Inputs: every other column, 0 on the rows an input is invalid; y: the output's column."""
    t = np.arange(200) / 100.0
    a_t = np.delete(t, np.s_[50:80])             # input a misses 0.50..0.79 s: a long gap
    streams = [clean_samples(a_t, np.sin(a_t), max_gap_s=0.05),
               clean_samples(t, np.cos(t), max_gap_s=0.05),
               clean_samples(t, 2 * t, max_gap_s=0.05)]
    g = replace(grid(streams, 100.0, max_gap_s=0.05),
                columns={'a': [0], 'b': [1], 'seat': [2]}, output='seat', source='rig')
    gap = (g.t > 0.495) & (g.t < 0.795)
    assert gap.sum() == 30 and g.input_columns == [0, 1]
    assert_array_equal(g.inputs_valid, ~gap)
    assert_array_equal(g.valid, ~gap)
    assert_array_equal(g.inputs[gap], 0.0)
    assert_allclose(g.inputs[~gap], np.column_stack([np.sin(g.t), np.cos(g.t)])[~gap],
                    atol=1e-12)
    assert_allclose(g.y, 2 * g.t, atol=1e-12)     # the output is valid on every row
    plain = replace(g, output='')                # no output: every column is an input
    assert plain.input_columns == [0, 1, 2]
    with pytest.raises(SignalError, match='output needs one column, not 0'):
        _ = plain.y
    with pytest.raises(SignalError, match="rig: output 'hitch' is not a stream of the grid"):
        _ = replace(g, output='hitch').inputs


def test_reversed_stamps_are_refused_not_sorted():
    t = np.arange(0, 1, 0.01)[::-1]
    with pytest.raises(SignalError, match=r"topic 'x': 99 of 99 header stamps step backwards"
                                          r'.*run in reverse'):
        clean_samples(t, np.sin(t), max_gap_s=0.1, name="topic 'x'")
    with pytest.raises(SignalError, match='run in reverse'):
        align([t], [t], 100.0, max_gap_s=0.1)


# -- silent channels -----------------------------------------------------------------------
def _silent_case(a, t_stop, t_resume, t_end=3.0):
    """Channel 0 at 100 Hz throughout; channel 1 silent in (t_stop, t_resume)."""
    rows = []
    for ti in np.arange(0, t_end, 0.01) + 0.001:
        a.push(0, ti, ti)
        if not t_stop < ti < t_resume:
            a.push(1, ti, 2 * ti)
        rows.append(a.pop_ready(ti))
    return np.concatenate([r[0] for r in rows]), np.concatenate([r[1] for r in rows])


def test_silent_channel_stops_the_stream():
    a = _aligner(n=2, max_latency_s=0.05, max_gap_s=0.5)
    t_s, x_s = _silent_case(a, 1.0, 1.2)
    ev = a.events()
    silent = [e for e in ev if e.kind == 'silent']
    assert silent and all(e.channel == 1 for e in silent)
    assert a.stats.breaks == 1 and a.stats.resets == 1
    assert 'sends again' in [e for e in ev if e.kind == 'reset'][0].reason
    # no row between the last sample before the silence and the restart
    assert not ((t_s > 0.991 + 1e-9) & (t_s < 1.201)).any()
    assert_allclose(x_s, np.column_stack([t_s, 2 * t_s]), rtol=1e-12, atol=1e-12)
    assert a.stats.channels[1].silent_rows == 0
    assert a.stats.channels[0].discarded > 0
    assert not a.broken and t_s[-1] > 2.9


@pytest.mark.parametrize('policy', ['hold', 'zero'])
def test_silent_channel_hold_or_zero(policy):
    a = _aligner(n=2, max_latency_s=0.05, max_gap_s=0.5, on_silent=policy)
    t_s, x_s = _silent_case(a, 1.0, 1.2)
    assert a.stats.resets == 0 and a.stats.breaks == 0
    assert_allclose(np.diff(t_s), 1 / FS, rtol=1e-6)  # no hole in the grid
    assert_allclose(x_s[:, 0], t_s, rtol=1e-12, atol=1e-12)
    filled = a.stats.channels[1].silent_rows
    held = ~np.isclose(x_s[:, 1], 2 * t_s, rtol=1e-12, atol=1e-12)
    assert held.sum() == filled > 0
    expect = 2 * 0.991 if policy == 'hold' else 0.0
    assert_allclose(x_s[held, 1], expect, rtol=1e-12)
    assert (t_s[held] > 0.991).all() and (t_s[held] < 1.201).all()
    kinds = [(e.kind, e.channel) for e in a.events()]
    assert ('silent', 1) in kinds and ('recovered', 1) in kinds


def test_channel_that_never_sends():
    a = _aligner(n=2, max_latency_s=0.1)
    for ti in np.arange(0, 20, 0.001):
        a.push(0, ti, 1.0)
        if int(ti * 1000) % 50 == 0:
            t_s, _ = a.pop_ready(ti)
            assert t_s.size == 0
    ev = a.events()
    assert [e.kind for e in ev] == ['waiting'] and ev[0].channel == 1
    assert a.buffer_lengths()[0] <= 0.1 * 1000 + 2 and not a.started
    assert a.silent_channels(20.0) == [1]
    z = _aligner(n=2, max_latency_s=0.1, on_silent='zero')
    rows = []
    for ti in np.arange(0, 1, 0.01):
        z.push(0, ti, 1.0)
        rows.append(z.pop_ready(ti))
    t_z = np.concatenate([r[0] for r in rows])
    x_z = np.concatenate([r[1] for r in rows])
    # starts once the latency has expired, then follows now - max_latency
    assert t_z[0] == pytest.approx(0.0) and t_z[-1] == pytest.approx(0.89)
    assert_allclose(np.diff(t_z), 1 / FS)
    assert_allclose(x_z, np.column_stack([np.ones(t_z.size), np.zeros(t_z.size)]))
    assert z.stats.channels[1].silent_rows == t_z.size


# -- memory ----------------------------------------------------------------------------
def test_buffers_bounded_by_latency_times_rate():
    cap_expected = math.ceil(2 * 0.1 * 500.0) + 8
    a = StreamAligner(2, FS, max_latency_s=0.1, max_gap_s=0.05, max_input_rate_hz=500.0)
    assert a.buffer_cap == cap_expected
    t = np.arange(0, 4, 0.002)
    _push(a, 0, t, np.sin(t))  # nobody pops: hard cap
    _push(a, 1, t, np.cos(t))
    # before the start (channel 1 missing) channel 0 keeps only the latency window
    assert a.buffer_lengths()[0] <= 0.1 * 500 + 2
    # channel 1 alone is pruned to its latency window whenever it reaches the hard cap
    assert 0.1 * 500 <= a.buffer_lengths()[1] <= a.buffer_cap
    st = a.stats.channels[1]
    assert st.received == st.accepted + st.overflow == t.size
    b = StreamAligner(2, FS, max_latency_s=0.1, max_gap_s=0.05, max_input_rate_hz=500.0)
    longest = 0
    for i in range(0, t.size, 7):
        _push(b, 0, t[i:i + 7], np.sin(t[i:i + 7]))
        _push(b, 1, t[i:i + 7], np.cos(t[i:i + 7]))
        b.pop_ready(t[min(i + 6, t.size - 1)])
        longest = max(longest, *b.buffer_lengths())
    assert longest <= 7 + 2  # one chunk plus the bracketing samples
    assert b.stats.channels[0].overflow == 0
    assert b.stats.rows == pytest.approx(4 * FS, abs=2)


def test_event_list_is_bounded():
    a = StreamAligner(1, 100.0, max_latency_s=0.1, max_gap_s=0.05, max_events=5)
    for k in range(20):
        a.reset(f'manual {k}')
    ev = a.events()
    assert len(ev) == 5 and ev[-1].reason == 'manual 19'
    assert a.stats.events_dropped == 15 and a.stats.resets == 20
    assert a.events() == []


# -- arguments ---------------------------------------------------------------------------
def test_invalid_arguments():
    with pytest.raises(SignalError, match='on_silent'):
        StreamAligner(2, 100.0, max_latency_s=0.1, max_gap_s=0.05, on_silent='ignore')
    with pytest.raises(SignalError, match='fs'):
        StreamAligner(2, 0.0, max_latency_s=0.1, max_gap_s=0.05)
    with pytest.raises(SignalError, match='max_latency_s'):
        StreamAligner(2, 100.0, max_latency_s=-1.0, max_gap_s=0.05)
    a = StreamAligner(2, 100.0, max_latency_s=0.1, max_gap_s=0.05)
    with pytest.raises(SignalError, match='out of range'):
        a.push(2, 0.0, 1.0)
    with pytest.raises(SignalError, match='do not overlap'):
        align([[0.0, 1.0], [2.0, 3.0]], [[0, 1], [0, 1]], 10.0, max_gap_s=2.0)
    with pytest.raises(SignalError, match='no finite'):
        align([[np.nan]], [[1.0]], 10.0, max_gap_s=1.0)


def test_reset_reports_complete_rows_not_popped():
    a = StreamAligner(2, 100.0, max_latency_s=0.2, max_gap_s=0.1)
    t = np.arange(0, 1, 0.01)
    _push(a, 0, t, t)
    _push(a, 1, t, t)
    a.pop_ready(0.5)  # emits every covered row: 0 .. 0.99 s
    _push(a, 0, t + 1.0, t + 1.0)
    _push(a, 1, t + 1.0, t + 1.0)  # rows 1.00 .. 1.99 s complete, not popped
    a.push(0, 0.0, 0.0)  # clock reset
    reset = [e for e in a.events() if e.kind == 'reset'][0]
    assert a.stats.rows_discarded == 100 and '100 complete rows' in reset.reason


def test_settings_can_change_while_streaming():
    a = StreamAligner(1, 100.0, max_latency_s=0.1, max_gap_s=0.05, max_input_rate_hz=100.0)
    assert a.buffer_cap == math.ceil(2 * 0.1 * 100) + 8
    a.max_latency_s = 0.5
    assert a.buffer_cap == math.ceil(2 * 0.5 * 100) + 8
    a.on_silent = 'zero'
    with pytest.raises(SignalError, match='on_silent'):
        a.on_silent = 'skip'
    with pytest.raises(SignalError, match='max_gap_s'):
        a.max_gap_s = float('nan')
    fixed = StreamAligner(1, 100.0, max_latency_s=0.1, max_gap_s=0.05, buffer_cap=16)
    fixed.max_latency_s = 1.0
    assert fixed.buffer_cap == 16


def test_nominal_interval_is_the_median_of_the_last_intervals():
    # a steady clock (the interval leaving the window often equals the one arriving: the
    # median is kept) with jittered stretches (it is recomputed): statistics.median of
    # the last N_INTERVALS intervals at every sample
    rng = np.random.default_rng(7)
    steps = np.full(400, 0.005)
    steps[100:140] += rng.uniform(-5e-4, 5e-4, 40)
    steps[250:] = np.where(rng.random(150) < 0.5, 0.005, 0.00499)
    t = (1.7e9 + np.cumsum(steps)).tolist()
    a = _aligner(n=1, max_latency_s=0.5, max_gap_s=0.5)
    for i, ti in enumerate(t):
        a.push(0, ti, 0.0)
        d = np.diff(t[:i + 1])[-N_INTERVALS:].tolist()
        nom = a.stats.channels[0].nominal_interval_s
        if len(d) < MIN_INTERVALS:
            assert math.isnan(nom)
        else:
            assert nom == statistics.median(d), i
