# SPDX-License-Identifier: Apache-2.0
r"""
Four-DoF lumped model of the agricultural tractor in its longitudinal plane (paper §3.1).

DoFs, in matrix order: ``z1`` vertical displacement of the seat with the
operator (mass ``m1``), ``z2`` and ``th2`` vertical displacement and pitch of
the rigid frame (``m2, I2``), ``z3`` vertical displacement of the front axle
(``m3``), and the prescribed ground displacements ``zF`` (under the front
wheels) and ``zR`` (under the rear wheels), which carry no mass. A frame point
at signed position ``x`` from the frame CoG moves by ``z(x) = z2 - x th2``
(:mod:`vibtx_ros.dynamics.models`). Elements (spring ``k`` parallel to damper
``c``), each acting on the relative displacement ``a^T u``:

======================  =========================================  ===========
element                 relative displacement                      paper
======================  =========================================  ===========
seat suspension         ``z1 - z2 + x_seat th2``                   ``k1, c1``
rear tyres (no susp.)   ``z2 - x_rear_axle th2 - zR``              ``k2, c2``
front axle suspension   ``z2 - x_front_axle th2 - z3``             ``k3, c3``
front tyres             ``z3 - zF``                                ``k4, c4``
======================  =========================================  ===========

.. math:: K = \sum_e k_e\, a_e a_e^T,\qquad C = \sum_e c_e\, a_e a_e^T,\qquad
          M = \mathrm{diag}(m_1, m_2, I_2, m_3, 0, 0)

The frame points are dependent DoFs of the frame, stored in its
``constraint`` (``u_all = T u``): the coupling points
``P.z = z2 - x_P th2``, ``P.ry = th2``, ``A.z = z2 - x_A th2``, ``A.ry = th2``,
and the frame above the rear axle ``R.z = z2 - x_rear_axle th2`` and above the
front-axle suspension ``F.z = z2 - x_front_axle th2`` (``R.ry = F.ry = th2``),
where frame-mounted IMUs sit: an input can prescribe their motion
(:func:`~vibtx_ros.dynamics.system.promote`).

Resolving the paper
-------------------
*A and P.* §3.1 says the connection points "with the rear and front linkage
systems are indicated with A and P respectively" (A rear, P front), but §3.2
(rear linkage couples at P), §3.3 (front linkage at A), §3.4 (trailer hitch at
P) and Figures 6-10 all use **P rear, A front**. We follow §3.2-3.4: three
sections and five figures against one sentence.

*l2 and l3.* §4 gives "the distances between the two axle[s] and the CoG of
the tractor frame are l2 = 1.68 m and l3 = 1.16 m" without saying which is
which; pairing them with ``k2`` (rear tyres) and ``k3`` (front suspension)
would put the rear axle 1.68 m behind the CoG. Two facts decide against that:
(1) Fig. 5 (§4.1): the seat transmissibility from the front wheel peaks near
1.5 Hz and the one from the rear wheel near 2 Hz, where it exceeds the front
one. With the front axle 1.68 m ahead and the rear axle 1.16 m behind the CoG
the peaks are at 1.6 Hz (front) and 2.2 Hz (rear); the other way round they
move to 1.3 Hz and 2.6 Hz (``test/dynamics/test_paper_fig5.py`` checks both).
(2) The static split of an unballasted tractor is about 40 % front / 60 %
rear (hitch-and-implement-data.md, Deere 8245R): the CoG 1.16 m ahead of the
rear axle on a 2.84 m wheelbase puts 59 % of the frame weight on the rear.
So ``x_front_axle = +1.68 m`` (l2) and ``x_rear_axle = -1.16 m`` (l3).

*Seat side, a and b.* l1 = 0.28 m has no side either; the seat is put behind
the CoG (``x_seat = -0.28 m``, i.e. 0.88 m ahead of the rear axle, where a cab
seat sits). The Fig. 5 statements hold with the seat on either side (tested).
``a = b = 0.25 m`` is the distance of A ahead of the front axle and of P
behind the rear axle (the rear lower-link pivots sit 0.15-0.35 m behind the
rear axle, hitch-and-implement-data.md), so ``x_A = +1.93 m``,
``x_P = -1.41 m``. The paper's unit of ``I2`` ("kg/m^3") is a typo for kg m^2.

*Damping.* The paper gives none; ``c = 2 zeta sqrt(k m)`` with the mass each
element carries statically (:func:`carried_masses`) and the ratios stated in
``config/tractor.yaml``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass

import numpy as np
import scipy.sparse as sp

from vibtx_ros.dynamics.models.schema import Number, validate
from vibtx_ros.dynamics.system import Constraint, Substructure
from vibtx_ros.errors import ConfigError

__all__ = [
    'GROUND_DOFS',
    'SCHEMA',
    'TRACTOR_DOFS',
    'TractorParams',
    'build_tractor',
    'carried_masses',
    'damping_coefficient',
    'damping_ratios',
]

#: Independent DoFs of the tractor, in matrix order (without the name prefix).
TRACTOR_DOFS = ('z1', 'z2', 'th2', 'z3', 'zF', 'zR')
#: DoFs with prescribed motion (wheel contact points).
GROUND_DOFS = ('zF', 'zR')
#: Frame points (dependent DoFs ``<point>.z``, ``<point>.ry``): name -> attribute with its x.
#: P and A are the coupling points; R and F are the frame above the rear axle and above the
#: front-axle suspension, where frame IMUs sit (inputs that prescribe the frame's motion).
POINTS = {'P': 'x_P', 'A': 'x_A', 'R': 'x_rear_axle', 'F': 'x_front_axle'}

_MASS, _STIFF, _DAMP, _POS = (Number('kg', gt=0.0), Number('N/m', gt=0.0),
                              Number('N s/m', ge=0.0), Number('m'))
#: Config keys of a ``type: tractor`` substructure and their checks.
SCHEMA = {
    'm1': _MASS, 'm2': _MASS, 'I2': Number('kg m^2', gt=0.0), 'm3': _MASS,
    'k1': _STIFF, 'k2': _STIFF, 'k3': _STIFF, 'k4': _STIFF,
    'c1': _DAMP, 'c2': _DAMP, 'c3': _DAMP, 'c4': _DAMP,
    'x_seat': _POS, 'x_front_axle': _POS, 'x_rear_axle': _POS, 'x_A': _POS, 'x_P': _POS,
    # Optional seated occupant: a body mass on the seat pan m1 (then m1 is the pan and the
    # part of the body that moves with it); absent or 0: the paper's rigid m1.
    'occupant_mass': Number('kg', ge=0.0, default=0.0),
    'occupant_k': Number('N/m', gt=0.0, default=44130.0),
    'occupant_c': Number('N s/m', ge=0.0, default=1485.0),
}
#: The occupant's body DoF (present when ``occupant_mass > 0``), after TRACTOR_DOFS.
OCCUPANT_DOF = 'zb'


@dataclass(frozen=True)
class TractorParams:
    """
    Parameters of the lumped tractor, paper symbols, SI units.

    Parameters
    ----------
    m1, m2, m3 : float
        Seat + operator, frame and front-axle masses, kg.
    I2 : float
        Frame pitch inertia about its CoG, kg m^2.
    k1, k2, k3, k4 : float
        Seat suspension, rear tyres, front-axle suspension, front tyres, N/m.
    c1, c2, c3, c4 : float
        Matching viscous dampers, N s/m.
    x_seat, x_front_axle, x_rear_axle, x_A, x_P : float
        Signed longitudinal positions from the frame CoG, forward positive, m.
    occupant_mass, occupant_k, occupant_c : float
        Optional seated occupant: a body mass (kg) on the seat pan ``m1`` through a
        spring (N/m) and a damper (N s/m), the DoF ``zb``; 0 kg (the default): none,
        the paper's rigid ``m1``. Defaults of k and c: Fairley & Griffin (1989), the
        single-DoF apparent-mass model of the seated body (45.6 kg, 44 130 N/m,
        1 485 N s/m: 4.95 Hz, zeta 0.52; ``config/tractor_occupant.yaml``).
    """

    m1: float
    m2: float
    I2: float
    m3: float
    k1: float
    k2: float
    k3: float
    k4: float
    c1: float
    c2: float
    c3: float
    c4: float
    x_seat: float
    x_front_axle: float
    x_rear_axle: float
    x_A: float  # noqa: N815 - the paper's point names
    x_P: float  # noqa: N815
    occupant_mass: float = 0.0
    occupant_k: float = 44130.0
    occupant_c: float = 1485.0

    @classmethod
    def from_mapping(cls, values: Mapping, where: str = 'tractor') -> TractorParams:
        """
        Build from a mapping of the field names, checking keys and values.

        Parameters
        ----------
        values : mapping
            Field name -> number.
        where : str
            Location used in error messages (config file and key path).

        Raises
        ------
        ConfigError
            On a missing or unknown key, a non-numeric value, a mass, inertia
            or stiffness that is not > 0, a damping < 0, or an axle order that
            is not front ahead of rear.
        """
        out = validate(values, SCHEMA, where)
        if not out['x_front_axle'] > out['x_rear_axle']:
            raise ConfigError(f'{where}.x_front_axle: {out["x_front_axle"]!r} must be ahead of '
                              f'x_rear_axle = {out["x_rear_axle"]!r} (x is forward positive)')
        return cls(**out)

    def as_dict(self) -> dict[str, float]:
        """Return the parameters as a plain dict."""
        return asdict(self)


def carried_masses(p: TractorParams) -> dict[str, float]:
    r"""
    Return the static mass carried by each suspension element, kg (lever rule).

    The frame and the seat (with the occupant's body, when there is one) rest on the
    rear tyres and the front-axle suspension; the front tyres carry that share plus
    the front axle:

    .. math:: m_{rear} = \frac{m_2 x_f + m_1 (x_f - x_s)}{x_f - x_r},\quad
              m_{susp} = m_1 + m_2 - m_{rear},\quad m_{front} = m_{susp} + m_3

    Parameters
    ----------
    p : TractorParams
        Tractor parameters.

    Returns
    -------
    dict
        ``{'k1': m1, 'k2': m_rear, 'k3': m_susp, 'k4': m_front}``, kg.
    """
    xf, xr, xs = p.x_front_axle, p.x_rear_axle, p.x_seat
    seat = p.m1 + p.occupant_mass
    rear = (p.m2 * xf + seat * (xf - xs)) / (xf - xr)
    susp = seat + p.m2 - rear
    return {'k1': seat, 'k2': rear, 'k3': susp, 'k4': susp + p.m3}


def damping_coefficient(zeta: float, k: float, m: float) -> float:
    r"""
    Viscous damping giving ratio ``zeta`` to a mass ``m`` on a spring ``k``.

    .. math:: c = 2 \zeta \sqrt{k m}

    Parameters
    ----------
    zeta : float
        Damping ratio, dimensionless.
    k : float
        Stiffness, N/m.
    m : float
        Carried mass, kg.

    Returns
    -------
    float
        Damping coefficient, N s/m.
    """
    return 2.0 * zeta * float(np.sqrt(k * m))


def damping_ratios(p: TractorParams) -> dict[str, float]:
    """
    Damping ratio of each element with the mass it carries, ``c / (2 sqrt(k m))``.

    Returns
    -------
    dict
        ``{'c1': zeta1, 'c2': zeta2, 'c3': zeta3, 'c4': zeta4}``.
    """
    m = carried_masses(p)
    return {f'c{i}': getattr(p, f'c{i}') / (2.0 * np.sqrt(getattr(p, f'k{i}') * m[f'k{i}']))
            for i in range(1, 5)}


def _element_vectors(p: TractorParams) -> list[tuple[np.ndarray, float, float]]:
    """Return ``(a, k, c)`` per element, ``a`` over TRACTOR_DOFS."""
    z1, z2, th2, z3, zF, zR = np.eye(6)
    return [
        (z1 - (z2 - p.x_seat * th2), p.k1, p.c1),
        ((z2 - p.x_rear_axle * th2) - zR, p.k2, p.c2),
        ((z2 - p.x_front_axle * th2) - z3, p.k3, p.c3),
        (z3 - zF, p.k4, p.c4),
    ]


def build_tractor(p: TractorParams, name: str = 'tractor') -> Substructure:
    """
    Assemble the lumped tractor substructure.

    Parameters
    ----------
    p : TractorParams
        Parameters (paper §4 values in ``config/tractor.yaml``).
    name : str
        Substructure name and DoF prefix.

    Returns
    -------
    Substructure
        DoFs ``'<name>.z1', '<name>.z2', '<name>.th2', '<name>.z3', '<name>.zF',
        '<name>.zR'``; dense M (kg, kg m^2), C (N s/m), K (N/m); ``constraint``
        (``u_all = T u``) adds the dependent frame-point DoFs ``'<name>.P.z',
        '<name>.P.ry', '<name>.A.z', '<name>.A.ry'`` (coupling points) and
        ``R.z, R.ry, F.z, F.ry`` (over the axles), ``prescribed`` are the
        wheel contact DoFs; ``meta`` holds ``'params'`` and ``'points'`` (x of
        each frame point, m).
    """
    body = p.occupant_mass > 0
    n = 7 if body else 6
    K = np.zeros((n, n))
    C = np.zeros((n, n))
    elements = [(np.concatenate([a, np.zeros(n - 6)]), k, c) for a, k, c in
                _element_vectors(p)]
    if body:  # the occupant's body on the seat pan
        a = np.zeros(n)
        a[6], a[0] = 1.0, -1.0
        elements.append((a, p.occupant_k, p.occupant_c))
    for a, k, c in elements:
        K += k * np.outer(a, a)
        C += c * np.outer(a, a)
    M = np.diag([p.m1, p.m2, p.I2, p.m3, 0.0, 0.0] + ([p.occupant_mass] if body else []))
    dofs = tuple(f'{name}.{d}' for d in TRACTOR_DOFS + ((OCCUPANT_DOF,) if body else ()))
    rows = [np.eye(n)]
    all_dofs = list(dofs)
    points = {}
    for pt, attr in POINTS.items():
        x = getattr(p, attr)
        points[pt] = x
        rz = np.zeros(n)
        rz[1], rz[2] = 1.0, -x
        rr = np.zeros(n)
        rr[2] = 1.0
        rows += [rz[None], rr[None]]
        all_dofs += [f'{name}.{pt}.z', f'{name}.{pt}.ry']
    T = sp.csr_matrix(np.vstack(rows))
    meta = {'params': p.as_dict(), 'points': points, 'kind': 'tractor'}
    return Substructure(name, dofs, M, C, K, meta,
                        constraint=Constraint(tuple(all_dofs), T),
                        prescribed=tuple(f'{name}.{d}' for d in GROUND_DOFS))
