# SPDX-License-Identifier: Apache-2.0
r"""
An independent truth for the diagnosis: a tractor that is *not* the vibtx model.

The paper's 4-DoF tractor (§3.1: seat ``z1``, frame ``z2, th2``, front axle ``z3``;
a frame point at ``x`` moves by ``z2 - x th2``) is assembled here from its own element
list, with none of vibtx's model code, plus physics vibtx lacks:

``occupant``
    A seated body mode (Fairley & Griffin 1989, J. Biomech. 22: 81-94, their
    single-DoF apparent-mass model: 45.6 kg on 44 130 N/m and 1 485 N s/m, about
    4.95 Hz, zeta 0.52); the rest of the paper's 88 kg ``m1`` stays rigid on the pan.
``friction``
    Coulomb friction in the seat suspension, smoothed: ``F = -F_c tanh(v / v_0)``
    on the relative seat velocity.
``cab``
    A cab on rubber mounts between the frame and the seat: a 600 kg cab on a
    mount of 4.5 Hz, zeta 0.15 (the seat suspension sits on the cab).

The road is a sum of cosines with the ISO 8608 class C displacement PSD
:math:`G_d(n) = 256\times10^{-6}\,(n / 0.1)^{-2}` m^3 (0.01-10 cycles/m), the rear
wheel on the front wheel's track delayed by the wheelbase; the integration is the
exact discretization of the linear part for inputs linear over each step (first-order
hold, :func:`scipy.linalg.expm` of the augmented matrix), 2 steps per sample, with the
friction force held over each step (explicit). The recorded channels are the ground
accelerations under the wheels (exact) and the seat pan acceleration plus white noise.
"""

from __future__ import annotations

import functools

import numpy as np
from scipy.linalg import expm
from scipy.signal import lfilter

__all__ = ['CONFIG', 'PAPER', 'bag_streams', 'independent_drive', 'independent_record']

#: The paper's tractor values (config/tractor.yaml), re-typed here on purpose.
PAPER = dict(m1=88.0, m2=7655.0, I2=15938.0, m3=900.0, k1=16.0e3, k2=894.0e3, k3=640.0e3,
             k4=748.0e3, c1=712.0, c2=8967.0, c3=17971.0, c4=7709.0, x_seat=-0.28,
             x_front=1.68, x_rear=-1.16)
WHEELBASE = 2.84
CONFIG = 'tractor'
#: Fairley & Griffin (1989) single-DoF seated-body model (sprung part).
OCCUPANT = dict(mass=45.6, k=44130.0, c=1485.0)
CAB = dict(mass=600.0, f_hz=4.5, zeta=0.15)


def _road(t0: float, h: float, n_t: int, speed: float, delay: float, seed: int):
    """Ground z, dz, d2z on ``t0 + k h`` (complex-exponential recursion, chunked)."""
    rng = np.random.default_rng(seed)
    n = np.geomspace(0.01, 10.0, 800)
    dn = np.gradient(n)
    amp = np.sqrt(2.0 * 256e-6 * (n / 0.1) ** -2.0 * dn)
    ph = rng.uniform(0.0, 2.0 * np.pi, n.size)
    w = 2.0 * np.pi * n * speed
    chunk = 1024
    step = np.exp(1j * np.outer(np.arange(chunk) * h, w))
    out = np.zeros((3, n_t))
    for i0 in range(0, n_t, chunk):
        m = min(chunk, n_t - i0)
        e = np.exp(1j * (w * (t0 + i0 * h - delay) + ph))[None, :] * step[:m]
        out[0, i0:i0 + m] = e.real @ amp
        out[1, i0:i0 + m] = -e.imag @ (amp * w)
        out[2, i0:i0 + m] = -e.real @ (amp * w ** 2)
    return out


