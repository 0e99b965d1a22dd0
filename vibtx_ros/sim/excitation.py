# SPDX-License-Identifier: Apache-2.0
"""
What drives a simulated field test: the track under each wheel, the hitch forces.

Every road channel sees the same track delayed by its contact point's distance behind the
front axle (:func:`wheel_offsets` from the config, :func:`contact_offsets` with the
caller's wheelbase or offsets; :func:`road_inputs`); every load channel gets
band-limited Gaussian noise at its r.m.s. over the record (:func:`hitch_forces`,
:func:`band_limited_noise`, which also makes the seat's measured-only lateral).

Imported by :mod:`vibtx_ros.sim.simulator` (the field tests) and the tests; it imports
:class:`~vibtx_ros.sim.time_integration.InputSignal`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from scipy.signal import butter, sosfiltfilt

from vibtx_ros.dynamics.model import Model
from vibtx_ros.errors import ModelError, SignalError
from vibtx_ros.sim.time_integration import InputSignal

__all__ = ['band_limited_noise', 'contact_offsets', 'hitch_forces', 'road_inputs',
           'wheel_offsets']


def band_limited_noise(t: np.ndarray, rms: float, band: tuple[float, float], *,
                       seed: int | np.random.Generator = 0, order: int = 4) -> np.ndarray:
    """
    Gaussian noise band-limited by a zero-phase Butterworth band-pass.

    The white noise is drawn over ``4 / band[0]`` s more on each side and
    trimmed after filtering, so the record carries no filter edge transients
    (stationary from its first sample).

    Parameters
    ----------
    t : numpy.ndarray
        Uniform sample times, s.
    rms : float
        RMS of the result (exact over the samples), in the caller's unit.
    band : tuple of float
        Pass band edges, Hz (below the Nyquist frequency).
    seed : int or numpy.random.Generator
        Random seed or generator.
    order : int
        Butterworth order (applied forwards and backwards).

    Returns
    -------
    numpy.ndarray
        The noise at ``t``.
    """
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    fs = 1.0 / float(np.mean(np.diff(t)))
    lo, hi = band
    if not 0 < lo < hi < fs / 2:
        raise SignalError(f'band {band} Hz must satisfy 0 < low < high < fs/2 = {fs / 2} Hz')
    pad = int(math.ceil(4.0 / lo * fs))
    white = rng.standard_normal(t.size + 2 * pad)
    if rms == 0:
        return np.zeros(t.size)
    sos = butter(order, [lo, hi], btype='bandpass', fs=fs, output='sos')
    y = sosfiltfilt(sos, white)[pad:pad + t.size]
    return y * (rms / math.sqrt(np.mean(y ** 2)))


def wheel_offsets(model: Model) -> dict[str, float]:
    """
    Distance of each ground channel's contact point behind the front axle, m.

    From the config: the tractor's ``zF`` is at 0 and ``zR`` at the wheelbase
    ``x_front_axle - x_rear_axle``; a trailed machine's ``zT`` is
    ``axle.behind_hitch`` behind the rear coupling point ``x_P``, a prescribed
    DoF of an FRF part its ``behind_hitch`` entry.

    Parameters
    ----------
    model : Model
        A model from :func:`~vibtx_ros.dynamics.config.load_model`.

    Returns
    -------
    dict of str to float
        Ground channel name -> offset, m.

    Raises
    ------
    ModelError
        A ground channel whose position the config does not give.
    """
    cfg = model.config or {}
    subs = cfg.get('substructures', {})
    tractor = next(((n, s['params']) for n, s in subs.items() if s['type'] == 'tractor'), None)
    pos: dict[str, float] = {}
    if tractor is not None:
        name, tp = tractor
        front = float(tp['x_front_axle'])
        pos[f'{name}.zF'] = 0.0
        pos[f'{name}.zR'] = front - float(tp['x_rear_axle'])
        for n, s in subs.items():
            if s['type'] == 'trailed':
                pos[f'{n}.zT'] = front - float(tp['x_P']) + float(
                    s['params']['axle']['behind_hitch'])
            if s['type'] == 'frf':  # prescribed DoFs of an FRF part, placed by the config
                for d, x in s['params'].get('behind_hitch', {}).items():
                    pos[d if d.startswith(f'{n}.') else f'{n}.{d}'] = (
                        front - float(tp['x_P']) + float(x))
    out = {}
    for ch in model.channels:
        if not ch.motion:
            continue
        if ch.dof not in pos:
            raise ModelError(f'model {model.name!r}: no wheel position for ground channel '
                             f'{ch.name!r} (DoF {ch.dof!r}); pass offsets={{...}}')
        out[ch.name] = pos[ch.dof]
    return out


def contact_offsets(machine, offsets: Mapping[str, float] | None,
                     wheelbase: float | None) -> dict[str, float]:
    """Return each ground channel's distance behind the front axle, m."""
    offs = dict(wheel_offsets(machine) if offsets is None else offsets)
    if wheelbase is not None and offsets is None:
        for ch in machine.channels:
            if ch.dof.endswith('.zR') and ch.name in offs:
                offs[ch.name] = float(wheelbase)
    return offs


def road_inputs(machine, profile, point_inputs, speed: float, start_time: float,
                 offs: dict[str, float]) -> dict[str, InputSignal]:
    """Return the ground motion under each road channel, the track delayed by its offset."""
    def motion(offset):
        def f(tau):  # the front axle is at x = 0 m at the first recorded stamp
            d = point_inputs(profile, speed, tau - start_time, {'p': offset})['p']
            return d['z'], d['zdot'], d['zddot']
        return f

    inputs: dict[str, InputSignal] = {}
    for ch in machine.channels:
        if ch.kind.simulated == 'road':
            if ch.name not in offs:
                raise ModelError(f'no offset for ground channel {ch.name!r}; offsets: '
                                 f'{sorted(offs)}')
            inputs[ch.name] = InputSignal.ground_motion(motion(offs[ch.name]))
    return inputs


def hitch_forces(machine, tau_all: np.ndarray, n_warm: int, substeps: int,
                  force_rms: float, torque_rms: float, band: tuple[float, float],
                  rng: np.random.Generator) -> dict[str, np.ndarray]:
    """Return band-limited noise per load channel, N or N m, at its exact RMS over the record."""
    forces = {}
    for ch in machine.channels:
        if ch.kind.simulated != 'load':
            continue
        rms = torque_rms if 'torque' in ch.field else force_rms
        f = band_limited_noise(tau_all, 1.0, band, seed=rng)
        recorded = f[n_warm * substeps::substeps]
        forces[ch.name] = f * (rms / math.sqrt(np.mean(recorded ** 2)))
    return forces
