# SPDX-License-Identifier: Apache-2.0
"""
Test support for the updating tests: simulated drives with known departures, in memory.

The truth is :func:`vibtx_ros.sim.simulator.simulate_scenario` of the *unreduced* model with
the departure applied (exact first-order-hold time integration; no FRF, no Welch
estimate); the records are what a bag of that drive holds, built without writing one.
Simulations are cached per process so the test modules share them.
"""

from __future__ import annotations

import functools

import numpy as np

from vibtx_ros.signal.cleaning import AlignStats
from vibtx_ros.signal.gridding import Aligned
from vibtx_ros.dynamics.config import load_model
from vibtx_ros.sim.simulator import Scenario, simulate_scenario
from vibtx_ros.sim.time_integration import InputSignal, simulate
from vibtx_ros.signal.profile import SineProfile, point_inputs

__all__ = ['drive', 'front_only', 'gridded', 'record', 'truth']


def gridded(name: str, t, X, y, fs: float) -> Aligned:
    """Return the record of inputs ``X`` and seat ``y`` on the grid ``t`` (all rows valid)."""
    q = X.shape[1]
    n = X.shape[0]
    return Aligned(t=t, X=np.column_stack([X, y]), valid=np.ones(n, bool),
                   column_valid=np.ones((n, q + 1), bool), stats=AlignStats(), fs=fs,
                   columns={'inputs': list(range(q)), 'seat': [q]}, output='seat',
                   source=name)


def record(res: Scenario, name: str = 'sim') -> Aligned:
    """Return the aligned record a bag of a simulated drive gives (all rows valid)."""
    model = res.model
    X = np.column_stack([res.inputs[ch.name] for ch in model.channels])
    return gridded(name, res.t, X, res.seat, float(res.params['fs']))


@functools.cache
def _full(config: str):
    return load_model(config, reduce=False)


@functools.cache
def drive(config: str, perturb: tuple = (), *, seed: int = 1, duration: float = 60.0,
          noise: float = 0.02, hitch: float = 0.0, fs: float = 500.0) -> Scenario:
    """
    Simulate a drive of ``config`` at 2 m/s over ISO 8608 class C, ``perturb`` applied.

    ``perturb`` is a tuple of ``(name, factor)`` pairs (hashable for the cache); ``noise``
    the seat noise r.m.s. at the sample rate ``fs`` (white: one-sided PSD 2 noise^2 / fs).
    """
    return simulate_scenario(_full(config), duration=duration, fs=fs, seed=seed,
                             noise_rms=noise, hitch_force_rms=hitch,
                             perturb=dict(perturb) or None)


def truth(res: Scenario, name: str) -> float:
    """Return the value of parameter ``name`` in the model a drive simulated."""
    from vibtx_ros.dynamics.parameters import resolve

    return resolve(res.model.config, name).value


@functools.cache
def front_only(config: str = 'tractor', *, both: bool = False, seed: int = 3,
               duration: float = 20.0, noise: float = 0.2, fs: float = 500.0) -> Aligned:
    """
    Simulate a rig test: the front wheel driven over the class C track, the rear held.

    With ``both`` the rear is driven too, the track delayed by the wheelbase (the road).
    ``noise``: the seat noise r.m.s. at the sample rate ``fs``.
    """
    full = _full(config)
    prof = SineProfile.iso8608('C', seed=np.random.default_rng(seed))
    warm = 20.0
    t = np.arange(-int(warm * fs), int(duration * fs)) / fs

    def motion(offset):
        def f(tau):
            d = point_inputs(prof, 2.0, tau, {'p': offset})['p']
            return d['z'], d['zdot'], d['zddot']
        return f

    inputs = {'front_wheel': InputSignal.ground_motion(motion(0.0))}
    if both:
        inputs['rear_wheel'] = InputSignal.ground_motion(motion(2.84))
    res = simulate(full, inputs, t, substeps=4, x0='static',
                   dofs=['tractor.zF', 'tractor.zR'])
    keep = t >= 0
    X = np.column_stack([res['accel']['tractor.zF'][keep], res['accel']['tractor.zR'][keep]])
    y = res['output'][keep] + noise * np.random.default_rng(seed + 1).standard_normal(
        int(keep.sum()))
    return gridded('front-only' if not both else 'both', t[keep], X, y, fs)
