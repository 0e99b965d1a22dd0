# SPDX-License-Identifier: Apache-2.0
"""
Start-up budget: ``vibtx --help`` imports nothing heavy, and costs less than ``import numpy``.

The CPU time of whole processes (``resource.getrusage(RUSAGE_CHILDREN)``: on a shared
machine wall time measures the neighbours), ``vibtx --help`` and a bare
``python -c 'import numpy'`` interleaved in the same run, the best of three each,
compared as a ratio so the test holds on a slow or loaded machine. Before the lean
start ``vibtx --help`` imported every command's module (scipy.signal, scipy.stats,
rosbags): about 9x a bare numpy import.
"""

import resource
import subprocess
import sys

import pytest

HEAVY = ('numpy', 'scipy', 'scipy.signal', 'scipy.stats', 'matplotlib', 'rosbags', 'rclpy')
# vibtx --help needs no numpy at all; 1.5x leaves room for a noisy neighbour.
HELP_RATIO = 1.5


def _loaded(code: str) -> set[str]:
    """Heavy modules in ``sys.modules`` after running ``code`` in a fresh interpreter."""
    probe = (f'{code}\nimport sys\n'
             f'print(",".join(m for m in {HEAVY!r} if m in sys.modules))')
    out = subprocess.run([sys.executable, '-c', probe], capture_output=True, text=True,
                         timeout=60, check=True).stdout.strip().splitlines()[-1:]
    return set(out[0].split(',')) - {''} if out else set()


def _cpu_s(argv: list[str]) -> float:
    """CPU seconds (user + system) of one run of ``argv``."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=60,
                   check=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def test_help_imports_nothing_heavy():
    code = ('import contextlib, io\nfrom vibtx_ros.cli import main\n'
            'with contextlib.redirect_stdout(io.StringIO()):\n'
            '    try:\n        main(["--help"])\n    except SystemExit:\n        pass')
    assert _loaded(code) == set()


def test_engines_import_without_scipy_signal():
    # the predictor (node and vibtx predict) designs its weighting filter on first use
    loaded = _loaded('import vibtx_ros.engine.predictor, vibtx_ros.dynamics.state_space')
    assert not loaded & {'scipy.signal', 'scipy.stats', 'matplotlib'}, loaded


def test_analysis_commands_import_without_scipy_signal_or_stats():
    # vibtx analyze / update / whatif import them on first use: a run that stops at its
    # arguments or its bag (most of the CLI's error paths) does not pay 0.6 s CPU for them
    loaded = _loaded('import vibtx_ros.commands.analyze, vibtx_ros.commands.update, '
                     'vibtx_ros.commands.whatif, vibtx_ros.commands.report')
    assert not loaded & {'scipy.signal', 'scipy.stats', 'matplotlib'}, loaded


def test_seat_predictor_node_declares_its_parameters_before_the_engine():
    # its first log line ("building the model ...") comes after rclpy and the parameter
    # table, before the model code and scipy: the operator sees the node alive in about
    # half the time (README "Latency, CPU and start-up"); nor numpy, rosbags or
    # sensor_msgs (whose classes import numpy) at the module's import (rclpy's parameter
    # services import numpy when the node is made: the first line still waits for that)
    pytest.importorskip('rclpy')
    probe = ('import sys\nimport vibtx_ros.nodes.seat_predictor\n'
             'print(",".join(m for m in ("scipy", "vibtx_ros.engine.predictor",'
             ' "vibtx_ros.dynamics", "vibtx_ros.nodes.cdr", "numpy", "rosbags",'
             ' "sensor_msgs") if m in sys.modules))')
    out = subprocess.run([sys.executable, '-c', probe], capture_output=True, text=True,
                         timeout=60, check=True).stdout.strip()
    assert out == '', f"imported at the node module's import: {out}"


def test_help_costs_less_than_importing_numpy():
    help_argv = [sys.executable, '-m', 'vibtx_ros.cli', '--help']
    numpy_argv = [sys.executable, '-c', 'import numpy']
    ours, bare = [], []
    for _ in range(3):  # interleaved: both see the same machine
        ours.append(_cpu_s(help_argv))
        bare.append(_cpu_s(numpy_argv))
    ratio = min(ours) / min(bare)
    assert ratio <= HELP_RATIO, (f'vibtx --help {min(ours):.3f} s CPU vs import numpy '
                                 f'{min(bare):.3f} s: {ratio:.2f}x > {HELP_RATIO}x')
