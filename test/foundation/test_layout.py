# SPDX-License-Identifier: Apache-2.0
"""The package is a valid ament_python package whose core needs no ROS."""

import subprocess
import sys
import xml.etree.ElementTree as ET

from conftest import REPO


def test_package_xml_format3_ament_python():
    root = ET.parse(REPO / 'package.xml').getroot()
    assert root.get('format') == '3'
    assert root.findtext('name') == 'vibtx_ros'
    assert root.find('export/build_type').text == 'ament_python'
    deps = {e.text for e in root.findall('exec_depend')}
    for dep in ('rclpy', 'std_msgs', 'sensor_msgs', 'geometry_msgs', 'diagnostic_msgs',
                'python3-numpy', 'python3-scipy', 'python3-yaml'):
        assert dep in deps, dep
    assert root.findtext('license') == 'Apache-2.0'


def test_ament_marker_and_script_dirs():
    marker = REPO / 'resource' / 'vibtx_ros'
    assert marker.is_file() and marker.stat().st_size == 0
    cfg = (REPO / 'setup.cfg').read_text()
    assert 'script_dir=$base/lib/vibtx_ros' in cfg
    assert 'install_scripts=$base/lib/vibtx_ros' in cfg


CORE_IMPORT = r"""
import importlib.abc, sys
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        root = name.split('.')[0]
        if root in {'rclpy', 'std_msgs', 'sensor_msgs', 'geometry_msgs', 'diagnostic_msgs',
                    'builtin_interfaces', 'rosidl_runtime_py'}:
            raise ImportError(f'{name} blocked: the core must not need ROS')
sys.meta_path.insert(0, Block())
import pkgutil, vibtx_ros
skip = ('vibtx_ros.nodes', 'vibtx_ros.bench.ros')  # the only rclpy code
names = [m.name for m in pkgutil.walk_packages(vibtx_ros.__path__, 'vibtx_ros.')
         if not m.name.startswith(skip)]
for n in names:
    importlib.import_module(n)
import vibtx_ros.cli
vibtx_ros.cli.build_parser()
print(len(names))
"""


def test_core_imports_without_rclpy():
    """Every module outside vibtx_ros.nodes and vibtx_ros.bench.ros imports without ROS."""
    out = subprocess.run([sys.executable, '-c', CORE_IMPORT], capture_output=True, text=True,
                         cwd=REPO, timeout=120)
    assert out.returncode == 0, out.stderr
    assert int(out.stdout.split()[-1]) >= 5


def test_lint_clean():
    """Ruff with the ament-like settings in .ci/ruff.toml reports nothing in vibtx_ros/."""
    out = subprocess.run([sys.executable, '-m', 'ruff', 'check', '--config',
                          str(REPO / '.ci' / 'ruff.toml'), 'vibtx_ros', 'setup.py', 'test'],
                         capture_output=True, text=True, cwd=REPO, timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr
