# SPDX-License-Identifier: Apache-2.0
"""The ROS-free predictor engine: truth, determinism, measured FRFs, bad input, memory."""

import math
from dataclasses import replace

import numpy as np
import pytest

from vibtx_ros.dynamics.config import load_model
from vibtx_ros.dynamics.frf import FRF
from vibtx_ros.dynamics.frf_model import FRFModel
from vibtx_ros.dynamics.uff import write_uff58
from vibtx_ros.engine.predictor import PredictorParams, SeatPredictor, load_predictor_model, replay
from vibtx_ros.signal.iso2631 import ExposureMeter, exposure_metrics
from vibtx_ros.sim.simulator import simulate_scenario

FS = 250.0


@pytest.fixture(scope='module')
def tractor():
    return load_model('tractor')


@pytest.fixture(scope='module')
def scenario():
    return simulate_scenario(load_model('tractor', reduce=False), profile_class='C', speed=2.0,
                             duration=40.0, fs=FS, seed=3, start_time=50.0)


def _streams(sc, jitter=0.0, seed=0):
    rng = np.random.default_rng(seed)
    out = {}
    for topic, s in sc.topics.items():
        if topic.lstrip('/') == 'seat/accel':
            continue
        recv = s.stamps + 0.002 + jitter * rng.random(len(s))
        out[topic.lstrip('/')] = replace(s, receive_times=recv)
    return out


@pytest.fixture(scope='module')
def replayed(tractor, scenario):
    """``replay()`` of the scenario's inputs, default parameters (read-only: two tests)."""
    return replay(tractor, _streams(scenario), PredictorParams(fs=FS))


def test_replay_matches_full_model_simulation(scenario, replayed):
    """FIR path (DC blocker on) vs exact time integration of the full model: < 1 % r.m.s."""
    run = replayed
    t, y, pred = run.t, run.y, run.predictor   # a typed result that also unpacks
    assert tuple(run) == (t, y, pred)
    truth = dict(zip(np.round(np.asarray(scenario.t) * FS).astype(int),
                     scenario.seat_true, strict=True))
    keep = t >= t[0] + pred.settling_times()['start_s']  # the settling the exposure skips
    ref = np.array([truth[int(round(s * FS))] for s in t[keep]])
    rel = np.sqrt(np.mean((y[keep] - ref) ** 2) / np.mean(ref ** 2))
    assert keep.sum() > 10 * FS
    assert rel < 0.01, rel


def test_node_schedule_is_bit_for_bit_replay(tractor, scenario):
    """feed() per message in receive order == replay(): identical floats."""
    streams = _streams(scenario, jitter=0.004, seed=1)
    t_r, y_r, _ = replay(tractor, streams, PredictorParams(fs=FS))
    pred = SeatPredictor(tractor, PredictorParams(fs=FS))
    events = []
    for inp in tractor.inputs:
        s = streams[inp.topic]
        stamps, values, recv = s.stamps, s.values, s.receive_times
        k = pred.channel_index(inp.channels[0].name)
        events += [(recv[i], stamps[i], k, values[i, 0]) for i in range(len(stamps))]
    events.sort(key=lambda e: e[0])
    ts, ys = [], []
    for _, st, k, v in events:
        a, b = pred.feed(k, float(st), float(v))
        ts.append(a)
        ys.append(b)
    assert np.array_equal(np.concatenate(ts), t_r)
    assert np.array_equal(np.concatenate(ys), y_r)


def test_any_interleaving_of_the_inputs_gives_the_same_bits(tractor, scenario):
    """
    Any interleaving of the inputs' messages gives the same predictions to the bit.

    DDS keeps the order within a topic, not across topics: the rear wheel's messages
    one message or 0.4 s late (within max_latency) change nothing. Grid rows take a
    sample's value exactly where its stamp is on the row (whether or not the next sample
    has arrived), and the DC blocker and the convolver see whole blocks.
    """
    streams = _streams(scenario)
    params = PredictorParams(fs=FS, max_latency_s=1.0)
    chans = []
    for inp in tractor.inputs:
        s = streams[inp.topic]
        chans.append((inp.channels[0].name, s.stamps, s.values[:, 0]))

    def run(lag):
        pred = SeatPredictor(tractor, params)
        ks = [pred.channel_index(name) for name, _, _ in chans]
        n = len(chans[0][1])
        ts, ys = [], []
        for i in range(n + lag):
            for j, (k, (_, st, v)) in enumerate(zip(ks, chans, strict=True)):
                m = i - lag * j
                if 0 <= m < n:
                    a, b = pred.feed(k, float(st[m]), float(v[m]))
                    ts.append(a)
                    ys.append(b)
        return np.concatenate(ts), np.concatenate(ys)

    t0, y0 = run(0)
    for lag in (1, int(0.4 * FS)):
        t1, y1 = run(lag)
        assert np.array_equal(t1, t0) and np.array_equal(y1, y0), lag


