# SPDX-License-Identifier: Apache-2.0
"""Beam elements and FE assembly against Euler-Bernoulli theory."""

import numpy as np
import pytest
import scipy.linalg as sla
from numpy.testing import assert_allclose
from scipy.optimize import brentq

from vibtx_ros.dynamics.assembly import FEModel, rayleigh_coefficients
from vibtx_ros.dynamics.beam import (
    beam_matrices,
    planar_beam_matrices,
    rigid_body_mass,
    rigid_link_matrix,
)
from vibtx_ros.errors import ModelError

B, H = 0.05, 0.10  # m, width (y) and height (z) of a steel bar
STEEL = {'E': 210e9, 'G': 81e9, 'rho': 7850.0, 'A': B * H,
         'Iy': B * H ** 3 / 12, 'Iz': H * B ** 3 / 12, 'J': 0.229 * H * B ** 3}
LENGTH = 2.0


def _roots(k):
    """First k roots of cos(b) cosh(b) = -1 (cantilever)."""
    f = lambda b: np.cos(b) * np.cosh(b) + 1.0  # noqa: E731
    return np.array([brentq(f, (i + 0.5) * np.pi - 1.0, (i + 0.5) * np.pi + 1.0)
                     for i in range(k)])


def _analytic(k, EI):
    bl = _roots(k)
    return bl ** 2 / (2 * np.pi * LENGTH ** 2) * np.sqrt(EI / (STEEL['rho'] * STEEL['A']))


def _cantilever(n_elem, planar=False, angle=0.0):
    fe = FEModel(planar=planar)
    fe.add_node('A', (0, 0, 0))
    fe.add_node('T', (LENGTH * np.cos(angle), 0, LENGTH * np.sin(angle)))
    fe.add_beam('A', 'T', STEEL, n_elem=n_elem)
    fe.ground('A')
    return fe


def _modes(sub):
    w2, v = sla.eigh(sub.K.toarray(), sub.M.toarray())
    return np.sqrt(np.abs(w2)) / (2 * np.pi), v


def _vertical_bending(sub, k):
    """Frequencies of the first k modes dominated by z / ry motion."""
    f, v = _modes(sub)
    M = sub.M.toarray()
    mask = np.array([d.endswith(('.z', '.ry')) for d in sub.dofs])
    out = []
    for i in range(len(f)):
        phi = v[:, i]
        share = (phi[mask] @ (M[np.ix_(mask, mask)] @ phi[mask])) / (phi @ M @ phi)
        if share > 0.99:
            out.append(f[i])
        if len(out) == k:
            break
    return np.array(out)


def test_cantilever_frequencies_converge_at_h4():
    f_ref = _analytic(3, STEEL['E'] * STEEL['Iy'])
    n_list = np.array([2, 4, 8, 16])
    err = np.array([np.abs(_vertical_bending(_cantilever(n).build('c'), 3) / f_ref - 1)
                    for n in n_list])
    assert err[-1].max() < 1e-4
    for mode in range(3):
        rate = np.polyfit(np.log(LENGTH / n_list[1:]), np.log(err[1:, mode]), 1)[0]
        assert 3.7 < rate < 4.3, (mode, rate, err[:, mode])


def test_cantilever_constants_match_paper_values():
    assert_allclose(_roots(3), [1.8751, 4.6941, 7.8548], atol=5e-5)


def test_tip_load_deflection_and_rotation_exact():
    fe = _cantilever(5)
    sub = fe.build('c')
    P, EI = 1e3, STEEL['E'] * STEEL['Iy']
    f = np.zeros(sub.n)
    f[sub.index('c.T.z')] = P
    u = np.linalg.solve(sub.K.toarray(), f)
    assert_allclose(u[sub.index('c.T.z')], P * LENGTH ** 3 / (3 * EI), rtol=1e-10)
    # ry = -dw/dx: an upward tip load tilts the tip nose-up, ry < 0
    assert_allclose(u[sub.index('c.T.ry')], -P * LENGTH ** 2 / (2 * EI), rtol=1e-10)
    # lateral (y) bending uses Iz
    f[:] = 0
    f[sub.index('c.T.y')] = P
    u = np.linalg.solve(sub.K.toarray(), f)
    assert_allclose(u[sub.index('c.T.y')], P * LENGTH ** 3 / (3 * STEEL['E'] * STEEL['Iz']),
                    rtol=1e-10)


