# SPDX-License-Identifier: Apache-2.0
"""
The uniform-grid evaluation of a sine profile over several chunks, against the complex sums.

Truth: the block evaluation by complex matrix products (the formula the profile used before
it took the real part by real products), kept here as written then: ``Re sum_i e^{i k_i m dx}
A_i e^{i theta_i(x_b)} (1, i k_i, -k_i^2)``; and, at a few positions, the direct cosine sums.
"""

from __future__ import annotations

import numpy as np
from numpy.testing import assert_allclose

from vibtx_ros.signal import profile as prof
from vibtx_ros.signal.profile import SineProfile


def _complex_blocks(p: SineProfile, x: np.ndarray) -> np.ndarray:
    m, B = x.size, prof._BLOCK
    dx = (x[-1] - x[0]) / (m - 1)
    k = 2 * np.pi * p.n_cpm
    rot = np.exp(1j * np.multiply.outer(dx * np.arange(B), k))
    weights = np.stack([np.ones_like(k), 1j * k, -k * k]).astype(complex)
    n_blk = -(-m // B)
    out = np.empty((3, n_blk * B))
    per = 200  # blocks per product, chunks of its own
    for j0 in range(0, n_blk, per):
        js = np.arange(j0, min(n_blk, j0 + per))
        xb = x[0] + dx * B * js
        ph = p.amplitude_m * np.exp(1j * (np.multiply.outer(xb, k) + p.phase_rad))
        q = (ph[None, :, :] * weights[:, None, :]).reshape(-1, k.size).T
        r = (rot @ q).real.reshape(B, 3, js.size)
        out[:, js[0] * B:(js[-1] + 1) * B] = r.transpose(1, 2, 0).reshape(3, -1)
    return out[:, :m]


def test_uniform_grid_over_chunks_equals_the_complex_products():
    p = SineProfile.iso8608('C', seed=7)  # 1000 components: 349 blocks per chunk
    x = -5.0 + 2.0 * np.arange(100_003) / 1000.0  # x0 + v t at 2 m/s, 1 kHz: 3 chunks
    got = p.evaluate(x)
    want = _complex_blocks(p, x)
    for a, b in zip(got, want, strict=True):
        assert_allclose(a, b, rtol=0, atol=1e-12 * np.abs(b).max())
    at = np.array([0, 1, 127, 128, 44_671, 44_672, 100_002])  # block and chunk edges
    th = np.multiply.outer(x[at], 2 * np.pi * p.n_cpm) + p.phase_rad
    assert_allclose(got[0][at], np.cos(th) @ p.amplitude_m, rtol=0,
                    atol=1e-12 * np.abs(want[0]).max())