def test_the_exposure_meters_every_row_when_a_poll_brings_many(tractor, scenario):
    """
    Rows that reach the predictor several at a time (grid at twice the input rate) all count.

    Truth: a meter fed the predictions of every complete block in one call; the rows of a
    poll that crossed a block boundary once went to the discarded block's list.
    """
    fs = 2 * FS
    pred = SeatPredictor(tractor, PredictorParams(fs=fs))
    streams = _streams(scenario)
    chans = [(pred.channel_index(inp.channels[0].name), streams[inp.topic].stamps,
              streams[inp.topic].values[:, 0]) for inp in tractor.inputs]
    ts, ys = [], []
    for m in range(int(32 * FS)):  # 32 s: the settling (26 s) and some counted rows
        for k, st, v in chans:
            t, y = pred.feed(k, float(st[m]), float(v[m]))
            ts.append(t)
            ys.append(y)
    starts = np.cumsum([len(y) for y in ys]) - [len(y) for y in ys]
    crossing = [a // 32 != (a + len(y) - 1) // 32
                for a, y in zip(starts, ys, strict=True) if len(y) > 1]
    assert sum(crossing) > 100  # polls of rows across a block boundary
    t, y = np.concatenate(ts), np.concatenate(ys)
    full = (len(y) // 32) * 32
    meter = pred.meter
    assert meter.n_samples + round(meter.excluded_s * fs) == full
    ref = ExposureMeter(fs, kind='Wk', exposure_s=pred.params.exposure_s)
    ref.update(y[:full], t[:full] >= pred.stream_stats()['settle_until'] - 1e-9 / fs)
    assert meter.n_samples == ref.n_samples > 5 * fs
    assert meter.metrics().a_w == pytest.approx(ref.metrics().a_w, rel=1e-9)


def test_measured_frf_file_gives_the_model_prediction(tractor, scenario, replayed, tmp_path):
    """
    Frf_file path: the model's own FRFs as UFF 58 (6 mHz lines) reproduce the model path.

    The difference is the linear interpolation between lines (0.46 % at 31 mHz lines).
    """
    f = np.linspace(0.0, FS / 2, 20001)
    H = tractor.frf_to_output(f)
    frf = FRF(f, H[:, None, :], (tractor.output.dof,), tuple(c.dof for c in tractor.channels),
              kind='transmissibility')
    path = tmp_path / 'seat.uff'
    write_uff58(path, frf)
    measured = load_predictor_model('tractor', str(path))
    assert isinstance(measured, FRFModel) and measured.state_space is None
    y_model = replayed.y   # the model path: replay(tractor, the same streams, the same p)
    _, y_meas, pm = replay(measured, _streams(scenario), PredictorParams(fs=FS))
    n = min(len(y_model), len(y_meas))
    rel = np.sqrt(np.mean((y_model[:n] - y_meas[:n]) ** 2) / np.mean(y_model[:n] ** 2))
    assert rel < 2e-3, rel
    assert pm.ir.tail_error.max() <= 1e-4 * 1.01  # the causal tail meets ir_tolerance


def test_nan_never_reaches_the_output(tractor):
    pred = SeatPredictor(tractor, PredictorParams(fs=FS))
    t = 10 + np.arange(2000) / FS
    x = np.sin(2 * np.pi * 2 * t)
    x[500:503] = np.nan
    ys = []
    for i in range(len(t)):
        for k in range(2):
            ys.append(pred.feed(k, t[i], x[i] if k == 0 else np.cos(t[i]))[1])
    y = np.concatenate(ys)
    assert len(y) > 1800 and np.all(np.isfinite(y))
    assert pred.health(t[-1])['front_wheel']['nonfinite'] == 3


@pytest.mark.parametrize('config, duration, hitch, rtol', [
    ('tractor', 24.0, 0.0, 0.01),
    ('rear_mounted', 34.0, 500.0, 0.02),   # ground motion and hitch forces, 5 channels
])
def test_fir_path_matches_the_full_model_with_and_without_hitch_forces(config, duration,
                                                                        hitch, rtol):
    """
    The FIR path alone (DC blocker off) vs exact time integration of the unreduced model.

    An ISO 8608 class C track at 2 m/s (rear wheel delayed by the wheelbase) and, with the
    rear-mounted machine, random hitch forces: the seat within 1 % / 2 % r.m.s. of the truth
    once the impulse responses have settled, a_w within 1 %. (This was proven through DDS by
    test/nodes/test_seat_predictor_truth.py; the node publishes the engine's values bit for
    bit: test/nodes/test_play.py.)
    """
    fs = 250.0
    sc = simulate_scenario(load_model(config, reduce=False), profile_class='C', speed=2.0,
                           duration=duration, fs=fs, hitch_force_rms=hitch,
                           hitch_torque_rms=hitch * 0.2, seed=7, start_time=1000.0)
    t, y, pred = replay(load_model(config), _streams(sc), PredictorParams(fs=fs,
                                                                          dc_window_s=0.0))
    truth = dict(zip(np.round(np.asarray(sc.t) * fs).astype(int), sc.seat_true,
                     strict=True))
    settled = t >= t[0] + (pred.ir_info['n_taps'] + 64) / fs
    assert settled.sum() > 6 * fs, settled.sum()
    ref = np.array([truth[int(round(s * fs))] for s in t[settled]])
    rel = np.sqrt(np.mean((y[settled] - ref) ** 2) / np.mean(ref ** 2))
    assert rel < rtol, f'{config}: r.m.s. error {100 * rel:.3f} % of the seat r.m.s.'
    aw_pred = exposure_metrics(y[settled], fs).a_w
    aw_true = exposure_metrics(ref, fs).a_w
    assert abs(aw_pred / aw_true - 1) < 0.01, (aw_pred, aw_true)


def test_engine_memory_is_bounded_at_ten_times_the_rate(tractor):
    """
    Inputs at 10x the nominal rate (2 kHz per wheel into a 200 Hz grid): nothing accumulates.

    Once the windows are full (DC blocker 1 s here, the aligner's buffers at their cap),
    each further 1.5 s of such input (6000 samples: 48 kB as float64, 190 kB as Python
    floats, if kept) leaves the engine's traced memory within 16 kB, and the aligner's
    buffers never pass their cap. (Was: a 30 s wall-clock RSS loop over DDS,
    test_seat_predictor_io.py::test_memory_bounded_at_ten_times_rate, which keeps a short
    DDS smoke test of the same input.)
    """
    import gc  # noqa: PLC0415
    import tracemalloc   # noqa: PLC0415

    fs_in = 2000.0
    pred = SeatPredictor(tractor, PredictorParams(fs=200.0, dc_window_s=1.0))
    out = np.zeros(1, dtype=np.int64)     # predictions made (this test keeps nothing else)

    def feed(t0, seconds):
        for i in range(int(seconds * fs_in)):
            ts = t0 + i / fs_in
            for k in (0, 1):
                out[0] += len(pred.feed(k, ts, math.sin(ts))[0])
            assert max(pred.aligner.buffer_lengths()) <= pred.aligner.buffer_cap
        gc.collect()      # garbage is not kept memory
        return tracemalloc.get_traced_memory()[0]

    tracemalloc.start()
    try:
        used = [feed(1000.0, 2.0)]
        n0 = int(out[0])
        used += [feed(1002.0, 1.5), feed(1003.5, 1.5)]
    finally:
        tracemalloc.stop()
    assert out[0] - n0 > 0.9 * 3.0 * 200.0, out[0] - n0    # predictions kept flowing
    grown = np.diff(used)
    assert np.all(grown < 16_000), f'the engine kept {grown / 1e3} kB per 1.5 s of input'
