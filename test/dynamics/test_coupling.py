# SPDX-License-Identifier: Apache-2.0
"""Primal assembly and LM-FBS against monolithic and analytic models."""

import numpy as np
import pytest
import scipy.sparse as sp
from numpy.testing import assert_allclose

from vibtx_ros.dynamics.assembly import FEModel
from vibtx_ros.dynamics.coupling import (
    block_diag_frf,
    lmfbs,
    localization,
    primal_assembly,
    signed_boolean,
)
from vibtx_ros.dynamics.craig_bampton import craig_bampton
from vibtx_ros.dynamics.frf import receptance
from vibtx_ros.dynamics.system import Constraint, Substructure
from vibtx_ros.errors import ModelError

F = np.linspace(0.5, 80.0, 300)
STEEL = {'E': 210e9, 'G': 81e9, 'rho': 7850.0, 'A': 5e-3,
         'Iy': 4.1667e-6, 'Iz': 1.0417e-6, 'J': 2.86e-7}


def _kc(k, c):
    e = np.array([[1.0, -1.0], [-1.0, 1.0]])
    return k * e, c * e


def test_localization_is_exact_null_space():
    dofs = ['a.1', 'a.2', 'b.1', 'b.2', 'c.1']
    pairs = [('a.2', 'b.1'), ('c.1', 'b.1'), ('a.1', None)]
    B = signed_boolean(dofs, pairs)
    assert_allclose(B.toarray(), [[0, 1, -1, 0, 0], [0, 0, -1, 0, 1], [1, 0, 0, 0, 0]])
    L = localization(B)
    assert abs(B @ L).max() == 0.0
    # kept: a.2 (stands for a.2 = b.1 = c.1) and b.2; a.1 is grounded
    assert_allclose(L.toarray(), [[0, 0], [1, 0], [1, 0], [0, 1], [1, 0]])
    # a non-Boolean constraint falls back to an orthonormal null space
    Bw = np.array([[1.0, -2.0, 0.0]])
    Lw = localization(Bw).toarray()
    assert Lw.shape == (3, 2) and np.abs(Bw @ Lw).max() < 1e-14


def test_two_spring_mass_chains_vs_analytic():
    # A: ground -k1,c1- mA ; B: mB -k2,c2- mC (free-free). Couple mA to mB.
    mA, mB, mC, k1, k2, c1, c2 = 30.0, 20.0, 15.0, 4e5, 1e5, 300.0, 80.0
    A = Substructure('A', ['A.m'], np.array([[mA]]), np.array([[c1]]), np.array([[k1]]))
    K2, C2 = _kc(k2, c2)
    Bs = Substructure('B', ['B.m', 'B.c'], np.diag([mB, mC]), C2, K2)
    cpl = primal_assembly([A, Bs], [('B.m', 'A.m')])
    assert cpl.dofs == ('A.m', 'B.c')
    w = 2 * np.pi * F
    d11 = k1 + k2 + 1j * w * (c1 + c2) - w ** 2 * (mA + mB)
    d22 = k2 + 1j * w * c2 - w ** 2 * mC
    d12 = -(k2 + 1j * w * c2)
    det = d11 * d22 - d12 ** 2
    H = receptance(cpl, F).data
    assert_allclose(H[:, 0, 0], d22 / det, rtol=1e-10)
    assert_allclose(H[:, 0, 1], -d12 / det, rtol=1e-10)
    assert_allclose(H[:, 1, 1], d11 / det, rtol=1e-10)
    Y = block_diag_frf([receptance(A, F), receptance(Bs, F)])
    Yc = lmfbs(Y, pairs=[('A.m', 'B.m')])
    assert_allclose(Yc.get('B.c', 'B.c'), d11 / det, rtol=1e-10)
    assert_allclose(Yc.get('B.m', 'A.m'), d22 / det, rtol=1e-10)


FRAME = {'A': (0, 0, 0), 'B': (1.2, 0, 0.4), 'C': (2.6, 0, 0.1)}


