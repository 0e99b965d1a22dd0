# SPDX-License-Identifier: Apache-2.0
"""
Benchmark: start-up, ``vibtx --help`` and the seat_predictor's first log line.

Each command runs as a fresh process, interleaved round by round with a bare
``python -c 'import numpy'`` (the floor of any numpy program), so each ratio compares
the two on the same machine state. ``vibtx --help`` is timed in CPU seconds of the
child (``resource.getrusage(RUSAGE_CHILDREN)``: on a shared machine wall time measures
the neighbours); the seat_predictor (``rear_mounted``: rclpy, parameters, then the
model, FRFs, impulse responses and the ISO 2631-1 weighting) in wall seconds from the
start of the process to its first log line (what an operator waits for: the node says
what it builds before it imports the engine) and to its subscriptions (the last
"waiting for the first message" line: the node hears its inputs from then on). Goals on
an idle machine: ``vibtx --help`` <= 0.4 s, the first log line <= 0.8 s (the
subscriptions have no goal: the model and its weighting take what they take); the
records give the ratios to the numpy import, which hold on a loaded machine too.
"""

from __future__ import annotations

import os
import resource
import shutil
import signal
import subprocess
import sys
import time

__all__ = ['run']

NUMPY = [sys.executable, '-c', 'import numpy']
HELP = [sys.executable, '-m', 'vibtx_ros.cli', '--help']
#: an analysis command's start: its module and the model code, scipy.signal / scipy.stats
#: left to first use (what every run that stops at its arguments or its bag pays)
ANALYZE_HELP = [sys.executable, '-m', 'vibtx_ros.cli', 'analyze', '--help']
DOMAIN = 231


def _cpu(argv: list[str]) -> tuple[float, float]:
    """CPU and wall seconds of one run of ``argv``."""
    before, w0 = resource.getrusage(resource.RUSAGE_CHILDREN), time.perf_counter()
    subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=120,
                   check=False)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return cpu, time.perf_counter() - w0


def _first_log(exe: str) -> tuple[float | None, float | None]:
    """Wall seconds from the start of the seat_predictor to its first log line, and to ready."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               RCUTILS_LOGGING_BUFFERED_STREAM='0', PYTHONUNBUFFERED='1')
    t0 = time.perf_counter()
    p = subprocess.Popen([exe, '--ros-args', '-p', 'model_config:=rear_mounted.yaml'],
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
    took = ready = None
    waiting = 0
    try:
        for line in p.stdout:
            if '[seat_predictor]' in line and took is None:
                took = time.perf_counter() - t0
            if 'waiting for the first message' in line:
                waiting += 1
                if waiting == 3:   # rear_mounted: front wheel, rear wheel, hitch
                    ready = time.perf_counter() - t0
                    break
    finally:
        p.send_signal(signal.SIGINT)
        try:
            p.wait(timeout=20)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
    return took, ready


def run(quick: bool = False) -> list[dict]:
    """
    Time ``vibtx --help`` and the seat_predictor's start against ``import numpy``.

    Parameters
    ----------
    quick : bool, optional
        3 rounds instead of 7.

    Returns
    -------
    list of dict
        The ``vibtx --help`` and ``vibtx analyze --help`` records (CPU s) and the
        seat_predictor records (wall s).
    """
    rounds = 3 if quick else 7
    exe = shutil.which('seat_predictor')
    numpy_cpu, numpy_wall, help_cpu, node_wall, node_ready = [], [], [], [], []
    analyze_cpu = []
    for _ in range(rounds):
        c, w = _cpu(NUMPY)
        numpy_cpu.append(c)
        numpy_wall.append(w)
        help_cpu.append(_cpu(HELP)[0])
        analyze_cpu.append(_cpu(ANALYZE_HELP)[0])
        if exe:
            first, ready = _first_log(exe)
            node_wall.append(first)
            node_ready.append(ready)
    base = {'rounds': rounds, 'import_numpy_cpu_s': numpy_cpu, 'import_numpy_wall_s': numpy_wall,
            'loadavg': os.getloadavg()}
    h, nc = min(help_cpu), min(numpy_cpu)
    recs = [{'name': 'start: vibtx --help (CPU s)', 'ours_s': h,
             'peer': "python -c 'import numpy' (CPU s)", 'peer_s': nc, 'ratio': nc / h,
             'limit': None, 'limit_s': None, 'n': rounds,
             'params': dict(base, runs_s=help_cpu, x_import_numpy=h / nc, goal='<= 0.4 s idle',
                            check=f'ok: {h / nc:.2f}x import numpy')}]
    a = min(analyze_cpu)
    recs.append({'name': 'start: vibtx analyze --help (CPU s)', 'ours_s': a,
                 'peer': "python -c 'import numpy' (CPU s)", 'peer_s': nc, 'ratio': nc / a,
                 'limit': None, 'limit_s': None, 'n': rounds,
                 'params': dict(base, runs_s=analyze_cpu, x_import_numpy=a / nc,
                                goal='none (numpy, scipy.linalg, the model code)',
                                check=f'ok: {a / nc:.2f}x import numpy')})
    good = [w for w in node_wall if w is not None]
    if good:
        nw, nn = min(good), min(numpy_wall)
        recs.append({'name': 'start: seat_predictor rear_mounted to its first log line (wall s)',
                     'ours_s': nw, 'peer': "python -c 'import numpy' (wall s)", 'peer_s': nn,
                     'ratio': nn / nw, 'limit': None, 'limit_s': None, 'n': len(good),
                     'params': dict(base, runs_s=node_wall, x_import_numpy=nw / nn,
                                    goal='<= 0.8 s idle',
                                    check=f'ok: {nw / nn:.2f}x import numpy')})
        ready = [w for w in node_ready if w is not None]
        if ready:
            nr = min(ready)
            recs.append({'name': 'start: seat_predictor rear_mounted to its subscriptions '
                                 '(wall s)', 'ours_s': nr,
                         'peer': "python -c 'import numpy' (wall s)", 'peer_s': nn,
                         'ratio': nn / nr, 'limit': None, 'limit_s': None, 'n': len(ready),
                         'params': dict(base, runs_s=node_ready, x_import_numpy=nr / nn,
                                        goal='none (the model, FIRs and weighting)',
                                        check=f'ok: {nr / nn:.2f}x import numpy')})
    else:
        recs.append({'name': 'start: seat_predictor first log line', 'ours_s': None,
                     'peer': None, 'peer_s': None, 'ratio': None, 'limit': None,
                     'limit_s': None, 'n': 0,
                     'params': {'check': 'not available: seat_predictor (ROS) not installed'
                                if not exe else 'FAIL: no log line'}})
    return recs