def test_planar_and_3d_agree_for_inclined_beam():
    angle = np.deg2rad(35.0)
    p = _cantilever(6, planar=True, angle=angle).build('p')
    s = _cantilever(6, angle=angle).build('s')
    fp, _ = _modes(p)
    fs, _ = _modes(s)
    nearest = fs[np.abs(fs[None, :] - fp[:, None]).argmin(1)]
    assert_allclose(nearest, fp, rtol=1e-9)
    f = np.zeros(p.n)
    f[p.index('p.T.x')], f[p.index('p.T.z')], f[p.index('p.T.ry')] = 3e3, -2e3, 5e2
    up = np.linalg.solve(p.K.toarray(), f)
    f3 = np.zeros(s.n)
    for c in ('x', 'z', 'ry'):
        f3[s.index(f's.T.{c}')] = f[p.index(f'p.T.{c}')]
    us = np.linalg.solve(s.K.toarray(), f3)
    for c in ('x', 'z', 'ry'):
        assert_allclose(us[s.index(f's.T.{c}')], up[p.index(f'p.T.{c}')], rtol=1e-10)
    assert_allclose(us[s.index('s.T.y')], 0.0, atol=1e-20)


def test_element_rigid_body_motion_is_stress_free():
    x1, x2 = np.array([0.3, -0.2, 0.1]), np.array([1.1, 0.4, 0.9])
    K, M = beam_matrices(x1, x2, STEEL, ref=(0.2, 1.0, 0.3))
    for k in range(6):
        th = np.zeros(6)
        th[k] = 1.0
        # rigid motion about node 1: u(x) = t + theta x (x - x1)
        u = np.concatenate([th, rigid_link_matrix(x2 - x1) @ th])
        assert np.abs(K @ u).max() < 1e-6 * np.abs(K).max()
    t = np.tile([1.0, 0, 0, 0, 0, 0], 2)
    assert_allclose(t @ M @ t, STEEL['rho'] * STEEL['A'] * np.linalg.norm(x2 - x1), rtol=1e-12)
    Kp, Mp = planar_beam_matrices((0, 0, 0), (1, 0, 1), STEEL)
    assert_allclose(Kp, Kp.T, atol=0)
    assert np.linalg.eigvalsh(Mp).min() > 0


def test_rigid_link_offset_load_matches_beam_theory():
    a, c = 0.4, 0.3  # m, offsets of the loaded points ahead of / left of the tip
    fe = _cantilever(4)
    fe.add_node('S', (LENGTH + a, 0, 0))
    fe.add_node('Q', (LENGTH, c, 0))
    fe.add_rigid_link('T', 'S')
    fe.add_rigid_link('T', 'Q')
    sub = fe.build('c')
    assert 'c.S.z' not in sub.dofs
    T, names = sub.constraint.T, sub.constraint.dofs
    EI, GJ, P = STEEL['E'] * STEEL['Iy'], STEEL['G'] * STEEL['J'], 1e3
    for point, expect in (
            ('S', P * LENGTH ** 3 / (3 * EI) + P * a * LENGTH ** 2 / (2 * EI)
             + a * (P * LENGTH ** 2 / (2 * EI) + P * a * LENGTH / EI)),
            ('Q', P * LENGTH ** 3 / (3 * EI) + c * c * P * LENGTH / GJ)):
        f_all = np.zeros(len(names))
        f_all[names.index(f'c.{point}.z')] = P
        u = T @ np.linalg.solve(sub.K.toarray(), T.T @ f_all)
        assert_allclose(u[names.index(f'c.{point}.z')], expect, rtol=1e-10)