def test_kept_dof_is_named_by_dof_b():
    """[dof_a, dof_b]: dof_a joins dof_b (the config's couplings convention)."""
    A = Substructure('A', ['A.m'], np.eye(1), np.zeros((1, 1)), np.eye(1))
    B = Substructure('B', ['B.m', 'B.c'], np.eye(2), np.zeros((2, 2)), np.eye(2))
    assert primal_assembly([A, B], [('B.m', 'A.m')]).dofs == ('A.m', 'B.c')
    assert primal_assembly([A, B], [('A.m', 'B.m')]).dofs == ('B.m', 'B.c')


def test_dependent_dof_pair_against_hand_derived_lagrangian():
    """A mass rigidly on point P of a bar (bounce z, pitch th): u_P = z - x th."""
    mb, Ib, m, kb, kt, km, x = 400.0, 90.0, 60.0, 2e5, 3e4, 5e4, 0.7
    T = sp.csr_matrix(np.array([[1.0, 0.0], [0.0, 1.0], [1.0, -x]]))
    bar = Substructure('bar', ['bar.z', 'bar.th'], np.diag([mb, Ib]), np.zeros((2, 2)),
                       np.diag([kb, kt]),
                       constraint=Constraint(('bar.z', 'bar.th', 'bar.P.z'), T))
    mass = Substructure('m', ['m.z', 'm.g'], np.diag([m, 0.0]), np.zeros((2, 2)),
                        km * np.array([[1.0, -1.0], [-1.0, 1.0]]))
    # m.z is the independent side: eliminated; m.g (a ground DoF) stays
    cpl = primal_assembly([bar, mass], [('bar.P.z', 'm.z')], keep=['m.g'])
    assert cpl.dofs == ('bar.z', 'bar.th', 'm.g')
    t = np.array([1.0, -x])
    M = np.zeros((3, 3))
    M[:2, :2] = np.diag([mb, Ib]) + m * np.outer(t, t)
    K = np.zeros((3, 3))
    K[:2, :2] = np.diag([kb, kt]) + km * np.outer(t, t)
    K[:2, 2] = K[2, :2] = -km * t
    K[2, 2] = km
    assert_allclose(cpl.M.toarray(), M, rtol=1e-12, atol=0)
    assert_allclose(cpl.K.toarray(), K, rtol=1e-12, atol=0)
    con = cpl.constraint
    rows = dict(zip(con.dofs, con.T.toarray(), strict=True))
    assert_allclose(rows['m.z'], [1.0, -x, 0.0], rtol=1e-15)
    assert_allclose(rows['bar.P.z'], rows['m.z'], rtol=1e-15)
    # a kept DoF is never eliminated, whichever side of the pair it is on
    grounded = primal_assembly([bar, mass], [('bar.P.z', 'm.z'), ('m.g', 'bar.z')],
                               keep=['m.g'])
    assert grounded.dofs == ('bar.th', 'm.g')
    with pytest.raises(ModelError, match='redundant'):
        primal_assembly([bar, mass], [('bar.P.z', 'm.z'), ('m.z', 'bar.P.z')])


@pytest.mark.parametrize('pairs', [
    [('a.x', 'b.x'), ('b.x', 'a.x')],                       # the same pair twice
    [('a.x', 'b.x'), ('b.x', 'c.x'), ('c.x', 'a.x')],       # a cycle
    [('a.x', None), ('a.x', None)],                          # grounded twice
    [('a.x', None), ('b.x', None), ('a.x', 'b.x')],          # both sides already grounded
    [('a.x', 'b.x'), ('b.x', None), ('a.x', None)],          # grounded through the group
])
def test_redundant_boolean_pairs_are_named(pairs):
    subs = [Substructure(k, (f'{k}.x', f'{k}.y'), np.eye(2), np.zeros((2, 2)), np.eye(2))
            for k in 'abc']
    with pytest.raises(ModelError, match=r'redundant') as info:
        primal_assembly(subs, pairs)
    assert repr(pairs[-1][0]) in str(info.value)
    # Without the last pair the same coupling is accepted.
    assert primal_assembly(subs, pairs[:-1]).n == 6 - len(pairs[:-1])