def _matrices(extra: str, perturb: dict):
    p = dict(PAPER)
    p.update({f'occupant_{k}': v for k, v in OCCUPANT.items()})
    for k, v in perturb.items():
        p[k] *= v
    dofs = ['z1', 'z2', 'th2', 'z3']
    masses = [p['m1'], p['m2'], p['I2'], p['m3']]
    if extra == 'occupant':
        dofs.append('zb')
        masses[0] = p['m1'] - OCCUPANT['mass']  # the pan and the rigid part of the body
        masses.append(p['occupant_mass'])
    if extra == 'cab':
        dofs.append('zc')
        masses.append(CAB['mass'])
    n = len(dofs)
    idx = {d: i for i, d in enumerate(dofs)}

    def vec(**c):
        a = np.zeros(n + 2)  # + zF, zR
        for k, v in c.items():
            a[{'zF': n, 'zR': n + 1}[k] if k in ('zF', 'zR') else idx[k]] += v
        return a

    seat_base = dict(zc=-1.0) if extra == 'cab' else dict(z2=-1.0, th2=p['x_seat'])
    elements = [
        (vec(z1=1.0, **seat_base), p['k1'], p['c1']),
        (vec(z2=1.0, th2=-p['x_rear'], zR=-1.0), p['k2'], p['c2']),
        (vec(z2=1.0, th2=-p['x_front'], z3=-1.0), p['k3'], p['c3']),
        (vec(z3=1.0, zF=-1.0), p['k4'], p['c4']),
    ]
    if extra == 'occupant':
        elements.append((vec(zb=1.0, z1=-1.0), p['occupant_k'], p['occupant_c']))
    if extra == 'cab':
        m = CAB['mass']
        k = m * (2 * np.pi * CAB['f_hz']) ** 2
        elements.append((vec(zc=1.0, z2=-1.0, th2=p['x_seat']), k, 2 * CAB['zeta'] *
                         np.sqrt(k * m)))
    K = sum(k * np.outer(a, a) for a, k, _ in elements)
    C = sum(c * np.outer(a, a) for a, _, c in elements)
    seat_rel = elements[0][0][:n]
    return np.diag(masses), K, C, n, seat_rel


