# SPDX-License-Identifier: Apache-2.0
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
  - SDynPy (if installed): ``System.concatenate`` +
    ``System.substructure_by_coordinate`` + ``frequency_response``, and
    ``TransferFunctionArray.substructure_by_coordinate`` (its LM-FBS) on the
    same uncoupled receptances (:func:`_sdynpy_peers`); the System peer,
    which solves the full dynamic stiffness per line, runs in full mode only
    (best of 2; quick mode reports it as not run, with its full-mode time);
    without SDynPy the records say ``peer not installed``; the SDynPy import
    time is ``params['sdynpy_import_s']`` (not part of any timing);

* limit: the residue sum alone (the ``O(n_freq n_modes n_out n_in)`` part
  of ours, eigen-decomposition excluded).

Every peer's answer is checked against ours per frequency line,
``max|H - H_ours| <= 1e-10 max|H_ours|``; a record whose check fails says
``FAIL``. Each FBS peer's ``peer_s`` includes computing the uncoupled
receptances (``params['uncoupled_frf_s']``); the coupling alone is
``params['coupling_only_s']``. Those per-line solves are most of an FBS
peer's time: the LM-FBS step alone takes about as long as ours, which
``params['note']`` states with the measured numbers (:func:`_fbs_note`).

Timing: every record runs with the numpy/scipy OpenBLAS limited to one
thread (:func:`vibtx_ros.bench.peers.blas_threads`, ``params['blas_threads']``)
for ours and every peer alike: on a shared 2-core machine, threaded BLAS
calls on 20 x 20 .. 200 x 200 matrices cost milliseconds of thread hand-off
each. Times are CPU seconds of this process, the best of ``n`` runs
(:func:`vibtx_ros.bench.best_of`; ``params['clock']``): single-threaded, they
equal wall time on an idle machine and do not count the neighbours' time on
a shared one (best wall times are in ``params['ours_wall_s']`` and
``params['peer_wall_s']``). Ours and the limit, which take milliseconds, are
the best of ``params['ours_n']`` runs (:data:`REPEATS`).

The product model (:func:`run_product`): ``load_model('rear_mounted')``
(tractor + rear linkage and implement, Craig-Bampton with 10 modes, 22 DoFs
of which 2 are grounded wheel DoFs), every input channel (2 wheel ground
accelerations, 3 hitch force/moment components) to the seat acceleration,
2,000 lines 0.1-50 Hz, in ``MatrixModel.frf_to_output`` units:

* ours: ``MatrixModel.frf_to_output(method='modal')`` as the product calls
  it (one state-space modal decomposition of the coupled free block and a
  residue sum per channel, the right-hand sides written as polynomials in
  ``j w``), the decomposition included in every timed run
  (:func:`_product_modal`);
* peers: ``MatrixModel.frf_to_output(method='direct')`` (monolithic batched solve),
  LM-FBS (vibtx :func:`lmfbs`, and the pyFBS dense-``B`` recipe) on the
  components' FRFs at the seat, the coupling point P on both sides and the
  hitch DoFs, with the wheel transmissibilities as extra columns
  (:func:`_component_frfs`); their ``peer_s`` includes computing those
  component FRFs (``params['uncoupled_frf_s']``, by direct solves), the
  coupling alone is ``params['coupling_only_s']``;
* check: per line ``max|H - H_ours| <= 1e-8 max|H_ours|`` (``PRODUCT_RTOL``).
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from vibtx_ros.bench import best_of
from vibtx_ros.bench.peers import blas_threads, import_sdynpy, sdynpy_import_s
from vibtx_ros.dynamics.config import load_model
from vibtx_ros.dynamics.coupling import lmfbs, primal_assembly
from vibtx_ros.dynamics.frf import receptance
from vibtx_ros.dynamics.state_space import StateSpace
from vibtx_ros.dynamics.system import Substructure, as_dense, constraint_rows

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
    pairs = [(f'B.q{k}', f'A.q{40 - N_INTERFACE + k}') for k in range(N_INTERFACE)]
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


