# SPDX-License-Identifier: Apache-2.0
"""
Node executables in a core-only install (issue 24): one line naming the extra, exit 2.

The install without ROS 2 is made in a fresh interpreter by blocking the import of
``rclpy`` (``sys.modules['rclpy'] = None``: Python's own "not installed" for that import),
then the console script's entry point runs as ``seat_predictor`` runs it.
"""

import subprocess
import sys

import pytest

_CORE_ONLY = """
import sys
sys.modules['rclpy'] = None
from vibtx_ros.nodes import entry
sys.exit(entry.{name}())
"""


@pytest.mark.parametrize('name', ['seat_predictor', 'transmissibility_analyzer'])
def test_a_node_without_ros_says_what_to_install(name):
    run = subprocess.run([sys.executable, '-c', _CORE_ONLY.format(name=name)],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 2, run.stderr[-2000:]
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and 'Traceback' not in run.stderr, run.stderr[-2000:]
    assert lines[0].startswith(f'{name}: ROS 2 is not installed')
    assert "pip install 'vibtx_ros[ros]'" in lines[0] and 'ros-jazzy' in lines[0]
    assert run.stdout == ''
