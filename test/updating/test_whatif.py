# SPDX-License-Identifier: Apache-2.0
"""
What-if replay against analytic exposure and against the measured seat of the bag.

The SDOF bag is written by rosbags directly (test/analysis_support.write_bag) with the
closed-form steady-state seat response; the exposure truth is the analytic Wk weighting
of a sine (ISO 2631-1 Annex A) and the VDV of a sine, ``B (3 T / 8)^(1/4)``.
"""

import math

import numpy as np
import pytest
import yaml
from analysis_support import write_bag
from conftest import REPO, loads_strict
from vibtx_ros.analysis import read_aligned
from vibtx_ros.cli import main
from vibtx_ros.dynamics.config import load_config, load_model
from vibtx_ros.errors import ConfigError
from vibtx_ros.signal.iso2631 import analog_weighting
from vibtx_ros.updating.whatif import Configuration, channel_map, parse_setting, replay

M, K, F0, A = 88.0, 16e3, 4.0, 1.0   # kg, N/m, Hz, m/s^2


def _config(path, zeta):
    c = 2 * zeta * math.sqrt(K * M)
    path.write_text(f"""name: sdof_{zeta:g}
substructures:
  rig:
    type: matrix
    dofs: [z1, zb]
    M: [[{M}, 0.0], [0.0, 0.0]]
    C: [[{c}, {-c}], [{-c}, {c}]]
    K: [[{K}, {-K}], [{-K}, {K}]]
    prescribed: [zb]
inputs:
  - {{name: base, topic: base/accel, msg_type: sensor_msgs/msg/Imu,
      quantity: ground_acceleration, channels: [{{field: linear_acceleration.z, dof: rig.zb}}]}}
output: {{name: seat, dof: rig.z1, topic: seat/accel_predicted, measured_topic: seat/accel}}
""")
    return path


def _transmissibility(zeta, f):
    w = 2 * np.pi * f
    c = 2 * zeta * math.sqrt(K * M)
    return (K + 1j * w * c) / (K - w * w * M + 1j * w * c)


@pytest.fixture(scope='module')
def sdof(tmp_path_factory):
    d = tmp_path_factory.mktemp('sdof')
    # 20 s (80 periods of the 4 Hz sine): the closed forms hold for any whole record (the
    # VDV's through the compared time); the SDOF settles in about 1 s. 60 s gave the same
    # errors within 0.1 % (a_w -3e-4 vs -1e-4, VDV 1e-5 vs 1e-3, PSD -9e-4 at both) and cost
    # 6 s more of writing with rosbags.
    fs, T = 500.0, 20.0
    t = np.arange(int(T * fs)) / fs
    Tr = _transmissibility(0.3, F0)
    base = A * np.sin(2 * np.pi * F0 * t)
    seat = A * abs(Tr) * np.sin(2 * np.pi * F0 * t + np.angle(Tr))
    write_bag(d / 'bag', {'base/accel': ('sensor_msgs/msg/Imu', t,
                                         {'linear_acceleration.z': base}),
                          'seat/accel': ('sensor_msgs/msg/Imu', t,
                                         {'linear_acceleration.z': seat})})
    return d, _config(d / 'sdof.yaml', 0.3), _config(d / 'soft.yaml', 0.6)


def test_sdof_seat_on_a_sine_base_matches_the_closed_form(sdof):
    d, own, soft = sdof
    base = load_model(own)
    rec = read_aligned(d / 'bag', base)
    res = replay(rec, base, [Configuration('own', base), Configuration('soft', load_model(soft))])
    wk = abs(analog_weighting(np.array([F0]))[0])
    for row, zeta in zip(res.rows, (0.3, 0.6), strict=True):
        B = A * abs(_transmissibility(zeta, F0)) * wk        # weighted seat amplitude
        assert row['a_w'] == pytest.approx(B / math.sqrt(2), rel=0.01)
        assert row['vdv'] == pytest.approx(B * (3 * res.compared_s / 8) ** 0.25, rel=0.01)
        assert row['a8'] == pytest.approx(B / math.sqrt(2) * math.sqrt(8 * 3600 / 28800),
                                          rel=0.01)
    assert res.measured['a_w'] == pytest.approx(res.rows[0]['a_w'], rel=1e-3)
    i = np.argmin(abs(res.f_hz - F0))
    assert res.psd['own'][i] == pytest.approx(res.psd['measured'][i], rel=1e-3)


