"""
A signal while a node is still starting (importing rclpy, numpy, scipy; building the model).

Was: the executables imported the node module before any handler existed, so SIGTERM in
the first seconds killed the process (exit -15) and SIGINT printed a KeyboardInterrupt
traceback. Now :mod:`vibtx_ros.nodes.entry` installs the handlers first: a clean stop, exit
0, nothing written, at any moment of the start.
"""

import os
import signal
import time

import pytest

from conftest import executable

pytestmark = pytest.mark.ros


@pytest.mark.parametrize('node', ['seat_predictor', 'transmissibility_analyzer'])
@pytest.mark.parametrize('sig', [signal.SIGTERM, signal.SIGINT])
@pytest.mark.parametrize('delay', [0.4, 1.2])
def test_signal_during_start_is_a_clean_stop(procs, tmp_path, node, sig, delay):
    p = procs.start([executable(node), '--ros-args', '-p', 'model_config:=tractor.yaml'],
                    cwd=tmp_path)
    time.sleep(delay)
    os.killpg(p.pid, sig)
    text = p.communicate(timeout=30)[0]
    assert p.returncode == 0, (p.returncode, text)
    assert 'Traceback' not in text, text
    assert list(tmp_path.iterdir()) == []
