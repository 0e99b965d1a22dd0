# SPDX-License-Identifier: Apache-2.0
"""
Model config loading: the shipped configs, and every bad-config case raising ConfigError.

Bad configs are written to ``tmp_path``; each must raise
:class:`~vibtx_ros.errors.ConfigError` whose message names the offending key
(and the file and line where the loader knows them).
"""

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import yaml

from vibtx_ros.dynamics.config import load_config, load_model, load_substructures
from vibtx_ros.errors import ConfigError
from vibtx_ros.resources import config_path

REPO = Path(__file__).resolve().parents[2]
MODELS = ('tractor', 'rear_mounted', 'front_mounted', 'trailed')


def _write(tmp_path: Path, text: str, name: str = 'bad.yaml') -> Path:
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


def _tractor_config(tmp_path: Path, **changes) -> Path:
    """Write a standalone tractor config (no include) with ``changes`` to the tractor block."""
    raw = yaml.safe_load(config_path('tractor.yaml').read_text())
    raw.pop('include')
    block = raw['substructures']['tractor']
    for k, v in changes.items():
        if v is None:
            block.pop(k)
        else:
            block[k] = v
    p = tmp_path / 'tractor_bad.yaml'
    p.write_text(yaml.safe_dump(raw, sort_keys=False))
    return p


# ------------------------------------------------------------------ shipped configs
@pytest.mark.parametrize('name', MODELS)
def test_shipped_configs_load_reduced_and_full(name):
    for reduce in (True, False):
        m = load_model(name, reduce=reduce)
        assert m.name == name
        assert m.output.dof == 'tractor.z1'
        assert {'tractor.zF', 'tractor.zR'} <= set(m.grounded)


def test_rear_mounted_inputs_exactly_as_the_brief():
    m = load_model('rear_mounted')
    assert [i.name for i in m.inputs] == ['front_wheel', 'rear_wheel', 'hitch']
    assert [c.name for c in m.channels] == [
        'front_wheel', 'rear_wheel', 'hitch:wrench.force.z', 'hitch:wrench.force.x',
        'hitch:wrench.torque.y']
    assert [c.dof for c in m.channels] == [
        'tractor.zF', 'tractor.zR', 'rear_machine.O.z', 'rear_machine.O.x',
        'rear_machine.O.ry']
    hitch = m.inputs[2]
    assert (hitch.topic, hitch.msg_type, hitch.quantity) == (
        'hitch/wrench', 'geometry_msgs/msg/WrenchStamped', 'force')
    o = m.output
    assert (o.name, o.topic, o.measured_topic, o.field) == (
        'seat', 'seat/accel_predicted', 'seat/accel', 'linear_acceleration.z')


def test_trailed_adds_trailer_wheel_and_front_uses_q():
    t = load_model('trailed')
    assert [c.name for c in t.channels] == ['front_wheel', 'rear_wheel', 'trailer_wheel']
    assert 'trailed.zT' in t.grounded
    f = load_model('front_mounted')
    assert [c.dof for c in f.channels][2:] == [
        'front_machine.Q.z', 'front_machine.Q.x', 'front_machine.Q.ry']


def test_every_number_in_the_configs_has_a_comment():
    """
    Each numeric config line carries a comment (its source or reasoning).

    Or one of the lines just around it does (a comment continued over lines).
    """
    for name in MODELS + ('common',):
        lines = config_path(f'{name}.yaml').read_text().splitlines()
        for i, line in enumerate(lines):
            code = line.split('#', 1)[0]
            if any(ch.isdigit() for ch in code.split(':', 1)[-1]) and ':' in code:
                near = lines[max(0, i - 3):i + 2]
                assert '#' in line or any('#' in x for x in near), (name, i + 1, line)


def test_float_without_dot_and_include_merge(tmp_path):
    p = _write(tmp_path, """
        include: tractor.yaml
        name: soft_seat
        substructures:
          tractor: {k1: 8e3}
    """)
    cfg = load_config(p)
    assert cfg['substructures']['tractor']['params']['k1'] == 8000.0
    assert cfg['substructures']['tractor']['params']['m2'] == 7655.0   # from the include
    assert [i['name'] for i in cfg['inputs']] == ['front_wheel', 'rear_wheel']