def test_own_config_reproduces_the_measured_exposure():
    """The sample bag through its own config: every exposure value within 1 %."""
    bag = REPO / 'bags' / 'rear_mounted'
    model = load_model('rear_mounted')
    res = replay(read_aligned(bag, model), model, [Configuration('rear_mounted', model)])
    for key in ('a_w', 'a8', 'vdv', 'vdv8', 'mtvv'):
        assert res.rows[0][key] == pytest.approx(res.measured[key], rel=0.01), key


def test_inputs_the_bag_cannot_drive():
    tractor, rear, trailed = (load_model(n) for n in ('tractor', 'rear_mounted', 'trailed'))
    with pytest.raises(ConfigError, match=r"trailed: the bag cannot drive ground input\(s\) "
                                          r"'trailer_wheel'"):
        channel_map(rear, trailed, 'trailed')
    cols, notes = channel_map(tractor, rear, 'rear_mounted')
    assert cols[:2] == [0, 1] and cols[2:] == [None, None, None]
    assert any('hitch:wrench.force.z not in the bag: replayed as zero' in n for n in notes)
    cols, notes = channel_map(rear, tractor, 'tractor')
    assert cols == [0, 1] and any('not an input of tractor' in n for n in notes)


def test_settings_are_names_with_values_factors_or_percentages():
    cfg = load_config('rear_mounted')
    # the truth: the values written in the shipped tractor.yaml (which rear_mounted.yaml
    # includes without changing them), read here as plain YAML, not through the loader
    shipped = yaml.safe_load((REPO / 'config' / 'tractor.yaml').read_text())
    tractor = shipped['substructures']['tractor']
    assert parse_setting(cfg, 'seat_damping=+30%') == {
        'tractor.c1': pytest.approx(tractor['c1'] * 1.30)}
    assert parse_setting(cfg, 'tractor.k2=x0.8, implement_mass=2000') == {
        'tractor.k2': pytest.approx(tractor['k2'] * 0.8), 'rear_machine.implement.mass': 2000.0}
    for bad, match in [('tractor.k2', 'expected NAME=VALUE'), ('tractor.k2=fast', 'not a '
                       'number'), ('tractor.k22=1', "did you mean 'tractor.k2'")]:
        with pytest.raises(ConfigError, match=match):
            parse_setting(cfg, bad)


def test_cli_whatif(tmp_path, capsys):
    # in-process (cli.main): the exit code, the JSON and the one-line error are asserted,
    # not the process (a real `vibtx` start: test_cli_safety.py, test_first_day_blas.py)
    exe = ['whatif', str(REPO / 'bags' / 'rear_mounted_worn'), '--config', 'rear_mounted']
    code = main(exe + ['--set', 'tractor.c1=x0.6,tractor.k2=x0.8', '--compare', 'tractor',
                       '--json', '--plot', str(tmp_path / 'w.png')])
    out = capsys.readouterr()
    assert code == 0, out.err
    d = loads_strict(out.out)
    rows = {r['label']: r for r in d['configurations']}
    worn = 'tractor.c1 x0.60, tractor.k2 x0.80'
    assert set(rows) == {'rear_mounted', worn, 'tractor'}, set(rows)
    # the bag's tractor has c1 x 0.6 and k2 x 0.8: that configuration reproduces its seat
    for key in ('a8', 'vdv8', 'mtvv'):
        assert rows[worn][key] == pytest.approx(d['measured'][key], rel=0.01), key
    assert abs(rows['rear_mounted']['vdv8'] / d['measured']['vdv8'] - 1) > 0.03
    assert (tmp_path / 'w.png').stat().st_size > 10_000
    assert main(exe + ['--compare', 'trailed']) == 2
    bad = capsys.readouterr()
    assert bad.err.count('\n') == 1 and 'trailer_wheel' in bad.err


