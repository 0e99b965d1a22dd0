# SPDX-License-Identifier: Apache-2.0
"""
One eigen policy for fixed-interface modes and one PSD check, against independent truths.

The policy (:func:`~vibtx_ros.dynamics.craig_bampton.fixed_interface_modes`) serves the
Craig-Bampton reduction and the modal damping of the linkages; it is checked against
scipy's direct generalized solver on a well-conditioned pencil and against the
Euler-Bernoulli cantilever frequencies on a fine mesh, where the direct form
``eigh(K, M)`` loses digits of the low modes.
"""

import numpy as np
import pytest
import scipy.linalg as sla
from numpy.testing import assert_allclose
from scipy.optimize import brentq

from vibtx_ros.dynamics.assembly import FEModel
from vibtx_ros.dynamics.beam import rigid_body_mass
from vibtx_ros.dynamics.craig_bampton import fixed_interface_modes
from vibtx_ros.dynamics.models.building_blocks import modal_damping
from vibtx_ros.dynamics.system import Substructure, check_psd
from vibtx_ros.errors import ModelError

B, H = 0.05, 0.10  # m, steel bar
STEEL = {'E': 210e9, 'G': 81e9, 'rho': 7850.0, 'A': B * H,
         'Iy': B * H ** 3 / 12, 'Iz': H * B ** 3 / 12, 'J': 0.229 * H * B ** 3}
LENGTH = 2.0


def _cantilever_hz(k: int) -> np.ndarray:
    """First ``k`` Euler-Bernoulli cantilever frequencies (roots of cos b cosh b = -1)."""
    f = lambda b: np.cos(b) * np.cosh(b) + 1.0  # noqa: E731
    bl = np.array([brentq(f, (i + 0.5) * np.pi - 1.0, (i + 0.5) * np.pi + 1.0)
                   for i in range(k)])
    return bl ** 2 / (2 * np.pi * LENGTH ** 2) * np.sqrt(STEEL['E'] * STEEL['Iy']
                                                         / (STEEL['rho'] * STEEL['A']))


def _beam(n_elem: int):
    """Planar free beam (the clamp 'A' is the interface); 100 elements: cond(K_ff) ~ 3e10."""
    fe = FEModel(planar=True)
    fe.add_node('A', (0, 0, 0))
    fe.add_node('T', (LENGTH, 0, 0))
    fe.add_beam('A', 'T', STEEL, n_elem=n_elem)
    return fe.build('c')


def test_well_conditioned_pencil_matches_scipy_direct():
    rng = np.random.default_rng(3)
    X = rng.standard_normal((30, 30))
    K = X @ X.T + 30 * np.eye(30)
    Y = rng.standard_normal((30, 30))
    M = Y @ Y.T + 30 * np.eye(30)
    w2, Phi = fixed_interface_modes(K, M)
    assert_allclose(w2, sla.eigh(K, M, eigvals_only=True), rtol=1e-12)
    assert_allclose(Phi.T @ M @ Phi, np.eye(30), atol=1e-12)
    assert_allclose(K @ Phi, M @ Phi * w2, atol=1e-10 * np.abs(K).max())
    w2_4, _ = fixed_interface_modes(K, M, 4)
    assert_allclose(w2_4, w2[:4], rtol=1e-12)


def test_fine_cantilever_mesh_keeps_the_low_modes_where_the_direct_form_loses_digits():
    sub = _beam(100)
    f = np.setdiff1d(np.arange(sub.n), sub.index(['c.A.x', 'c.A.z', 'c.A.ry']))
    K, M = (sub.K.toarray()[np.ix_(f, f)], sub.M.toarray()[np.ix_(f, f)])
    ref = _cantilever_hz(3)  # the FE discretization error at 100 elements is < 1e-10
    w2, _ = fixed_interface_modes(K, M, 3)
    err = np.abs(np.sqrt(w2) / (2 * np.pi) / ref - 1)
    assert err.max() < 5e-8, err
    # the old direct form on the same matrices (kept here as the reason for the policy)
    w2_direct = sla.eigh(K, M, eigvals_only=True, subset_by_index=[0, 2])
    err_direct = np.abs(np.sqrt(w2_direct) / (2 * np.pi) / ref - 1)
    assert err_direct.max() > 5e-7 > 10 * err.max(), (err_direct, err)


