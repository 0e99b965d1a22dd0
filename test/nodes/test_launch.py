# SPDX-License-Identifier: Apache-2.0
"""
The launch files compile, install, and hold their arguments to the nodes' settings tables.

``launch`` / ``launch_ros`` are not on PyPI (the ``launch`` there is an unrelated 2017
project), so the arguments are read from each file's source with :mod:`ast` (its
``ARGUMENTS`` / ``PARAMETERS`` / ``STRINGS`` literals), and the files are loaded and
their descriptions built only where the ROS launch packages are importable (an apt
install: ``ros2 launch vibtx_ros seat_predictor.launch.py``).
"""

import ast
import importlib.util
import py_compile
from pathlib import Path

import pytest

from vibtx_ros.analysis import live as analyzer
from vibtx_ros.engine import predictor

REPO = Path(__file__).resolve().parents[2]
FILES = {'seat_predictor': predictor.NODE_SETTINGS,
         'transmissibility_analyzer': analyzer.NODE_SETTINGS}
LAUNCH_ONLY = {'namespace', 'params_file', 'managed'}   # not node parameters
ROS = {'use_sim_time': 'false'}    # rclpy's own parameter, default false


def _literals(path: Path) -> dict:
    out = {}
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, ast.Assign) and isinstance(node.targets[0], ast.Name):
            name = node.targets[0].id
            if name in ('ARGUMENTS', 'PARAMETERS', 'STRINGS'):
                out[name] = ast.literal_eval(node.value)
    return out


@pytest.mark.parametrize('node', sorted(FILES))
def test_launch_file_compiles_and_its_arguments_are_the_table(node, tmp_path):
    path = REPO / 'launch' / f'{node}.launch.py'
    py_compile.compile(str(path), cfile=str(tmp_path / 'x.pyc'), doraise=True)
    lit = _literals(path)
    table = FILES[node]
    args, params = lit['ARGUMENTS'], lit['PARAMETERS']
    assert {'namespace', 'use_sim_time', 'params_file', 'model_config'} <= set(args)
    for name, (default, text) in args.items():
        assert text, name
        if name in LAUNCH_ONLY:
            continue
        if name in ROS:
            assert default == ROS[name]
            continue
        assert name in table, f'{node}.launch.py argument {name} is no parameter'
        assert default == str(table[name].ros_default), (name, default)
        assert name in params, f'{name} declared but not passed to the node'
    assert set(params) <= set(args)
    assert set(lit['STRINGS']) == {n for n in params if n in table and table[n].kind is str}


def test_launch_files_are_installed():
    setup = (REPO / 'setup.py').read_text()
    assert "('share/' + package_name + '/launch', glob('launch/*.launch.py'))" in setup
    assert sorted(p.name for p in (REPO / 'launch').glob('*.launch.py')) == [
        'seat_predictor.launch.py', 'transmissibility_analyzer.launch.py']


@pytest.mark.parametrize('node', sorted(FILES))
def test_launch_description_builds_where_launch_is_installed(node):
    launch = pytest.importorskip('launch')
    if not hasattr(launch, 'LaunchDescription'):
        pytest.skip('the PyPI `launch` is another project; ROS launch comes with apt')
    pytest.importorskip('launch_ros')
    spec = importlib.util.spec_from_file_location(node, REPO / 'launch' / f'{node}.launch.py')
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    ld = mod.generate_launch_description()
    declared = {a.name for a in ld.entities if hasattr(a, 'default_value')}
    assert declared == set(mod.ARGUMENTS)
