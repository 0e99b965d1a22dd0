# SPDX-License-Identifier: Apache-2.0
"""
Benchmark: the product's BLAS thread policy (:mod:`vibtx_ros.blas`) on the user's commands.

Two commands as a user types them, each in a fresh process with ``OPENBLAS_NUM_THREADS``,
``MKL_NUM_THREADS`` and ``OMP_NUM_THREADS`` unset (an activated venv, a colcon install):

* the main job, ``vibtx report`` (the sample bag through the predictor, the analysis, the
  likely causes, the report folder; ``--bag bags/rear_mounted_worn``);
* ``vibtx update bags/rear_mounted_worn --config rear_mounted``.

* **ours**: as shipped: the product sets one BLAS thread at start;
* **peer**: the same command with ``VIBTX_BLAS_THREADS=default``: the BLAS libraries'
  own defaults (OpenBLAS: one thread per core), what the product did before the policy.

Wall seconds of the whole process, best of ``n``; ``ratio = peer / ours`` (> 1: the policy
is faster). The models are small, so threads buy nothing and cost a hand-off per call; on
a loaded machine the hand-offs wait for a core (issue 24 measured 51 s against 12.5 s for
``vibtx report``). Check: both runs exit 0.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from vibtx_ros.resources import bag_path

__all__ = ['run']

_UNSET = ('OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS', 'OMP_NUM_THREADS', 'VIBTX_BLAS_THREADS')


def _vibtx() -> list[str]:
    exe = Path(sys.executable).parent / 'vibtx'
    return [str(exe)] if exe.exists() else [sys.executable, '-m', 'vibtx_ros.cli']


def _time(args: list[str], policy: bool, n: int) -> tuple[float, int, str]:
    env = {k: v for k, v in os.environ.items() if k not in _UNSET}
    if not policy:
        env['VIBTX_BLAS_THREADS'] = 'default'
    best, code, tail = float('inf'), 0, ''
    for _ in range(n):
        t = time.perf_counter()
        out = subprocess.run(args, env=env, capture_output=True, text=True, check=False)
        best = min(best, time.perf_counter() - t)
        if out.returncode != 0:
            code, tail = out.returncode, (out.stderr or out.stdout).strip()[-300:]
    return best, code, tail


def run(quick: bool = False) -> list[dict]:
    """
    Time both commands with and without the policy (see the module docstring).

    Parameters
    ----------
    quick : bool
        One run each instead of the best of two.

    Returns
    -------
    list of dict
        One record per command.
    """
    n = 1 if quick else 2
    bag = str(bag_path('rear_mounted_worn'))
    records = []
    with tempfile.TemporaryDirectory(prefix='vibtx_bench_threads_') as tmp:
        jobs = [('main job: vibtx report (rear_mounted_worn)',
                 _vibtx() + ['report', '--bag', bag, '--out', str(Path(tmp) / 'report')]),
                ('vibtx update rear_mounted_worn --config rear_mounted',
                 _vibtx() + ['update', bag, '--config', 'rear_mounted'])]
        for name, args in jobs:
            ours_s, c1, t1 = _time(args, True, n)
            peer_s, c2, t2 = _time(args, False, n)
            ok = c1 == 0 and c2 == 0
            check = (f'{"ok" if ok else "FAIL"}: exit {c1} with the policy, {c2} without; '
                     f'policy {ours_s:.1f} s vs library default {peer_s:.1f} s '
                     f'({peer_s / ours_s:.2f}x)' + (f'; {t1 or t2}' if not ok else ''))
            records.append({
                'name': f'{name}, BLAS threads: product policy (1)',
                'ours_s': ours_s, 'peer': 'the same, VIBTX_BLAS_THREADS=default '
                                         f'({os.cpu_count()} threads)',
                'peer_s': peer_s, 'ratio': peer_s / ours_s, 'limit': None, 'limit_s': None,
                'n': n, 'params': {'check': check}})
    return records
