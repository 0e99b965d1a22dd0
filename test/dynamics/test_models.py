# SPDX-License-Identifier: Apache-2.0
"""
Model building blocks against independent truths.

Section constants against textbook formulas, the generalized primal assembly
against the paper's ``L = null(B)`` and a stiff-spring (penalty) coupling,
the tractor's static deflection against the lever rule, the modal damping
against its definition (every fixed-interface mode at the stated ratio, no
damping of rigid-body motion), the linkage statics against moment
equilibrium, and the FE mesh against a refined one.
"""

import numpy as np
import pytest
import scipy.linalg as sla
from numpy.testing import assert_allclose

from vibtx_ros.dynamics.config import (
    _context,
    load_component,
    load_config,
    load_substructures,
)
from vibtx_ros.dynamics.coupling import primal_assembly
from vibtx_ros.dynamics.frf import force_transmissibility
from vibtx_ros.dynamics.state_space import StateSpace
from vibtx_ros.dynamics.models import rear_linkage
from vibtx_ros.dynamics.models.building_blocks import section_properties
from vibtx_ros.dynamics.models.tractor import TractorParams, build_tractor, carried_masses
from vibtx_ros.dynamics.system import Substructure, as_dense

G = 9.81


def _freqs(K, M):
    w2 = sla.eigh(as_dense(K), as_dense(M), eigvals_only=True)
    return np.sqrt(np.abs(w2)) / (2 * np.pi)


# ------------------------------------------------------------------ sections
def test_section_constants_against_textbook_formulas():
    r, t = 0.05, 0.001
    tube = section_properties({'shape': 'tube', 'd': 2 * r + t, 't': t})
    assert tube['Iy'] == pytest.approx(np.pi * r ** 3 * t, rel=1e-3)        # thin-walled
    assert tube['J'] == pytest.approx(2 * np.pi * r ** 3 * t, rel=1e-3)
    sq = section_properties({'shape': 'rectangle', 'b': 0.1, 'h': 0.1})
    assert sq['J'] == pytest.approx(0.1406 * 0.1 ** 4, rel=0.01)             # Roark, a/b = 1
    flat = section_properties({'shape': 'rectangle', 'b': 0.035, 'h': 0.100})
    assert flat['Iy'] == pytest.approx(0.035 * 0.1 ** 3 / 12)
    assert flat['J'] == pytest.approx(0.1 * 0.035 ** 3 / 3 * (1 - 0.63 * 0.35), rel=0.01)
    rhs = section_properties({'shape': 'rhs', 'b': 0.15, 'h': 0.15, 't': 0.002})
    assert rhs['J'] == pytest.approx(0.148 ** 3 * 0.002, rel=1e-9)          # Bredt
    solid = section_properties({'shape': 'solid', 'd': 0.04})
    assert solid['J'] == pytest.approx(np.pi * 0.04 ** 4 / 32)


# ------------------------------------------------------------------ coupling
def test_couple_boolean_pairs_equal_paper_null_space():
    """Two 2-DoF chains joined at one DoF: our elimination vs L = null(B) (eqs 6-10)."""
    def chain(name, k, m):
        K = np.array([[2 * k, -k], [-k, k]])
        return Substructure(name, (f'{name}.a', f'{name}.b'), np.diag([m, m]),
                            np.zeros((2, 2)), K)
    s1, s2 = chain('s1', 1e4, 2.0), chain('s2', 3e4, 1.0)
    c = primal_assembly([s1, s2], [('s2.a', 's1.b')]).dense()
    assert c.dofs == ('s1.a', 's1.b', 's2.b')
    B = np.array([[0.0, -1.0, 1.0, 0.0]])
    L = sla.null_space(B)
    K = sla.block_diag(s1.K, s2.K)
    M = sla.block_diag(s1.M, s2.M)
    assert_allclose(_freqs(c.K, c.M), _freqs(L.T @ K @ L, L.T @ M @ L), rtol=1e-12)


def test_couple_dependent_dof_equals_stiff_spring_coupling():
    """tractor.P.z = z2 - x_P th2: exact elimination vs penalty springs of growing stiffness."""
    subs = load_substructures('rear_mounted')
    tr, rm = subs['tractor'], subs['rear_machine']
    exact = primal_assembly([tr, rm], [('rear_machine.P.z', 'tractor.P.z'),
                                       ('rear_machine.P.ry', 'tractor.P.ry')],
                            keep=tr.prescribed).dense()
    x_p = tr.meta['points']['P']
    K = sla.block_diag(as_dense(tr.K), as_dense(rm.K))
    M = sla.block_diag(as_dense(tr.M), as_dense(rm.M))
    dofs = tr.dofs + rm.dofs
    ix = {d: i for i, d in enumerate(dofs)}
    a1 = np.zeros(len(dofs))
    a1[[ix['rear_machine.P.z'], ix['tractor.z2'], ix['tractor.th2']]] = [1.0, -1.0, x_p]
    a2 = np.zeros(len(dofs))
    a2[[ix['rear_machine.P.ry'], ix['tractor.th2']]] = [1.0, -1.0]
    free = [i for i, d in enumerate(dofs) if d not in tr.prescribed]
    fe = [i for i, d in enumerate(exact.dofs) if d not in tr.prescribed]
    f_exact = _freqs(np.asarray(exact.K)[np.ix_(fe, fe)], np.asarray(exact.M)[np.ix_(fe, fe)])
    errs = []
    for kp in (1e9, 1e11):
        Kp = K + kp * (np.outer(a1, a1) + 1e2 * np.outer(a2, a2))
        f_pen = _freqs(Kp[np.ix_(free, free)], M[np.ix_(free, free)])[:len(f_exact)]
        errs.append(np.abs(f_pen[:8] / f_exact[:8] - 1).max())
    assert errs[1] < errs[0] and errs[1] < 1e-4


