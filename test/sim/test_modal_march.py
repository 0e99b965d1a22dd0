# SPDX-License-Identifier: Apache-2.0
"""
The modal time march over spans and groups of modes, against its definition step by step.

Truth: the recursion ``z_{k+1} = E z_k + P0 w_k + P1 w_{k+1}``, ``y = Re(C V z)`` at every
``every``-th step, run here one step at a time for all modes (complex arithmetic, no
filter, no chunks), on a random stable modal system; :func:`_march_modal` runs it by
:func:`scipy.signal.lfilter` per mode over spans, for groups of modes, with real products.
"""

from __future__ import annotations

import numpy as np
import pytest

from vibtx_ros.dynamics.state_space import ModalFOH
from vibtx_ros.sim.time_integration import _march_modal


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