def _frame(nodes: str, name: str) -> Substructure:
    """
    Planar frame on the nodes ``nodes`` of A-B-C, damped; A on a spring, a body at C.

    Beams of 6 elements join consecutive nodes; A (if there) sits on a spring and
    damper to ground with ``x, ry`` held, C (if there) carries a rigid body.
    """
    fe = FEModel(planar=True)
    for nd in nodes:
        fe.add_node(nd, FRAME[nd])
    for a, b in zip(nodes[:-1], nodes[1:], strict=True):
        fe.add_beam(a, b, STEEL, n_elem=6, prefix=(a + b).lower())
    if 'C' in nodes:
        fe.add_rigid_body('C', 80.0, 6.0, offset=(0.2, -0.1))
    if 'A' in nodes:
        fe.add_spring('A.z', None, k=3e5)
        fe.add_damper('A.z', None, c=500.0)
        fe.ground(['A.x', 'A.ry'])
    fe.set_damping(0.8, 3e-5)
    return fe.build(name)


def _frame_parts():
    """Return the monolithic planar frame and its two halves (split at node B)."""
    return _frame('ABC', 'm'), _frame('AB', 'l'), _frame('BC', 'r')


def test_primal_lmfbs_and_monolithic_agree():
    mono, left, right = _frame_parts()
    pairs = [(f'r.B.{c}', f'l.B.{c}') for c in ('x', 'z', 'ry')]
    cpl = primal_assembly([left, right], pairs)
    assert abs(signed_boolean(cpl.meta['uncoupled_dofs'], pairs) @ cpl.meta['L']).max() == 0
    assert cpl.n == mono.n
    pts = {'m.C.z': 'r.C.z', 'm.B.ry': 'l.B.ry', 'm.A.z': 'l.A.z', 'm.ab3.x': 'l.ab3.x'}
    H_mono = receptance(mono, F, list(pts), list(pts), method='direct').data
    H_prim = receptance(cpl, F, list(pts.values()), list(pts.values()), method='direct').data
    scale = np.abs(H_mono).max(axis=(1, 2), keepdims=True)
    assert_allclose(H_prim / scale, H_mono / scale, rtol=1e-8, atol=1e-8)
    Y = block_diag_frf([receptance(left, F), receptance(right, F)])
    H_fbs = lmfbs(Y, pairs=pairs, outputs=list(pts.values()), inputs=list(pts.values())).data
    assert_allclose(H_fbs / scale, H_mono / scale, rtol=1e-8, atol=1e-8)
    # the ndarray interface and both DoFs of a pair give the same coupled response
    raw = lmfbs(Y.data, Y.outputs, pairs, outputs=['l.B.z', 'r.B.z'], inputs=['r.C.z'])
    assert_allclose(raw[:, 0], raw[:, 1], rtol=1e-10)


def test_craig_bampton_components_couple_like_full_ones():
    _, left, right = _frame_parts()
    bl = ['l.A.z', 'l.B.x', 'l.B.z', 'l.B.ry']
    br = ['r.B.x', 'r.B.z', 'r.B.ry', 'r.C.z']
    pairs = [(f'l.B.{c}', f'r.B.{c}') for c in ('x', 'z', 'ry')]
    full = primal_assembly([left, right], pairs)
    red = primal_assembly([craig_bampton(left, bl, 15), craig_bampton(right, br, 15)], pairs)
    out = ['l.A.z', 'r.C.z']
    Hf = receptance(full, F, out, out).data
    Hr = receptance(red, F, out, out).data
    assert np.abs(Hr - Hf).max() / np.abs(Hf).max() < 1e-4


