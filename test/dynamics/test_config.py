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


def test_malformed_yaml_names_file_and_line(tmp_path):
    p = _write(tmp_path, """
        name: broken
        substructures:
          tractor:
            type: tractor
           m1: 88.0
    """)
    with pytest.raises(ConfigError, match=r'bad\.yaml:\d+: malformed YAML'):
        load_model(p)


def test_duplicate_key(tmp_path):
    p = _write(tmp_path, """
        include: tractor.yaml
        name: dup
        name: dup2
    """)
    with pytest.raises(ConfigError, match=r"bad\.yaml:4: duplicate key 'name'"):
        load_model(p)


def test_unknown_top_level_key(tmp_path):
    p = _write(tmp_path, """
        include: tractor.yaml
        name: typo
        couplngs: []
    """)
    with pytest.raises(ConfigError, match=r"unknown key 'couplngs'; did you mean 'couplings'"):
        load_model(p)


def test_unknown_nested_linkage_key(tmp_path):
    p = _write(tmp_path, """
        include: rear_mounted.yaml
        substructures:
          rear_machine:
            lower_link: {lenght: 1.0}
    """)
    with pytest.raises(ConfigError, match=r"lower_link\.lenght: unknown key 'lenght'; did "
                                          r"you mean 'length'"):
        load_model(p)


def test_negative_implement_mass(tmp_path):
    p = _write(tmp_path, """
        include: rear_mounted.yaml
        substructures:
          rear_machine:
            implement: {mass: -1600.0}
    """)
    with pytest.raises(ConfigError, match=r'bad\.yaml:5: .*implement\.mass: -1600\.0 must be'):
        load_model(p)


def test_unknown_substructure_type(tmp_path):
    p = _write(tmp_path, """
        include: tractor.yaml
        substructures:
          plough: {type: plow}
    """)
    with pytest.raises(ConfigError, match=r"substructures\.plough\.type: 'plow' is not one of"):
        load_model(p)


def test_missing_include(tmp_path):
    p = _write(tmp_path, 'include: nosuch.yaml\nname: x\n')
    with pytest.raises(ConfigError, match=r"include\[0\]: file 'nosuch.yaml' not found"):
        load_model(p)


def test_coupling_to_unknown_dof(tmp_path):
    p = _write(tmp_path, """
        include: rear_mounted.yaml
        couplings:
          - [rear_machine.P.z, tractor.Q.z]
          - [rear_machine.P.ry, tractor.P.ry]
    """)
    with pytest.raises(ConfigError, match=r"couplings\[0\]\[1\]: 'tractor\.Q\.z' is not a DoF"):
        load_model(p)


def test_input_on_unknown_dof(tmp_path):
    p = _write(tmp_path, """
        include: tractor.yaml
        inputs:
          - name: rear_wheel
            channels: [{field: linear_acceleration.z, dof: tractor.zX}]
    """)
    with pytest.raises(ConfigError, match=r"inputs\[1\]\.channels\[0\]\.dof: 'tractor\.zX'"):
        load_model(p)


def test_ground_acceleration_on_a_free_dof(tmp_path):
    p = _write(tmp_path, """
        include: tractor.yaml
        inputs:
          - name: rear_wheel
            channels: [{field: linear_acceleration.z, dof: tractor.z3}]
    """)
    with pytest.raises(ConfigError, match=r'channels\[0\]\.dof: ground_acceleration input on '
                                          r"'tractor\.z3' needs a prescribed ground DoF"):
        load_model(p)


def test_output_on_unknown_dof(tmp_path):
    p = _write(tmp_path, """
        include: tractor.yaml
        output: {dof: tractor.seat}
    """)
    with pytest.raises(ConfigError, match=r"output\.dof: 'tractor\.seat'"):
        load_model(p)


def test_missing_coupling_leaves_rigid_body_mode_named(tmp_path):
    """Without the pitch coupling the linkage + implement rotate freely about P."""
    p = _write(tmp_path, """
        include: rear_mounted.yaml
        couplings:
          - [rear_machine.P.z, tractor.P.z]
    """)
    with pytest.raises(ConfigError, match=r'1 rigid-body \(zero-frequency\) mode.*'
                                          r'rear_machine\.P\.ry'):
        load_model(p)


def test_unheld_lateral_dof_leaves_rigid_body_mode(tmp_path):
    p = _write(tmp_path, """
        include: rear_mounted.yaml
        substructures:
          rear_machine: {hold: [x, rx, rz]}
    """)
    with pytest.raises(ConfigError, match=r'rigid-body .*rear_machine\.P\.y'):
        load_model(p)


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


def test_matrix_substructure_couples(tmp_path):
    p = _write(tmp_path, MATRIX.replace('{K}', '[[1.0e+4, -1.0e+4], [-1.0e+4, 1.0e+4]]'))
    m = load_model(p)
    assert 'extra.b' in m.system.dofs and 'extra.a' not in m.system.dofs
    K = np.asarray(m.system.K)
    i, j = m.system.dofs.index('tractor.z3'), m.system.dofs.index('extra.b')
    assert K[i, j] == pytest.approx(-1e4)


def test_non_symmetric_matrix(tmp_path):
    p = _write(tmp_path, MATRIX.replace('{K}', '[[1.0e+4, -1.0e+4], [-2.0e+4, 1.0e+4]]'))
    with pytest.raises(ConfigError, match=r'substructures\.extra\.K is not symmetric: '
                                          r'.*K\[0\]\[1\] = -10000\.0 but .*K\[1\]\[0\] = '
                                          r'-20000\.0'):
        load_model(p)


def test_indefinite_matrix(tmp_path):
    p = _write(tmp_path, MATRIX.replace('{K}', '[[1.0e+4, 2.0e+4], [2.0e+4, 1.0e+4]]'))
    with pytest.raises(ConfigError, match=r'substructures\.extra\.K is indefinite'):
        load_model(p)


def test_matrix_shape_mismatch(tmp_path):
    p = _write(tmp_path, MATRIX.replace('{K}', '[[1.0e+4]]'))
    with pytest.raises(ConfigError, match=r'substructures\.extra\.K: shape \[1, 1\]'):
        load_model(p)


def test_geometry_that_cannot_close(tmp_path):
    p = _write(tmp_path, """
        include: rear_mounted.yaml
        substructures:
          rear_machine:
            top_link: {length: 0.05}
    """)
    with pytest.raises(ConfigError, match=r'top_link\.length: 0\.05 m is shorter'):
        load_model(p)


def test_unknown_material_and_category(tmp_path):
    p = _write(tmp_path, """
        include: rear_mounted.yaml
        substructures:
          rear_machine: {category: cat9}
    """)
    with pytest.raises(ConfigError, match=r"category: 'cat9' is not one of \['cat2', 'cat3'\]"):
        load_model(p)


def test_n_modes_must_be_an_integer(tmp_path):
    p = _write(tmp_path, """
        include: rear_mounted.yaml
        reduction: {n_modes: 2.5}
    """)
    with pytest.raises(ConfigError, match=r'reduction\.n_modes: 2\.5 must be an integer'):
        load_model(p)


def test_not_a_mapping(tmp_path):
    p = _write(tmp_path, '- just\n- a list\n')
    with pytest.raises(ConfigError, match=r'bad\.yaml:1: the config must be a mapping'):
        load_model(p)


def test_missing_file():
    with pytest.raises(ConfigError, match=r"'no_such_model.yaml' not found"):
        load_model('no_such_model')
