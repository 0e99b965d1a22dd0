# SPDX-License-Identifier: Apache-2.0
"""
The README's ROS commands run as written: ``colcon build``, ``install/setup.bash``, ``ros2 run``.

The workspace is built with the README's own line (``cd ~/ws && colcon build
--packages-select vibtx_ros && . install/setup.bash``, ``HOME`` pointing at the test's
folder) by PyPI's colcon (``colcon-package-selection`` gives ``--packages-select``,
``colcon-bash`` gives ``install/setup.bash``). ros2cli is not on PyPI: ``ros2 run PKG
EXE`` runs ``<prefix>/lib/PKG/EXE`` and ``ros2 pkg prefix PKG`` prints ``<prefix>``,
the prefix found in the ament index (``ament_index_python``, what ros2cli calls); a
stand-in ``ros2`` doing exactly that is put on ``PATH`` and the README's ``ros2 run``
lines run in bash after sourcing ``install/setup.bash``. The nodes are checked over
DDS (parameters reached the node) and by their exit code.
"""

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import REPO, bag_excerpt

pytestmark = pytest.mark.ros

BIN = Path(sys.executable).parent

ROS2_STANDIN = f'''#!{sys.executable}
"""Stand-in for ros2cli's ``ros2 run`` and ``ros2 pkg prefix`` (ament index lookup)."""
import os
import sys

from ament_index_python.packages import get_package_prefix

if sys.argv[1:3] == ['pkg', 'prefix']:
    print(get_package_prefix(sys.argv[3]))
elif sys.argv[1:2] == ['run']:
    exe = os.path.join(get_package_prefix(sys.argv[2]), 'lib', sys.argv[2], sys.argv[3])
    os.execv(exe, [exe] + sys.argv[4:])
else:
    sys.exit('ros2 stand-in: only `run` and `pkg prefix`')
'''


def readme_ros_commands() -> dict[str, str]:
    """Return the README's ROS block: the build line and the two ``ros2 run`` commands."""
    text = (REPO / 'README.md').read_text()
    section = text[text.index('## On a ROS 2 machine'):]
    block = re.search(r'```bash\n(.*?)```', section, re.S).group(1)
    lines = block.replace('\\\n', ' ').splitlines()
    cmds = {}
    for line in lines:
        line = re.sub(r'\s+#.*$', '', line).strip()
        if 'colcon build' in line:
            cmds['build'] = line
        elif line.startswith('ros2 run vibtx_ros seat_predictor'):
            cmds['seat_predictor'] = re.sub(r'\s+', ' ', line)
        elif line.startswith('ros2 run vibtx_ros transmissibility_analyzer'):
            cmds['transmissibility_analyzer'] = line
    assert set(cmds) == {'build', 'seat_predictor', 'transmissibility_analyzer'}, block
    return cmds


@pytest.fixture(scope='module')
def workspace(tmp_path_factory):
    """``~/ws`` with the repository in ``src/``, built with the README's line."""
    if not (BIN / 'colcon').exists():
        pytest.fail('colcon not installed: pip install -e .[ros,test]')
    home = tmp_path_factory.mktemp('home')
    ws = home / 'ws'
    src = ws / 'src' / 'vibtx_ros'
    src.parent.mkdir(parents=True)
    # the checkout as git has it (plus uncommitted edits), not build products or reports
    files = subprocess.run(['git', 'ls-files', '-co', '--exclude-standard', '-z'], cwd=REPO,
                           capture_output=True, check=True).stdout.decode().split('\0')
    for rel in filter(None, files):
        if (REPO / rel).is_file():
            (src / rel).parent.mkdir(parents=True, exist_ok=True)
            (src / rel).write_bytes((REPO / rel).read_bytes())
    (home / 'bin').mkdir()
    (home / 'bin' / 'ros2').write_text(ROS2_STANDIN)
    (home / 'bin' / 'ros2').chmod(0o755)
    env = dict(os.environ, HOME=str(home), PATH=f'{home / "bin"}:{BIN}:{os.environ["PATH"]}')
    cmds = readme_ros_commands()
    out = subprocess.run(['bash', '-c', f'set -e; {cmds["build"]}; env -0'], env=env,
                         capture_output=True, timeout=300)
    assert out.returncode == 0, (out.stdout[-3000:] + out.stderr[-3000:]).decode()
    pairs = (kv.split('=', 1) for kv in out.stdout.decode().split('\0') if '=' in kv)
    installed = dict(pairs)
    assert 'vibtx_ros' in installed.get('AMENT_PREFIX_PATH', ''), installed
    return ws, env, cmds