def test_modal_damping_of_a_fine_mesh_gives_zeta_at_the_analytic_frequency():
    """
    phi_1^T C phi_1 = 2 zeta omega_1 with omega_1 from beam theory (the policy's accuracy).

    The direct form ``eigh(K_ff, M_ff)`` misses omega_1 by 9e-8 on this mesh, the policy by 1e-9.
    """
    sub = modal_damping(_beam(100), ['c.A.x', 'c.A.z', 'c.A.ry'], 0.02)
    f = np.setdiff1d(np.arange(sub.n), sub.index(['c.A.x', 'c.A.z', 'c.A.ry']))
    K, M = sub.K.toarray()[np.ix_(f, f)], sub.M.toarray()[np.ix_(f, f)]
    C = np.asarray(sub.C)[np.ix_(f, f)]
    theta, Phi = sla.eigh(M, K, subset_by_index=[len(f) - 1, len(f) - 1])  # lowest mode
    phi = Phi[:, 0] / np.sqrt(theta[0])  # K-normalized -> mass-normalized
    w1 = 2 * np.pi * _cantilever_hz(1)[0]
    assert phi @ C @ phi == pytest.approx(2 * 0.02 * w1, rel=1e-8)


def test_massless_dofs_condense_in_the_policy_and_are_refused_by_modal_damping():
    K = np.array([[2.0, -1.0], [-1.0, 2.0]])
    M = np.diag([1.0, 0.0])
    w2, _ = fixed_interface_modes(K, M, 1)
    assert w2[0] == pytest.approx(1.5)  # static condensation of the massless DoF: 2 - 1/2
    sub = Substructure('s', ('s.g', 's.a', 's.b'), np.diag([1.0, 1.0, 0.0]), np.zeros((3, 3)),
                       np.array([[1.0, -1.0, 0.0], [-1.0, 2.0, -1.0], [0.0, -1.0, 2.0]]), {})
    with pytest.raises(ModelError, match=r"modal damping of 's'.*massless DoFs"):
        modal_damping(sub, ['s.g'], 0.02)


# ------------------------------------------------------------------ the PSD check
@pytest.mark.parametrize(('a', 'message'), [
    ([[1.0, 2.0], [3.0, 1.0]], r'^X is not symmetric: X\[0\]\[1\] = 2\.0 but X\[1\]\[0\] = 3\.0$'),
    ([[1.0, 2.0], [2.0, 1.0]], r'^X is indefinite \(eigenvalue -1\); hint$'),
])
def test_check_psd_refuses_with_the_culprit(a, message):
    with pytest.raises(ModelError, match=message):
        check_psd(np.array(a), 'X', rtol=1e-9, hint='; hint')


def test_check_psd_accepts_semi_definite_within_tolerance():
    e = np.array([1.0, -1.0])
    check_psd(np.outer(e, e), 'X', rtol=1e-12)          # singular PSD: eigenvalues 0 and 2
    check_psd(np.outer(e, e) - 1e-13 * np.eye(2), 'X', rtol=1e-12)  # -1e-13 > -2e-12
    check_psd(np.zeros((0, 0)), 'X', rtol=1e-12)
    with pytest.raises(ModelError, match='indefinite'):
        check_psd(np.outer(e, e) - 1e-11 * np.eye(2), 'X', rtol=1e-12)


def test_inertia_tensor_uses_the_psd_check():
    with pytest.raises(ModelError, match=r'inertia is not symmetric: inertia\[0\]\[1\]'):
        rigid_body_mass(10.0, [[1.0, 0.1, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    with pytest.raises(ModelError, match=r'inertia is indefinite .* must be positive semi-def'):
        rigid_body_mass(10.0, [1.0, -1.0, 1.0])
    with pytest.raises(ModelError, match='symmetric 3x3 tensor'):
        rigid_body_mass(10.0, [[1.0, 0.0], [0.0, 1.0]])
