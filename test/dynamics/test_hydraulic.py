# SPDX-License-Identifier: Apache-2.0
"""
The hydraulic-cylinder element against its closed form, and the linkages built with it.

Truths: the oil-column formula k = A^2 beta_eff / V written out by hand, the
single-DoF oscillator (f = sqrt(k/m) / 2 pi, zeta = c / (2 sqrt(k m))), modal
strain energy computed here from the mode shapes, and the unit-load (virtual
work) theorem across the steel and hydraulic linkages.
"""

import numpy as np
import pytest
import scipy.linalg as sla
from numpy.testing import assert_allclose

from vibtx_ros.dynamics.assembly import FEModel
from vibtx_ros.dynamics.config import load_component, load_config
from vibtx_ros.dynamics.state_space import StateSpace
from vibtx_ros.dynamics.hydraulic import (
    CYLINDER_SCHEMA,
    CylinderElement,
    add_cylinder,
    cylinder,
    loss_stiffness,
)
from vibtx_ros.dynamics.models.building_blocks import (constraint_rows, modal_damping,
                                                       section_properties)
from vibtx_ros.dynamics.models.schema import validate
from vibtx_ros.dynamics.system import as_dense
from vibtx_ros.errors import ConfigError

STEEL = {'E': 210e9, 'G': 81e9, 'rho': 7850.0}
BLOCK = {
    'bore': 0.080, 'rod': 0.045, 'loaded_side': 'rod', 'stroke': 0.25, 'closed_length': 0.46,
    'dead_volume': 1.7e-4, 'hose': {'length': 1.0, 'bore': 0.010},
    'oil_bulk_modulus': 1.55e9, 'hose_wall_modulus': 3.0e8, 'loss_factor': 0.10,
    'steel': {'rod_length': 0.30, 'barrel_length': 0.40, 'barrel_wall': 0.0075},
}


def _block(**changes):
    """Return a validated block; a change to None drops the key (its default)."""
    raw = {k: v for k, v in {**BLOCK, **changes}.items() if v is not None}
    return validate(raw, CYLINDER_SCHEMA, 'hydraulic')


def _by_hand(b, pin_length):
    """Return (k, beta_eff): A^2 beta_eff / V in series with the steel, written out."""
    D, d = b['bore'], b['rod']
    A = np.pi / 4 * (D ** 2 - d ** 2) if b['loaded_side'] == 'rod' else np.pi / 4 * D ** 2
    ext = pin_length - b['closed_length']
    chamber = A * (b['stroke'] - ext if b['loaded_side'] == 'rod' else ext)
    hose = np.pi / 4 * b['hose']['bore'] ** 2 * b['hose']['length'] / b['hose']['shared_by']
    V = chamber + b['dead_volume'] + hose
    # each volume compresses under its own modulus; the hose also swells
    compliance = (chamber + b['dead_volume']) / b['oil_bulk_modulus'] \
        + hose * (1 / b['oil_bulk_modulus'] + 1 / b['hose_wall_modulus'])
    beta_eff = V / compliance
    k_oil = A ** 2 * beta_eff / V
    if b['steel'] is None:
        return k_oil, beta_eff
    s = b['steel']
    a_rod = np.pi / 4 * d ** 2
    a_barrel = np.pi / 4 * ((D + 2 * s['barrel_wall']) ** 2 - D ** 2)
    steel = s['rod_length'] / (210e9 * a_rod) + s['barrel_length'] / (210e9 * a_barrel)
    return 1 / (1 / k_oil + steel), beta_eff


@pytest.mark.parametrize('changes', [{}, {'loaded_side': 'piston', 'steel': None},
                                     {'hose': {'length': 3.0, 'bore': 0.0127, 'shared_by': 2}}])
def test_axial_stiffness_is_the_closed_form(changes):
    b = _block(**changes)
    cyl = cylinder(b, 0.581, STEEL)
    k, beta = _by_hand(b, 0.581)
    assert cyl.stiffness == pytest.approx(k, rel=1e-12)
    assert cyl.bulk_modulus == pytest.approx(beta, rel=1e-12)
    # the hose's wall makes beta_eff lower than the oil's, never higher
    assert cyl.bulk_modulus < b['oil_bulk_modulus']