def _check(H: np.ndarray, ref: np.ndarray, rtol: float = RTOL) -> str:
    """Per frequency line (axis 0): ``max|H - ref| <= rtol max|ref|``."""
    axes = tuple(range(1, H.ndim))
    err = float((np.abs(H - ref).max(axis=axes) / np.abs(ref).max(axis=axes)).max())
    return (f'ok (max err {err:.1e} of max per line, rtol {rtol:g})' if err <= rtol
            else f'FAIL: max err {err:.1e} of max per line > rtol {rtol:g}')


def run(quick: bool = False) -> list[dict]:
    """
    Time coupled-FRF methods: the synthetic 40 + 60 DoF pair and the product model.

    Parameters
    ----------
    quick : bool, optional
        Fewer repeats, and the SDynPy ``System`` peer reported as not run
        (see :data:`REPEATS`).

    Returns
    -------
    list of dict
        One record per peer (synthetic pair, then :func:`run_product`).
    """
    with blas_threads(1) as was:
        return _synthetic(quick, was) + run_product(quick)


SD_SYSTEM = ('SDynPy System: concatenate + substructure_by_coordinate (primal) + '
             'frequency_response')
SD_FBS = 'SDynPy TransferFunctionArray.substructure_by_coordinate (LM-FBS)'
#: best-of-N (quick, full): ours and the limit are cheap, so many runs; 0 = not run
REPEATS = {'ours': (7, 15), 'peer': (2, 5), SD_SYSTEM: (0, 2)}
#: why the System peer is not run in quick mode (measured in full mode)
SD_SYSTEM_QUICK = ('peer not run: quick mode (SDynPy System solves the 100 x 100 dynamic '
                   'stiffness at every line: {} s CPU per run, best of 2, in full mode on '
                   'the shared 2-core test machine)')
SD_SYSTEM_FULL_S = '2.1-2.3'


def _synthetic(quick: bool, was: int | None) -> list[dict]:
    A, B, pairs, outputs, inputs, f = _problem()
    n_ours, repeat = (REPEATS[k][0 if quick else 1] for k in ('ours', 'peer'))

    def ours():
        cpl = primal_assembly([A, B], pairs)
        return receptance(cpl, f, outputs, inputs, method='modal').data

    ours_wall, ours_s, H = best_of(ours, n_ours)
    cpl = primal_assembly([A, B], pairs)
    ss = StateSpace.of(cpl)
    part, modal = ss.part, ss.modal
    o, i = part.free_index(outputs), part.free_index(inputs)
    P0 = np.zeros((part.n, len(i)))
    P0[i, np.arange(len(i))] = 1.0
    _, limit_s, _ = best_of(lambda: modal.response(f, o, (P0,)), n_ours)
    # the FBS peers get the uncoupled receptances on the DoFs they need (as measured
    # FRFs would be): outputs, inputs and both sides of the interface
    keep = list(dict.fromkeys(outputs + inputs + [d for pr in pairs for d in pr]))
    _, y_s, Y = best_of(lambda: _uncoupled([A, B], f, keep), repeat)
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
    peers.update(_sdynpy_peers(A, B, pairs, outputs, inputs, f, keep, Y))
    n_sys = REPEATS[SD_SYSTEM][0 if quick else 1]
    if n_sys == 0 and callable(peers[SD_SYSTEM]):
        peers[SD_SYSTEM] = SD_SYSTEM_QUICK.format(SD_SYSTEM_FULL_S)
    records = []
    for peer, fn in peers.items():
        rep = n_sys if peer == SD_SYSTEM else repeat
        fbs = 'LM-FBS' in peer
        base = {'name': 'coupling.frf_2000_lines_40+60dof', 'ours_s': ours_s, 'peer': peer,
                'limit': 'residue sum only (modal, eigen excluded)', 'limit_s': limit_s,
                'n': rep}
        params = {'n_freq': N_LINES, 'n_dof': (A.n, B.n), 'n_interface': N_INTERFACE,
                  'n_out': len(outputs), 'n_in': len(inputs), 'clock': 'process_time',
                  'ours_n': n_ours, 'ours_wall_s': ours_wall,
                  'blas_threads': 1 if was is not None else 'default'}
        if peer.startswith('SDynPy'):
            params['sdynpy_import_s'] = sdynpy_import_s()
        if isinstance(fn, str):  # the peer could not be run: say why
            records.append(dict(base, peer_s=None, ratio=None, n=0,
                                params=dict(params, check=fn)))
            continue
        try:
            wall, t, Hp = best_of(fn, rep)
        except Exception as exc:  # noqa: BLE001 - a peer's failure is reported, not raised
            records.append(dict(base, peer_s=None, ratio=None, n=0, params=dict(
                params, check=f'peer not run: {type(exc).__name__}: {exc}'[:200])))
            continue
        peer_s = t + y_s if fbs else t
        extra = {'note': _fbs_note(y_s, peer_s, t, ours_s)} if fbs else {}
        records.append(dict(base, peer_s=peer_s, ratio=peer_s / ours_s, params=dict(
            params, peer_wall_s=wall, coupling_only_s=t if fbs else None,
            uncoupled_frf_s=y_s if fbs else None, check=_check(Hp, H), **extra)))
    return records


