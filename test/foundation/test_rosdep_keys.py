# SPDX-License-Identifier: Apache-2.0
"""
rosdep that installs: every package.xml key is real and every import is declared (issue 28).

Truth: the vendored snapshot ``rosdep_keys.yaml`` (ros/rosdistro rosdep/python.yaml at a
stated commit and date, and the Jazzy packages we use with the repositories releasing
them). The imports are read from the source with :mod:`ast`, not from a list kept by hand.
"""

import ast
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import yaml
from helpers.source import walk

REPO = Path(__file__).resolve().parents[2]
SNAPSHOT = yaml.safe_load((Path(__file__).parent / 'rosdep_keys.yaml').read_text())

# import name -> rosdep key (for the modules rosdep installs)
ROSDEP = {'rclpy': 'rclpy', 'rcl_interfaces': 'rcl_interfaces',
          'rosgraph_msgs': 'rosgraph_msgs', 'lifecycle_msgs': 'lifecycle_msgs',
          'std_msgs': 'std_msgs', 'sensor_msgs': 'sensor_msgs', 'geometry_msgs': 'geometry_msgs',
          'diagnostic_msgs': 'diagnostic_msgs', 'ament_index_python': 'ament_index_python',
          'numpy': 'python3-numpy', 'scipy': 'python3-scipy', 'yaml': 'python3-yaml',
          'matplotlib': 'python3-matplotlib'}
# import name -> PyPI distribution (no rosdep key: the README's pip line installs them)
PIP = {'rosbags': 'rosbags', 'mcap': 'mcap', 'lz4': 'lz4', 'zstandard': 'zstandard',
       'isal': 'isal', 'pyuff': 'pyuff', 'threadpoolctl': 'threadpoolctl'}
# imported only by an optional feature (vibtx fleet on a Dask cluster), installed with it
OPTIONAL = {'dask': 'dask[distributed]'}


def _keys(kind):
    root = ET.parse(REPO / 'package.xml').getroot()
    return [e.text.strip() for e in root.iter(kind)]


def _imports(paths):
    found = set()
    for path in paths:
        for node in walk(path):
            if isinstance(node, ast.Import):
                found |= {a.name.split('.')[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                found.add(node.module.split('.')[0])
    return found


def test_every_key_is_in_the_snapshot():
    known = set(SNAPSHOT['python']) | set(SNAPSHOT['ros_jazzy'])
    keys = _keys('exec_depend') + _keys('test_depend') + _keys('depend') + \
        _keys('build_depend')
    assert keys
    assert [k for k in keys if k not in known] == []
    assert [k for k in keys if k in SNAPSHOT['absent']] == []   # was python3-lz4 ...
    assert SNAPSHOT['source'] and SNAPSHOT['date']


def test_every_import_of_the_product_is_declared():
    product = [p for p in (REPO / 'vibtx_ros').rglob('*.py') if 'bench' not in p.parts]
    mods = _imports(product) - set(sys.stdlib_module_names) - {'vibtx_ros'}
    undeclared = sorted(m for m in mods if m not in {**ROSDEP, **PIP, **OPTIONAL})
    assert undeclared == [], 'map them to a rosdep key or a pip package here'
    exec_keys = set(_keys('exec_depend'))
    assert sorted(ROSDEP[m] for m in mods if m in ROSDEP and ROSDEP[m] not in exec_keys) == []


def test_test_tools_are_declared():
    tests = list((REPO / 'test').rglob('*.py'))
    mods = _imports(tests)
    keys = set(_keys('test_depend'))
    if 'hypothesis' in mods:
        assert 'python3-hypothesis' in keys
    assert 'python3-pytest' in keys
    assert 'timeout' in (REPO / 'setup.cfg').read_text() and 'python3-pytest-timeout' in keys


def test_readme_pip_line_installs_every_pip_only_dependency():
    readme = (REPO / 'README.md').read_text()
    lines = [ln for ln in readme.splitlines() if re.search(r'\bpip install\b.*rosbags', ln)]
    assert lines, 'no pip line for the rosdep install'
    for dist in PIP.values():
        assert any(re.search(rf'\b{dist}\b', ln) for ln in lines), (dist, lines)


def test_maintainer_is_not_an_example_address():
    root = ET.parse(REPO / 'package.xml').getroot()
    email = root.find('maintainer').get('email')
    assert not email.endswith(('example.com', 'example.org')), email
    setup = (REPO / 'setup.py').read_text()
    assert 'example.com' not in setup
