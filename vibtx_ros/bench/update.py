# SPDX-License-Identifier: Apache-2.0
"""
Benchmark: ``vibtx update`` on a 120 s, three-input bag with the default candidate set.

The bag is a simulated drive of the unreduced rear_mounted model (ISO 8608 class C at
2 m/s, 500 N hitch forces, 0.02 m/s^2 seat noise, seat damping x1.5), written once as
an MCAP bag (:func:`vibtx_ros.bagio.write_topics`) to a temporary folder; quick mode: a
60 s tractor drive (two inputs).

* **ours**: read the bag (:func:`vibtx_ros.analysis.read_aligned`) and
  :func:`vibtx_ros.updating.identify.identify` with the config's default candidates:
  matrix derivatives of the affine parameters, the others linearized about the fit's
  current values, exact sensitivities through the model's state space, weights re-estimated
  until they settle, intervals, identifiability screening and the explanation search;
* **peer**: what one writes with scipy alone: the same reading, fit spectra and
  residual (:mod:`vibtx_ros.updating.fit_spectra`; the weights ours settled on are handed
  to it), the model rebuilt from the config at every evaluation
  (:func:`vibtx_ros.dynamics.parameters.load_with`) and
  :func:`scipy.optimize.least_squares` with ``jac='2-point'`` (finite-difference
  sensitivities), over the parameters ours finds identifiable; no intervals, no
  re-weighting, no explanation;
* **limit**: reading the bag, the fit spectra and one model evaluation: what any fit of
  this kind pays before its first iteration.

Wall seconds, best of ``n`` (:func:`vibtx_ros.bench.best_of`), BLAS on one thread. Check:
the peer's estimates lie within 2 of ours' standard errors (log scale), and ours names
the departure (``tractor.c1``) as the explanation. Goal: ours under 30 s
(``params['goal_s']``).
"""

from __future__ import annotations

import math
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from vibtx_ros import bagio
from vibtx_ros.analysis import read_aligned
from vibtx_ros.bench import best_of
from vibtx_ros.bench.peers import blas_threads
from vibtx_ros.dynamics import parameters
from vibtx_ros.dynamics.config import load_config, load_model
from vibtx_ros.sim.simulator import simulate_scenario
from vibtx_ros.updating.fit_spectra import FitSettings, fit_spectra, input_settle_time
from vibtx_ros.updating.identify import identify

__all__ = ['GOAL_S', 'run']

GOAL_S = 30.0


def _write_bag(folder: Path, config: str, duration: float, hitch: float) -> Path:
    res = simulate_scenario(load_model(config, reduce=False), duration=duration, seed=7,
                            noise_rms=0.02, hitch_force_rms=hitch,
                            perturb={'seat_damping': 1.5})
    path = folder / f'{config}_{duration:g}s'
    bagio.write_topics(path, res.topics, storage='mcap', compression=None)
    return path


def _ours(path: Path, config: str):
    rec = read_aligned(path, load_model(config))
    return identify([rec], config)


def _limit(path: Path, config: str):
    model = load_model(config)
    rec = read_aligned(path, model)
    st = FitSettings()
    settle = input_settle_time(model.frf_to_output, rec.inputs, rec.fs, valid=rec.valid,
                               band_hz=(st.band_lo_hz / 1.2, st.band_hi_hz * 1.2),
                               energy=st.settle_energy)
    spec = fit_spectra(rec.inputs, rec.y, rec.fs, [c.name for c in model.channels],
                       valid=rec.valid, inputs_valid=rec.inputs_valid, settle_s=settle)
    spec.cross(spec.predict(model.frf_to_output(spec.f_pred, spec.channels)))
    return spec


def _peer(path: Path, config: str, names: list[str], spec):
    """Fit by a plain least_squares with '2-point' sensitivities, rebuilding per call."""
    _limit(path, config)  # the same reading and spectra as ours (weights: ours' final ones)
    cfg = load_config(config)
    theta0 = np.array([parameters.resolve(cfg, n).value for n in names])

    def residual(phi):
        model = parameters.load_with(cfg, dict(zip(names, np.exp(phi), strict=True)))
        y = spec.predict(model.frf_to_output(spec.f_pred, spec.channels))[:, 0]
        e = spec.residual(spec.cross(y)).ravel()
        return np.concatenate([e.real, e.imag])

    phi0 = np.log(theta0)
    res = least_squares(residual, phi0, jac='2-point', method='trf', x_scale='jac',
                        bounds=(phi0 - math.log(10), phi0 + math.log(10)), max_nfev=60)
    return dict(zip(names, np.exp(res.x), strict=True)), res


def run(quick: bool = False) -> list[dict]:
    """
    Time ours, the plain peer and the limit (see the module docstring).

    Parameters
    ----------
    quick : bool
        A 60 s tractor bag instead of the 120 s rear_mounted one.

    Returns
    -------
    list of dict
        One record.
    """
    config, duration, hitch = ('tractor', 60.0, 0.0) if quick else ('rear_mounted', 120.0,
                                                                      500.0)
    with tempfile.TemporaryDirectory(prefix='vibtx_bench_update_') as tmp, blas_threads(1):
        t = time.perf_counter()
        path = _write_bag(Path(tmp), config, duration, hitch)
        t_bag = time.perf_counter() - t
        ours_s, ours_cpu, res = best_of(lambda: _ours(path, config), 2)
        names = [p.name for p in res.parameters if p.identifiable]
        peer_s, peer_cpu, (peer, pres) = best_of(
            lambda: _peer(path, config, names, res.spectra[0]), 1)
        limit_s, _, _ = best_of(lambda: _limit(path, config), 2)
    worst = max(abs(math.log(peer[p.name] / p.estimate)) / p.sigma_log
                for p in res.parameters if p.identifiable)
    ok = worst <= 2.0 and res.explanation == ['tractor.c1'] and ours_s < GOAL_S

    n_in = len(load_model(config).inputs)
    check = (f'{"ok" if ok else "FAIL"}: peer within {worst:.2f} standard errors of ours '
             f'({len(names)} parameters); explanation {res.explanation}; ours '
             f'{ours_s:.1f} s (goal < {GOAL_S:g} s)')
    return [{
        'name': f'update {duration:g} s x {n_in} inputs ({config}, default candidates)',
        'ours_s': ours_s, 'peer': "scipy least_squares, jac='2-point', model rebuilt per call",
        'peer_s': peer_s, 'ratio': peer_s / ours_s,
        'limit': 'read + fit spectra + one model evaluation', 'limit_s': limit_s,
        'n': 2, 'params': {'check': check, 'goal_s': GOAL_S, 'ours_cpu_s': ours_cpu,
                           'peer_cpu_s': peer_cpu, 'peer_nfev': int(pres.nfev),
                           'ours_nfev': res.fit['nfev'], 'bag_write_s': t_bag,
                           # model evaluations with sensitivities, estimation + explanation
                           # search (load-independent; this bag: 62 before the candidate
                           # screening of explanation.select, 57 after; the demo bag
                           # bags/rear_mounted_worn: 147 -> 113)
                           'ours_jacobians': res.fit['n_jac'] + res.fit['select_n_jac'],
                           'parameters': len(res.parameters), 'estimated': len(names)},
    }]
