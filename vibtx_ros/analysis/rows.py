# SPDX-License-Identifier: Apache-2.0
"""
Rows of a uniform grid: which are settled after a (re)start, and the runs of good rows.

Masks are ``(n,)`` boolean arrays over the grid rows.
"""

from __future__ import annotations

import numpy as np

__all__ = ['row_runs', 'settled_rows']


def settled_rows(bad: np.ndarray, n_settle: int) -> np.ndarray:
    """
    Mark the rows preceded by at least ``n_settle`` good rows (and good themselves).

    Parameters
    ----------
    bad : numpy.ndarray of bool
        ``(n,)`` rows where a convolution input is invalid (or the record starts).
    n_settle : int
        Rows a (re)started convolution needs before its output is compared.

    Returns
    -------
    numpy.ndarray of bool
        ``(n,)`` settled good rows.
    """
    n = bad.size
    idx = np.arange(n)
    last_bad = np.maximum.accumulate(np.where(bad, idx, -1))
    last_bad = np.where(last_bad < 0, -1, last_bad)
    since = idx - last_bad                 # rows since the last bad row (or since -1)
    ok = since > n_settle
    ok[bad] = False
    return ok


def row_runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """
    Start/stop index pairs of the runs of True in ``mask``.

    Parameters
    ----------
    mask : numpy.ndarray of bool
        ``(n,)`` rows.

    Returns
    -------
    list of (int, int)
        ``[start, stop)`` of every run, in order.
    """
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist(), strict=True))
