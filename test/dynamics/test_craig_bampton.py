# SPDX-License-Identifier: Apache-2.0
"""Craig-Bampton reduction against the full model it reduces."""

import numpy as np
import pytest
import scipy.linalg as sla
from numpy.testing import assert_allclose

from vibtx_ros.dynamics import craig_bampton as cbm
from vibtx_ros.dynamics.assembly import FEModel
from vibtx_ros.dynamics.craig_bampton import craig_bampton, expand
from vibtx_ros.dynamics.system import Substructure
from vibtx_ros.errors import ModelError

STEEL = {'E': 210e9, 'G': 81e9, 'rho': 7850.0, 'A': 5e-3,
         'Iy': 4.1667e-6, 'Iz': 1.0417e-6, 'J': 2.86e-7}


def _frame(planar=True, n_elem=8, ground=True):
    """Build an L-shaped frame with a rigid body, springs and non-proportional damping."""
    fe = FEModel(planar=planar)
    fe.add_node('A', (0, 0, 0))
    fe.add_node('B', (0, 0, 1.5))
    fe.add_node('C', (2.5, 0, 1.5))
    fe.add_node('S', (2.5, 0, 1.0))
    fe.add_beam('A', 'B', STEEL, n_elem=n_elem)
    fe.add_beam('B', 'C', STEEL, n_elem=n_elem)
    fe.add_rigid_body('C', 150.0, np.diag([20.0, 30.0, 25.0]), offset=(0.3, 0.0, -0.2))
    fe.add_spring('C.z', 'S.z', k=2e5)
    fe.add_mass('S.z', 40.0)
    fe.add_damper('C.z', 'S.z', c=900.0)
    fe.set_damping(0.5, 2e-5)
    if ground:
        fe.ground('A')
    return fe  # build with prune=True: S carries z only


def _receptance(sub, f_hz, dofs):
    """Direct dense solve, independent of vibtx_ros.dynamics.frf."""
    M, C, K = (np.asarray(a.toarray() if hasattr(a, 'toarray') else a)
               for a in (sub.M, sub.C, sub.K))
    idx = sub.index(dofs)
    out = []
    for f in f_hz:
        w = 2 * np.pi * f
        H = np.linalg.inv(-w * w * M + 1j * w * C + K)
        out.append(H[np.ix_(idx, idx)])
    return np.array(out)


BOUNDARY = ['fr.B.x', 'fr.B.z', 'fr.C.z', 'fr.S.z']


def test_all_modes_kept_reproduces_full_frf():
    sub = _frame().build('fr', prune=True)
    n_i = sub.n - len(BOUNDARY)
    red = craig_bampton(sub, BOUNDARY, n_i, name='red')
    assert red.dofs[:4] == tuple(BOUNDARY) and red.dofs[-1] == f'red.eta{n_i}'
    f = np.linspace(0.5, 200.0, 60)
    assert_allclose(_receptance(red, f, BOUNDARY), _receptance(sub, f, BOUNDARY), rtol=1e-10)


def test_band_error_decreases_with_modes():
    sub = _frame(n_elem=12).build('fr', prune=True)
    f = np.linspace(0.5, 50.0, 200)
    full = _receptance(sub, f, BOUNDARY)
    errs = []
    for m in (0, 2, 4, 8, 16):
        red = craig_bampton(sub, BOUNDARY, m)
        H = _receptance(red, f, BOUNDARY)
        errs.append(np.abs(H - full).max() / np.abs(full).max())
    assert all(a > b for a, b in zip(errs[:-1], errs[1:], strict=True)), errs
    assert errs[-1] < 1e-4 * errs[0]


def test_guyan_is_static_condensation():
    sub = _frame().build('fr', prune=True)
    red = craig_bampton(sub, BOUNDARY, 0)
    K = sub.K.toarray()
    b = sub.index(BOUNDARY)
    i = np.setdiff1d(np.arange(sub.n), b)
    Kg = K[np.ix_(b, b)] - K[np.ix_(b, i)] @ np.linalg.solve(K[np.ix_(i, i)], K[np.ix_(i, b)])
    assert_allclose(red.K, Kg, rtol=1e-9, atol=1e-9 * np.abs(Kg).max())


def test_expansion_reproduces_full_static_solution():
    sub = _frame(planar=False, n_elem=5).build('fr', prune=True)
    bnd = ['fr.C.z', 'fr.C.y', 'fr.B.rx', 'fr.S.z']
    red = craig_bampton(sub, bnd, 6)
    f = np.zeros(sub.n)
    f[sub.index(bnd)] = [1e3, -4e2, 2e2, 5e2]  # loads on boundary DoFs only
    u_full = np.linalg.solve(sub.K.toarray(), f)
    p = np.linalg.solve(red.K, red.meta['Gamma'].T @ f)
    assert_allclose(expand(red, p), u_full, rtol=1e-9, atol=1e-12 * np.abs(u_full).max())
    # named expansion from a larger vector, e.g. a coupled solution
    names = ('other.z',) + red.dofs
    assert_allclose(expand(red, np.concatenate([[7.0], p]), dofs=names), u_full,
                    rtol=1e-9, atol=1e-12 * np.abs(u_full).max())
    # frequency data (n_freq, n_red, n_in)
    P = np.stack([p[:, None], 2 * p[:, None]])
    assert_allclose(expand(red, P)[1, :, 0], 2 * u_full, rtol=1e-9,
                    atol=1e-12 * np.abs(u_full).max())


