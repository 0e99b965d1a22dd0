# SPDX-License-Identifier: Apache-2.0
"""
Substructure models built from config: tractor, three-point linkages, trailed machine.

Conventions (documented once, followed by every model here)
-----------------------------------------------------------
* Axes: x forward, y left, z up, right-handed. Rotations ``rx, ry, rz`` are
  about +x, +y, +z. ``ry`` positive is nose-down pitch, so a point at signed
  longitudinal position ``x`` (m, forward positive, from the reference point)
  moves vertically by ``dz = -x * ry`` and a point at height ``h`` above it
  moves horizontally by ``dx = h * ry``.
* Tractor frame: ``tractor.z2`` is the vertical displacement of the frame CoG
  and ``tractor.th2`` its pitch in the sense above, so any point of the rigid
  frame moves by ``z(x) = z2 - x * th2``, with ``x`` measured from the frame
  CoG. The coupling points ``P`` (rear linkage / hitch) and ``A`` (front
  linkage) are such points: ``tractor.P.z = z2 - x_P * th2``,
  ``tractor.P.ry = th2``.
* Paper symbols are used as in the paper (§3.1, §4): ``m1`` seat with
  operator, ``m2, I2`` tractor frame, ``m3`` front axle, ``k1, c1`` seat
  suspension, ``k2, c2`` rear tyres, ``k3, c3`` front-axle suspension,
  ``k4, c4`` front tyres, ``k5, c5`` trailer wheels. Distances are given as
  explicit signed positions ``x_seat, x_front_axle, x_rear_axle, x_A, x_P``
  from the frame CoG rather than the paper's unsigned ``l1, l2, l3, a, b``
  (see :mod:`vibtx_ros.dynamics.models.tractor` for how they were resolved).
* DoF names: ``'<substructure>.<dof>'`` for lumped models (``'tractor.z1'``),
  ``'<substructure>.<node>.<x|y|z|rx|ry|rz>'`` for finite-element nodes
  (``'rear_machine.O.z'``), ``'<substructure>.eta<k>'`` for Craig-Bampton
  modal coordinates.
* Dependent DoFs: points that move rigidly with independent DoFs (the
  tractor's ``P`` and ``A``, the implement's connection point ``E``) are not
  matrix DoFs; every model has a ``constraint`` (``dofs``, ``T``) with
  ``u_all = T @ u`` so that couplings, loads and responses can name them.
* Units: SI throughout (m, rad, kg, kg m^2, N, N m, N/m, N s/m, Pa, Hz).
"""

__all__: list[str] = []
