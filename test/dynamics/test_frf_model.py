# SPDX-License-Identifier: Apache-2.0
"""
FRF-only substructures (``type: frf``, UFF 58) coupled by LM-FBS, against primal assembly.

The rear machine's receptance is exported with ``vibtx export-uff`` from the
model-based rear_mounted config and coupled back to the tractor by LM-FBS;
on the file's frequency lines this must reproduce the primal-assembly model
(an independent coupling method) to round-off. The same for the trailed
machine, whose wheel contact ``zT`` is exported free and prescribed again in
the FRF config (a ground input on an FRF part). Every command is run on both
FRF configs through the CLI: it answers like the model-based config, or
refuses in one line.
"""

import csv
import json
import textwrap

import numpy as np
import pytest
from numpy.testing import assert_allclose

from vibtx_ros import bagio
from vibtx_ros.cli import main
from vibtx_ros.dynamics.config import load_model
from vibtx_ros.dynamics.frf_model import FRFModel
from vibtx_ros.dynamics.uff import read_uff58
from vibtx_ros.errors import ConfigError, ModelError
from vibtx_ros.resources import config_path

CONFIG = """
    include: tractor.yaml
    name: rear_frf
    substructures:
      rear_machine: {{type: frf, file: {file}}}
    couplings:
      - [rear_machine.P.z, tractor.P.z]
      - [rear_machine.P.ry, tractor.P.ry]
    inputs:
      - name: hitch
        topic: hitch/wrench
        msg_type: geometry_msgs/msg/WrenchStamped
        quantity: force
        channels: [{{field: wrench.force.z, dof: rear_machine.O.z}},
                   {{field: wrench.torque.y, dof: rear_machine.O.ry}}]
"""


LINES = ['--n', '120', '--fmin', '0.5', '--fmax', '60']   # the exported files' own lines


@pytest.fixture(scope='module')
def exported(tmp_path_factory):
    d = tmp_path_factory.mktemp('frf')
    assert main(['export-uff', 'rear_mounted', '--substructure', 'rear_machine', '--out',
                 str(d / 'rear.uff')] + LINES) == 0
    (d / 'rear_frf.yaml').write_text(textwrap.dedent(CONFIG.format(file='rear.uff')))
    # trailed: the same config with the machine replaced by its exported receptance
    assert main(['export-uff', 'trailed', '--substructure', 'trailed', '--out',
                 str(d / 'trailed.uff')] + LINES) == 0
    text = open(config_path('trailed')).read()
    tail = text[text.index('\ncouplings:'):]
    (d / 'trailed_frf.yaml').write_text(
        'include: tractor.yaml\nname: trailed_frf\nsubstructures:\n'
        '  trailed: {type: frf, file: trailed.uff, prescribed: [trailed.zT],\n'
        '            behind_hitch: {trailed.zT: 4.20}}\n' + tail)
    return d


PAIRS = [('rear_frf.yaml', 'rear_mounted'), ('trailed_frf.yaml', 'trailed')]


def _run(capsys, *argv):
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def _csv(path):
    with open(path) as fh:
        rows = list(csv.reader(fh))[1:]
    a = np.array(rows, dtype=float)
    return a[:, 0], a[:, 1] + 1j * a[:, 2]


@pytest.mark.parametrize(('frf_config', 'ref'), PAIRS)
def test_cli_frf_every_input_to_the_seat_equals_the_model_config(exported, tmp_path, capsys,
                                                                  frf_config, ref):
    """On the file's own lines, through `vibtx frf`, every channel, to 1e-6 relative."""
    model = load_model(exported / frf_config)
    assert isinstance(model, FRFModel) and model.state_space is None
    for ch in model.channels:
        got, want = tmp_path / 'a.csv', tmp_path / 'b.csv'
        for cfg, path in ((str(exported / frf_config), got), (ref, want)):
            code, _, err = _run(capsys, 'frf', cfg, '--input', ch.name, '--output', 'seat',
                                *LINES, '--csv', str(path))
            assert code == 0, err
        fa, a = _csv(got)
        fb, b = _csv(want)
        assert_allclose(fa, fb, rtol=1e-12)
        assert np.max(np.abs(a - b) / np.abs(b)) < 1e-6, ch.name


@pytest.mark.parametrize(('frf_config', 'ref'), PAIRS)
def test_cli_frf_other_kinds_and_dofs_or_a_one_line_refusal(exported, tmp_path, capsys,
                                                              frf_config, ref):
    model = load_model(exported / frf_config)
    force = [c for c in model.channels if c.quantity == 'force']
    if force:  # receptance and mobility of the force input, and at a DoF of the FRF part
        for kind, out in (('receptance', 'seat'), ('mobility', force[0].dof)):
            vals = []
            for cfg in (str(exported / frf_config), ref):
                path = tmp_path / f'{len(vals)}.csv'
                assert _run(capsys, 'frf', cfg, '--input', force[0].name, '--output', out,
                            '--kind', kind, *LINES, '--csv', str(path))[0] == 0
                vals.append(_csv(path)[1])
            assert np.max(np.abs(vals[0] - vals[1]) / np.abs(vals[1])) < 1e-6, kind
        code, out, err = _run(capsys, 'frf', str(exported / frf_config), '--input',
                              force[0].name, '--output', 'seat', '--kind',
                              'force-transmissibility', *LINES)
        assert code == 2 and out == '' and len(err.strip().splitlines()) == 1
        assert 'cannot give the force-transmissibility' in err
    # a ground input to a dependent DoF of the model part (the coupling point)
    vals = []
    for cfg in (str(exported / frf_config), ref):
        path = tmp_path / f'g{len(vals)}.csv'
        assert _run(capsys, 'frf', cfg, '--input', 'rear_wheel', '--output', 'tractor.P.z',
                    *LINES, '--csv', str(path))[0] == 0
        vals.append(_csv(path)[1])
    assert np.max(np.abs(vals[0] - vals[1]) / np.abs(vals[1])) < 1e-6
    # above the file's band: one line, exit 2
    code, _, err = _run(capsys, 'frf', str(exported / frf_config), '--input', 'front_wheel',
                        '--output', 'seat', '--fmax', '80')
    assert code == 2 and 'the data end at 60 Hz' in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize(('frf_config', 'ref'), PAIRS)