def _fbs_note(y_s: float, peer_s: float, t: float, ours_s: float) -> str:
    """Say what an LM-FBS peer's time is made of: the ratio is mostly its uncoupled FRFs."""
    return (f'{y_s / peer_s:.0%} of peer_s is the uncoupled receptances by per-line direct '
            f'solves (uncoupled_frf_s); the LM-FBS step alone (coupling_only_s) is '
            f'{t / ours_s:.2g}x ours, so the ratio is mostly per-line solves vs one modal '
            f'decomposition, not the coupling formula')


def _sdynpy_peers(A, B, pairs, outputs, inputs, f, keep, Y) -> dict:
    """
    SDynPy peers for the synthetic pair: callables, or the reason they cannot run.

    DoF ``'A.q<k>'`` is SDynPy coordinate ``<k+1>X+``, ``'B.q<k>'`` is
    ``<1001+k>X+``. The System peer builds the components from our M, C, K
    (construction timed with it), couples them by primal assembly
    (``substructure_by_coordinate``: null space of ``B`` by SVD) and evaluates
    ``frequency_response`` at the outputs and inputs. The FRF peer wraps the
    same uncoupled receptances the LM-FBS peers get in a
    ``TransferFunctionArray`` and couples them with its
    ``substructure_by_coordinate`` (``pinv`` of ``B Y B^T``), then picks the
    outputs and inputs by coordinate.
    """
    sdpy, why = import_sdynpy()
    if sdpy is None:
        return {SD_SYSTEM: why, SD_FBS: why}
    from sdynpy.core.sdynpy_coordinate import outer_product  # noqa: PLC0415 -- optional: sdynpy
    from sdynpy.core.sdynpy_data import FunctionTypes  # noqa: PLC0415 -- optional: sdynpy

    def coord(names):
        nodes = [(1 if d.startswith('A.') else 1001) + int(d.split('.q')[1]) for d in names]
        return sdpy.coordinate_array(node=np.array(nodes), direction=1)

    def system(s):
        return sdpy.System(coord(s.dofs), np.asarray(s.M), np.asarray(s.K), np.asarray(s.C))

    def sd_system():
        full = sdpy.System.concatenate([system(A), system(B)])
        cpl = full.substructure_by_coordinate([(coord([a]), coord([b])) for a, b in pairs])
        fr = cpl.frequency_response(f, responses=coord(outputs), references=coord(inputs))
        return np.moveaxis(fr.ordinate, -1, 0)

    def sd_fbs():
        tfa = sdpy.data_array(FunctionTypes.FREQUENCY_RESPONSE_FUNCTION, f,
                              np.moveaxis(Y, 0, -1), outer_product(coord(keep), coord(keep)))
        c = tfa.substructure_by_coordinate([(coord([a])[0], coord([b])[0]) for a, b in pairs])
        rc, fc = list(abs(c.response_coordinate[:, 0])), list(abs(c.reference_coordinate[0]))
        ro = [rc.index(x) for x in coord(outputs)]
        ri = [fc.index(x) for x in coord(inputs)]
        return np.moveaxis(c.ordinate, -1, 0)[:, ro][:, :, ri]

    return {SD_SYSTEM: sd_system, SD_FBS: sd_fbs}


