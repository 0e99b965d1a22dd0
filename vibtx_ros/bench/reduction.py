# SPDX-License-Identifier: Apache-2.0
"""
Benchmark: Craig-Bampton reduction of 3,000- and 30,000-DoF beam-grid models.

The model is a flat square grid of 3D Euler-Bernoulli beams (steel tube,
5 cm pitch; 22 x 23 nodes = 3,036 DoFs, 71 x 71 nodes = 30,246 DoFs),
clamped for the fixed-interface problem at the 12 DoFs of two corner nodes
of one edge (the boundary), and reduced to 10 and 50 fixed-interface modes.

* ours: :func:`vibtx_ros.dynamics.craig_bampton.craig_bampton` (one
  factorization of ``K_ii``, reused for the constraint modes and as ARPACK's
  shift-invert operator: a banded Cholesky in reverse Cuthill-McKee order
  when the half-bandwidth is at most ``craig_bampton.BAND_LIMIT`` (the
  3,036-DoF grid: 70), else SuperLU with a symmetric minimum-degree ordering
  and no pivoting (the 30,246-DoF grid: 216); ``params['factorization']``);
* peer: the naive scipy recipe: ``splu(K_ii)`` with default options for the
  constraint modes and ``eigsh(K_ii, k=m, M=M_ii, sigma=0)`` (which factorizes
  ``K_ii`` again, with default options), then the same projection;
* limit: ours with no fixed-interface modes (Guyan: the factorization of
  ``K_ii``, the constraint-mode solve and the projection): the part every
  Craig-Bampton reduction must pay, modes aside.

* peer (second record per case): SDynPy ``System.reduce_craig_bampton``
  (dense: ``scipy.linalg.eigh`` subset of ``K_ii, M_ii`` and a dense solve
  for the constraint modes) on the same matrices converted to dense (the
  conversion and ``System`` construction are not timed,
  ``params['peer_build_s']``); its fixed-interface frequencies are
  ``sqrt(diag(K_red))`` of the mass-normalized modal block. Best of 1. A
  dense reduction takes seconds even at 3,036 DoFs (README "Benchmarks"), so
  ``quick=True`` reports it as not run; at 30,246 DoFs its dense matrices
  would need 7.3 GB each, so it is never run there. It runs with the
  process's BLAS threads (not limited here: dense LAPACK is what threads
  help; ``params['blas_threads']``).

Timing: ours, the limit and the naive peer (sparse, single-threaded) run
with OpenBLAS limited to one thread (:func:`vibtx_ros.bench.peers.blas_threads`:
ARPACK's orthogonalization is BLAS-2 on 30,000 x 85 blocks, where a second
thread on a shared machine costs more in hand-offs than it gains). Times are
the best wall time of ``n`` runs (:func:`vibtx_ros.bench.best_of`; 3 for
ours and the limit, 3 / 2 for the naive peer at 3,036 / 30,246 DoFs), with
the best CPU times in ``params['ours_cpu_s']`` and ``params['peer_cpu_s']``.

The check compares the fixed-interface natural frequencies of ours and the
peer (rtol 1e-7). Goal: 30k DoFs, 50 modes in < 5 s (``params['goal_s']``).
``quick=True`` runs the 3,000-DoF case only.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse.linalg as spla

from vibtx_ros.bench import best_of
from vibtx_ros.bench.peers import (blas_thread_count, blas_threads, import_sdynpy,
                                   sdynpy_installed)
from vibtx_ros.dynamics.craig_bampton import craig_bampton
from vibtx_ros.dynamics.assembly import FEModel
from vibtx_ros.dynamics.partition import Partition
from vibtx_ros.dynamics.system import Substructure

__all__ = ['grid_model', 'run']

TUBE = {'E': 210e9, 'G': 81e9, 'rho': 7850.0, 'A': 1.0e-3, 'Iy': 2.0e-7, 'Iz': 2.0e-7,
        'J': 3.0e-7}  # ~ 40 x 3 mm steel tube
RTOL = 1e-7
SIZES = {3000: (22, 23), 30000: (71, 71)}


def grid_model(nx: int, ny: int, pitch: float = 0.05) -> tuple[Substructure, list[str]]:
    """
    Build a flat grid of beams in the x-y plane and its 12 boundary DoFs.

    Parameters
    ----------
    nx, ny : int
        Nodes along x and y.
    pitch : float
        Node spacing, m.

    Returns
    -------
    sub : Substructure
        ``6 nx ny`` DoFs named ``'grid.g<i>_<j>.<comp>'``.
    boundary : list of str
        The DoFs of the corner nodes ``g0_0`` and ``g0_<ny-1>``.
    """
    fe = FEModel()
    for i in range(nx):
        for j in range(ny):
            fe.add_node(f'g{i}_{j}', (i * pitch, j * pitch, 0.0))
    for i in range(nx):
        for j in range(ny):
            if i + 1 < nx:
                fe.add_beam(f'g{i}_{j}', f'g{i + 1}_{j}', TUBE)
            if j + 1 < ny:
                fe.add_beam(f'g{i}_{j}', f'g{i}_{j + 1}', TUBE)
    fe.set_damping(0.0, 2e-5)
    boundary = [f'grid.{nd}.{c}' for nd in ('g0_0', f'g0_{ny - 1}')
                for c in ('x', 'y', 'z', 'rx', 'ry', 'rz')]
    return fe.build('grid'), boundary


def _split(sub: Substructure, boundary: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """Boundary and interior DoF indices (the one partition helper)."""
    part = Partition(sub, boundary, sparse=True)
    return part.g, part.f


def _naive(sub: Substructure, boundary: list[str], m: int) -> np.ndarray:
    """Textbook scipy Craig-Bampton; returns the fixed-interface frequencies, Hz."""
    b, i = _split(sub, boundary)
    K, M = sub.K.tocsr(), sub.M.tocsr()
    Kii, Mii = K[i][:, i].tocsc(), M[i][:, i].tocsc()
    Phi_c = -spla.splu(Kii).solve(K[i][:, b].toarray())
    w2, Phi = spla.eigsh(Kii, k=m, M=Mii, sigma=0.0)
    Gamma = np.zeros((sub.n, len(b) + m))
    Gamma[b, np.arange(len(b))] = 1.0
    Gamma[i, :len(b)] = Phi_c
    Gamma[i, len(b):] = Phi
    for a in (sub.M, sub.C, sub.K):
        Gamma.T @ (a @ Gamma)
    return np.sqrt(np.sort(w2)) / (2 * np.pi)


def _limit(sub: Substructure, boundary: list[str]) -> None:
    craig_bampton(sub, boundary, 0)  # Guyan: factorization, constraint modes, projection


def run(quick: bool = False) -> list[dict]:
    """
    Time Craig-Bampton reductions against the naive scipy recipe.

    Parameters
    ----------
    quick : bool, optional
        Only the 3,000-DoF model.

    Returns
    -------
    list of dict
        One record per (model size, number of modes).
    """
    records = []
    for size in ((3000,) if quick else (3000, 30000)):
        t = time.perf_counter()
        sub, bnd = grid_model(*SIZES[size])
        build_s = time.perf_counter() - t
        n_peer = 3 if size <= 3000 else 2
        with blas_threads(1) as was:
            limit_s, _, _ = best_of(lambda sub=sub, bnd=bnd: _limit(sub, bnd), 3)
            cases = []
            for m in (10, 50):
                ours = best_of(lambda sub=sub, bnd=bnd, m=m: craig_bampton(sub, bnd, m), 3)
                peer = best_of(lambda sub=sub, bnd=bnd, m=m: _naive(sub, bnd, m), n_peer)
                cases.append((m, ours, peer))
        for m, (ours_s, ours_cpu, red), (peer_s, peer_cpu, f_peer) in cases:
            err = float(np.max(np.abs(red.meta['f_fixed_hz'] / f_peer - 1)))
            check = (f'ok (fixed-interface f agree to {err:.1e})' if err <= RTOL
                     else f'FAIL: fixed-interface f differ by {err:.1e}')
            records.append({
                'name': f'reduction.cb_{sub.n}dof_{m}modes', 'ours_s': ours_s,
                'peer': 'scipy naive (splu default + eigsh sigma=0)', 'peer_s': peer_s,
                'ratio': peer_s / ours_s, 'limit': 'Guyan (ours: factor K_ii + constraint modes)',
                'limit_s': limit_s, 'n': n_peer,
                'params': {'n_dof': sub.n, 'n_modes': m, 'n_boundary': len(bnd),
                           'ours_n': 3, 'ours_cpu_s': ours_cpu, 'peer_cpu_s': peer_cpu,
                           'factorization': red.meta['factorization'],
                           'blas_threads': 1 if was is not None else 'default',
                           'build_s': build_s, 'goal_s': 5.0 if size == 30000 else None,
                           'f_max_hz': float(red.meta['f_fixed_hz'][-1]), 'check': check}})
            records.append(_sdynpy_record(sub, bnd, m, red, ours_s, quick))
    return records


SD_PEER = 'SDynPy System.reduce_craig_bampton (dense)'
SD_FULL_S = '6-13'  # measured full-mode peer time at 3,036 DoFs, quoted in quick mode


def _sdynpy_record(sub: Substructure, bnd: list[str], m: int, red: Substructure,
                   ours_s: float, quick: bool) -> dict:
    """One record: SDynPy's Craig-Bampton reduction, or why it was not run."""
    rec = {'name': f'reduction.cb_{sub.n}dof_{m}modes', 'ours_s': ours_s, 'peer': SD_PEER,
           'peer_s': None, 'ratio': None, 'limit': None, 'limit_s': None, 'n': 0,
           'params': {'n_dof': sub.n, 'n_modes': m, 'n_boundary': len(bnd)}}
    why = sdynpy_installed()
    if not why and sub.n > 5000:
        gb = sub.n ** 2 * 8 / 1e9
        why = f'peer not run: SDynPy System needs dense M, C, K ({gb:.1f} GB each at {sub.n} DoFs)'
    if not why and quick:
        why = ('peer not run: quick mode (dense reduce_craig_bampton takes '
               f'{SD_FULL_S} s per case at 3,036 DoFs, best of 1, in full mode on the '
               'shared 2-core test machine)')
    sdpy = None
    if not why:
        sdpy, why = import_sdynpy()
    if sdpy is None:
        rec['params']['check'] = why
        return rec
    try:
        t = time.perf_counter()
        b, _ = _split(sub, bnd)
        system = sdpy.System(sdpy.coordinate_array(node=np.arange(1, sub.n + 1), direction=1),
                             sub.M.toarray(), sub.K.toarray(), sub.C.toarray())
        build_s = time.perf_counter() - t
        peer_s, peer_cpu, R = best_of(lambda: system.reduce_craig_bampton(np.asarray(b), m), 1)
        f_peer = np.sort(np.sqrt(np.maximum(np.diag(R.K)[:m], 0.0))) / (2 * np.pi)
    except Exception as exc:  # noqa: BLE001 - a peer's failure is reported, not raised
        rec['params']['check'] = f'peer not run: {type(exc).__name__}: {exc}'[:200]
        return rec
    err = float(np.max(np.abs(red.meta['f_fixed_hz'] / f_peer - 1)))
    rec.update(peer_s=peer_s, ratio=peer_s / ours_s, n=1)
    check = (f'ok (fixed-interface f agree to {err:.1e})' if err <= RTOL
             else f'FAIL: fixed-interface f differ by {err:.1e}')
    rec['params'].update(peer_cpu_s=peer_cpu, peer_build_s=build_s,
                         blas_threads=blas_thread_count() or 'default', check=check)
    return rec
