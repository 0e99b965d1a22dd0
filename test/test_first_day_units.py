# SPDX-License-Identifier: Apache-2.0
"""
Units right for every kind of input (issue 24): force, torque, motion, in every output.

Truths: the SI units written out here (an acceleration per force is (m/s^2)/N, per torque
(m/s^2)/(N m); a displacement or rotation per force or torque: m/N, rad/N, m/(N m),
rad/(N m)); the UFF file read back by pyuff's own reader.
"""

import contextlib
import io

import pytest
import pyuff
from first_day_support import worn_analysis

from vibtx_ros.cli import main
from vibtx_ros.dynamics.model import frf_unit


@pytest.mark.parametrize('kind, out, inp, want', [
    ('inertance', 'tractor.z1', 'rear_machine.O.z', '(m/s^2)/N'),
    ('inertance', 'tractor.z1', 'rear_machine.O.ry', '(m/s^2)/(N m)'),
    ('receptance', 'rear_machine.O.ry', 'rear_machine.O.z', 'rad/N'),
    ('receptance', 'rear_machine.O.ry', 'rear_machine.O.ry', 'rad/(N m)'),
    ('receptance', 'rear_machine.O.z', 'rear_machine.O.rx', 'm/(N m)'),
    ('mobility', 'tractor.th2', 'tractor.z1', '(rad/s)/N'),
    ('transmissibility', 'tractor.z1', 'tractor.zR', '-'),
])
def test_frf_units_by_kind_of_input_and_output(kind, out, inp, want):
    assert frf_unit(kind, out, inp) == want


def test_vibtx_frf_labels_a_torque_input():
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(['frf', 'rear_mounted', '--input', 'hitch:wrench.torque.y',
                     '--output', 'seat']) == 0
    assert '((m/s^2)/(N m))' in buf.getvalue(), buf.getvalue()


def test_analysis_and_report_json_units():
    _, res = worn_analysis()
    units = {ch.name: ch.unit for ch in res.channels}
    assert units['hitch:wrench.torque.y'] == '(m/s^2)/(N m)'
    assert units['hitch:wrench.force.z'] == units['hitch:wrench.force.x'] == '(m/s^2)/N'
    assert units['front_wheel'] == units['rear_wheel'] == '1'
    doc = res.to_dict()
    assert {c['name']: c['unit'] for c in doc['channels']} == units


def test_uff_export_labels_rotational_frfs(tmp_path):
    out = tmp_path / 'rear_machine.uff'
    with contextlib.redirect_stdout(io.StringIO()):
        assert main(['export-uff', 'rear_mounted', '--substructure', 'rear_machine', '--out',
                     str(out), '--n', '8', '--fmax', '10']) == 0
    sets = pyuff.UFF(str(out)).read_sets()
    units = {(s['id2'].strip()[4:], s['id3'].strip()[3:]): s['id5'].strip() for s in sets}
    assert units[('rear_machine.P.z', 'rear_machine.P.z')] == 'units=m/N'
    assert units[('rear_machine.P.ry', 'rear_machine.P.z')] == 'units=rad/N'
    assert units[('rear_machine.P.z', 'rear_machine.P.ry')] == 'units=m/(N m)'
    assert units[('rear_machine.P.ry', 'rear_machine.O.ry')] == 'units=rad/(N m)'