def test_mass_on_a_cylinder_rings_at_sqrt_k_over_m():
    """A mass on a locked cylinder along an oblique axis: f = sqrt(k/m) / 2 pi within 0.1 %."""
    cyl = cylinder(_block(), 0.581, STEEL)
    fe = FEModel()
    fe.add_node('anchor', (0.0, 0.0, 0.0))
    axis = np.array([0.333, 0.03, -0.475])
    fe.add_node('eye', 0.581 * axis / np.linalg.norm(axis))
    m = 250.0
    fe.add_rigid_body('eye', m, (0.0, 0.0, 0.0))
    add_cylinder(fe, 'anchor', 'eye', cyl, (0.0, 0.0))
    fe.ground('anchor')
    fe.ground(['eye.rx', 'eye.ry', 'eye.rz'])
    sub = fe.build('one')
    w2 = sla.eigh(as_dense(sub.K), as_dense(sub.M), eigvals_only=True)
    f = np.sqrt(np.abs(w2)) / (2 * np.pi)
    k, _ = _by_hand(_block(), 0.581)
    assert f[-1] == pytest.approx(np.sqrt(k / m) / (2 * np.pi), rel=1e-3)
    assert_allclose(f[:2], 0.0, atol=1e-6)   # no stiffness across the axis (a two-force member)


def _sdof(scheme):
    """Mass on a cylinder along x, the other DoFs held: K = k, M = m."""
    cyl = cylinder(_block(), 0.581, STEEL)
    fe = FEModel()
    fe.add_node('anchor', (0.0, 0.0, 0.0))
    fe.add_node('eye', (0.581, 0.0, 0.0))
    fe.add_rigid_body('eye', 250.0, (0.0, 0.0, 0.0))
    el = add_cylinder(fe, 'anchor', 'eye', cyl, (0.0, 0.0), scheme)
    if scheme['model'] == 'stiffness':
        fe.set_damping(0.0, 2 * scheme['zeta'] / (2 * np.pi * scheme['f_ref_hz']))
    fe.ground('anchor')
    fe.ground(['eye.y', 'eye.z', 'eye.rx', 'eye.ry', 'eye.rz'])
    return fe.build('one'), el, cyl


def test_loss_factor_in_the_modal_scheme_adds_eta_over_two():
    """All strain energy in the cylinder: zeta_mode = zeta + eta / 2."""
    sub, el, cyl = _sdof({'model': 'modal', 'zeta': 0.02})
    damped = modal_damping(sub, [], 0.02, loss_stiffness(sub, [el]))
    f, z = StateSpace.of(damped).natural_modes()
    assert z[0] == pytest.approx(0.02 + cyl.loss_factor / 2, rel=1e-9)
    assert f[0] == pytest.approx(np.sqrt(cyl.stiffness / 250.0) / (2 * np.pi), rel=1e-3)


def test_loss_factor_in_the_stiffness_scheme_is_eta_at_f_ref():
    """C = beta K plus the dashpot: c w_ref / k = eta at f_ref."""
    scheme = {'model': 'stiffness', 'zeta': 0.02, 'f_ref_hz': 10.0}
    sub, _, cyl = _sdof(scheme)
    c, k = as_dense(sub.C)[0, 0], as_dense(sub.K)[0, 0]
    assert c * 2 * np.pi * 10.0 / k == pytest.approx(cyl.loss_factor, rel=1e-12)


@pytest.mark.parametrize(('changes', 'match'), [
    ({'closed_length': 0.70}, r'closed_length: .*outside the stroke'),
    ({'closed_length': 0.20}, r'closed_length: .*outside the stroke'),
    ({'rod': 0.09}, r'rod: 0.09 m must be smaller than the bore'),
])
def test_bad_cylinder_blocks_are_named(changes, match):
    with pytest.raises(ConfigError, match=match):
        cylinder(_block(**changes), 0.581, STEEL)