def test_load_substructures_reduced_sizes():
    subs = load_substructures('rear_mounted')
    assert subs['rear_machine'].n == 2 + 6 + 10       # P.z, P.ry, O (6), 10 modes
    assert subs['rear_machine'].dofs[-1] == 'rear_machine.eta10'
    full = load_substructures('rear_mounted', reduce=False)
    assert full['rear_machine'].n > 100


@pytest.mark.xdist_group('realtime')   # a wall-clock bound
def test_default_model_loads_well_under_a_second():
    """Warm load + couple of rear_mounted in a fresh process (single-threaded BLAS)."""
    code = ('import time; from vibtx_ros.dynamics.config import load_model; '
            'load_model("rear_mounted"); t = time.perf_counter(); load_model("rear_mounted"); '
            'print(time.perf_counter() - t)')
    env = dict(os.environ, OPENBLAS_NUM_THREADS='1', OMP_NUM_THREADS='1',
               PYTHONPATH=str(REPO))
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         env=env, cwd=REPO, timeout=120)
    assert out.returncode == 0, out.stderr
    assert float(out.stdout.split()[-1]) < 1.0


# ------------------------------------------------------------------ bad configs
@pytest.mark.parametrize('key, value, match', [
    ('m1', None, r'tractor\.m1: missing'),
    ('k2', 'stiff', r"k2: 'stiff' is not a finite number"),
    ('m2', -7655.0, r'm2: -7655.0 must be > 0'),
    ('k1', 0.0, r'k1: 0.0 must be > 0'),
    ('I2', 0, r'I2: 0 must be > 0'),
    ('c3', -1.0, r'c3: -1.0 must be >= 0'),
    ('k22', 5.0, r"unknown key 'k22'; did you mean 'k2'"),
])
def test_bad_tractor_values(tmp_path, key, value, match):
    p = _tractor_config(tmp_path, **{key: value})
    with pytest.raises(ConfigError, match=match):
        load_model(p)


def test_error_names_file_and_line(tmp_path):
    p = _tractor_config(tmp_path, m3=-900.0)
    with pytest.raises(ConfigError) as exc:
        load_model(p)
    line = next(i + 1 for i, t in enumerate(p.read_text().splitlines()) if 'm3:' in t)
    assert f'tractor_bad.yaml:{line}' in str(exc.value)


MATRIX = """
    include: tractor.yaml
    substructures:
      extra:
        type: matrix
        dofs: [a, b]
        M: [[1.0, 0.0], [0.0, 1.0]]
        C: [[0.0, 0.0], [0.0, 0.0]]
        K: {K}
    couplings:
      - [extra.a, tractor.z3]
"""

