# SPDX-License-Identifier: Apache-2.0
"""Parameter names of a config: one resolver for --perturb, update and whatif."""

import numpy as np
import pytest
from vibtx_ros.dynamics import parameters as params
from vibtx_ros.dynamics.config import load_config, load_model
from vibtx_ros.errors import ConfigError
from vibtx_ros.sim.simulated_model import perturbed_model


@pytest.fixture(scope='module')
def rear():
    return load_config('rear_mounted')


def test_three_forms_resolve_to_one_canonical_name(rear):
    for name in ('tractor.c1', 'seat_damping', 'c1'):
        p = params.resolve(rear, name)
        assert (p.name, p.value, p.unit, p.kind) == ('tractor.c1', 712.0, 'N s/m', 'tractor')
    p = params.resolve(rear, 'implement_mass')
    assert (p.name, p.path, p.value, p.unit) == ('rear_machine.implement.mass',
                                                 ('implement', 'mass'), 1600.0, 'kg')
    assert params.resolve(rear, 'rear_tyre_stiffness').name == 'tractor.k2'
    names = params.parameter_names(rear)
    assert 'tractor.k4' in names and 'rear_machine.implement.mass' in names
    assert len(names) == len(set(names))


@pytest.mark.parametrize('name, match', [
    ('tractor.c9', r"unknown parameter 'tractor.c9'.*did you mean 'tractor.c\d'"),
    ('seat_dampng', r"did you mean 'seat_damping'"),
    ('rear_machine.implement.mas', r"did you mean 'rear_machine.implement.mass'"),
    ('trailer_tyre_stiffness', r"needs exactly one substructure of type 'trailed'"),
    ('tractor', r"unknown parameter 'tractor'"),
])
def test_unknown_names_fail_in_one_line_with_suggestions(rear, name, match):
    with pytest.raises(ConfigError, match=match) as exc:
        params.resolve(rear, name)
    assert '\n' not in str(exc.value)


def test_load_with_equals_editing_the_yaml(rear, tmp_path):
    """Setting values through the resolver gives the model an edited YAML file gives."""
    text = (tmp_path / 'edited.yaml')
    text.write_text('include: rear_mounted.yaml\nsubstructures:\n  tractor:\n    c1: 1068.0\n'
                    '  rear_machine:\n    implement:\n      mass: 2080.0\n')
    want = load_model(text)
    got = params.load_with(rear, {'seat_damping': 1068.0, 'rear_machine.implement.mass': 2080.0})
    assert got.system.dofs == want.system.dofs
    for key in ('M', 'C', 'K'):
        np.testing.assert_allclose(np.asarray(getattr(got.system, key)),
                                   np.asarray(getattr(want.system, key)), rtol=0, atol=1e-9)
    f = np.linspace(0.5, 20, 50)
    np.testing.assert_allclose(got.frf_to_output(f), want.frf_to_output(f), rtol=1e-10)


def test_perturb_is_load_with_the_factor():
    tractor = load_model('tractor')
    a = perturbed_model(tractor, {'seat_damping': 1.5, 'k2': 0.8})
    b = params.load_with(tractor.config, {'tractor.c1': 1.5 * 712.0,
                                              'tractor.k2': 0.8 * 894e3})
    np.testing.assert_array_equal(np.asarray(a.system.C), np.asarray(b.system.C))
    np.testing.assert_array_equal(np.asarray(a.system.K), np.asarray(b.system.K))
    with pytest.raises(ConfigError, match='not finite'):
        params.with_values(tractor.config, {'tractor.c1': float('nan')})


def test_load_with_reads_no_file_and_names_the_original_line(rear, monkeypatch):
    """A rebuild validates the loaded data: no YAML is written or read again (issue 25)."""
    from vibtx_ros.dynamics import config as config_module

    def no_file(path):
        raise AssertionError(f'load_with read {path}')

    monkeypatch.setattr(config_module, '_read_text', no_file)
    model = params.load_with(rear, {'seat_damping': 1068.0})
    assert model.config['path'] == rear['path'] == model.meta['path']
    assert model.config['substructures']['tractor']['params']['c1'] == 1068.0
    # a value the schema refuses is named at the line of the file the config came from
    line = rear['_raw']['substructures']['tractor'].marks['c1'][1]
    with pytest.raises(ConfigError, match=rf'tractor\.yaml:{line}\b.*c1') as exc:
        params.load_with(rear, {'seat_damping': -5.0})
    assert '\n' not in str(exc.value)
