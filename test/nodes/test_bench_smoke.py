# SPDX-License-Identifier: Apache-2.0
"""
Smoke tests of the node and bag benchmarks: the machinery runs and answers right.

Small sizes only (one rate, a 10 s bag): the numbers are not asserted, the
records' shape and their checks are. The checks themselves compare with
independent truths: the predictor's output with the analytic step response
of its FIR to constant inputs, the echo's with its inputs, ``read_fields``
with a plain ``deserialize_cdr`` loop.
"""

import math
import os

import pytest

from vibtx_ros.bench import bag as bag_bench
from vibtx_ros.bench import node as node_bench

KEYS = {'name', 'ours_s', 'peer', 'peer_s', 'ratio', 'limit', 'limit_s', 'n', 'params'}


def _well_formed(rec):
    assert set(rec) == KEYS, rec.keys()
    assert isinstance(rec['params'], dict)
    assert isinstance(rec['params']['check'], str)
    for k in ('ours_s', 'peer_s', 'limit_s', 'ratio'):
        assert rec[k] is None or (isinstance(rec[k], float) and math.isfinite(rec[k])), k
    if rec['ours_s'] and rec['peer_s']:
        assert rec['ratio'] == pytest.approx(rec['peer_s'] / rec['ours_s'], rel=1e-12)


@pytest.mark.slow(reason='the node benchmark: echo and predictor processes at one rate')
@pytest.mark.ros
@pytest.mark.xdist_group('realtime')   # lossless at a wall-clock rate: one such test at a time
@pytest.mark.timeout(240)
def test_node_bench_one_rate():
    """One 200 Hz rung for the echo node and the predictor: records well formed, checks ok."""
    s = node_bench.Settings(configs=('tractor.yaml',), warmup_s=0.3, duration_s=0.8,
                            tail_s=0.2, repeat=3, trials=1, echo_ladder=(200.0,),
                            pred_ladder=(200.0,), bisect=0, variants=(), base_only=(),
                            ready_timeout_s=180.0, base_hz=200.0)
    recs = node_bench.run_settings(s)
    assert [r['name'].split(' (')[0].split(' at ')[0] for r in recs] == [
        'node max lossless input rate', 'node CPU s per 1000 input messages',
        'node median stamp-to-output latency', 'node p99 stamp-to-output latency']
    for r in recs:
        _well_formed(r)
        assert r['params']['check'].startswith('ok'), r['params']['check']
    rate = recs[0]
    # The only rung passed for both: 1 / (200 Hz x 2 inputs) s per input message.
    assert rate['ours_s'] == pytest.approx(1.0 / 400.0, rel=1e-12)
    assert rate['limit_s'] == pytest.approx(1.0 / 400.0, rel=1e-12)
    assert 'ok predictor/events' in rate['params']['check']
    assert 'ok echo/events' in rate['params']['check']
    cpu, med, p99 = (r['ours_s'] for r in recs[1:])
    assert cpu > 0 and 0 < med <= p99
    # Every process the benchmark started is gone.
    mine = [p for p in os.popen('ps -eo ppid,args').read().splitlines()
            if 'vibtx_ros.bench.ros.' in p and p.split()[0] == str(os.getpid())]
    assert not mine, mine


@pytest.mark.slow(reason='each reader of the bag benchmark runs in its own process')
@pytest.mark.timeout(240)
def test_bag_bench_tiny_bag(tmp_path):
    """A 10 s bag (tractor inputs + seat): every reader sees every message, checks ok."""
    # every reader once (one round of the decoding limit too): a smoke test, not a measure
    recs = bag_bench.run_bag(10.0, repeat=1, folder=tmp_path, config='tractor.yaml',
                             limit_repeat=1)
    # analyze_bag, read_fields, vs read + decompress (CRCs checked, and not), vs Foxglove mcap
    assert len(recs) == 5
    for r in recs:
        _well_formed(r)
        assert r['params']['check'].startswith('ok'), r['params']['check']
        assert r['params']['messages'] == 3 * 5000
        assert r['ours_s'] > 0 and r['peer_s'] > 0 and r['limit_s'] > 0
        mem = r['params']['memory']
        assert all(m['peak_rss_mb'] >= m['rss_before_work_mb'] > 0 for m in mem.values())
    # The cache is reused, not rewritten.
    bags = [p for p in tmp_path.iterdir() if p.name.startswith('bag_')]
    assert len(bags) == 1 and bag_bench.bag_for(10.0, tmp_path, 'tractor.yaml') == bags[0]