def test_rigid_body_mass_offset_matches_parallel_axis():
    m, IG, d = 120.0, np.diag([3.0, 5.0, 7.0]), np.array([0.5, -0.2, 0.8])
    Mn = rigid_body_mass(m, IG, d)
    # inertia about the node: parallel-axis theorem
    I_node = IG + m * (d @ d * np.eye(3) - np.outer(d, d))
    assert_allclose(Mn[3:, 3:], I_node, rtol=1e-13)
    assert_allclose(Mn[:3, :3], m * np.eye(3))
    # kinetic energy of a pitch rate about the node: the CoG ahead of the node drops
    w = np.array([0, 0, 0, 0, 1.0, 0])
    v_cog = np.cross(w[3:], d)
    assert_allclose(w @ Mn @ w, m * v_cog @ v_cog + w[3:] @ IG @ w[3:], rtol=1e-13)
    assert v_cog[2] == pytest.approx(-d[0])
    Mp = rigid_body_mass(m, 5.0, (0.5, 0.8), planar=True)
    assert_allclose(Mp, Mn[np.ix_([0, 2, 4], [0, 2, 4])], rtol=1e-13)


def test_hinge_releases_moment():
    # A-B cantilever, hinge at B, B-C beam on a vertical roller at C: a load at B is
    # carried by the cantilever alone (the hinged span carries no moment).
    fe = FEModel(planar=True)
    fe.add_node('A', (0, 0, 0))
    fe.add_node('B', (LENGTH, 0, 0))
    fe.add_node('C', (2 * LENGTH, 0, 0))
    fe.add_beam('A', 'B', STEEL, n_elem=3)
    hb = fe.add_hinge('B', release=('ry',))
    fe.add_beam(hb, 'C', STEEL, n_elem=3)
    fe.ground(['A', 'C.z'])
    sub = fe.build('h')
    f = np.zeros(sub.n)
    f[sub.index('h.B.z')] = 1e3
    u = np.linalg.solve(sub.K.toarray(), f)
    assert_allclose(u[sub.index('h.B.z')], 1e3 * LENGTH ** 3 / (3 * STEEL['E'] * STEEL['Iy']),
                    rtol=1e-10)
    assert f'h.{hb}.ry' in sub.dofs and f'h.{hb}.z' not in sub.dofs


def test_springs_dampers_rayleigh_and_names():
    fe = FEModel(planar=True)
    fe.add_node('a', (0, 0, 0))
    fe.add_node('b', (1, 0, 0))
    fe.add_mass('a.z', 2.0)
    fe.add_mass('b.z', 3.0)
    fe.add_spring('a.z', None, k=100.0)
    fe.add_spring('a.z', 'b.z', k=50.0)
    fe.add_damper(('b', 'z'), 'a.z', c=4.0)
    alpha, beta = rayleigh_coefficients(0.02, 1.0, 10.0)
    fe.set_damping(alpha, beta)
    sub = fe.build('s', prune=True)
    assert sub.dofs == ('s.a.z', 's.b.z')
    assert_allclose(sub.K.toarray(), [[150, -50], [-50, 50]])
    assert_allclose(sub.C.toarray(), alpha * np.diag([2.0, 3.0]) + beta * sub.K.toarray()
                    + 4.0 * np.array([[1, -1], [-1, 1]]))
    for f in (1.0, 10.0):
        w = 2 * np.pi * f
        assert alpha / (2 * w) + beta * w / 2 == pytest.approx(0.02)
    assert sub.meta['nodes']['b'] == (1.0, 0.0, 0.0)


def test_errors_name_the_culprit():
    fe = FEModel(planar=True)
    fe.add_node('a', (0, 0, 0))
    with pytest.raises(ModelError, match="'nope'"):
        fe.add_beam('a', 'nope', STEEL)
    with pytest.raises(ModelError, match='rx'):
        fe.dof_index('a.rx')
    fe.add_node('b', (1, 0.5, 0))
    with pytest.raises(ModelError, match='x-z plane'):
        fe.add_beam('a', 'b', STEEL)
    with pytest.raises(ModelError, match="'Iy'"):
        beam_matrices((0, 0, 0), (1, 0, 0), {'E': 1, 'G': 1, 'rho': 1, 'A': 1, 'Iz': 1, 'J': 1})
    with pytest.raises(ModelError, match='already exists'):
        fe.add_node('a', (0, 0, 1))