# ------------------------------------------------------------------ linkages built with it
MACHINES = {'front_mounted': ('front_machine', 'Q', ('A4', 'LCl'), ('A5', 'LCr')),
            'rear_mounted': ('rear_machine', 'O', ('CAl', 'CBl'), ('CAr', 'CBr'))}


def _static(sub, load):
    """Displacements of every named DoF with the coupling node's free DoFs held."""
    node = sub.meta['coupling_node']
    held = [i for i, d in enumerate(sub.dofs) if d.startswith(f'{sub.name}.{node}.')]
    free = np.setdiff1d(np.arange(sub.n), held)
    K = as_dense(sub.K)
    u = np.zeros(sub.n)
    u[free] = np.linalg.solve(K[np.ix_(free, free)], load[free])
    names, T = constraint_rows(sub)
    return dict(zip(names, T @ u, strict=True))


def _gravity(sub):
    rz = np.array([1.0 if d.endswith('.z') else 0.0 for d in sub.dofs])
    return -9.81 * (as_dense(sub.M) @ rz)


@pytest.mark.parametrize('config', list(MACHINES))
def test_static_sag_under_gravity_is_a_few_millimetres(config):
    """
    The implement's sag on a rigid tractor, gravity on everything.

    Hydraulic lift: front weight 3.4 mm at Q, rotary harrow 6.9 mm at O, 4x the
    steel lift's 0.8 and 1.6 mm: the oil columns are most of the linkage's compliance.
    """
    name, node, _, _ = MACHINES[config]
    sag = {}
    for cfg in (config, f'{config}_steel'):
        sub = load_component(cfg, name)
        sag[cfg] = -_static(sub, _gravity(sub))[f'{name}.{node}.z']
    assert 1e-3 < sag[config] < 1e-2, sag
    assert 0.0 < sag[f'{config}_steel'] < 0.5 * sag[config]


@pytest.mark.parametrize(('config', 'rtol'), [('front_mounted', 1e-9), ('rear_mounted', 0.01)])
def test_cylinder_compliance_adds_the_unit_load_deflection(config, rtol):
    """
    Virtual work: a load F at the CoG sags it more by sum N_i^2 / F (1/k_hyd - 1/k_steel).

    N_i, the cylinder forces, are set by statics alone where the linkage is
    statically determinate for a load in its plane of symmetry (the front:
    exact), so they are the same in both models; k_steel is the steel lift's
    axial stiffness (front: the tube member, EA/L; rear: rigid, 1/k = 0). The
    rear linkage is slightly redundant (found 0.6 % off).
    """
    name, node, left, right = MACHINES[config]
    F = 10e3
    sag, forces, k_hyd = {}, [], []
    for cfg in (config, f'{config}_steel'):
        sub = load_component(cfg, name)
        load = np.zeros(sub.n)
        load[sub.index([f'{name}.{node}.z'])] = -F
        u = _static(sub, load)
        sag[cfg] = -u[f'{name}.{node}.z']
        if cfg == config:
            nodes = sub.meta['nodes']
            for (a, b), lab in ((left, 'CYl'), (right, 'CYr')):
                d = np.subtract(nodes[b], nodes[a]) / np.linalg.norm(np.subtract(nodes[b],
                                                                                  nodes[a]))
                ext = sum(dc * (u[f'{name}.{b}.{c}'] - u[f'{name}.{a}.{c}'])
                          for c, dc in zip('xyz', d, strict=True))
                k = sub.meta['cylinders'][lab].stiffness
                forces.append(k * ext)
                k_hyd.append(k)
            length = np.linalg.norm(np.subtract(nodes[left[1]], nodes[left[0]]))
    if config == 'front_mounted':   # the steel member: a tube, axial EA / L
        sec = load_config(f'{config}_steel')['substructures'][name]['params'][
            'lift_cylinder']['section']
        inv_steel = length / (STEEL['E'] * section_properties(sec)['A'])
    else:                           # lift-arm ends fixed to the frame
        inv_steel = 0.0
    predicted = sum(n ** 2 / F * (1 / k - inv_steel) for n, k in zip(forces, k_hyd,
                                                                      strict=True))
    assert sag[config] - sag[f'{config}_steel'] == pytest.approx(predicted, rel=rtol)


