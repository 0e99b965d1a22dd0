# SPDX-License-Identifier: Apache-2.0
"""
Euler-Bernoulli beam elements, rigid-body masses and rigid-link kinematics.

Frame (fixed for the project): x forward, y left, z up, right-handed;
``ry`` is the rotation about +y, so a point ahead of a node by ``dx`` moves
by ``dz = -dx * ry``. Node DoF order is ``(x, y, z, rx, ry, rz)`` in 3D and
``(x, z, ry)`` in the planar x-z variant. Units: m, rad, kg, kg m^2, N/m,
Pa (E, G), kg/m^3 (rho), m^2 (A), m^4 (Iy, Iz, J).

The element matrices are the classical ones (Przemieniecki): linear axial
and torsion shape functions, cubic Hermite bending in both planes, consistent
mass without rotary inertia. Local axes: ``e1`` along the element, ``e3``
the part of a reference vector normal to ``e1`` (the local x-z plane holds
the reference vector), ``e2 = e3 x e1``. ``Iy`` is the second moment about
local ``e2`` (bending in the local x-z plane) and ``Iz`` about ``e3``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from vibtx_ros.dynamics.system import check_psd
from vibtx_ros.errors import ModelError

__all__ = [
    'beam_local_mass',
    'beam_local_stiffness',
    'beam_matrices',
    'beam_rotation',
    'planar_beam_matrices',
    'rigid_body_mass',
    'rigid_link_matrix',
    'skew',
]

_AXIAL = np.array([[1.0, -1.0], [-1.0, 1.0]])
_AXIAL_MASS = np.array([[2.0, 1.0], [1.0, 2.0]]) / 6.0


def skew(r: Sequence[float]) -> np.ndarray:
    r"""
    Return the cross-product matrix of ``r``.

    .. math:: [r]_\times\, a = r \times a

    Parameters
    ----------
    r : array_like, shape (3,)
        Vector.

    Returns
    -------
    numpy.ndarray, shape (3, 3)
        Skew-symmetric matrix.
    """
    x, y, z = np.asarray(r, dtype=float)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def _hermite(L: float, sign: float) -> tuple[np.ndarray, np.ndarray]:
    """
    Cubic Hermite bending stiffness (per EI) and mass (per rho A) matrices.

    DoFs ``(w1, t1, w2, t2)`` with ``t = sign * dw/ds``: ``sign = +1`` for
    bending in the local x-y plane (``t = rz``), ``-1`` in the x-z plane
    (``t = ry``).
    """
    k = np.array([[12.0, 6 * L, -12.0, 6 * L],
                  [6 * L, 4 * L * L, -6 * L, 2 * L * L],
                  [-12.0, -6 * L, 12.0, -6 * L],
                  [6 * L, 2 * L * L, -6 * L, 4 * L * L]]) / L ** 3
    m = np.array([[156.0, 22 * L, 54.0, -13 * L],
                  [22 * L, 4 * L * L, 13 * L, -3 * L * L],
                  [54.0, 13 * L, 156.0, -22 * L],
                  [-13 * L, -3 * L * L, -22 * L, 4 * L * L]]) * L / 420.0
    d = np.diag([1.0, sign, 1.0, sign])
    return d @ k @ d, d @ m @ d


def beam_local_stiffness(L: float, E: float, G: float, A: float, Iy: float, Iz: float,
                         J: float) -> np.ndarray:
    r"""
    Stiffness of a 3D Euler-Bernoulli beam in local axes, 12 x 12.

    DoFs ``(u, v, w, rx, ry, rz)`` at node 1 then node 2. With
    :math:`s \in [0, L]` along the element,

    .. math::

        K = \int_0^L \left(EA\,N_u'^T N_u' + GJ\,N_\theta'^T N_\theta'
            + EI_z\,N_v''^T N_v'' + EI_y\,N_w''^T N_w''\right) ds

    with linear :math:`N_u, N_\theta` and cubic Hermite :math:`N_v, N_w`
    (:math:`r_z = v'`, :math:`r_y = -w'`).

    Parameters
    ----------
    L : float
        Element length, m.
    E, G : float
        Young's and shear modulus, Pa.
    A : float
        Area, m^2.
    Iy, Iz : float
        Second moments about local y and z, m^4.
    J : float
        Torsion constant, m^4.

    Returns
    -------
    numpy.ndarray, shape (12, 12)
        Local stiffness, N/m, N, N m.
    """
    K = np.zeros((12, 12))
    K[np.ix_([0, 6], [0, 6])] = E * A / L * _AXIAL
    K[np.ix_([3, 9], [3, 9])] = G * J / L * _AXIAL
    kv, _ = _hermite(L, 1.0)
    kw, _ = _hermite(L, -1.0)
    K[np.ix_([1, 5, 7, 11], [1, 5, 7, 11])] = E * Iz * kv
    K[np.ix_([2, 4, 8, 10], [2, 4, 8, 10])] = E * Iy * kw
    return K


def beam_local_mass(L: float, rho: float, A: float, Iy: float, Iz: float) -> np.ndarray:
    r"""
    Consistent mass of a 3D Euler-Bernoulli beam in local axes, 12 x 12.

    .. math::

        M = \int_0^L \left(\rho A\,(N_u^T N_u + N_v^T N_v + N_w^T N_w)
            + \rho I_p\,N_\theta^T N_\theta\right) ds,
        \qquad I_p = I_y + I_z

    Rotary inertia of the cross-section in bending is neglected
    (Euler-Bernoulli); the torsional inertia uses the polar moment ``Iy + Iz``.

    Parameters
    ----------
    L : float
        Element length, m.
    rho : float
        Density, kg/m^3.
    A : float
        Area, m^2.
    Iy, Iz : float
        Second moments, m^4.

    Returns
    -------
    numpy.ndarray, shape (12, 12)
        Local mass, kg, kg m, kg m^2.
    """
    M = np.zeros((12, 12))
    M[np.ix_([0, 6], [0, 6])] = rho * A * L * _AXIAL_MASS
    M[np.ix_([3, 9], [3, 9])] = rho * (Iy + Iz) * L * _AXIAL_MASS
    _, mv = _hermite(L, 1.0)
    _, mw = _hermite(L, -1.0)
    M[np.ix_([1, 5, 7, 11], [1, 5, 7, 11])] = rho * A * mv
    M[np.ix_([2, 4, 8, 10], [2, 4, 8, 10])] = rho * A * mw
    return M


def beam_rotation(x1: Sequence[float], x2: Sequence[float],
                  ref: Sequence[float] | None = None) -> np.ndarray:
    r"""
    Direction cosines of the element axes, rows ``e1, e2, e3``.

    .. math::

        e_1 = \frac{x_2 - x_1}{\lVert x_2 - x_1 \rVert},\quad
        e_3 = \frac{r - (r\cdot e_1)e_1}{\lVert\cdot\rVert},\quad
        e_2 = e_3 \times e_1

    Parameters
    ----------
    x1, x2 : array_like, shape (3,)
        End coordinates, m.
    ref : array_like, shape (3,), optional
        A vector in the local x-z plane. Default: global +z, or global -x
        for an element along z, so that ``e2 = +y`` for every element in
        the global x-z plane.

    Returns
    -------
    numpy.ndarray, shape (3, 3)
        ``R`` with ``u_local = R @ u_global``.

    Raises
    ------
    ModelError
        If the element has zero length or ``ref`` is parallel to it.
    """
    d = np.asarray(x2, dtype=float) - np.asarray(x1, dtype=float)
    L = np.linalg.norm(d)
    if L == 0.0:
        raise ModelError(f'beam element from {list(x1)} to {list(x2)} has zero length')
    e1 = d / L
    if ref is None:
        ref = (0.0, 0.0, 1.0) if abs(e1[2]) < 1.0 - 1e-9 else (-1.0, 0.0, 0.0)
    r = np.asarray(ref, dtype=float)
    e3 = r - (r @ e1) * e1
    n3 = np.linalg.norm(e3)
    if n3 < 1e-9 * max(np.linalg.norm(r), 1e-300):
        raise ModelError(f'beam reference vector {list(r)} is parallel to the element '
                         f'axis {list(e1)}; pass another ref')
    e3 /= n3
    return np.vstack([e1, np.cross(e3, e1), e3])


def beam_matrices(x1: Sequence[float], x2: Sequence[float], section: dict,
                  ref: Sequence[float] | None = None) -> tuple[np.ndarray, np.ndarray]:
    r"""
    Stiffness and consistent mass of a 3D beam element in global axes.

    .. math:: K = T^T K_l T,\quad M = T^T M_l T,\quad
              T = \mathrm{diag}(R, R, R, R)

    Parameters
    ----------
    x1, x2 : array_like, shape (3,)
        End coordinates, m.
    section : dict
        ``E, G`` (Pa), ``rho`` (kg/m^3), ``A`` (m^2), ``Iy, Iz, J`` (m^4).
    ref : array_like, optional
        Reference vector, see :func:`beam_rotation`.

    Returns
    -------
    K, M : numpy.ndarray, shape (12, 12)
        Global stiffness and mass, DoFs ``(x, y, z, rx, ry, rz)`` x 2.
    """
    s = _section(section, ('E', 'G', 'rho', 'A', 'Iy', 'Iz', 'J'))
    R = beam_rotation(x1, x2, ref)
    L = float(np.linalg.norm(np.subtract(x2, x1)))
    T = np.kron(np.eye(4), R)
    Kl = beam_local_stiffness(L, s['E'], s['G'], s['A'], s['Iy'], s['Iz'], s['J'])
    Ml = beam_local_mass(L, s['rho'], s['A'], s['Iy'], s['Iz'])
    return T.T @ Kl @ T, T.T @ Ml @ T


def planar_beam_matrices(x1: Sequence[float], x2: Sequence[float],
                         section: dict) -> tuple[np.ndarray, np.ndarray]:
    r"""
    Stiffness and consistent mass of a beam in the global x-z plane, 6 x 6.

    DoFs ``(x, z, ry)`` at each node. With direction cosines
    :math:`(c, s)` of the axis in the x-z plane, the local axial and
    transverse displacements are :math:`u = c\,x + s\,z`,
    :math:`w = -s\,x + c\,z` and the bending rotation is :math:`r_y = -w'`:

    .. math::

        K_l = \frac{EA}{L}\begin{bmatrix}1&-1\\-1&1\end{bmatrix}_{u}
            \oplus \frac{EI_y}{L^3}\begin{bmatrix}
            12&-6L&-12&-6L\\-6L&4L^2&6L&2L^2\\
            -12&6L&12&6L\\-6L&2L^2&6L&4L^2\end{bmatrix}_{w, r_y}

    Parameters
    ----------
    x1, x2 : array_like
        End coordinates ``(x, z)`` or ``(x, y, z)`` (y must match), m.
    section : dict
        ``E`` (Pa), ``rho`` (kg/m^3), ``A`` (m^2), ``Iy`` (m^4).

    Returns
    -------
    K, M : numpy.ndarray, shape (6, 6)
        Global stiffness and mass.

    Raises
    ------
    ModelError
        If the element leaves the x-z plane or has zero length.
    """
    p1, p2 = _xz(x1), _xz(x2)
    s = _section(section, ('E', 'rho', 'A', 'Iy'))
    d = p2 - p1
    L = float(np.hypot(*d))
    if L == 0.0:
        raise ModelError(f'planar beam from {list(x1)} to {list(x2)} has zero length')
    c, sn = d / L
    R = np.array([[c, sn, 0.0], [-sn, c, 0.0], [0.0, 0.0, 1.0]])
    T = np.kron(np.eye(2), R)
    kw, mw = _hermite(L, -1.0)
    Kl, Ml = np.zeros((6, 6)), np.zeros((6, 6))
    Kl[np.ix_([0, 3], [0, 3])] = s['E'] * s['A'] / L * _AXIAL
    Ml[np.ix_([0, 3], [0, 3])] = s['rho'] * s['A'] * L * _AXIAL_MASS
    Kl[np.ix_([1, 2, 4, 5], [1, 2, 4, 5])] = s['E'] * s['Iy'] * kw
    Ml[np.ix_([1, 2, 4, 5], [1, 2, 4, 5])] = s['rho'] * s['A'] * mw
    return T.T @ Kl @ T, T.T @ Ml @ T


def rigid_link_matrix(d: Sequence[float], planar: bool = False) -> np.ndarray:
    r"""
    Kinematics of a point rigidly attached to a node.

    A point at offset ``d`` from the master node moves with

    .. math:: u_s = u_m + \theta_m \times d = u_m - [d]_\times \theta_m,
              \qquad \theta_s = \theta_m

    Parameters
    ----------
    d : array_like, shape (3,)
        Offset of the point from the master node, m (``(dx, dz)`` accepted
        in planar mode).
    planar : bool
        Return the 3 x 3 x-z-ry block instead of the 6 x 6 matrix.

    Returns
    -------
    numpy.ndarray
        ``S`` with ``u_s = S @ u_m``: ``(6, 6)`` or, planar, ``(3, 3)``
        (``x_s = x_m + dz ry``, ``z_s = z_m - dx ry``).
    """
    d3 = _vec3(d)
    S = np.eye(6)
    S[:3, 3:] = -skew(d3)
    if planar:
        keep = [0, 2, 4]
        return S[np.ix_(keep, keep)]
    return S


def rigid_body_mass(mass: float, inertia, offset: Sequence[float] = (0.0, 0.0, 0.0),
                    planar: bool = False) -> np.ndarray:
    r"""
    Mass matrix, at a node, of a rigid body whose CoG is offset from the node.

    With the CoG at ``d`` from the node and :math:`S` from
    :func:`rigid_link_matrix`,

    .. math:: M_n = S^T \begin{bmatrix} m I_3 & 0 \\ 0 & I_G \end{bmatrix} S

    Parameters
    ----------
    mass : float
        Mass, kg.
    inertia : float or array_like
        Inertia tensor about the CoG in global axes, kg m^2: ``(3, 3)``, the
        diagonal ``(3,)``, or (planar only) the scalar ``Iyy``.
    offset : array_like
        CoG position relative to the node, m.
    planar : bool
        Return the 3 x 3 ``(x, z, ry)`` block.

    Returns
    -------
    numpy.ndarray
        ``(6, 6)`` or ``(3, 3)`` mass matrix, kg, kg m, kg m^2.

    Raises
    ------
    ModelError
        If the mass is negative or the inertia is not symmetric PSD.
    """
    IG = _inertia(inertia, planar)
    if not mass >= 0.0:
        raise ModelError(f'rigid body mass {mass!r} kg must be >= 0')
    MG = np.zeros((6, 6))
    MG[:3, :3] = mass * np.eye(3)
    MG[3:, 3:] = IG
    S = rigid_link_matrix(offset)
    Mn = S.T @ MG @ S
    if planar:
        keep = [0, 2, 4]
        return Mn[np.ix_(keep, keep)]
    return Mn


def _inertia(inertia, planar: bool) -> np.ndarray:
    a = np.asarray(inertia, dtype=float)
    if a.ndim == 0:
        if not planar:
            raise ModelError('a scalar inertia (Iyy) is only accepted in planar mode; '
                             'pass the 3x3 tensor or its diagonal')
        a = np.diag([0.0, float(a), 0.0])
    elif a.shape == (3,):
        a = np.diag(a)
    if a.shape != (3, 3):
        raise ModelError(f'inertia must be a symmetric 3x3 tensor (kg m^2), got {a.tolist()}')
    check_psd(a, 'inertia', rtol=1e-12,
              hint=f' of {a.tolist()}: an inertia tensor (kg m^2) must be positive semi-definite')
    return a


def _section(section: dict, keys: tuple[str, ...]) -> dict:
    missing = [k for k in keys if k not in section]
    if missing:
        raise ModelError(f'beam section {section!r} lacks {missing} (SI: E, G in Pa, rho '
                         f'kg/m^3, A m^2, Iy, Iz, J m^4)')
    out = {k: float(section[k]) for k in keys}
    bad = [k for k in keys if not out[k] > 0.0]
    if bad:
        raise ModelError(f'beam section values {[(k, out[k]) for k in bad]} must be > 0')
    return out


def _vec3(d: Sequence[float]) -> np.ndarray:
    a = np.asarray(d, dtype=float).ravel()
    if a.shape == (2,):
        return np.array([a[0], 0.0, a[1]])
    if a.shape != (3,):
        raise ModelError(f'offset {list(a)} must have 3 components (x, y, z) or 2 (x, z)')
    return a


def _xz(x: Sequence[float]) -> np.ndarray:
    a = np.asarray(x, dtype=float).ravel()
    if a.shape == (3,):
        return a[[0, 2]]
    if a.shape != (2,):
        raise ModelError(f'planar node coordinate {list(a)} must be (x, z) or (x, y, z)')
    return a
