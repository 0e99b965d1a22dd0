# SPDX-License-Identifier: Apache-2.0
"""
Benchmarks behind every speed claim, run by ``vibtx bench``.

Each module has ``run(quick=False) -> list[dict]`` returning records
``{"name", "ours_s", "peer", "peer_s", "ratio", "limit", "limit_s", "n",
"params"}`` (``ratio = peer_s / ours_s``), see :mod:`vibtx_ros.commands.bench`.
:func:`best_of` is the one timing loop they share.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TypeVar

__all__ = ['best_of']

T = TypeVar('T')


def best_of(fn: Callable[[], T], repeat: int) -> tuple[float, float, T]:
    """
    Run ``fn()`` ``repeat`` times and keep the fastest run on two clocks.

    On a shared machine the wall clock (:func:`time.perf_counter`) also
    counts the time the neighbours hold the cores; the CPU time of this
    process (:func:`time.process_time`, all its threads) does not. For
    single-threaded code (numpy/scipy with BLAS limited to one thread, see
    :func:`vibtx_ros.bench.peers.blas_threads`) both agree on an idle
    machine.

    Parameters
    ----------
    fn : callable
        The work to time, without arguments.
    repeat : int
        Number of runs (at least 1).

    Returns
    -------
    wall_s : float
        Shortest wall time of one run, s.
    cpu_s : float
        Shortest CPU time of one run, s (minimized separately).
    out : object
        What the last run returned.
    """
    wall = cpu = float('inf')
    out = None
    for _ in range(max(int(repeat), 1)):
        t, c = time.perf_counter(), time.process_time()
        out = fn()
        cpu = min(cpu, time.process_time() - c)
        wall = min(wall, time.perf_counter() - t)
    return wall, cpu, out