# ---------------------------------------------------------------- product model
PRODUCT_LINES = 2000
PRODUCT_BAND = (0.1, 50.0)  # Hz
PRODUCT_RTOL = 1e-8


def _product_modal(model, f: np.ndarray) -> np.ndarray:
    """
    Ours: ``MatrixModel.frf_to_output(method='modal')`` on a fresh copy of ``model``.

    The copy has no cached modal decomposition, so every timed run pays for it.
    """
    return dataclasses.replace(model).frf_to_output(f, method='modal')


def _component_frfs(model, f: np.ndarray):
    """
    Uncoupled FRFs of each component on the DoFs LM-FBS needs, as if measured.

    Returns ``(Y, dofs)``: a block-diagonal square array over the named DoFs
    (seat, interface points on both sides, hitch-force DoFs) plus one column
    per wheel (ground) DoF holding the component's displacement
    transmissibility from that wheel; the wheel rows are the identity (they
    are never outputs or interface DoFs). Each component is solved directly
    per line with its own grounded DoFs held.
    """
    subs = model.substructures
    pairs = [tuple(p) for p in model.config['couplings']]
    iface = {d for p in pairs for d in p}
    forces = {ch.dof for ch in model.channels if not ch.motion}
    grounds = [ch.dof for ch in model.channels if ch.motion]
    w = 2 * np.pi * f
    blocks, names = [], []
    for s in subs.values():
        rows, T = constraint_rows(s)
        T = T.toarray()
        want = [d for d in rows if d in iface or d in forces or d == model.output.dof]
        Tw = T[[rows.index(d) for d in want]]
        pres = list(s.prescribed)
        gnd = [d for d in pres if d in grounds]
        g = list(s.index(gnd)) if gnd else []
        held = set(s.index(pres)) if pres else set()
        fr = [k for k in range(s.n) if k not in held]
        mck = tuple(as_dense(a) for a in (s.M, s.C, s.K))
        D = functools.partial(_dyn_stiffness, mck, w)
        Tf = Tw[:, fr]
        rhs = np.concatenate([np.broadcast_to(Tf.T, (len(f),) + Tf.T.shape),
                              -D(fr, g)], axis=2)
        X = np.linalg.solve(D(fr, fr), rhs)
        Yb = Tf[None] @ X  # (n_freq, n_want, n_want + n_g)
        Yb[:, :, len(want):] += Tw[:, g][None]
        n = len(want) + len(g)
        full = np.zeros((len(f), n, n), dtype=complex)
        full[:, :len(want)] = Yb
        full[:, len(want):, len(want):] = np.eye(len(g))
        blocks.append(full)
        names.extend(want + list(gnd))
    N = len(names)
    Y = np.zeros((len(f), N, N), dtype=complex)
    s0 = 0
    for b in blocks:
        Y[:, s0:s0 + b.shape[1], s0:s0 + b.shape[1]] = b
        s0 += b.shape[1]
    return Y, names, pairs


