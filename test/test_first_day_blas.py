# SPDX-License-Identifier: Apache-2.0
"""
The product decides its BLAS threads at every entry point (issue 24, "Fast by default").

Each process check runs a fresh interpreter with ``OPENBLAS_NUM_THREADS`` (and the other
thread variables) unset, imports numpy first (so the BLAS library is loaded with its own
default, ``os.cpu_count()`` threads on OpenBLAS) and then enters the product the way it is
started: ``vibtx_ros.cli.main`` (stopped right after the policy, before the parser), a
node executable's entry point (:mod:`vibtx_ros.nodes.entry`, with a probe node).
threadpoolctl, a reader independent of the product, reports the threads afterwards. The
fleet's worker processes and dask tasks are checked in this process (they call the same
policy).
"""

import json
import os
import signal
import subprocess
import sys

import pytest

threadpoolctl = pytest.importorskip('threadpoolctl')

_PROBE = """
import json, sys, types
import numpy, threadpoolctl
def blas():
    return [i['num_threads'] for i in threadpoolctl.threadpool_info()
            if i['user_api'] == 'blas']
before = max(blas())
{enter}
print(json.dumps({{'before': before, 'after': blas()}}))
"""

_CLI = """
from vibtx_ros import cli
def stop(*args, **kwargs):
    raise SystemExit(0)
cli.build_parser = stop
try:
    cli.main(['--version'])
except SystemExit:
    pass
"""

_NODE = """
seen = {}
mod = types.ModuleType('vibtx_ros.nodes._probe_node')
mod.main = lambda: seen.setdefault('threads', blas())
sys.modules['vibtx_ros.nodes._probe_node'] = mod
from vibtx_ros.nodes import entry
entry._run('_probe_node')
assert seen['threads'] == blas(), seen
"""

_POLICY = """
from vibtx_ros import blas as policy
policy.apply()
"""

_UNSET = ('OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS', 'OMP_NUM_THREADS', 'VIBTX_BLAS_THREADS')


def _run(enter: str, **env_over) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in _UNSET}
    env.update(env_over)
    out = subprocess.run([sys.executable, '-c', _PROBE.format(enter=enter)], env=env,
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr[-2000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize('enter', [_CLI, _NODE], ids=['cli', 'node'])
def test_entry_points_use_one_blas_thread(enter):
    got = _run(enter)
    if got['before'] == 1:
        pytest.skip('this machine gives OpenBLAS one thread by default (1 core)')
    assert got['after'] and set(got['after']) == {1}, got


def test_vibtx_blas_threads_overrides():
    got = _run(_POLICY, VIBTX_BLAS_THREADS='2')
    assert set(got['after']) == {2}, got
    got = _run(_POLICY, VIBTX_BLAS_THREADS='default')
    assert set(got['after']) == {got['before']}, got


def test_an_explicit_openblas_num_threads_is_respected():
    got = _run(_POLICY, OPENBLAS_NUM_THREADS='2')
    assert got['before'] == 2 and set(got['after']) == {2}, got


def test_fleet_workers_and_dask_tasks_apply_the_policy(monkeypatch):
    from vibtx_ros.analysis import fleet

    calls = []
    monkeypatch.setattr(fleet.blas, 'apply', lambda: calls.append('apply'))
    monkeypatch.setattr(fleet, '_safe', lambda *a: calls.append(('safe', a)) or 'result')
    old = signal.getsignal(signal.SIGINT)
    try:
        fleet._worker_init()
    finally:
        signal.signal(signal.SIGINT, old)
    assert calls == ['apply']
    assert fleet._dask_task('bag', 'model') == 'result'
    assert calls[1:] == ['apply', ('safe', ('bag', 'model'))]


def test_decide_reads_the_environment():
    from vibtx_ros import blas

    assert blas.decide({})[0] == 1
    assert blas.decide({'VIBTX_BLAS_THREADS': '3'})[0] == 3
    assert blas.decide({'VIBTX_BLAS_THREADS': '3', 'OPENBLAS_NUM_THREADS': '2'})[0] == 3
    assert blas.decide({'OMP_NUM_THREADS': '4'})[0] is None
    n, why = blas.decide({'VIBTX_BLAS_THREADS': 'many'})
    assert n == 1 and 'many' in why
    env = {}
    assert blas.apply(env) == 1 and env['OPENBLAS_NUM_THREADS'] == '1'