def test_executables_and_marker_installed(workspace):
    ws, _, _ = workspace
    assert [p.name for p in (ws / 'build').iterdir() if p.is_dir()] == ['vibtx_ros']
    lib = ws / 'install' / 'vibtx_ros' / 'lib' / 'vibtx_ros'
    for exe in ('seat_predictor', 'transmissibility_analyzer', 'vibtx'):
        path = lib / exe
        assert path.is_file(), path
        assert os.access(path, os.X_OK), path
    share = ws / 'install' / 'vibtx_ros' / 'share'
    assert (share / 'ament_index' / 'resource_index' / 'packages' / 'vibtx_ros').is_file()
    assert (share / 'vibtx_ros' / 'package.xml').is_file()
    assert (share / 'vibtx_ros' / 'config' / 'seat_predictor.yaml').is_file()
    assert (share / 'vibtx_ros' / 'bags' / 'rear_mounted' / 'metadata.yaml').is_file()


def _in_workspace(ws: Path, command: str) -> list[str]:
    """Bash running ``command`` as the README's reader does: in ``~/ws``, setup sourced."""
    return ['bash', '-c', f'cd {ws} && . install/setup.bash && exec {command}']


def test_readme_seat_predictor_command_runs(workspace, procs):
    """``ros2 run vibtx_ros seat_predictor --params-file $(ros2 pkg prefix ...)/...``."""
    import rclpy
    from rcl_interfaces.srv import GetParameters

    ws, env, cmds = workspace
    p = procs.start(_in_workspace(ws, cmds['seat_predictor']), env=env)
    rclpy.init()
    try:
        node = rclpy.create_node('colcon_probe')
        cli = node.create_client(GetParameters, '/seat_predictor/get_parameters')
        assert cli.wait_for_service(timeout_sec=30.0), procs.stop(p)
        fut = cli.call_async(GetParameters.Request(names=['fs', 'model_config']))
        rclpy.spin_until_future_complete(node, fut, timeout_sec=10.0)
        values = fut.result().values
        # the values of the installed params file
        assert values[0].double_value == 500.0
        assert values[1].string_value == 'rear_mounted.yaml'
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
    assert p.poll() is None, procs.stop(p)
    out = procs.stop(p)
    assert p.returncode == 0 and 'Traceback' not in out, out


@pytest.mark.slow(reason='the README command in a colcon workspace: a node analysing a bag')
def test_readme_analyzer_command_runs(workspace, procs, tmp_path):
    """``ros2 run vibtx_ros transmissibility_analyzer -p bag_path:=<bag>``: report, exit 0."""
    ws, env, cmds = workspace
    installed = ws / 'install' / 'vibtx_ros' / 'share' / 'vibtx_ros' / 'bags' / 'rear_mounted'
    # the installed sample bag's first 30 s: the command and the install, not the numbers
    # (those: test_transmissibility_analyzer.py, test_report_main_job.py)
    bag = bag_excerpt(installed, tmp_path / 'rear_mounted', 30.0)
    command = cmds['transmissibility_analyzer'].replace('/data/run1', str(bag))
    assert command != cmds['transmissibility_analyzer']
    p = procs.start(_in_workspace(ws, command), env=env)
    end = time.monotonic() + 120
    while p.poll() is None and time.monotonic() < end:
        time.sleep(0.2)
    if p.poll() is None:
        os.killpg(p.pid, signal.SIGKILL)
    out = p.communicate()[0]
    assert p.returncode == 0, out
    assert (ws / 'vibtx_report' / 'report.json').is_file(), out
