"""
``colcon build`` installs the layout that ``ros2 run vibtx_ros X`` executes.

ros2cli's ``ros2 run PKG EXE`` runs ``<prefix>/lib/PKG/EXE`` found through the
ament index; there is no ros2cli on PyPI, so the test starts the installed
executable the same way and checks, over DDS, that ``--ros-args -p`` reached
the node.
"""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import REPO

pytestmark = pytest.mark.ros

COLCON = Path(sys.executable).parent / 'colcon'


@pytest.fixture(scope='module')
def workspace(tmp_path_factory):
    if not COLCON.exists():
        pytest.fail('colcon not installed: pip install -e .[ros,test]')
    ws = tmp_path_factory.mktemp('ws')
    src = ws / 'src' / 'vibtx_ros'
    shutil.copytree(REPO, src, ignore=shutil.ignore_patterns(
        '.git', '.venv', 'build', 'install', 'log', '__pycache__', '*.egg-info', 'report'))
    env = dict(os.environ, PATH=f'{Path(sys.executable).parent}:{os.environ["PATH"]}')
    out = subprocess.run([str(COLCON), 'build', '--base-paths', 'src'], cwd=ws, env=env,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr
    return ws


def test_executables_and_marker_installed(workspace):
    lib = workspace / 'install' / 'vibtx_ros' / 'lib' / 'vibtx_ros'
    for exe in ('seat_predictor', 'transmissibility_analyzer', 'vibtx'):
        path = lib / exe
        assert path.is_file(), path
        assert os.access(path, os.X_OK), path
    share = workspace / 'install' / 'vibtx_ros' / 'share'
    assert (share / 'ament_index' / 'resource_index' / 'packages' / 'vibtx_ros').is_file()
    assert (share / 'vibtx_ros' / 'package.xml').is_file()
    assert (share / 'vibtx_ros' / 'config' / 'rear_mounted.yaml').is_file()


def _installed_env(ws: Path) -> dict:
    """Return the environment ``source install/setup.sh`` gives, read back from a shell."""
    out = subprocess.run(['sh', '-c', '. install/setup.sh && env -0'], cwd=ws,
                         capture_output=True, timeout=60)
    assert out.returncode == 0, out.stderr
    pairs = (kv.split('=', 1) for kv in out.stdout.decode().split('\0') if '=' in kv)
    return dict(pairs)


def test_installed_node_takes_ros_args(workspace, procs):
    """The installed seat_predictor starts with ``--ros-args -p`` and exposes the value."""
    import rclpy
    from rcl_interfaces.srv import GetParameters

    env = _installed_env(workspace)
    exe = workspace / 'install' / 'vibtx_ros' / 'lib' / 'vibtx_ros' / 'seat_predictor'
    p = procs.start([exe, '--ros-args', '-p', 'fs:=250.0', '-p',
                     'model_config:=tractor.yaml'], env=env, cwd=workspace)
    rclpy.init()
    try:
        node = rclpy.create_node('colcon_probe')
        cli = node.create_client(GetParameters, '/seat_predictor/get_parameters')
        assert cli.wait_for_service(timeout_sec=30.0), procs.stop(p)
        fut = cli.call_async(GetParameters.Request(names=['fs', 'model_config']))
        rclpy.spin_until_future_complete(node, fut, timeout_sec=10.0)
        values = fut.result().values
        assert values[0].double_value == 250.0
        assert values[1].string_value == 'tractor.yaml'
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
    assert p.poll() is None, procs.stop(p)
    out = procs.stop(p)
    assert 'Traceback' not in out, out