def _dyn_stiffness(mck: tuple, w: np.ndarray, a: list, b: list) -> np.ndarray:
    """``K + j w C - w^2 M`` on rows ``a``, columns ``b``: ``(n_freq, len(a), len(b))``."""
    M, C, K = (x[np.ix_(a, b)][None] for x in mck)
    return K + 1j * w[:, None, None] * C - (w ** 2)[:, None, None] * M


def _fbs_to_channels(model, Hc: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Coupled receptance / transmissibility columns -> frf_to_output units."""
    out = Hc[:, 0, :].copy()
    for c, ch in enumerate(model.channels):
        if not ch.motion:
            out[:, c] *= -(2 * np.pi * f) ** 2
    return out


def run_product(quick: bool = False) -> list[dict]:
    """
    Time the product model's channel FRFs: tractor + rear-mounted machine.

    ``load_model('rear_mounted')`` (Craig-Bampton, 10 fixed-interface modes),
    every input channel to the seat acceleration, 2,000 lines 0.1-50 Hz.
    Ours: :func:`_product_modal`; peers: ``MatrixModel.frf_to_output``
    (monolithic batched direct solve) and LM-FBS on the components' FRFs
    (vibtx :func:`lmfbs` and the pyFBS dense-``B`` recipe). Every answer is
    checked against the direct solve per line with ``PRODUCT_RTOL``.

    Parameters
    ----------
    quick : bool, optional
        Best of 3 instead of best of 7.

    Returns
    -------
    list of dict
        One record per peer; times are CPU seconds (``params['clock']``).
    """
    model = load_model('rear_mounted')
    f = np.linspace(*PRODUCT_BAND, PRODUCT_LINES)
    repeat = 3 if quick else 7
    with blas_threads(1) as was:
        return _product_records(model, f, repeat, was)


def _cpu(fn, repeat: int) -> tuple[float, object]:
    _, cpu, out = best_of(fn, repeat)
    return cpu, out


def _product_records(model, f: np.ndarray, repeat: int, was: int | None) -> list[dict]:
    ours_s, H = _cpu(lambda: _product_modal(model, f), repeat)
    ref_s, ref = _cpu(lambda: model.frf_to_output(f, method='direct'), repeat)
    y_s, (Y, dofs, pairs) = _cpu(lambda: _component_frfs(model, f), repeat)
    outs = [model.output.dof]
    ins = [ch.dof for ch in model.channels]
    name = 'coupling.product_rear_mounted_2000_lines'
    params = {'n_freq': PRODUCT_LINES, 'band_hz': PRODUCT_BAND,
              'n_dof': model.system.n, 'n_free': len(model.free),
              'n_channels': len(ins), 'components': {k: s.n for k, s in
                                                     model.substructures.items()},
              'n_modes': model.n_modes,
              'blas_threads': 1 if was is not None else 'default', 'clock': 'process_time'}
    peers = {
        'MatrixModel.frf_to_output (monolithic batched direct solve)':
            (ref_s, ref, None),
        'LM-FBS, B by indexing (vibtx lmfbs) on component FRFs':
            _cpu(lambda: _fbs_to_channels(
                model, lmfbs(Y, dofs, pairs, outputs=outs, inputs=ins), f), repeat) + (y_s,),
        'pyFBS LM-FBS recipe (numpy, dense B, pinv) on component FRFs':
            _cpu(lambda: _fbs_to_channels(
                model, _pyfbs_recipe(Y, dofs, pairs, outs, ins), f), repeat) + (y_s,),
    }
    records = []
    for peer, (t, Hp, ys) in peers.items():
        peer_s = t + (ys or 0.0)
        records.append({
            'name': name, 'ours_s': ours_s, 'peer': peer, 'peer_s': peer_s,
            'ratio': peer_s / ours_s, 'limit': None, 'limit_s': None, 'n': repeat,
            'params': dict(params, coupling_only_s=t if ys else None, uncoupled_frf_s=ys,
                           check=_check(H, Hp, PRODUCT_RTOL))})
    return records