# ------------------------------------------------------------------ tractor statics
def test_tractor_static_deflection_gives_lever_rule_axle_loads():
    p = TractorParams(**load_config('tractor')['substructures']['tractor']['params'])
    sub = build_tractor(p)
    f = [0, 1, 2, 3]
    weight = -G * np.array([p.m1, p.m2, 0.0, p.m3])
    u = np.linalg.solve(sub.K[np.ix_(f, f)], weight)
    z1, z2, th2, z3 = u
    rear_force = -p.k2 * (z2 - p.x_rear_axle * th2)
    front_force = -p.k4 * z3
    m = carried_masses(p)
    assert rear_force == pytest.approx(m['k2'] * G, rel=1e-9)
    assert front_force == pytest.approx(m['k4'] * G, rel=1e-9)
    assert rear_force + front_force == pytest.approx((p.m1 + p.m2 + p.m3) * G, rel=1e-12)
    assert z1 - (z2 - p.x_seat * th2) == pytest.approx(-p.m1 * G / p.k1, rel=1e-9)


# ------------------------------------------------------------------ damping
def test_modal_damping_gives_the_ratio_to_every_fixed_interface_mode():
    """Steel lift: no loss-factor elements (the hydraulic case: test_hydraulic.py)."""
    sub = load_component('rear_mounted_steel', 'rear_machine')
    zeta = load_config('rear_mounted_steel')['substructures']['rear_machine']['params'][
        'damping']['zeta']
    f, z = StateSpace.of(sub, ['rear_machine.P.z', 'rear_machine.P.ry']).natural_modes()
    assert len(f) > 50
    assert_allclose(z, zeta, rtol=1e-3)   # state-space eig of close modes: ~1e-5


def test_modal_damping_does_not_damp_rigid_body_motion():
    sub = load_component('rear_mounted', 'rear_machine')
    names = list(sub.constraint.dofs)
    T = sub.constraint.T
    # heave and pitch about P of the whole structure: solve K u = 0 with P.z / P.ry imposed
    K, C = as_dense(sub.K), as_dense(sub.C)
    b = sub.index(['rear_machine.P.z', 'rear_machine.P.ry'])
    i = np.setdiff1d(np.arange(sub.n), b)
    for ub in ([1.0, 0.0], [0.0, 1.0]):
        u = np.zeros(sub.n)
        u[b] = ub
        u[i] = -np.linalg.solve(K[np.ix_(i, i)], K[np.ix_(i, b)] @ np.array(ub))
        assert np.abs(K @ u).max() < 1e-6 * np.abs(K).max()    # a rigid motion
        assert np.abs(C @ u).max() < 1e-9 * np.abs(C).max() * np.abs(u).max()
        uz = T @ u
        assert uz[names.index('rear_machine.O.z')] == pytest.approx(
            ub[0] - sub.meta['points']['O'][0] * ub[1], rel=1e-6)


# ------------------------------------------------------------------ linkage statics and mesh
def test_rear_linkage_reactions_satisfy_moment_equilibrium():
    """Quasi-static reactions at the pivots balance the moment of a vertical force on O."""
    sub = load_component('rear_mounted', 'rear_machine', variant='pivots')
    pts = sub.meta['points']
    blocked = [f'rear_machine.P{i}.{c}' for i in range(1, 8)
               for c in ('x', 'y', 'z', 'rx', 'ry', 'rz')]
    T = force_transmissibility(sub, [1e-4], blocked, ['rear_machine.O.z'])
    # F_i is the force transmitted into the support (equal to the applied force in total)
    moment = 0.0
    for i in range(1, 8):
        fx = T.get(f'rear_machine.P{i}.x', 'rear_machine.O.z')[0].real
        fz = T.get(f'rear_machine.P{i}.z', 'rear_machine.O.z')[0].real
        my = T.get(f'rear_machine.P{i}.ry', 'rear_machine.O.z')[0].real
        x, _, z = pts[f'P{i}']
        moment += z * fx - x * fz + my
    xo, _, zo = pts['O']
    assert moment == pytest.approx(-xo * 1.0, rel=1e-6)


def test_rear_linkage_mesh_converged():
    cfg = load_config('rear_mounted')
    p = dict(cfg['substructures']['rear_machine']['params'])
    ctx = _context(cfg)
    fixed = ['rear_machine.P.z', 'rear_machine.P.ry']

    def first(h):
        sub = rear_linkage.build_rear_linkage(dict(p, max_element_length=h), ctx)
        keep = np.setdiff1d(np.arange(sub.n), sub.index(fixed))
        K, M = as_dense(sub.K), as_dense(sub.M)
        return _freqs(K[np.ix_(keep, keep)], M[np.ix_(keep, keep)])[:6]

    assert_allclose(first(p['max_element_length']), first(p['max_element_length'] / 2),
                    rtol=0.005)


def test_rigid_joints_are_stiffer_than_pinned():
    cfg = load_config('rear_mounted')
    p = dict(cfg['substructures']['rear_machine']['params'])
    ctx = _context(cfg)
    out = {}
    for j in ('pinned', 'rigid'):
        sub = rear_linkage.build_rear_linkage(dict(p, joints=j), ctx)
        keep = np.setdiff1d(np.arange(sub.n), sub.index(['rear_machine.P.z',
                                                         'rear_machine.P.ry']))
        out[j] = _freqs(as_dense(sub.K)[np.ix_(keep, keep)],
                        as_dense(sub.M)[np.ix_(keep, keep)])[:3]
    assert np.all(out['rigid'] > out['pinned'])
