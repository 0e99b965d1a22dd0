"""
Benchmark: coupled FRFs of two substructures at 2,000 frequency lines.

A synthetic pair of random substructures (40 and 60 DoFs, SPD mass and
stiffness with natural frequencies 2-150 Hz, non-proportional viscous
damping) is coupled at 6 interface DoFs; the coupled receptance is wanted
at 8 outputs x 4 inputs (internal and interface DoFs), 0.5-100 Hz.

* ours: :func:`~vibtx_ros.dynamics.coupling.primal_assembly` then
  :func:`~vibtx_ros.dynamics.frf.receptance` by state-space modal
  superposition (one eigen-decomposition, then residues);
* peers, timed from the same substructure models:

  - the pyFBS LM-FBS recipe in numpy: ``Y - Y B^T pinv(B Y B^T) B Y`` with a
    dense Boolean ``B`` (pyFBS itself is not installed; this is its formula),
    on uncoupled receptances computed by batched solves for the DoFs the
    coupling needs (outputs, inputs, both interface sides; as measured FRFs
    would be given);
  - LM-FBS with ``B`` applied by indexing
    (:func:`~vibtx_ros.dynamics.coupling.lmfbs`) on the same uncoupled
    receptances;
  - primal assembly and a batched direct solve of the coupled system;

* limit: the residue sum alone (the ``O(n_freq n_modes n_out n_in)`` part
  of ours, eigen-decomposition excluded).

Every peer's answer is checked against ours per frequency line,
``max|H - H_ours| <= 1e-10 max|H_ours|``; a record whose check fails says
``FAIL``. Timings are the best of ``n`` runs (``time.perf_counter``).
"""

from __future__ import annotations

import time

import numpy as np

from vibtx_ros.dynamics import frf as frf_mod
from vibtx_ros.dynamics.coupling import lmfbs, primal_assembly
from vibtx_ros.dynamics.frf import receptance
from vibtx_ros.dynamics.system import Substructure

__all__ = ['random_substructure', 'run']

RTOL = 1e-10
N_LINES = 2000
N_INTERFACE = 6


def random_substructure(name: str, n: int, seed: int) -> Substructure:
    r"""
    Random SPD substructure with modes in 2-150 Hz and non-proportional damping.

    With :math:`M = L L^T` and random orthogonal :math:`Q, Q'`,
    :math:`K = L Q \Omega^2 Q^T L^T` and
    :math:`C = L Q' \,\mathrm{diag}(2\zeta\omega)\, Q'^T L^T`.

    Parameters
    ----------
    name : str
        Substructure name; DoFs ``'<name>.q<k>'``.
    n : int
        Number of DoFs.
    seed : int
        Random seed.

    Returns
    -------
    Substructure
        Dense matrices (kg, N s/m, N/m).
    """
    rng = np.random.default_rng(seed)
    a = rng.standard_normal((n, n))
    M = a @ a.T / n + np.eye(n)
    Lm = np.linalg.cholesky(M)
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    Q2, _ = np.linalg.qr(rng.standard_normal((n, n)))
    w = 2 * np.pi * np.geomspace(2.0, 150.0, n)
    zeta = rng.uniform(0.01, 0.05, n)
    K = Lm @ Q @ np.diag(w ** 2) @ Q.T @ Lm.T
    C = Lm @ Q2 @ np.diag(2 * zeta * w) @ Q2.T @ Lm.T
    return Substructure(name, [f'{name}.q{k}' for k in range(n)], M, 0.5 * (C + C.T),
                        0.5 * (K + K.T))


def _problem():
    A, B = random_substructure('A', 40, 1), random_substructure('B', 60, 2)
    pairs = [(f'A.q{40 - N_INTERFACE + k}', f'B.q{k}') for k in range(N_INTERFACE)]
    outputs = ['A.q0', 'A.q1', 'A.q17', 'A.q36', 'B.q8', 'B.q20', 'B.q41', 'B.q59']
    inputs = ['A.q5', 'A.q38', 'B.q30', 'B.q55']
    f = np.linspace(0.5, 100.0, N_LINES)
    return A, B, pairs, outputs, inputs, f


