# SPDX-License-Identifier: Apache-2.0
"""
The dynamics subcommands through ``vibtx_ros.cli.main``: modes, frf, dofs, figures, export-uff.

Numbers are checked against independent computations: the undamped
eigenvalues of the coupled matrices (modes), ``MatrixModel.frf_to_output``
(frf), Maxwell-Betti reciprocity of a receptance matrix (export-uff).
"""

import csv

import numpy as np
import pytest
import scipy.linalg as sla
from numpy.testing import assert_allclose

from vibtx_ros.cli import main
from vibtx_ros.dynamics.config import load_model
from vibtx_ros.dynamics.uff import read_uff58
from conftest import loads_strict


def _run(capsys, *argv):
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_modes_json_ascending_and_matches_eigenvalues(capsys):
    code, out, _ = _run(capsys, 'modes', 'rear_mounted', '--fmax', '15', '--json')
    assert code == 0
    modes = loads_strict(out)['modes']
    f = [m['f_hz'] for m in modes]
    p = load_model('rear_mounted').state_space.part
    w2 = sla.eigh(p.Kff, p.Mff, eigvals_only=True)
    f_und = np.sqrt(w2) / (2 * np.pi)
    f_und = f_und[f_und < 15.0]
    assert f == sorted(f) and len(f) == len(f_und) and all(0 < m['zeta'] < 1 for m in modes)
    assert_allclose(f, f_und, rtol=0.02)   # light, non-proportional damping


def test_modes_table(capsys):
    code, out, _ = _run(capsys, 'modes', 'tractor')
    assert code == 0
    assert out.splitlines()[0].split() == ['mode', 'f', '(Hz)', 'zeta']
    assert len(out.splitlines()) == 5     # the 4 tractor modes


@pytest.mark.parametrize('inp, kind', [('front_wheel', None),
                                       ('hitch:wrench.force.z', 'inertance')])
def test_frf_csv_matches_coupled_model(tmp_path, capsys, inp, kind):
    path = tmp_path / 'h.csv'
    args = ['frf', 'rear_mounted', '--input', inp, '--output', 'seat', '--fmin', '0.5',
            '--fmax', '30', '--n', '200', '--csv', str(path)]
    if kind:
        args += ['--kind', kind]
    code, _, _ = _run(capsys, *args)
    assert code == 0
    with open(path) as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ['f_hz', 're', 'im', 'mag', 'phase_deg']
    a = np.array(rows[1:], dtype=float)
    assert a.shape == (200, 5)
    h = a[:, 1] + 1j * a[:, 2]
    ref = load_model('rear_mounted').frf_to_output(a[:, 0], [inp])[:, 0]
    assert_allclose(h, ref, rtol=1e-7)
    assert_allclose(a[:, 3], np.abs(h), rtol=1e-9)
    assert_allclose(a[:, 4], np.degrees(np.angle(h)), atol=1e-5)


def test_frf_plot_and_summary(tmp_path, capsys):
    png = tmp_path / 'h.png'
    code, _, _ = _run(capsys, 'frf', 'front_mounted', '--input', 'front_machine.Q.z',
                      '--output', 'tractor.z2', '--n', '100', '--plot', str(png))
    assert code == 0 and png.stat().st_size > 1000
    code, out, _ = _run(capsys, 'frf', 'tractor', '--input', 'rear_wheel', '--output', 'seat',
                        '--n', '400')
    assert code == 0 and 'transmissibility rear_wheel -> seat' in out
    peak = float(out.split(' at ')[-1].split()[0])
    assert 1.8 < peak < 2.4   # Fig. 5: rear wheel -> seat near 2 Hz


def test_frf_force_transmissibility_dependent_input(capsys):
    """A force on the implement's connection point E (dependent DoF) to the blocked seat."""
    code, out, _ = _run(capsys, 'frf', 'rear_mounted', '--input', 'rear_machine.E.z',
                        '--output', 'tractor.z1', '--kind', 'force-transmissibility',
                        '--n', '50')
    assert code == 0 and 'force-transmissibility' in out


@pytest.mark.parametrize('argv, match', [
    (['frf', 'rear_mounted', '--input', 'nosuch', '--output', 'seat'], "'nosuch' is not a"),
    (['frf', 'rear_mounted', '--input', 'front_wheel', '--output', 'seat', '--kind',
      'inertance'], 'prescribed ground DoF'),
    (['frf', 'rear_mounted', '--input', 'front_wheel', '--output', 'seat', '--fmin', '10',
      '--fmax', '1'], '--fmin'),
    (['modes', 'no_such_config'], 'not found'),
    (['export-uff', 'rear_mounted', '--substructure', 'nosuch', '--out', 'x.uff'],
     "--substructure: 'nosuch'"),
])
def test_errors_exit_2_with_a_message(capsys, argv, match):
    code, _, err = _run(capsys, *argv)
    assert code == 2
    assert match in err


def test_dofs_lists_dofs_and_inputs(capsys):
    code, out, _ = _run(capsys, 'dofs', 'trailed')
    assert code == 0
    assert 'tractor.zF  (grounded)' in out and 'trailed.zT  (grounded)' in out
    assert 'trailer_wheel' in out and 'trailed.eta15' in out
    code, out, _ = _run(capsys, 'dofs', 'rear_mounted', '--all', '--json')
    d = loads_strict(out)
    assert [c['name'] for c in d['inputs']][-1] == 'hitch:wrench.torque.y'
    assert 'tractor.P.z' in d['dependent'] and 'rear_machine.E.z' in d['dependent']
    # every output with its axis and formula (issue 26; x_seat -0.28 m, h 0.90 m)
    assert [(o['name'], o['axis'], o['formula'], o['topic']) for o in d['outputs']] == [
        ('seat', 'z', 'tractor.z1', 'seat/accel_predicted'),
        ('seat_fore_aft', 'x', '0.9 tractor.th2', 'seat/accel_predicted'),
        ('floor', 'z', 'tractor.z2 + 0.28 tractor.th2', 'floor/accel_predicted')]


def test_export_uff_roundtrip_and_reciprocity(tmp_path, capsys):
    path = tmp_path / 'rear.uff'
    code, out, _ = _run(capsys, 'export-uff', 'rear_mounted', '--substructure', 'rear_machine',
                        '--out', str(path), '--n', '40', '--fmin', '1', '--fmax', '100')
    assert code == 0 and 'receptance 8 x 8' in out
    H = read_uff58(path)
    assert H.kind == 'receptance'
    assert H.outputs == H.inputs == (
        'rear_machine.P.z', 'rear_machine.P.ry', 'rear_machine.O.x', 'rear_machine.O.y',
        'rear_machine.O.z', 'rear_machine.O.rx', 'rear_machine.O.ry', 'rear_machine.O.rz')
    assert_allclose(H.data, np.swapaxes(H.data, 1, 2), rtol=1e-8, atol=1e-14)


@pytest.mark.slow(reason='every figure of the paper drawn')
def test_figures_command(tmp_path, capsys):
    code, out, _ = _run(capsys, 'figures', '--out', str(tmp_path), '--n', '60')
    assert code == 0
    summary = loads_strict((tmp_path / 'figures.json').read_text())
    assert sorted(summary) == sorted(f'fig{k}' for k in range(5, 11))
    for fig in summary.values():
        assert (tmp_path / fig['file']).stat().st_size > 1000
        assert fig['curves'] and all('peaks_hz' in c for c in fig['curves'])
    assert len(summary['fig6']['curves']) == 16   # O.x/O.z -> P1, P2, P4, P6 in x and z
    assert len(summary['fig9']['curves']) == 4