def test_massless_dofs_and_grounding_pairs():
    K2, C2 = _kc(2e5, 100.0)
    s = Substructure('s', ['s.m', 's.c'], np.diag([10.0, 5.0]), C2, K2)
    ground = _kc(5e4, 50.0)
    t = Substructure('t', ['t.top', 't.wheel'], np.diag([0.0, 0.0]), ground[1], ground[0])
    # wheel point as a massless coupled DoF that is later grounded
    cpl = primal_assembly([s, t, 'road.z'], [('t.top', 's.c'), ('road.z', 't.wheel')])
    assert 'road.z' not in cpl.dofs and 't.wheel' in cpl.dofs
    assert cpl.meta['massless'] == ('road.z',)
    H1 = receptance(cpl, F, ['s.m'], ['s.m'], grounded=['t.wheel']).data
    clamped = primal_assembly([s, t], [('t.top', 's.c'), ('t.wheel', None)])
    H2 = receptance(clamped, F, ['s.m'], ['s.m']).data
    assert_allclose(H1, H2, rtol=1e-12)


def test_errors_name_the_dofs():
    s = Substructure('s', ['s.a', 's.b'], np.eye(2), np.zeros((2, 2)), np.eye(2))
    with pytest.raises(ModelError, match='s.nope'):
        primal_assembly([s], [('s.a', 's.nope')])
    with pytest.raises(ModelError, match='repeated'):
        primal_assembly([s, s], [])
    with pytest.raises(ModelError, match='lonely'):
        primal_assembly([s, 'lonely.z'], [])
    Y = receptance(s, F)
    with pytest.raises(ModelError, match='singular'):
        lmfbs(Y, pairs=[('s.a', 's.b'), ('s.b', 's.a')])
    with pytest.raises(ModelError, match='s.zz'):
        lmfbs(Y, pairs=[('s.a', 's.zz')])


def _random_part(name, n, seed):
    rng = np.random.default_rng(seed)
    mats = []
    for scale in (1.0, 20.0, 1e4):
        a = rng.standard_normal((n, n))
        mats.append(scale * (a @ a.T / n + np.eye(n)))
    return Substructure(name, [f'{name}.q{k}' for k in range(n)], *mats)


def test_dense_and_sparse_projection_agree(monkeypatch):
    """The dense path for small Boolean couplings equals the sparse products (and L^T A L)."""
    import vibtx_ros.dynamics.coupling as cmod  # noqa: PLC0415
    a, b = _random_part('a', 7, 1), _random_part('b', 9, 2)
    c = Substructure('c', ['c.x', 'c.y'], sp.csr_matrix(np.diag([2.0, 3.0])),
                     sp.csr_matrix(np.eye(2)), sp.csr_matrix(4e3 * np.eye(2)))
    subs = [a, b, c, 'road.z']
    # two interface groups, a group with two DoFs of one component, a clamp, a massless DoF
    pairs = [('a.q5', 'b.q0'), ('a.q6', 'b.q1'), ('b.q1', 'c.x'), ('b.q3', 'b.q7'),
             ('a.q0', None), ('c.y', 'road.z')]
    dense = primal_assembly(subs, pairs)
    monkeypatch.setattr(cmod, 'DENSE_LIMIT', 0)
    sparse = primal_assembly(subs, pairs)
    assert dense.dofs == sparse.dofs
    L = sparse.meta['L'].toarray()
    for key in 'MCK':
        got, ref = getattr(dense, key), getattr(sparse, key)
        assert sp.issparse(got) and got.format == 'csr'
        blk = sp.block_diag([sp.csr_matrix(getattr(s, key)) for s in subs[:3]]
                            + [sp.csr_matrix((1, 1))]).toarray()
        assert_allclose(got.toarray(), ref.toarray(), rtol=1e-14, atol=0)
        assert_allclose(got.toarray(), L.T @ blk @ L, rtol=1e-13, atol=1e-13 * abs(blk).max())
        assert abs(got - got.T).max() == 0
    assert abs(dense.constraint.T - sparse.constraint.T).max() == 0
