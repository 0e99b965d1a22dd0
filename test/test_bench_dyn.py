# SPDX-License-Identifier: Apache-2.0
"""Benchmark helpers and the dynamics benchmarks' checks, at small sizes."""

import numpy as np
import scipy.linalg as sla
from numpy.testing import assert_allclose

from vibtx_ros.bench import best_of, coupling, peers, reduction
from vibtx_ros.dynamics import craig_bampton as cbm


def test_best_of_runs_n_times_and_keeps_the_last_result():
    calls = []
    wall, cpu, out = best_of(lambda: calls.append(len(calls)) or len(calls), 4)
    assert len(calls) == 4 and out == 4
    assert 0.0 <= wall < 1.0 and 0.0 <= cpu < 1.0
    assert best_of(lambda: 'x', 0)[2] == 'x'  # at least one run


def test_blas_threads_restores_the_count():
    before = peers.blas_thread_count()
    with peers.blas_threads(1) as was:
        if before is not None:
            assert was == before and peers.blas_thread_count() == 1
    assert peers.blas_thread_count() == before


def test_reduction_ours_and_naive_peer_agree_with_dense_eigenproblem():
    sub, bnd = reduction.grid_model(5, 6)  # 180 DoFs, 168 interior
    red = cbm.craig_bampton(sub, bnd, 12)
    b = sub.index(bnd)
    i = np.setdiff1d(np.arange(sub.n), b)
    K, M = sub.K.toarray()[np.ix_(i, i)], sub.M.toarray()[np.ix_(i, i)]
    f_dense = np.sqrt(sla.eigh(K, M, eigvals_only=True, subset_by_index=[0, 11])) / (2 * np.pi)
    assert_allclose(red.meta['f_fixed_hz'], f_dense, rtol=1e-9)
    assert_allclose(reduction._naive(sub, bnd, 12), f_dense, rtol=1e-9)


def test_reduction_quick_sdynpy_record_says_why_it_is_not_run():
    sub, bnd = reduction.grid_model(3, 3)
    red = cbm.craig_bampton(sub, bnd, 2)
    rec = reduction._sdynpy_record(sub, bnd, 2, red, 1.0, quick=True)
    assert rec['peer_s'] is None and rec['n'] == 0
    assert rec['params']['check'].startswith(('peer not run: quick mode', 'peer not installed'))


def test_coupling_check_fails_a_wrong_answer():
    rng = np.random.default_rng(0)
    H = rng.standard_normal((5, 2, 3)) + 1j * rng.standard_normal((5, 2, 3))
    assert coupling._check(H.copy(), H).startswith('ok')
    bad = H.copy()
    bad[3, 1, 2] *= 1 + 1e-8
    assert coupling._check(bad, H).startswith('FAIL')
    assert coupling._check(bad[:, 0], H[:, 0], 1e-6).startswith('ok')
