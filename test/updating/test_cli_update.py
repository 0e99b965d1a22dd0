# SPDX-License-Identifier: Apache-2.0
"""
``vibtx update`` on the shipped demo bag, its updated config, and its bad inputs.

``bags/rear_mounted_worn`` is the ``rear_mounted`` drive on a tractor whose seat damper
``c1`` is 0.6 times and rear tyre stiffness ``k2`` 0.8 times the config's (bags/README.md).
"""

import contextlib
import io

import numpy as np
import pytest
from analysis_support import write_bag
from conftest import REPO, bag_excerpt, loads_strict
from updating_support import drive
from vibtx_ros.cli import main
from vibtx_ros.dynamics.config import load_model
from vibtx_ros.updating.export import MARKER

DEMO = REPO / 'bags' / 'rear_mounted_worn'


pytestmark = pytest.mark.slow(reason='vibtx update on the 120 s demo bag (module fixture)')


def _cli(*argv: str) -> tuple[int, str, str]:
    """
    Run ``vibtx ARGV`` in this process (``cli.main``): exit code, stdout, stderr.

    The process boundary is not what these tests are about (the entry point's own start:
    test_first_day_blas.py, test_cli_safety.py): the command's exit code, its JSON on stdout
    and the files it writes are the same, without a Python start and the imports per run.
    """
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(list(argv))
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope='module')
def updated(tmp_path_factory):
    out = tmp_path_factory.mktemp('update') / 'updated.yaml'
    code, text, err = _cli('update', str(DEMO), '--config', 'rear_mounted', '--json',
                           '--out', str(out))
    assert code == 0, err
    return loads_strict(text), out


def test_demo_bag_names_the_worn_seat_damper_and_the_soft_tyre(updated):
    d, _ = updated
    assert d['status'] == 'explained'
    names = [p['name'] for p in d['parameters']]
    assert {'tractor.c1', 'tractor.k2'} <= set(names) and len(names) == len(set(names))
    for p in d['parameters']:
        assert set(p) >= {'name', 'model', 'estimate', 'ratio', 'ci95', 'identifiable'}
        if p['identifiable']:
            assert p['ci95'][0] <= p['estimate'] <= p['ci95'][1]
            assert p['ratio'] == pytest.approx(p['estimate'] / p['model'])
        else:
            assert p['estimate'] is None and p['ci95'] is None and p['reason']
    model = load_model('rear_mounted').config['substructures']['tractor']['params']
    for name, factor in (('tractor.c1', 0.6), ('tractor.k2', 0.8)):
        p = next(p for p in d['parameters'] if p['name'] == name)
        truth = factor * model[name.split('.')[1]]
        assert p['ratio'] == pytest.approx(factor, rel=0.02), name
        assert p['ci95'][0] <= truth <= p['ci95'][1], name
    assert sorted(d['explanation']) == sorted(d['changed']) == ['tractor.c1', 'tractor.k2']
    corr = d['correlation']
    assert corr['names'] == names and len(corr['matrix']) == len(names)
    before, after = np.array(d['residual_db_before'], float), np.array(d['residual_db_after'],
                                                                      float)
    assert len(before) == len(after) == len(d['bands_hz'])
    assert d['flagged_bands_hz_before'] and not d['flagged_bands_hz_after']
    assert np.nanmax(np.abs(before)) > 2.0 > 1.0 > np.nanmax(np.abs(after[:-1]))


def test_updated_config_is_a_config_the_tools_accept(updated, tmp_path):
    d, out = updated
    text = out.read_text()
    assert text.startswith(MARKER + '\n') and str(DEMO) in text
    model = load_model(out)
    for key in ('c1', 'k2'):
        assert model.config['substructures']['tractor']['params'][key] == pytest.approx(
            d['explanation_values'][f'tractor.{key}'])
    from vibtx_ros.engine.predictor import SeatPredictor

    SeatPredictor(model)  # what seat_predictor builds from model_config
    code, text, err = _cli('analyze', str(DEMO), '--config', str(out), '--report',
                           str(tmp_path / 'r'), '--json', '--no-plots')
    assert code == 0, err
    rep = loads_strict(text)
    assert rep['flagged'] == [] and rep['time']['rel_rms_error'] < 0.05


def test_out_never_replaces_what_it_did_not_write(updated, tmp_path, capsys):
    ours = tmp_path / 'updated.yaml'  # a copy: the module's file stays as written
    ours.write_bytes(updated[1].read_bytes())
    foreign = tmp_path / 'mine.yaml'
    foreign.write_text('# my notes\n')
    code = main(['update', str(DEMO), '--config', 'rear_mounted', '--params', 'tractor.c1',
                 '--out', str(foreign)])
    assert code == 2 and foreign.read_text() == '# my notes\n'
    assert 'was not written by vibtx update' in capsys.readouterr().err
    # replacing our own file: the file, not the numbers (those: the demo bag tests above),
    # from the demo bag's first 30 s
    bag = bag_excerpt(DEMO, tmp_path / 'demo30', 30.0)
    code = main(['update', str(bag), '--config', 'rear_mounted', '--params', 'tractor.c1',
                 '--out', str(ours), '--force'])  # c1 alone does not explain: --force
    assert code == 0 and ours.read_text().startswith(MARKER)
    assert ours.read_text() != updated[1].read_text()   # replaced
    assert '# status: ' in ours.read_text() and 'explained' in ours.read_text()
    assert not list(ours.parent.glob('.*.tmp'))


@pytest.mark.parametrize('args, match', [
    (['--params', 'tractor.c11'], "unknown parameter 'tractor.c11'.*did you mean 'tractor.c1'"),
    (['--params', 'seat_damping,tractor.x_A'], 'cannot inform tractor.x_A: flat sensitivity'),
])
def test_bad_parameters_exit_2_in_one_line(args, match, capsys):
    assert main(['update', str(DEMO), '--config', 'rear_mounted'] + args) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1
    import re

    assert re.search(match, err), err


def test_bag_too_short_exits_2(tmp_path, capsys):
    # 200 Hz, not the drives' 500 Hz: too short is a duration (the fit's resolution, in
    # seconds), whatever the rate; 2.5 times fewer messages for rosbags to write
    res = drive('tractor', (), seed=22, duration=12.0, fs=200.0)
    t = res.t
    write_bag(tmp_path / 'short', {
        'front_wheel/accel': ('sensor_msgs/msg/Imu', t,
                              {'linear_acceleration.z': res.inputs['front_wheel']}),
        'rear_wheel/accel': ('sensor_msgs/msg/Imu', t,
                             {'linear_acceleration.z': res.inputs['rear_wheel']}),
        'seat/accel': ('sensor_msgs/msg/Imu', t, {'linear_acceleration.z': res.seat})})
    assert main(['update', str(tmp_path / 'short'), '--config', 'tractor']) == 2
    err = capsys.readouterr().err
    assert 'too short for the fit' in err and err.count('\n') == 1
