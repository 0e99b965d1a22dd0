# SPDX-License-Identifier: Apache-2.0
"""``vibtx simulate``: the bag it writes holds what simulate_scenario computed."""


import numpy as np
import pytest

from vibtx_ros import bagio
from vibtx_ros.cli import main
from vibtx_ros.commands.simulate import parse_perturb
from vibtx_ros.dynamics.config import load_model
from vibtx_ros.errors import ConfigError
from vibtx_ros.sim.simulator import simulate_scenario
from conftest import loads_strict


def test_tractor_bag_matches_scenario(tmp_path, capsys):
    bag = tmp_path / 'bag'
    rc = main(['simulate', 'tractor', '--duration', '2', '--rate', '200', '--seed', '3',
               '--perturb', 'seat_damping=1.5', '--noise', '0.01', '--out', str(bag)])
    assert rc == 0
    assert '/seat/accel' in capsys.readouterr().out
    want = simulate_scenario(load_model('tractor', reduce=False), duration=2.0, fs=200.0,
                             seed=3, perturb={'seat_damping': 1.5}, noise_rms=0.01)
    data = bagio.read_fields(bag, {'front_wheel/accel': ['linear_acceleration.z'],
                                   'rear_wheel/accel': ['linear_acceleration.z'],
                                   'seat/accel': ['linear_acceleration.z']})
    assert data.missing == ()
    np.testing.assert_array_equal(data['seat/accel'].values[:, 0], want.seat)
    np.testing.assert_array_equal(data['rear_wheel/accel'].values[:, 0],
                                  want.inputs['rear_wheel'])
    np.testing.assert_allclose(data['seat/accel'].stamps, want.t, rtol=0, atol=1e-9)
    summary = bagio.bag_summary(bag)
    assert summary.storage == 'mcap' and summary.compression == 'storage:zstd'
    params = loads_strict(summary.custom['vibtx.simulate'])
    assert params['perturb'] == {'seat_damping': 1.5} and params['seed'] == 3
    assert params['reduced'] is False


def test_hitch_wrench_topic_and_sqlite3(tmp_path):
    bag = tmp_path / 'bag'
    rc = main(['simulate', 'rear_mounted', '--reduced', '--duration', '1', '--rate', '200',
               '--hitch-force', '400', '--storage', 'sqlite3', '--out', str(bag)])
    assert rc == 0
    data = bagio.read_fields(bag, {'hitch/wrench': ['wrench.force.z', 'wrench.force.x',
                                                    'wrench.torque.y']},
                             types={'hitch/wrench': 'geometry_msgs/msg/WrenchStamped'})
    v = data['hitch/wrench'].values
    assert v.shape == (200, 3)
    np.testing.assert_allclose(np.sqrt(np.mean(v[:, :2] ** 2, axis=0)), 400.0, rtol=1e-9)
    assert not v[:, 2].any()
    assert bagio.bag_summary(bag).storage == 'sqlite3'


def test_errors_are_one_line_exit_2(tmp_path, capsys):
    (tmp_path / 'exists').mkdir()
    assert main(['simulate', 'tractor', '--out', str(tmp_path / 'exists')]) == 2
    assert 'exists' in capsys.readouterr().err
    assert main(['simulate', 'tractor', '--perturb', 'seat_damping', '--out',
                 str(tmp_path / 'x')]) == 2
    assert "'seat_damping' is not KEY=FACTOR" in capsys.readouterr().err
    assert main(['simulate', 'tractor', '--perturb', 'wheel_colour=2', '--out',
                 str(tmp_path / 'y')]) == 2
    assert 'wheel_colour' in capsys.readouterr().err
    assert parse_perturb(' seat_damping=1.5, tractor.k2=0.9 ,') == {
        'seat_damping': 1.5, 'tractor.k2': 0.9}
    with pytest.raises(ConfigError):
        parse_perturb('a=b')
