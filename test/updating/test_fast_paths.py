# SPDX-License-Identifier: Apache-2.0
"""
The identification's fast paths against independent answers.

* the modal residue sum, in both its forms (few outputs: Horner; many: one real
  product), against the direct complex solve of the dynamic stiffness per line;
* the FRF sensitivities (restricted to the DoFs the derivatives touch) against
  central differences of the FRF in the log-parameter;
* rebuilds that reuse unchanged substructures against fresh rebuilds from the config.
"""

import numpy as np
import pytest

from vibtx_ros.dynamics import prepared_cache
from vibtx_ros.dynamics import parameters
from vibtx_ros.dynamics.config import load_config, load_model
from vibtx_ros.updating.parametric import ParametricModel


@pytest.fixture(scope='module')
def tractor():
    return load_model(load_config('tractor')['path'])


@pytest.mark.parametrize('many', [False, True])
def test_modal_response_matches_the_direct_solve(tractor, many):
    ss = tractor.state_space
    md = ss.modal
    assert md is not None
    P = ss.channel_inputs(tractor.channels)
    n, n_in = ss.n, P[0].shape[1]
    f = np.linspace(0.2, 40.0, 700)
    if many:  # enough outputs for the one-product form (k > 2 n_modes)
        rows = np.random.default_rng(1).standard_normal((2 * len(md.lam) // n_in + 3, n))
        assert rows.shape[0] * n_in > 2 * len(md.lam)
    else:
        rows = np.arange(n)[:1]
    X = md.response(f, rows, P)
    ref = ss._direct(f, rows, P)
    scale = np.abs(ref).max(axis=0)
    assert np.max(np.abs(X - ref) / scale) < 1e-9


def test_sensitivities_match_central_differences():
    pm = ParametricModel(load_config('tractor'), ['tractor.k1', 'tractor.c2', 'tractor.k4'])
    f = np.linspace(0.5, 20.0, 300)
    theta = pm.theta0 * np.array([1.2, 0.7, 1.1])
    H, dH = pm.frf_sensitivity(theta, f)
    h = 1e-5
    for k in range(theta.size):
        up, dn = theta.copy(), theta.copy()
        up[k] *= np.exp(h)
        dn[k] *= np.exp(-h)
        fd = (pm.exact(up).frf_to_output(f) - pm.exact(dn).frf_to_output(f)) / (2 * h)
        scale = np.abs(fd).max(axis=0)
        scale[scale == 0] = 1.0
        assert np.max(np.abs(dH[:, :, k] - fd) / scale) < 1e-6, pm.names[k]
    # a subset gives the same columns
    _, d1 = pm.frf_sensitivity(theta, f, which=[2])
    np.testing.assert_allclose(d1[:, :, 0], dH[:, :, 2], rtol=0, atol=1e-12 * np.abs(dH).max())


def test_reused_substructures_equal_fresh_rebuilds(monkeypatch):
    cfg = load_config('rear_mounted')
    k1 = cfg['substructures']['tractor']['params']['k1']
    monkeypatch.setattr(prepared_cache, '_memory', type(prepared_cache._memory)())
    parameters.load_with(cfg, {'tractor.k1': k1 * 1.1})
    n_first = len(prepared_cache._memory)
    reused = parameters.load_with(cfg, {'tractor.k1': k1 * 0.9})
    assert len(prepared_cache._memory) == n_first + 1  # only the tractor is new
    monkeypatch.setenv('VIBTX_CACHE_DIR', 'off')
    monkeypatch.setattr(prepared_cache, '_memory', type(prepared_cache._memory)())
    fresh = parameters.load_with(cfg, {'tractor.k1': k1 * 0.9})   # built afresh
    assert reused.system.dofs == fresh.system.dofs
    for key in ('M', 'C', 'K'):
        np.testing.assert_array_equal(np.asarray(getattr(reused.system, key)),
                                      np.asarray(getattr(fresh.system, key)))
