# SPDX-License-Identifier: Apache-2.0
"""
The dense and modal time marches over blocks and chunks, against their definitions step by step.

Truth: the recursions ``x_{k+1} = Phi x_k + G0 w_k + G1 w_{k+1}``, ``y = C x``, and
``z_{k+1} = E z_k + P0 w_k + P1 w_{k+1}``, ``y = Re(C V z)``, at every ``every``-th step,
run here one step at a time (no blocks, no filter, no chunks) on random stable systems;
:func:`_march_dense` runs its recursion by blocks of steps (matrix powers, one product per
chunk), :func:`_march_modal` by :func:`scipy.signal.lfilter` per mode over spans, for
groups of modes, with real products.
"""

from __future__ import annotations

import numpy as np
import pytest

from vibtx_ros.dynamics.state_space import ModalFOH
from vibtx_ros.sim.time_integration import _march_dense, _march_modal


def _system(rng, n_modes=37, n_states=30, n_w=5):
    r = rng.uniform(0.5, 0.999, n_modes)
    E = r * np.exp(1j * rng.uniform(-np.pi, np.pi, n_modes))
    E[3] = 0.0  # a stiff mode that forgets its state within a step
    E[5] = 0.9  # a real one

    def cx(*shape):
        return rng.standard_normal(shape) + 1j * rng.standard_normal(shape)
    return ModalFOH(lam=np.log(np.where(E == 0, 1e-30, E)), V=cx(n_states, n_modes),
                    Vinv=cx(n_modes, n_states), E=E, P0=cx(n_modes, n_w),
                    P1=cx(n_modes, n_w), cond=1.0)


def _step_by_step(md, W, x0, every, C_out):
    CV = np.vstack([C for C in C_out]) @ md.V
    z = md.Vinv @ x0.astype(complex)
    n_steps = W.shape[1] - 1
    out = np.empty((CV.shape[0], n_steps // every + 1))
    out[:, 0] = (CV @ z).real
    for k in range(n_steps):
        z = md.E * z + md.P0 @ W[:, k] + md.P1 @ W[:, k + 1]
        if (k + 1) % every == 0:
            out[:, (k + 1) // every] = (CV @ z).real
    return out


@pytest.mark.parametrize(('span', 'elements'), [(250, 2048), (None, None)])
def test_modal_march_equals_the_recursion_step_by_step(span, elements):
    """Spans not a multiple of ``every``, a ragged last group and span; the defaults."""
    rng = np.random.default_rng(21)
    md = _system(rng)
    n_steps, every = 3001, 4
    W = rng.standard_normal((md.P0.shape[1], n_steps + 1))
    x0 = rng.standard_normal(md.V.shape[0])
    C_out = (rng.standard_normal((3, md.V.shape[0])), np.zeros((0, md.V.shape[0])),
             rng.standard_normal((6, md.V.shape[0])))
    kw = {} if span is None else {'span': span, 'elements': elements}
    got = _march_modal(md, W, x0, every, C_out, **kw)
    want = _step_by_step(md, W, x0, every, C_out)
    assert got.shape == want.shape == (9, n_steps // every + 1)
    for g, w in zip(got, want, strict=True):  # each output row to 1e-12 of its own scale
        np.testing.assert_allclose(g, w, rtol=0, atol=1e-12 * np.abs(w).max())


@pytest.mark.parametrize(('n_steps', 'every', 'kw'), [
    (5003, 4, {}), (5003, 4, {'block': 8, 'chunk': 7}), (1000, 3, {'block': 10, 'chunk': 5}),
    (3, 4, {}), (130, 1, {})])
def test_dense_march_equals_the_recursion_step_by_step(n_steps, every, kw):
    """Ragged last block and chunk, a block not a multiple of ``every``, fewer steps than one."""
    rng = np.random.default_rng(26)
    ns, nw = 8, 6
    A = rng.standard_normal((ns, ns))
    Phi = A * (0.995 / np.abs(np.linalg.eigvals(A)).max())  # stable, slowly decaying
    G0, G1 = rng.standard_normal((ns, nw)), rng.standard_normal((ns, nw))
    W, x0 = rng.standard_normal((nw, n_steps + 1)), rng.standard_normal(ns)
    C_out = (rng.standard_normal((3, ns)), np.zeros((0, ns)), rng.standard_normal((2, ns)))
    got = _march_dense(Phi, G0, G1, W, x0, every, C_out, **kw)
    C = np.vstack(C_out)
    want = np.empty((C.shape[0], n_steps // every + 1))
    x = x0.copy()
    want[:, 0] = C @ x
    for k in range(n_steps):
        x = Phi @ x + G0 @ W[:, k] + G1 @ W[:, k + 1]
        if (k + 1) % every == 0:
            want[:, (k + 1) // every] = C @ x
    assert got.shape == want.shape
    for g, w in zip(got, want, strict=True):
        np.testing.assert_allclose(g, w, rtol=0, atol=1e-12 * np.abs(w).max())
