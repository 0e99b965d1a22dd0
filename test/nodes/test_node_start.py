# SPDX-License-Identifier: Apache-2.0
"""
A signal while a node is still starting (importing rclpy, numpy, scipy; building the model).

Was: the executables imported the node module before any handler existed, so SIGTERM in
the first seconds killed the process (exit -15) and SIGINT printed a KeyboardInterrupt
traceback. Now :mod:`vibtx_ros.nodes.entry` installs the handlers first: a clean stop, exit
0, nothing written, at any moment of the start.
"""

import os
import signal

import pytest

from conftest import executable, wait_for

pytestmark = pytest.mark.ros


def _handlers_installed(pid: int) -> bool:
    """Whether the process catches SIGTERM (Python alone does not: nodes.entry does)."""
    try:
        with open(f'/proc/{pid}/status') as f:
            caught = next(int(ln.split()[1], 16) for ln in f if ln.startswith('SigCgt:'))
    except (OSError, StopIteration):
        return False
    return bool(caught & (1 << (signal.SIGTERM - 1)))


def _rclpy_loaded(pid: int) -> bool:
    """Whether the process has loaded rclpy's C library (the model is built next)."""
    try:
        with open(f'/proc/{pid}/maps') as f:
            return any('librcl.so' in ln for ln in f)
    except OSError:
        return False


def _start_and_reach(procs, tmp_path, node, moment):
    """
    Start ``node`` and return it once at ``moment`` of its start (or None if never caught).

    ``importing``: the handlers are in and rclpy is not loaded yet (the node module's
    imports run); ``building``: rclpy is loaded (the node is created, its model built). A
    start that passed the import before the poll saw it is tried again, three times.
    """
    for _ in range(3):
        p = procs.start([executable(node), '--ros-args', '-p', 'model_config:=tractor.yaml'],
                        cwd=tmp_path)
        first = _handlers_installed if moment == 'importing' else _rclpy_loaded
        reached = wait_for(lambda p=p, first=first: p.poll() is not None or first(p.pid),
                           60, interval=0.002)
        assert reached and p.poll() is None, procs.stop(p)
        if moment == 'building' or not _rclpy_loaded(p.pid):
            return p
        procs.stop(p)
    return None


@pytest.mark.parametrize('node', ['seat_predictor', 'transmissibility_analyzer'])
@pytest.mark.parametrize('sig', [signal.SIGTERM, signal.SIGINT])
@pytest.mark.parametrize('moment', ['importing', 'building'])
def test_signal_during_start_is_a_clean_stop(procs, tmp_path, node, sig, moment):
    p = _start_and_reach(procs, tmp_path, node, moment)
    assert p is not None, f'no start caught while {moment}: nothing was tested'
    os.killpg(p.pid, sig)
    text = p.communicate(timeout=30)[0]
    assert p.returncode == 0, (p.returncode, text)
    assert 'Traceback' not in text, text
    assert list(tmp_path.iterdir()) == []