@functools.cache
@functools.cache  # the drives are shared by the tests (the results are not changed)
def independent_drive(extra: str = '', perturb: tuple = (), *, seed: int = 1,
                      duration: float = 60.0, fs: float = 500.0, noise: float = 0.02,
                      friction_n: float = 40.0, speed: float = 2.0) -> dict:
    """
    Simulate a drive of the independent tractor.

    Parameters
    ----------
    extra : str
        ``''`` (the paper's model), ``'occupant'``, ``'friction'`` or ``'cab'``.
    perturb : tuple of (str, float)
        Factors on :data:`PAPER` values (``(('c1', 0.6),)``) and, with ``'occupant'``,
        on the body's ``occupant_mass``, ``occupant_k``, ``occupant_c``.
    seed, duration, fs, noise
        Road seed, s, sample rate Hz, seat noise r.m.s. m/s^2.
    friction_n : float
        Coulomb force of ``'friction'``, N.

    Returns
    -------
    dict
        ``t``, ``front``, ``rear`` (ground accelerations), ``seat`` (measured),
        ``seat_true``, ``fs``.
    """
    M, K, C, n, seat_rel = _matrices(extra, dict(perturb))
    Mi = np.linalg.inv(M)
    # x = [q, qdot]; w = [zF, zR, zFdot, zRdot]
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:, :n] = -Mi @ K[:n, :n]
    A[n:, n:] = -Mi @ C[:n, :n]
    B = np.zeros((2 * n, 4))
    B[n:, :2] = -Mi @ K[:n, n:]
    B[n:, 2:] = -Mi @ C[:n, n:]
    E = np.zeros(2 * n)  # friction force on the seat suspension (pair on its two ends)
    E[n:] = Mi @ seat_rel
    sub = 2
    h = 1.0 / (fs * sub)
    # FOH: x+ = Ad x + G0 w0 + G1 w1 (+ Ef f held)
    m = 2 * n
    big = np.zeros((m + 8 + 1, m + 8 + 1))
    big[:m, :m] = A * h
    big[:m, m:m + 4] = B * h
    big[m:m + 4, m + 4:m + 8] = np.eye(4)
    big[:m, m + 8] = E * h
    Fm = expm(big)
    Ad = Fm[:m, :m]
    G1 = Fm[:m, m + 4:m + 8]
    G0 = Fm[:m, m:m + 4] - G1
    Ef = Fm[:m, m + 8]
    warm = 15.0
    n_out = int(round(duration * fs))
    n_all = int(round((duration + warm) * fs)) * sub
    t_all = np.arange(n_all + 1) * h - warm
    delay = WHEELBASE / speed
    shift = round(delay / h)
    if abs(shift * h - delay) <= 1e-9 * delay:  # the rear road is the front one, delayed
        both = _road(-warm - delay, h, n_all + 1 + shift, speed, 0.0, seed)
        rF, rR = both[:, shift:], both[:, :n_all + 1]
    else:
        rF = _road(-warm, h, n_all + 1, speed, 0.0, seed)
        rR = _road(-warm, h, n_all + 1, speed, delay, seed)
    W = np.vstack([rF[0], rR[0], rF[1], rR[1]]).T
    U = W[:-1] @ G0.T + W[1:] @ G1.T
    fric = np.zeros(n_all // sub + 1)
    if extra != 'friction':
        # x+ = Ad x + u: per mode of Ad a first-order recursion (lfilter), from rest
        lam, V = np.linalg.eig(Ad)
        zu = np.linalg.solve(V, U.T)
        Z = np.vstack([lfilter([1.0], [1.0, -lam[j]], zu[j]) for j in range(m)])
        xs = np.vstack([np.zeros(m), (V @ Z).real.T])[::sub]
    else:
        Fc, v0 = friction_n, 0.02
        a = seat_rel
        xs = np.zeros((n_all // sub + 1, m))
        x = np.zeros(m)
        for i in range(n_all):
            f = -Fc * np.tanh(float(a @ x[n:]) / v0)
            x = Ad @ x + U[i] + Ef * f
            if (i + 1) % sub == 0:
                xs[(i + 1) // sub] = x
        fric = -Fc * np.tanh((xs[:, n:] @ a) / v0)
    Wk = W[::sub]
    acc = xs @ A[n:].T + Wk @ B[n:].T + fric[:, None] * E[n:][None, :]
    t = t_all[::sub]
    keep = t >= -1e-12
    keep_idx = np.flatnonzero(keep)[:n_out]
    seat_true = acc[keep_idx, 0]
    rng = np.random.default_rng(seed + 1000)
    return {'t': t[keep_idx], 'front': rF[2, ::sub][keep_idx], 'rear': rR[2, ::sub][keep_idx],
            'seat_true': seat_true, 'seat': seat_true + noise * rng.standard_normal(
                keep_idx.size), 'fs': fs}


def independent_record(res: dict, name: str = 'independent'):
    """Return the aligned record (columns front_wheel, rear_wheel) of a drive."""
    from updating_support import gridded

    X = np.column_stack([res['front'], res['rear']])
    return gridded(name, res['t'], X, res['seat'], float(res['fs']))


def bag_streams(res: dict) -> dict:
    """Return the streams of :func:`analysis_support.write_bag` for a drive (tractor config)."""
    t = res['t']
    return {'front_wheel/accel': ('sensor_msgs/msg/Imu', t,
                                  {'linear_acceleration.z': res['front']}),
            'rear_wheel/accel': ('sensor_msgs/msg/Imu', t,
                                 {'linear_acceleration.z': res['rear']}),
            'seat/accel': ('sensor_msgs/msg/Imu', t, {'linear_acceleration.z': res['seat']})}
