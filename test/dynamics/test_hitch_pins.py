# SPDX-License-Identifier: Apache-2.0
"""Hitch load pins: the implement's forces on the linkage at its three hitch points."""

from __future__ import annotations

import numpy as np
import pytest

from vibtx_ros.dynamics.config import load_component, load_config, load_model
from vibtx_ros.dynamics.hitch_pins import hitch_geometry, pin_forces, wrench_on_pins
from vibtx_ros.dynamics.partition import Partition
from vibtx_ros.dynamics.system import as_dense

G = 9.80665
COG = ['x', 'y', 'z', 'rx', 'ry', 'rz']


@pytest.fixture(scope='module')
def sensors():
    return load_model('rear_mounted_sensors')


def test_static_weight_appears_as_pin_forces_that_sum_to_it():
    # Truth: the full FE linkage (pivots as independent nodes, all blocked) under the harrow's
    # weight. The top link is a pin-ball member: the force it puts on the tractor at its pin P1
    # is the force the implement puts on it at HU; the pins' vertical forces sum to the weight.
    cfg = load_config('rear_mounted')
    imp = cfg['substructures']['rear_machine']['params']['implement']
    sub = load_component(cfg, 'rear_machine', variant='pivots')
    piv = [d for d in sub.dofs if d.split('.')[1] in [f'P{k}' for k in range(1, 8)]]
    part = Partition(sub, piv)
    f = np.zeros(part.n)
    f[part.free_index(['rear_machine.O.z'])[0]] = -imp['mass'] * G
    u = np.linalg.solve(as_dense(part.Kff), f)
    on_tractor = -(as_dense(sub.K)[np.ix_(part.g, part.f)] @ u)
    fe = dict(zip(part.fixed_names, on_tractor, strict=True))
    geo = hitch_geometry(sub.meta['points'])
    W = np.array([0, 0, -imp['mass'] * G, 0, 0, 0])[:, None]
    p = {k: float(v[0]) for k, v in pin_forces(geo, W).items()}
    weight = imp['mass'] * G
    assert p['HL.z'] + p['HR.z'] + p['HU.z'] == pytest.approx(-weight, rel=1e-12)
    assert p['HL.x'] + p['HR.x'] + p['HU.x'] == pytest.approx(0.0, abs=1e-9 * weight)
    assert p['HU.x'] == pytest.approx(fe['rear_machine.P1.x'], rel=1e-6)
    assert p['HU.z'] == pytest.approx(fe['rear_machine.P1.z'], rel=1e-6)
    assert p['HL.z'] == pytest.approx(p['HR.z'], rel=1e-12)
    # the tractor-side lower-link pivots carry something else: pushed up, not down
    assert fe['rear_machine.P2.z'] > 0.5 * weight


def test_pins_replace_the_implement_exactly(sensors):
    # Truth: the machine (road model: the rigid harrow back in, a wrench at its CoG). For every
    # machine input, the seat equals the sensor model driven by what its sensors record: the
    # IMUs' DoF motion and the pin forces from the harrow's motion (F_ext - M_O a_O).
    road = sensors.road_model()
    info = sensors.pinned['rear_machine']
    geo = hitch_geometry(sensors.substructures['rear_machine'].meta['points'])
    f = np.linspace(0.3, 30.0, 90)
    H = sensors.frf_to_output(f)
    for rc in road.channels:
        kind = 'transmissibility' if rc.motion else 'inertance'
        truth = road.frf('seat', rc.name, kind, f)[0]
        aO = np.array([road.frf(f'rear_machine.O.{c}', rc.name, kind, f)[0] for c in COG])
        F = np.zeros_like(aO)
        if not rc.motion:
            F[COG.index(rc.dof.rsplit('.', 1)[1])] = 1.0
        W = wrench_on_pins(info['mass'][0], info['mass'][3:], aO.real, F.real) \
            + 1j * wrench_on_pins(info['mass'][0], info['mass'][3:], aO.imag, F.imag)
        pins = {k: pin_forces(geo, W.real)[k] + 1j * pin_forces(geo, W.imag)[k]
                for k in ('HL.x', 'HL.z', 'HR.x', 'HR.z', 'HU.x', 'HU.z')}
        pred = np.zeros_like(truth)
        for k, ch in enumerate(sensors.channels):
            pred += H[:, k] * (road.frf(ch.dof, rc.name, kind, f)[0] if ch.motion
                               else pins[ch.dof.split('.', 1)[1]])
        np.testing.assert_allclose(pred, truth, rtol=0, atol=1e-9 * np.abs(truth).max())


def test_road_model_is_the_machine(sensors):
    machine = load_model('rear_mounted')
    road = sensors.road_model()
    np.testing.assert_allclose(road.modes()[0][:7], machine.modes()[0][:7], rtol=1e-9)
    f = np.linspace(0.5, 25, 40)
    np.testing.assert_allclose(road.frf_to_output(f), machine.frf_to_output(f), rtol=0,
                               atol=1e-10 * np.abs(machine.frf_to_output(f)).max())


def test_lower_pins_alone_leave_out_the_top_link(sensors):
    # What the measurement leaves out: without the upper pin the harrow's weight is not carried
    # (the lower pins alone take 1.125 W down, the top link 0.125 W up and 1.1 W back).
    geo = hitch_geometry(sensors.substructures['rear_machine'].meta['points'])
    m = sensors.pinned['rear_machine']['mass'][0]
    p = pin_forces(geo, np.array([0, 0, -m * G, 0, 0, 0])[:, None])
    lower = float(p['HL.z'][0] + p['HR.z'][0])
    assert lower == pytest.approx(-1.125 * m * G, rel=0.01)
    assert abs(float(p['top_link'][0])) == pytest.approx(1.10 * m * G, rel=0.01)