@pytest.mark.parametrize('value, state', [(0.0, 'dead'), (9.81, 'constant')])
def test_a_dead_seat_has_no_measured_exposure_and_dead_inputs_nothing_to_replay(
        sdof, value, state):
    # before: the measured row read 0.000 (an a_w of 0), and inputs without signal were
    # replayed (a constant's transient: a_w 0.012 m/s^2 and a SEAT % of 197 % on the tractor)
    from updating_support import gridded
    from vibtx_ros.commands.whatif import format_replay
    from vibtx_ros.errors import SignalError
    from vibtx_ros.updating.whatif import KEYS

    base = load_model(sdof[1])
    fs = 500.0
    t = np.arange(int(10 * fs)) / fs
    x = A * np.sin(2 * np.pi * F0 * t)
    res = replay(gridded('sim', t, x[:, None], np.full_like(t, value), fs), base,
                 [Configuration('own', base)])
    why = res.measured['no_measurement']
    assert why.startswith(f'the measured seat is {state}: '), why
    assert all(math.isnan(res.measured[k]) for k in KEYS) and np.isnan(res.psd['measured']).all()
    B = A * abs(_transmissibility(0.3, F0)) * abs(analog_weighting(np.array([F0]))[0])
    assert res.rows[0]['a_w'] == pytest.approx(B / math.sqrt(2), rel=0.01)   # still predicted
    line = [s for s in format_replay(res).splitlines() if s.startswith('measured')]
    assert line == [f'measured  no measurement ({why})'], line
    with pytest.raises(SignalError, match=r'sim: no input channel carries signal .*nothing to '
                                          r'replay'):
        replay(gridded('sim', t, np.full((t.size, 1), value), x, fs), base,
               [Configuration('own', base)])


@pytest.fixture(scope='module')
def frozen_seat(sdof):
    """Write the SDOF drive with the seat IMU frozen at its last value after 6 of 10 s."""
    d, own, _ = sdof
    fs, T = 200.0, 10.0
    t = np.arange(int(T * fs)) / fs
    Tr = _transmissibility(0.3, F0)
    seat = A * abs(Tr) * np.sin(2 * np.pi * F0 * t + np.angle(Tr))
    seat[1200:] = seat[1199]
    write_bag(d / 'frozen', {'base/accel': ('sensor_msgs/msg/Imu', t, {
        'linear_acceleration.z': A * np.sin(2 * np.pi * F0 * t)}),
        'seat/accel': ('sensor_msgs/msg/Imu', t, {'linear_acceleration.z': seat})})
    return d / 'frozen', own, seat[1199]


def test_cli_whatif_says_partial_and_exits_3_when_a_stretch_is_left_out(frozen_seat, capsys):
    # before: exit 0, status 'ok' in the JSON, the stretch only among the warnings
    bag, own, value = frozen_seat
    exe = ['whatif', str(bag), '--config', str(own)]
    assert main(exe + ['--json']) == 3
    d = loads_strict(capsys.readouterr().out)
    said = (f'seat/accel linear_acceleration.z frozen at {value:.6g} from 6.0 s to 10.0 s '
            '(40 % of the drive)')
    assert d['status'] == 'partial' and d['reason'].startswith(said), d['reason']
    assert 'replayed ' in d['reason'] and '% of the 10.0 s record' in d['reason']
    assert [(i['topic'], i['reason']) for i in d['dropped']['items']] == [
        ('seat/accel', 'frozen')] and d['dropped']['partial'] is True
    assert main(exe) == 3
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith(f'bag {bag}: exposure over the ')
    assert lines[1] == f'replay partial: {d["reason"]}', lines[:2]


def test_cli_whatif_says_complete(sdof, capsys):
    d, own, _ = sdof
    assert main(['whatif', str(d / 'bag'), '--config', str(own)]) == 0
    assert capsys.readouterr().out.splitlines()[1] == 'replay complete'