# Each config is written to bad.yaml (dedented) and must fail naming what is wrong.
BAD_CONFIGS = [
    pytest.param("""
        name: broken
        substructures:
          tractor:
            type: tractor
           m1: 88.0
    """, r'bad\.yaml:\d+: malformed YAML', id='malformed_yaml_names_file_and_line'),
    pytest.param("""
        include: tractor.yaml
        name: dup
        name: dup2
    """, r"bad\.yaml:4: duplicate key 'name'", id='duplicate_key'),
    pytest.param("""
        include: tractor.yaml
        name: typo
        couplngs: []
    """, r"unknown key 'couplngs'; did you mean 'couplings'", id='unknown_top_level_key'),
    pytest.param("""
        include: rear_mounted.yaml
        substructures:
          rear_machine:
            lower_link: {lenght: 1.0}
    """, r"lower_link\.lenght: unknown key 'lenght'; did you mean 'length'",
        id='unknown_nested_linkage_key'),
    pytest.param("""
        include: rear_mounted.yaml
        substructures:
          rear_machine:
            implement: {mass: -1600.0}
    """, r'bad\.yaml:5: .*implement\.mass: -1600\.0 must be', id='negative_implement_mass'),
    pytest.param("""
        include: tractor.yaml
        substructures:
          plough: {type: plow}
    """, r"substructures\.plough\.type: 'plow' is not one of", id='unknown_substructure_type'),
    pytest.param('include: nosuch.yaml\nname: x\n',
                 r"include\[0\]: file 'nosuch.yaml' not found", id='missing_include'),
    pytest.param("""
        include: rear_mounted.yaml
        couplings:
          - [rear_machine.P.z, tractor.Q.z]
          - [rear_machine.P.ry, tractor.P.ry]
    """, r"couplings\[0\]\[1\]: 'tractor\.Q\.z' is not a DoF", id='coupling_to_unknown_dof'),
    pytest.param("""
        include: tractor.yaml
        inputs:
          - name: rear_wheel
            channels: [{field: linear_acceleration.z, dof: tractor.zX}]
    """, r"inputs\[1\]\.channels\[0\]\.dof: 'tractor\.zX'", id='input_on_unknown_dof'),
    pytest.param("""
        include: tractor.yaml
        inputs:
          - name: rear_wheel
            channels: [{field: linear_acceleration.z, dof: tractor.z3}]
    """, r"channels\[0\]\.dof: ground_acceleration input on 'tractor\.z3' needs a prescribed "
         r'ground DoF', id='ground_acceleration_on_a_free_dof'),
    pytest.param("""
        include: tractor.yaml
        output: {dof: tractor.seat}
    """, r"output\.dof: 'tractor\.seat'", id='output_on_unknown_dof'),
    # without the pitch coupling the linkage + implement rotate freely about P
    pytest.param("""
        include: rear_mounted.yaml
        couplings:
          - [rear_machine.P.z, tractor.P.z]
    """, r'1 rigid-body \(zero-frequency\) mode.*rear_machine\.P\.ry',
        id='missing_coupling_leaves_rigid_body_mode_named'),
    pytest.param("""
        include: rear_mounted.yaml
        substructures:
          rear_machine: {hold: [x, rx, rz]}
    """, r'rigid-body .*rear_machine\.P\.y', id='unheld_lateral_dof_leaves_rigid_body_mode'),
    pytest.param(MATRIX.replace('{K}', '[[1.0e+4, -1.0e+4], [-2.0e+4, 1.0e+4]]'),
                 r'substructures\.extra\.K is not symmetric: .*K\[0\]\[1\] = -10000\.0 but '
                 r'.*K\[1\]\[0\] = -20000\.0', id='non_symmetric_matrix'),
    pytest.param(MATRIX.replace('{K}', '[[1.0e+4, 2.0e+4], [2.0e+4, 1.0e+4]]'),
                 r'substructures\.extra\.K is indefinite', id='indefinite_matrix'),
    pytest.param(MATRIX.replace('{K}', '[[1.0e+4]]'),
                 r'substructures\.extra\.K: shape \[1, 1\]', id='matrix_shape_mismatch'),
    pytest.param("""
        include: rear_mounted.yaml
        substructures:
          rear_machine:
            top_link: {length: 0.05}
    """, r'top_link\.length: 0\.05 m is shorter', id='geometry_that_cannot_close'),
    pytest.param("""
        include: rear_mounted.yaml
        substructures:
          rear_machine: {category: cat9}
    """, r"category: 'cat9' is not one of \['cat2', 'cat3'\]",
        id='unknown_material_and_category'),
    pytest.param("""
        include: rear_mounted.yaml
        reduction: {n_modes: 2.5}
    """, r'reduction\.n_modes: 2\.5 must be an integer', id='n_modes_must_be_an_integer'),
    pytest.param('- just\n- a list\n', r'bad\.yaml:1: the config must be a mapping',
                 id='not_a_mapping'),
]


@pytest.mark.parametrize('text, match', BAD_CONFIGS)
def test_bad_config(tmp_path, text, match):
    p = _write(tmp_path, text)
    with pytest.raises(ConfigError, match=match):
        load_model(p)


def test_matrix_substructure_couples(tmp_path):
    p = _write(tmp_path, MATRIX.replace('{K}', '[[1.0e+4, -1.0e+4], [-1.0e+4, 1.0e+4]]'))
    m = load_model(p)
    assert 'extra.b' in m.system.dofs and 'extra.a' not in m.system.dofs
    K = np.asarray(m.system.K)
    i, j = m.system.dofs.index('tractor.z3'), m.system.dofs.index('extra.b')
    assert K[i, j] == pytest.approx(-1e4)


def test_missing_file():
    with pytest.raises(ConfigError, match=r"'no_such_model.yaml' not found"):
        load_model('no_such_model')
