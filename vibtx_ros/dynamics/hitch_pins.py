# SPDX-License-Identifier: Apache-2.0
r"""
Hitch load pins: the forces a mounted implement exerts on the linkage at its three hitch points.

Where the pins sit, and what they replace
-----------------------------------------
The pins are the implement's own hitch pins: the two lower pins ``HL, HR``
through the lower links' balls and the upper pin ``HU`` through the top
link's ball, each a two-axis load pin (force along x and z of the tractor,
N). Together they carry everything the implement does to the tractor: soil
forces, its weight and its inertia. Measured there, the implement needs no
model: with ``implement.model: pins`` it is a *massless* rigid frame that
ties the three hitch points (the implement is rigid), and the pin forces are
force inputs on those points. The rest of the linkage, with its lift
hydraulics, stays in the model. This is exact: the implement's equations are
:math:`M_O \ddot u_O = F_{ext} - \sum_i p_i` (``p_i`` the force on the
linkage at pin ``i``), so the linkage sees :math:`\sum_i p_i = F_{ext} - M_O
\ddot u_O`, which a massless frame under the measured pin forces gives it.

Tractor-side pins (the draft-control pins in the lower-link pivots) cannot
do this: the lower links are levers held up by the lift rods, so the pivots
carry neither the lift-rod (rockshaft, cylinder) loads nor the top-link
force, which is most of what the implement puts into the frame. Statically,
under the harrow's weight W (``rear_mounted_steel``, FE), the frame is pushed
*up* at each lower-link pivot by 0.59 W and pulled down at each lift arm by
1.15 W, and the top link pulls its pin back by 1.10 W. The pivots' horizontal
force stays a good draft signal, not a seat-vibration input.

What the measurement leaves out: the pins' lateral (y) forces, which for
the mirrored lower pins form a pair with no resultant (and the planar
tractor has no sway or roll), and the top link's own inertia between its
ball and the pin (8 kg against the 1600 kg harrow: a two-force member here).
Lower-link pins without the upper pin leave out the top-link force, which
carries the implement's pitching moment (statically about 1.1 times the
harrow's weight, horizontally), and draft pins measuring x only leave out the
vertical loads as well: :func:`pin_forces` shows both.

Sign convention: ``p`` is the force *on the linkage from the implement* at
the pin, in tractor axes (x forward, z up), N: the harrow's weight loads the
lower pins with negative z; draft (the soil pulling the implement back)
gives negative x at the lower pins.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from vibtx_ros.errors import ModelError

__all__ = ['PINS', 'hitch_geometry', 'pin_forces', 'wrench_on_pins']

#: Hitch points carrying a load pin, and what each is.
PINS = {'HL': 'left lower hitch pin', 'HR': 'right lower hitch pin', 'HU': 'upper hitch pin'}


def hitch_geometry(points: Mapping) -> dict[str, np.ndarray]:
    """
    Positions of the pins relative to the implement's CoG and the top link's direction.

    Parameters
    ----------
    points : mapping
        The linkage's ``meta['points']`` (local frame, m): ``O`` (or ``Q``),
        ``HL, HR, HU`` and the top link's tractor pin ``P1`` (rear; front: ``A1``).

    Returns
    -------
    dict
        ``'r'``: ``(3, 3)`` rows ``HL, HR, HU`` minus the CoG, m; ``'top'``: unit
        vector from the top link's tractor pin to ``HU``.

    Raises
    ------
    ModelError
        If a point is missing.
    """
    cog = 'O' if 'O' in points else 'Q'
    pin = 'P1' if 'P1' in points else 'A1'
    need = [cog, pin, *PINS]
    missing = [k for k in need if k not in points]
    if missing:
        raise ModelError(f'hitch pins need the linkage points {need}; missing {missing}')
    o = np.asarray(points[cog], dtype=float)
    r = np.array([np.asarray(points[k], dtype=float) - o for k in PINS])
    d = np.asarray(points['HU'], dtype=float) - np.asarray(points[pin], dtype=float)
    return {'r': r, 'top': d / np.linalg.norm(d)}


def pin_forces(geometry: Mapping, wrench: np.ndarray) -> dict[str, np.ndarray]:
    r"""
    Return the forces on the linkage at each hitch pin for a wrench the implement passes on.

    Solves :math:`\sum_i p_i = F`, :math:`\sum_i r_i \times p_i = M` for the
    three pin forces with the upper one along the top link
    (:math:`p_{HU} = T\,d`: a pin-and-ball two-force member), seven unknowns
    for six equations; the one left free is the lateral pair
    :math:`p_{HL,y} = -p_{HR,y}`, which has no resultant and is set by least
    norm. x and z of every pin are unique.

    Parameters
    ----------
    geometry : mapping
        :func:`hitch_geometry`.
    wrench : numpy.ndarray
        ``(6, n)`` force (N) and moment about the CoG (N m), x y z: what the
        implement passes on to the linkage, :math:`F_{ext} - M_O \ddot u_O`
        (:func:`wrench_on_pins`).

    Returns
    -------
    dict
        ``'HL.x', 'HL.y', 'HL.z', 'HR.x', ...`` -> ``(n,)`` N, and ``'top_link'``
        the top link's axial force (tension positive), N.
    """
    r, d = geometry['r'], geometry['top']
    A = np.zeros((6, 7))
    for k in range(2):
        A[:3, 3 * k:3 * k + 3] = np.eye(3)
        A[3:, 3 * k:3 * k + 3] = _cross(r[k])
    A[:3, 6] = d
    A[3:, 6] = np.cross(r[2], d)
    W = np.atleast_2d(np.asarray(wrench, dtype=float))
    x = np.linalg.pinv(A) @ W
    out = {}
    for k, pin in enumerate(('HL', 'HR')):
        for c, comp in enumerate('xyz'):
            out[f'{pin}.{comp}'] = x[3 * k + c]
    for c, comp in enumerate('xyz'):
        out[f'HU.{comp}'] = d[c] * x[6]
    out['top_link'] = x[6]
    return out


def wrench_on_pins(mass: float, inertia, accel: np.ndarray, force: np.ndarray) -> np.ndarray:
    r"""
    Return what a rigid implement passes on to its pins, :math:`F_{ext} - M_O \ddot u_O`.

    Parameters
    ----------
    mass : float
        Implement mass, kg.
    inertia : array_like
        Principal inertia about the CoG (x, y, z axes), kg m^2.
    accel : numpy.ndarray
        ``(6, n)`` CoG accelerations x y z (m/s^2) and rx ry rz (rad/s^2).
    force : numpy.ndarray
        ``(6, n)`` external force (N) and moment (N m) at the CoG: soil forces,
        and the weight ``(0, 0, -m g)`` for what a pin records.

    Returns
    -------
    numpy.ndarray
        ``(6, n)``.
    """
    m = np.concatenate([np.full(3, float(mass)), np.asarray(inertia, dtype=float)])
    return np.asarray(force, dtype=float) - m[:, None] * np.asarray(accel, dtype=float)


def _cross(r: np.ndarray) -> np.ndarray:
    """Matrix of ``p -> r x p``."""
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
