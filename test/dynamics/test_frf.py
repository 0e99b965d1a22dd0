# SPDX-License-Identifier: Apache-2.0
"""FRFs: modal superposition vs direct solve, and 1-DoF transmissibility formulas."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from vibtx_ros.dynamics.frf import (
    FRF,
    displacement_transmissibility,
    force_transmissibility,
    receptance,
)
from vibtx_ros.dynamics.model import Channel, InputSpec, MatrixModel, OutputSpec
from vibtx_ros.dynamics.state_space import StateSpace
from vibtx_ros.dynamics.system import Substructure
from vibtx_ros.errors import ModelError

F = np.linspace(0.0, 60.0, 601)


def _random_system(n, seed=3):
    """Random SPD M, K and a non-proportional SPD damping matrix."""
    rng = np.random.default_rng(seed)

    def spd(scale):
        a = rng.standard_normal((n, n))
        return scale * (a @ a.T / n + 0.1 * np.eye(n))

    return Substructure('r', [f'r.q{k}' for k in range(n)], spd(10.0), spd(40.0), spd(1e5))


def _sdof(m=250.0, k=4e5, c=1.2e3):
    """Mass 'm' on a spring-damper to a massless base DoF 'b'."""
    M = np.diag([0.0, m])
    K = k * np.array([[1.0, -1.0], [-1.0, 1.0]])
    C = c * np.array([[1.0, -1.0], [-1.0, 1.0]])
    return Substructure('s', ['s.b', 's.m'], M, C, K), m, k, c


def test_modal_superposition_matches_direct_solve():
    sub = _random_system(12)
    Hm = receptance(sub, F, method='modal')
    Hd = receptance(sub, F, method='direct')
    assert Hm.meta['method'] == 'modal' and Hd.meta['method'] == 'direct'
    assert_allclose(Hm.data, Hd.data, rtol=1e-10)
    assert receptance(sub, F[:5]).meta['method'] == 'modal'  # 'auto' picks the fast path


def test_modal_superposition_normwise_on_larger_system():
    sub = _random_system(60, seed=7)
    out, inp = list(sub.dofs[:7]), list(sub.dofs[5:9])
    Hm = receptance(sub, F, out, inp, method='modal').data
    Hd = receptance(sub, F, out, inp, method='direct').data
    err = np.abs(Hm - Hd).max(axis=(1, 2)) / np.abs(Hd).max(axis=(1, 2))
    assert err.max() < 1e-10


def test_sdof_receptance_and_conversions():
    sub, m, k, c = _sdof()
    w = 2 * np.pi * F
    H = receptance(sub, F, ['s.m'], ['s.m'], grounded=['s.b'])
    h = 1.0 / (k - w ** 2 * m + 1j * w * c)
    assert_allclose(H.get('s.m', 's.m'), h, rtol=1e-12)
    assert_allclose(H.to_mobility().data[:, 0, 0], 1j * w * h, rtol=1e-12)
    assert_allclose(H.to_inertance().data[:, 0, 0], -w ** 2 * h, rtol=1e-12)
    assert_allclose(H.to_inertance().to_receptance().data[1:], H.data[1:], rtol=1e-12)


def test_sdof_displacement_and_force_transmissibility():
    sub, m, k, c = _sdof()
    w = 2 * np.pi * F
    t = (k + 1j * w * c) / (k - w ** 2 * m + 1j * w * c)
    Td = displacement_transmissibility(sub, F, 's.m', 's.b')
    TF = force_transmissibility(sub, F, 's.b', 's.m')
    assert Td.kind == 'transmissibility' and TF.kind == 'force-transmissibility'
    assert_allclose(Td.data[:, 0, 0], t, rtol=1e-12)
    assert_allclose(TF.data[:, 0, 0], t, rtol=1e-12)
    # amplification at resonance and isolation above sqrt(2) f_n
    fn = np.sqrt(k / m) / (2 * np.pi)
    assert abs(Td.data[np.argmin(abs(F - fn)), 0, 0]) > 5
    assert np.all(abs(Td.data[F > 1.5 * fn, 0, 0]) < 1)


def _chain():
    """Build a chain: base b - k1 - m1 - k2 - m2 - k3 - m3, with a grounded spring on m3."""
    m, k, c = [120.0, 80.0, 30.0], [3e5, 1e5, 5e4], [900.0, 300.0, 100.0]
    M = np.diag([0.0] + m)
    K, C = np.zeros((4, 4)), np.zeros((4, 4))
    for i in range(3):
        for A, v in ((K, k[i]), (C, c[i])):
            A[np.ix_([i, i + 1], [i, i + 1])] += v * np.array([[1, -1], [-1, 1]])
    K[3, 3] += 2e4
    return Substructure('ch', ['ch.b', 'ch.m1', 'ch.m2', 'ch.m3'], M, C, K)


def test_transmissibility_satisfies_its_definition():
    sub = _chain()
    w = 2 * np.pi * F
    T = displacement_transmissibility(sub, F, ['ch.m1', 'ch.m2', 'ch.m3'], 'ch.b')
    x = np.concatenate([np.ones((len(F), 1)), T.data[:, :, 0]], axis=1)  # x_b = 1
    D = (sub.K[None] + 1j * w[:, None, None] * sub.C[None]
         - (w ** 2)[:, None, None] * sub.M[None])
    resid = np.einsum('fij,fj->fi', D, x)[:, 1:]  # forces on the free DoFs
    scale = np.abs(np.einsum('fij,fj->fij', D, x)).max(axis=(1, 2))
    assert np.abs(resid).max(axis=1).max() / scale.min() < 1e-12
    assert_allclose(T.data[0, :, 0], np.linalg.solve(sub.K[1:, 1:], -sub.K[1:, :1])[:, 0],
                    rtol=1e-12)


def test_force_transmissibility_momentum_balance():
    # force on m3, base blocked: F_b (into the base) + F_ground(m3 spring) + inertia = F
    sub = _chain()
    w = 2 * np.pi * F
    TF = force_transmissibility(sub, F, 'ch.b', 'ch.m3').data[:, 0, 0]
    H = receptance(sub, F, ['ch.m1', 'ch.m2', 'ch.m3'], ['ch.m3'], grounded=['ch.b'])
    x = H.data[:, :, 0]
    inertia = -(w ** 2) * (x @ np.array([120.0, 80.0, 30.0]))  # sum of m x''
    to_ground = 2e4 * x[:, 2]
    assert_allclose(TF + to_ground, 1.0 - inertia, rtol=1e-10)


def natural_modes(sub, grounded=()):
    return StateSpace.of(sub, grounded).natural_modes()


def test_natural_modes_sdof_and_polynomial_roots():
    sub, m, k, c = _sdof()
    f, z = natural_modes(sub, grounded=['s.b'])
    assert_allclose(f, [np.sqrt(k / m) / (2 * np.pi)], rtol=1e-12)
    assert_allclose(z, [c / (2 * np.sqrt(k * m))], rtol=1e-12)
    sub = _chain()
    f, z = natural_modes(sub, grounded=['ch.b'])
    M, C, K = (a[1:, 1:] for a in (sub.M, sub.C, sub.K))
    # det(l^2 M + l C + K): polynomial from the eigenvalues of the companion linearization
    lam = np.linalg.eigvals(np.block([[np.zeros((3, 3)), np.eye(3)],
                                      [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]]))
    lam = lam[lam.imag > 0]
    lam = lam[np.argsort(abs(lam))]
    assert_allclose(f, abs(lam) / (2 * np.pi), rtol=1e-10)
    assert_allclose(z, -lam.real / abs(lam), rtol=1e-8)
    assert np.all(np.diff(f) > 0)


def test_poles_of_a_massless_free_dof_from_the_pencil():
    """No modal form (singular M): the pencil; two springs in series through a massless node."""
    m, k1, k2, c = 80.0, 3e4, 6e4, 150.0
    M = np.diag([m, 0.0])
    K = np.array([[k1, -k1], [-k1, k1 + k2]])
    sub = Substructure('p', ['p.m', 'p.n'], M, np.diag([c, 0.0]), K)
    ss = StateSpace.of(sub)
    assert ss.modal is None
    keff = k1 * k2 / (k1 + k2)
    f, z = ss.natural_modes()
    assert_allclose(f, [np.sqrt(keff / m) / (2 * np.pi)], rtol=1e-10)
    assert_allclose(z, [c / (2 * np.sqrt(keff * m))], rtol=1e-10)
    wn, zeta, lam = ss.damp()
    assert_allclose(np.sort(wn), 2 * np.pi * np.repeat(f, 2), rtol=1e-10)
    assert_allclose(ss.decay_rates(), [c / (2 * m)] * 2, rtol=1e-10)


def test_massless_dof_falls_back_to_direct():
    sub, m, k, c = _sdof()
    H = receptance(sub, F[1:], ['s.m'], ['s.b'])  # base free and massless: M singular
    assert H.meta['method'] == 'direct'
    with pytest.raises(ModelError, match='modal'):
        receptance(sub, F[1:], method='modal')


def test_errors():
    sub, *_ = _sdof()
    with pytest.raises(ModelError, match='grounded'):
        receptance(sub, F, ['s.b'], ['s.m'], grounded=['s.b'])
    with pytest.raises(ModelError, match='singular'):
        receptance(sub, [0.0, 1.0], ['s.m'], ['s.m'])  # free-floating at 0 Hz
    free = Substructure('f', ['f.a', 'f.b'], np.eye(2), np.zeros((2, 2)),
                        1e4 * np.array([[1.0, -1.0], [-1.0, 1.0]]))
    with pytest.raises(ModelError, match='singular'):
        receptance(free, [0.0, 1.0, 2.0])  # rigid-body pole on the 0 Hz line, modal path
    with pytest.raises(ModelError, match='s.zz'):
        receptance(sub, F, ['s.zz'], ['s.m'])
    with pytest.raises(ModelError, match='shape'):
        FRF(F, np.zeros((3, 1, 1)), ['a'], ['b'])
    with pytest.raises(ModelError, match='convert'):
        displacement_transmissibility(sub, F, 's.m', 's.b').to_inertance()


def test_consistent_with_coupled_model_channels():
    sub = _chain()
    road = InputSpec('road', 'road/accel', 'sensor_msgs/msg/Imu', 'ground_acceleration',
                     (Channel('road', 'road', 'linear_acceleration.z', 'ch.b',
                              'ground_acceleration'),))
    push = InputSpec('push', 'push/wrench', 'geometry_msgs/msg/WrenchStamped', 'force',
                     (Channel('push', 'push', 'wrench.force.z', 'ch.m2', 'force'),))
    model = MatrixModel(sub, ('ch.b',), (road, push), OutputSpec('seat', 'ch.m3', 's', 'm'))
    got = model.frf_to_output(F)
    T = displacement_transmissibility(sub, F, 'ch.m3', 'ch.b').data[:, 0, 0]
    A = receptance(sub, F, ['ch.m3'], ['ch.m2'], grounded=['ch.b']).to_inertance()
    assert_allclose(got[:, 0], T, rtol=1e-10)
    assert_allclose(got[1:, 1], A.data[1:, 0, 0], rtol=1e-10)



def _twin():
    """Two identical uncoupled copies of one system: every pole is repeated."""
    one = _random_system(8, seed=11)
    return Substructure('t', [f't.{h}{k}' for h in 'ab' for k in range(8)],
                        *(np.kron(np.eye(2), a) for a in (one.M, one.C, one.K)))


def _rigid():
    """Two masses on a spring, dashpots to ground: a rigid-body stiffness mode (pole 0)."""
    link = np.array([[1.0, -1.0], [-1.0, 1.0]])
    return Substructure('g', ['g.a', 'g.b'], np.diag([2.0, 3.0]), np.diag([40.0, 70.0]),
                        1e4 * link)


def _overdamped():
    """Heavy non-proportional damping: real poles besides complex pairs."""
    sub = _random_system(10, seed=5)
    return Substructure('o', sub.dofs, sub.M, 30.0 * sub.C, sub.K)


@pytest.mark.parametrize(('make', 'left'), [(lambda: _random_system(12), [True]),
                                            (_twin, [False]), (_rigid, []),
                                            (_overdamped, [True])],
                         ids=['distinct', 'repeated', 'rigid', 'overdamped'])
def test_modal_paths_match_direct_solve(make, left, monkeypatch):
    """
    Left eigenvectors from the state matrix's symmetry, or from an LU of V.

    Distinct poles use the symmetry; repeated poles fail its S-orthogonality
    check and a rigid mode skips it, both factorizing V; real (overdamped)
    poles are summed apart from the conjugate pairs. All equal the direct
    solve.
    """
    from vibtx_ros.dynamics import state_space as ss_mod  # noqa: PLC0415
    used = []
    real_fn = ss_mod._left_by_symmetry

    def spy(*args, **kwargs):
        got = real_fn(*args, **kwargs)
        used.append(got is not None)
        return got

    monkeypatch.setattr(ss_mod, '_left_by_symmetry', spy)
    sub = make()
    f = np.linspace(0.5, 60.0, 301)
    H = receptance(sub, f, method='modal').data
    D = receptance(sub, f, method='direct').data
    err = np.abs(H - D).max(axis=(1, 2)) / np.abs(D).max(axis=(1, 2))
    assert err.max() < 1e-10
    assert used == left
    if make is _overdamped:
        modal = StateSpace.of(sub).modal
        assert modal.n_pairs < len(modal.lam)  # some real poles
    # a right-hand side polynomial in jw (prescribed base motion) on the same paths
    base = sub.dofs[0]
    out = list(sub.dofs[1:4])
    Tm = displacement_transmissibility(sub, f, out, base, method='modal').data
    Td = displacement_transmissibility(sub, f, out, base, method='direct').data
    assert np.abs(Tm - Td).max() <= 1e-10 * np.abs(Td).max()