def _long_beam(n_elem):
    fe = FEModel()
    fe.add_node('a', (0, 0, 0))
    fe.add_node('b', (6.0, 0, 0.5))
    fe.add_beam('a', 'b', STEEL, n_elem=n_elem)
    fe.set_damping(0.0, 1e-5)
    return fe.build('lb')


@pytest.mark.parametrize('band_limit', [cbm.BAND_LIMIT, -1])  # banded Cholesky / SuperLU
def test_sparse_eigensolver_matches_dense(monkeypatch, band_limit):
    sub = _long_beam(40)  # 246 DoFs, 234 interior
    monkeypatch.setattr(cbm, 'DENSE_LIMIT', 50)  # force the sparse (shift-invert Lanczos) path
    monkeypatch.setattr(cbm, 'BAND_LIMIT', band_limit)
    bnd = [f'lb.{n}.{c}' for n in ('a', 'b') for c in ('x', 'y', 'z', 'rx', 'ry', 'rz')]
    red = craig_bampton(sub, bnd, 20)
    kind = 'banded Cholesky' if band_limit >= 0 else 'SuperLU'
    assert red.meta['factorization'].startswith(kind)
    b = sub.index(bnd)
    i = np.setdiff1d(np.arange(sub.n), b)
    K, M = sub.K.toarray()[np.ix_(i, i)], sub.M.toarray()[np.ix_(i, i)]
    n = len(i)
    theta = sla.eigh(M, K, eigvals_only=True, subset_by_index=[n - 20, n - 1])
    f_dense = np.sqrt(np.sort(1 / theta)) / (2 * np.pi)
    assert_allclose(red.meta['f_fixed_hz'], f_dense, rtol=1e-9)
    monkeypatch.setattr(cbm, 'DENSE_LIMIT', 10 ** 4)
    red_dense = craig_bampton(sub, bnd, 20)
    f = np.linspace(1.0, 300.0, 40)
    H, H_dense = _receptance(red, f, bnd[:6]), _receptance(red_dense, f, bnd[:6])
    assert_allclose(H, H_dense, rtol=1e-8, atol=1e-10 * np.abs(H_dense).max())


def _constraint_modes(sub, bnd):
    """Dense -K_ii^{-1} K_ib, independent of the factorizations under test."""
    K = sub.K.toarray() if hasattr(sub.K, 'toarray') else np.asarray(sub.K)
    b = sub.index(bnd)
    i = np.setdiff1d(np.arange(sub.n), b)
    return -np.linalg.solve(K[np.ix_(i, i)], K[np.ix_(i, b)]), i


def test_factorization_rule(monkeypatch):
    sub = _long_beam(60)  # a chain of beams: RCM half-bandwidth ~ 10
    bnd = [f'lb.{n}.{c}' for n in ('a', 'b') for c in ('x', 'y', 'z', 'rx', 'ry', 'rz')]
    Phi_c, i = _constraint_modes(sub, bnd)
    red = craig_bampton(sub, bnd, 8)
    assert red.meta['factorization'].startswith('banded Cholesky (RCM, half-bandwidth')
    assert int(red.meta['factorization'].rstrip(')').split()[-1]) <= cbm.BAND_LIMIT
    assert_allclose(red.meta['Gamma'][i, :12], Phi_c, rtol=1e-9,
                    atol=1e-10 * np.abs(Phi_c).max())
    monkeypatch.setattr(cbm, 'BAND_LIMIT', 3)  # too wide for the band: sparse LU
    red_lu = craig_bampton(sub, bnd, 8)
    assert red_lu.meta['factorization'].startswith('SuperLU')
    assert_allclose(red_lu.meta['Gamma'][i, :12], Phi_c, rtol=1e-9,
                    atol=1e-10 * np.abs(Phi_c).max())
    assert_allclose(red_lu.meta['f_fixed_hz'], red.meta['f_fixed_hz'], rtol=1e-10)
    assert_allclose(red_lu.K, red.K, rtol=1e-8, atol=1e-10 * np.abs(red.K).max())


def test_nonsymmetric_stiffness_uses_sparse_lu():
    base = _long_beam(10)
    bnd = [f'lb.{n}.{c}' for n in ('a', 'b') for c in ('x', 'y', 'z', 'rx', 'ry', 'rz')]
    K = base.K.toarray()
    i = np.setdiff1d(np.arange(base.n), base.index(bnd))
    j, k = next((j, k) for j in i for k in i if j < k and K[j, k] != 0.0)
    K[j, k] *= 1.001  # an asymmetric interior coupling (as from a follower force)
    sub = Substructure('lb', base.dofs, base.M, base.C, K)
    red = craig_bampton(sub, bnd, 0)
    assert red.meta['factorization'].startswith('SuperLU')
    Phi_c, i = _constraint_modes(sub, bnd)
    assert_allclose(red.meta['Gamma'][i], Phi_c, rtol=1e-9, atol=1e-10 * np.abs(Phi_c).max())


def test_errors():
    sub = _frame(ground=False).build('fr', prune=True)
    with pytest.raises(ModelError, match='fr.nope'):
        craig_bampton(sub, ['fr.nope'], 2)
    with pytest.raises(ModelError, match='singular'):
        craig_bampton(sub, ['fr.C.z'], 2)  # free frame: the interior floats
    with pytest.raises(ModelError, match='n_modes'):
        craig_bampton(sub, BOUNDARY, 10 ** 6)
    with pytest.raises(ModelError, match='Gamma'):
        expand(sub, np.zeros(sub.n))