def test_cli_modes_refuses_in_one_line(exported, capsys, frf_config, ref):
    """Never the modes of a part: an FRF model has no poles to give."""
    code, out, err = _run(capsys, 'modes', str(exported / frf_config))
    assert code == 2 and out == ''
    assert len(err.strip().splitlines()) == 1
    assert 'is an FRF model' in err and 'vibtx modes' in err
    assert _run(capsys, 'modes', ref)[0] == 0


@pytest.mark.parametrize(('frf_config', 'ref'), PAIRS)
def test_cli_simulate_runs_an_frf_model_through_its_impulse_responses(exported, tmp_path,
                                                                      capsys, frf_config, ref):
    """The seat r.m.s. of the FIR simulation is the reduced model's within 5 %."""
    rms = {}
    for cfg in (str(exported / frf_config), ref):
        out = tmp_path / f'bag{len(rms)}'
        extra = ['--hitch-force', '300'] if 'rear' in ref else []
        code, _, err = _run(capsys, 'simulate', cfg, '--out', str(out), '--duration', '8',
                            '--reduced', *extra)
        assert code == 0, err
        summary = bagio.bag_summary(out)
        params = json.loads(summary.custom['vibtx.simulate'])
        seat = bagio.read_fields(out, {'seat/accel': ['linear_acceleration.z']},
                                 types={'seat/accel': 'sensor_msgs/msg/Imu'})['seat/accel']
        rms[params['method']] = float(np.sqrt(np.mean(seat.values[:, 0] ** 2)))
    assert set(rms) == {'fir', 'dense'}
    assert rms['fir'] == pytest.approx(rms['dense'], rel=0.05)


def test_lmfbs_with_exported_frf_equals_primal_assembly(exported):
    """LM-FBS of the exported file == primal assembly, on the lines (Python API)."""
    m = load_model(exported / 'rear_frf.yaml')
    assert isinstance(m, FRFModel)
    assert [c.name for c in m.channels] == ['front_wheel', 'rear_wheel',
                                            'hitch:wrench.force.z', 'hitch:wrench.torque.y']
    ref = load_model('rear_mounted')
    f = read_uff58(exported / 'rear.uff').f_hz[::5]
    a = m.frf_to_output(f)
    chans = ['front_wheel', 'rear_wheel', 'hitch:wrench.force.z', 'hitch:wrench.torque.y']
    b = ref.frf_to_output(f, chans)
    assert_allclose(a, b, rtol=1e-8)
    # every output (issue 26): the seat's fore-aft and the floor, term by term by LM-FBS
    # here, one state-space solve of their row in the primal model
    assert [o.name for o in m.outputs] == ['seat', 'seat_fore_aft', 'floor']
    for out in ('seat_fore_aft', 'floor'):
        assert_allclose(m.output_frf(f, out), ref.output_frf(f, out, chans), rtol=1e-8)


def test_above_the_file_range_is_an_error(exported):
    m = load_model(exported / 'rear_frf.yaml')
    with pytest.raises(ModelError, match=r'data end at 60 Hz'):
        m.frf_to_output([80.0])


def test_missing_file_names_the_key(tmp_path):
    p = tmp_path / 'x.yaml'
    p.write_text(textwrap.dedent(CONFIG.format(file='nosuch.uff')))
    with pytest.raises(ConfigError, match=r'substructures\.rear_machine\.file: .*does not exist'):
        load_model(p)


def test_dof_names_must_carry_the_substructure_prefix(exported, tmp_path):
    p = tmp_path / 'y.yaml'
    text = CONFIG.format(file=str(exported / 'rear.uff')).replace('rear_machine', 'implement')
    p.write_text(textwrap.dedent(text))
    with pytest.raises(ConfigError, match=r"do not start with 'implement\.'"):
        load_model(p)


def test_interpolation_between_lines_is_close(exported):
    """Between lines the file is interpolated: away from resonances within a few %."""
    m = load_model(exported / 'rear_frf.yaml')
    ref = load_model('rear_mounted')
    f = np.array([0.7, 3.3, 40.0])
    assert_allclose(np.abs(m.frf_to_output(f)), np.abs(ref.frf_to_output(f, [
        'front_wheel', 'rear_wheel', 'hitch:wrench.force.z', 'hitch:wrench.torque.y'])),
        rtol=0.05)