def test_modal_damping_of_the_hydraulic_linkage_is_modal_strain_energy():
    """
    Each fixed-interface mode's ratio is zeta + eta/2 x its strain energy in the cylinders.

    The ratios come from the state-space eigenvalues of the damped model, the
    strain energy fractions from the undamped mode shapes computed here.
    """
    sub = load_component('rear_mounted', 'rear_machine')
    held = ['rear_machine.P.z', 'rear_machine.P.ry']
    f_ss, z_ss = StateSpace.of(sub, held).natural_modes()
    free = np.setdiff1d(np.arange(sub.n), sub.index(held))
    K, M = as_dense(sub.K), as_dense(sub.M)
    w2, Phi = sla.eigh(K[np.ix_(free, free)], M[np.ix_(free, free)])
    Kc = sum(Ke for Ke, _ in loss_stiffness_of(sub))[np.ix_(free, free)]
    frac = np.einsum('ir,ij,jr->r', Phi, Kc, Phi) / w2
    expected = 0.02 + 0.10 / 2 * frac
    assert frac.max() > 0.5                     # the implement's bounce strains mostly the oil
    assert_allclose(np.sqrt(w2) / (2 * np.pi), f_ss, rtol=1e-3)
    assert_allclose(z_ss, expected, rtol=2e-3, atol=1e-5)


def loss_stiffness_of(sub):
    """Return the cylinders of a built rear linkage as (K_e, eta), from its meta."""
    els = [CylinderElement(a, b, sub.meta['cylinders'][lab].stiffness,
                           sub.meta['cylinders'][lab].loss_factor)
           for (a, b), lab in ((('CAl', 'CBl'), 'CYl'), (('CAr', 'CBr'), 'CYr'))]
    return loss_stiffness(sub, els)


@pytest.mark.parametrize(('config', 'name', 'member', 'key', 'match'), [
    ('front_mounted', 'front_machine', 'lift_cylinder', 'hydraulic',
     r'front_machine\.lift_cylinder\.hydraulic: missing \(needed by model: hydraulic\)'),
    ('rear_mounted', 'rear_machine', 'lift_arm', 'hydraulic',
     r'rear_machine\.lift_arm\.hydraulic: missing'),
    ('rear_mounted', 'rear_machine', 'lift_arm', 'rockshaft',
     r"lift_arm: model: hydraulic needs \['rockshaft'\]"),
])
def test_hydraulic_lift_without_its_data_is_named(config, name, member, key, match):
    cfg = load_config(config)
    cfg['substructures'][name]['params'][member][key] = None
    with pytest.raises(ConfigError, match=match):
        load_component(cfg, name)


@pytest.mark.parametrize('config', ['front_mounted', 'rear_mounted'])
def test_steel_and_hydraulic_lift_differ_only_in_the_lift(config):
    """
    The machine's mass differs by the cylinders' lumped ends less the steel members' mass.

    Front: the steel model's cylinders are tubes (rho A L each); rear: the steel
    lift has no cylinders (the lift arms are the frame's).
    """
    name, _, (a, b), _ = MACHINES[config]
    hyd, steel = (load_component(c, name) for c in (config, f'{config}_steel'))

    def vertical_mass(sub):
        rz = np.array([1.0 if d.endswith('.z') else 0.0 for d in sub.dofs])
        return rz @ as_dense(sub.M) @ rz

    params = load_config(config)['substructures'][name]['params']
    member = params['lift_cylinder' if config == 'front_mounted' else 'lift_arm']
    expected = 2 * sum(member['hydraulic']['mass_ends'])
    if config == 'front_mounted':
        nodes = hyd.meta['nodes']
        length = np.linalg.norm(np.subtract(nodes[b], nodes[a]))
        expected -= 2 * STEEL['rho'] * section_properties(member['section'])['A'] * length
    assert vertical_mass(hyd) - vertical_mass(steel) == pytest.approx(expected, rel=1e-9)
    assert hyd.meta['cylinders'] and not steel.meta['cylinders']