def _uncoupled(subs, f, keep):
    """Uncoupled receptance on the DoFs ``keep`` (block diagonal), by batched solves."""
    w = 2 * np.pi * f
    Y = np.zeros((len(f), len(keep), len(keep)), dtype=complex)
    pos = {d: k for k, d in enumerate(keep)}
    for s in subs:
        mine = [d for d in keep if d in set(s.dofs)]
        idx, at = s.index(mine), [pos[d] for d in mine]
        D = (s.K[None] + 1j * w[:, None, None] * s.C[None]
             - (w ** 2)[:, None, None] * s.M[None])
        E = np.zeros((s.n, len(idx)))
        E[idx, np.arange(len(idx))] = 1.0
        Y[np.ix_(np.arange(len(f)), at, at)] = np.linalg.solve(D, E)[:, idx]
    return Y


def _pyfbs_recipe(Y, dofs, pairs, outputs, inputs):
    pos = {d: k for k, d in enumerate(dofs)}
    Bm = np.zeros((len(pairs), len(dofs)))
    for r, (a, b) in enumerate(pairs):
        Bm[r, pos[a]], Bm[r, pos[b]] = 1.0, -1.0
    YBt = Y @ Bm.T
    Yc = Y - YBt @ np.linalg.pinv(Bm @ YBt) @ (Bm @ Y)
    o = [pos[d] for d in outputs]
    i = [pos[d] for d in inputs]
    return Yc[:, o][:, :, i]


def _best(fn, repeat: int):
    best, out = float('inf'), None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def _check(H: np.ndarray, ref: np.ndarray) -> str:
    err = float((np.abs(H - ref).max(axis=(1, 2)) / np.abs(ref).max(axis=(1, 2))).max())
    return (f'ok (max err {err:.1e} of max per line)' if err <= RTOL
            else f'FAIL: max err {err:.1e} of max per line')


def run(quick: bool = False) -> list[dict]:
    """
    Time coupled-FRF methods on the synthetic 40 + 60 DoF pair.

    Parameters
    ----------
    quick : bool, optional
        Best of 2 instead of best of 5.

    Returns
    -------
    list of dict
        One record per peer.
    """
    A, B, pairs, outputs, inputs, f = _problem()
    repeat = 2 if quick else 5

    def ours():
        cpl = primal_assembly([A, B], pairs)
        return receptance(cpl, f, outputs, inputs, method='modal').data

    ours_s, H = _best(ours, repeat)
    cpl = primal_assembly([A, B], pairs)
    part = frf_mod._Partitioned(cpl, ())
    modal = frf_mod._Modal.build(part)
    o, i = part.free_index(outputs), part.free_index(inputs)
    P0 = np.zeros((part.n, len(i)))
    P0[i, np.arange(len(i))] = 1.0
    limit_s, _ = _best(lambda: modal.response(f, o, (P0,)), repeat)
    # the FBS peers get the uncoupled receptances on the DoFs they need (as measured
    # FRFs would be): outputs, inputs and both sides of the interface
    keep = list(dict.fromkeys(outputs + inputs + [d for pr in pairs for d in pr]))
    y_s, Y = _best(lambda: _uncoupled([A, B], f, keep), repeat)
    dofs = keep
    peers = {
        'pyFBS LM-FBS recipe (numpy, dense B, pinv)':
            lambda: _pyfbs_recipe(Y, dofs, pairs, outputs, inputs),
        'LM-FBS, B by indexing (vibtx lmfbs)':
            lambda: lmfbs(Y, dofs, pairs, outputs=outputs, inputs=inputs),
        'primal assembly + batched direct solve':
            lambda: receptance(primal_assembly([A, B], pairs), f, outputs, inputs,
                               method='direct').data,
    }
    records = []
    for peer, fn in peers.items():
        t, Hp = _best(fn, repeat)
        fbs = 'LM-FBS' in peer
        peer_s = t + y_s if fbs else t
        records.append({
            'name': 'coupling.frf_2000_lines_40+60dof', 'ours_s': ours_s, 'peer': peer,
            'peer_s': peer_s, 'ratio': peer_s / ours_s,
            'limit': 'residue sum only (modal, eigen excluded)', 'limit_s': limit_s,
            'n': repeat,
            'params': {'n_freq': N_LINES, 'n_dof': (A.n, B.n), 'n_interface': N_INTERFACE,
                       'n_out': len(outputs), 'n_in': len(inputs),
                       'coupling_only_s': t if fbs else None,
                       'uncoupled_frf_s': y_s if fbs else None,
                       'check': _check(Hp, H)}})
    return records
