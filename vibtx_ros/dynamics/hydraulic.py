# SPDX-License-Identifier: Apache-2.0
r"""
Locked hydraulic cylinders as axial springs (the lift cylinders of a linkage).

A lift cylinder held by a closed valve is an oil column. Pushing the piston in
by :math:`x` squeezes the oil on the loaded side by :math:`A x`. The pressure
then rises by :math:`\Delta p = \beta_{eff} A x / V`, so the column is a spring
(HAWE fluid lexicon, "hydraulic spring constant"):

.. math::

    k_{oil} = \frac{A^2 \beta_{eff}}{V},\qquad
    \frac{V}{\beta_{eff}} = \frac{V_c + V_d}{\beta_{oil}} + \frac{V_h}{\beta_h},\qquad
    \frac{1}{\beta_h} = \frac{1}{\beta_{oil}} + \frac{1}{\beta_{wall}}

Here :math:`A` is the loaded-side area: the bore for a pushing cylinder
(``loaded_side: piston``), the annulus :math:`\pi (D^2 - d^2)/4` for a
pulling one (``rod``). :math:`V_c` is the loaded chamber in the modelled pose
(extension :math:`e` = pin-to-pin length from the linkage geometry minus
``closed_length``; chamber length :math:`e` on the piston side,
``stroke`` :math:`- e` on the rod side). :math:`V_d` is the dead volume
(ports, valve block, steel pipe), all at the oil's modulus
:math:`\beta_{oil}` (entrained air included). :math:`V_h` is the cylinder's
share of the hose volume: a hose of ``length`` and ``bore`` feeding
``shared_by`` cylinders, whose wall adds the compliance
:math:`1/\beta_{wall}`. :math:`\beta_{eff}` therefore follows from the
volumes; it is not a free parameter. In series with the rod and barrel steel
(optional ``steel`` block):
:math:`k = (1/k_{oil} + L_r/(E A_r) + L_b/(E A_b))^{-1}`.

Damping: a loss factor :math:`\eta` (hysteresis of the hose wall, flow
losses) makes the element force :math:`k (1 + i\eta) x`. How it enters the
linkage's damping scheme (:mod:`vibtx_ros.dynamics.models.building_blocks`):

* ``model: modal`` (the default): modal strain energy. Every fixed-interface
  mode :math:`r` gets
  :math:`\zeta_r = \zeta + \sum_e \tfrac{\eta_e}{2}\, \phi_r^T K_e \phi_r / \omega_r^2`
  (:math:`\phi_r` mass-normalised). A mode whose strain energy is all in the
  cylinders has :math:`\zeta + \eta/2`; a mode that leaves them unstrained
  keeps :math:`\zeta`.
* ``model: stiffness`` (:math:`C = \beta K`, ratio :math:`\zeta` at
  :math:`f_{ref}`): a dashpot :math:`c = (\eta - 2\zeta) k / (2\pi f_{ref})`
  along the axis. The element loss factor, :math:`2\zeta` from
  :math:`\beta K` plus the dashpot, is then :math:`\eta` at :math:`f_{ref}`
  (nothing is added if :math:`\eta \le 2\zeta`).

The cylinder's own mass is lumped at its two ends (``mass_ends``). Its
bending and its lateral modes (well above 100 Hz) are not modelled: with pins
or balls at both ends it is a two-force member. SI units: m, m^2, m^3, Pa,
N/m, kg.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np

from vibtx_ros.dynamics.assembly import FEModel
from vibtx_ros.dynamics.system import constraint_rows
from vibtx_ros.dynamics.models.schema import Choice, Number, Struct, Vector
from vibtx_ros.dynamics.system import Substructure
from vibtx_ros.errors import ConfigError, ModelError

__all__ = ['CYLINDER_SCHEMA', 'LIFT_MODEL', 'OPTIONAL_CYLINDER', 'Cylinder', 'CylinderElement',
           'add_cylinder', 'cylinder', 'hydraulic_block', 'loss_stiffness', 'place_cylinder']

#: Config block of a locked hydraulic cylinder (see the module docstring).
CYLINDER_SCHEMA = Struct({
    'bore': Number('m', gt=0.0),
    'rod': Number('m', gt=0.0),
    'loaded_side': Choice(('piston', 'rod')),
    'stroke': Number('m', gt=0.0),
    'closed_length': Number('m', gt=0.0),
    'dead_volume': Number('m^3', ge=0.0, default=0.0),
    'hose': Struct({'length': Number('m', ge=0.0), 'bore': Number('m', gt=0.0),
                    'shared_by': Number('', ge=1, integer=True, default=1)}),
    'oil_bulk_modulus': Number('Pa', gt=0.0),
    'hose_wall_modulus': Number('Pa', gt=0.0),
    'loss_factor': Number('', ge=0.0, le=2.0),
    'steel': Struct({'rod_length': Number('m', gt=0.0), 'barrel_length': Number('m', gt=0.0),
                     'barrel_wall': Number('m', gt=0.0)}, default=None),
    'mass_ends': Vector(2, 'kg', ge=0.0, default=(0.0, 0.0)),
})
#: The same block, absent unless the lift model is hydraulic.
OPTIONAL_CYLINDER = replace(CYLINDER_SCHEMA, default=None)
#: The config switch of a linkage's lift: ``steel`` members (the paper's FE model) or
#: ``hydraulic`` oil columns.
LIFT_MODEL = Choice(('steel', 'hydraulic'), default='steel')


def hydraulic_block(member: Mapping, where: str) -> Mapping | None:
    """
    Return a member's ``hydraulic`` block if its ``model`` is ``hydraulic``, else None.

    Raises
    ------
    ConfigError
        If ``model: hydraulic`` has no ``hydraulic`` block.
    """
    if member['model'] != 'hydraulic':
        return None
    if member['hydraulic'] is None:
        raise ConfigError(f'{where}.hydraulic: missing (needed by model: hydraulic)')
    return member['hydraulic']


@dataclass(frozen=True)
class Cylinder:
    """
    A locked hydraulic cylinder in one pose.

    Attributes
    ----------
    bore, rod : float
        Piston and rod diameters, m.
    loaded_side : str
        ``'piston'`` (the cylinder pushes the load) or ``'rod'`` (it pulls).
    stroke, closed_length, pin_length : float
        Stroke, pin-to-pin length fully retracted and in the modelled pose, m.
    dead_volume : float
        Oil volume outside the chamber and hoses, m^3.
    hose_length, hose_bore : float
        Hose feeding the loaded side, m.
    hose_shared_by : int
        Cylinders fed by that hose (each gets its share of the volume).
    oil_bulk_modulus, hose_wall_modulus : float
        Oil (with entrained air) and hose-wall volume moduli, Pa.
    loss_factor : float
        Loss factor of the oil column, dimensionless.
    steel_compliance : float
        Compliance of the rod and barrel in series, m/N (0: not modelled).
    """

    bore: float
    rod: float
    loaded_side: str
    stroke: float
    closed_length: float
    pin_length: float
    dead_volume: float
    hose_length: float
    hose_bore: float
    hose_shared_by: int
    oil_bulk_modulus: float
    hose_wall_modulus: float
    loss_factor: float
    steel_compliance: float = 0.0

    @property
    def area(self) -> float:
        """Loaded-side area, m^2 (bore, or annulus when the rod side is loaded)."""
        full = np.pi * self.bore ** 2 / 4
        return full - np.pi * self.rod ** 2 / 4 if self.loaded_side == 'rod' else full

    @property
    def extension(self) -> float:
        """Extension from fully retracted in the modelled pose, m."""
        return self.pin_length - self.closed_length

    @property
    def chamber_volume(self) -> float:
        """Oil in the loaded chamber, m^3."""
        length = self.extension if self.loaded_side == 'piston' else self.stroke - self.extension
        return self.area * length

    @property
    def hose_volume(self) -> float:
        """Share of the hose volume that feeds this cylinder, m^3."""
        return np.pi * self.hose_bore ** 2 / 4 * self.hose_length / self.hose_shared_by

    @property
    def volume(self) -> float:
        """Oil on the loaded side: chamber, dead volume and hose share, m^3."""
        return self.chamber_volume + self.dead_volume + self.hose_volume

    @property
    def bulk_modulus(self) -> float:
        """Effective bulk modulus of all the loaded-side oil, Pa (``beta_eff``)."""
        hose = 1.0 / self.oil_bulk_modulus + 1.0 / self.hose_wall_modulus
        compliance = (self.chamber_volume + self.dead_volume) / self.oil_bulk_modulus \
            + self.hose_volume * hose
        return self.volume / compliance

    @property
    def oil_stiffness(self) -> float:
        """Oil-column stiffness ``A^2 beta_eff / V``, N/m."""
        return self.area ** 2 * self.bulk_modulus / self.volume

    @property
    def stiffness(self) -> float:
        """Axial stiffness, the oil column in series with the steel, N/m."""
        return 1.0 / (1.0 / self.oil_stiffness + self.steel_compliance)


def cylinder(block: Mapping, pin_length: float, material: Mapping | None = None,
             where: str = 'hydraulic') -> Cylinder:
    """
    Build a :class:`Cylinder` from a validated :data:`CYLINDER_SCHEMA` block.

    Parameters
    ----------
    block : mapping
        Validated config block.
    pin_length : float
        Pin-to-pin length in the modelled pose (from the linkage geometry), m.
    material : mapping, optional
        ``E`` (Pa) of the rod and barrel; needed only with a ``steel`` block.
    where : str
        Key path for error messages.

    Returns
    -------
    Cylinder
        The cylinder in that pose.

    Raises
    ------
    ConfigError
        If the rod is not thinner than the bore, the pose is outside the
        stroke, the loaded chamber is empty or a steel block lacks a material.
    """
    if not block['rod'] < block['bore']:
        raise ConfigError(f'{where}.rod: {block["rod"]!r} m must be smaller than the bore '
                          f'{block["bore"]!r} m')
    ext = pin_length - block['closed_length']
    if not 0.0 <= ext <= block['stroke']:
        raise ConfigError(f'{where}.closed_length: the linkage geometry puts the pins '
                          f'{pin_length:.4f} m apart, an extension of {ext:.4f} m outside the '
                          f'stroke 0..{block["stroke"]!r} m; fix closed_length or stroke')
    steel = 0.0
    if block['steel'] is not None:
        if material is None:
            raise ConfigError(f'{where}.steel: needs the linkage material (E)')
        s, E = block['steel'], material['E']
        wall = s['barrel_wall']
        barrel = np.pi * ((block['bore'] + 2 * wall) ** 2 - block['bore'] ** 2) / 4
        steel = s['rod_length'] / (E * np.pi * block['rod'] ** 2 / 4) \
            + s['barrel_length'] / (E * barrel)
    hose = block['hose']
    cyl = Cylinder(bore=block['bore'], rod=block['rod'], loaded_side=block['loaded_side'],
                   stroke=block['stroke'], closed_length=block['closed_length'],
                   pin_length=float(pin_length), dead_volume=block['dead_volume'],
                   hose_length=hose['length'], hose_bore=hose['bore'],
                   hose_shared_by=hose['shared_by'],
                   oil_bulk_modulus=block['oil_bulk_modulus'],
                   hose_wall_modulus=block['hose_wall_modulus'],
                   loss_factor=block['loss_factor'], steel_compliance=steel)
    if not cyl.volume > 0.0:
        raise ConfigError(f'{where}: no oil on the loaded side in this pose (chamber, dead '
                          f'volume and hose are all empty)')
    return cyl


@dataclass(frozen=True)
class CylinderElement:
    """A cylinder placed in an FE model: end nodes, axial stiffness (N/m) and loss factor."""

    a: str
    b: str
    stiffness: float
    loss_factor: float


def add_cylinder(fe: FEModel, a: str, b: str, cyl: Cylinder, mass_ends: Sequence[float],
                 damping: Mapping | None = None) -> CylinderElement:
    """
    Add a locked cylinder between nodes ``a`` and ``b`` of an FE model.

    Parameters
    ----------
    fe : FEModel
        Model being built.
    a, b : str
        End nodes (barrel eye, rod eye): their translations join through the
        axial spring.
    cyl : Cylinder
        The cylinder in the modelled pose.
    mass_ends : (float, float)
        Mass lumped at ``a`` and at ``b``, kg.
    damping : mapping, optional
        The linkage's damping block. With ``model: stiffness`` the dashpot of
        the module docstring is added here; ``model: modal`` uses
        :func:`loss_stiffness` after the build.

    Returns
    -------
    CylinderElement
        What :func:`loss_stiffness` needs.
    """
    c = 0.0
    if damping is not None and damping['model'] == 'stiffness':
        w_ref = 2 * np.pi * damping['f_ref_hz']
        c = max(0.0, cyl.loss_factor - 2 * damping['zeta']) * cyl.stiffness / w_ref
    fe.add_axial_spring(a, b, cyl.stiffness, c)
    for node, m in zip((a, b), mass_ends, strict=True):
        if m > 0.0:
            fe.add_rigid_body(node, m, (0.0, 0.0, 0.0))
    return CylinderElement(a, b, cyl.stiffness, cyl.loss_factor)


def place_cylinder(fe: FEModel, a: str, b: str, block: Mapping, material: Mapping,
                   damping: Mapping, where: str) -> tuple[Cylinder, CylinderElement]:
    """
    Build a config block's cylinder in the pose of nodes ``a``, ``b`` and add it to ``fe``.

    Returns
    -------
    cylinder : Cylinder
        The cylinder, its pin-to-pin length that of the two nodes.
    element : CylinderElement
        What :func:`loss_stiffness` needs.
    """
    pin = float(np.linalg.norm(np.subtract(fe.nodes[b], fe.nodes[a])))
    cyl = cylinder(block, pin, material, where)
    return cyl, add_cylinder(fe, a, b, cyl, block['mass_ends'], damping)


def loss_stiffness(sub: Substructure, elements: Sequence[CylinderElement]
                   ) -> list[tuple[np.ndarray, float]]:
    r"""
    Stiffness matrix of each cylinder in the DoFs of a built substructure.

    With :math:`g = d^T (t_b - t_a)`, where :math:`t_a, t_b` are the rows
    giving the end translations from the substructure DoFs (dependent ends
    included), the element stiffness is :math:`K_e = k\, g^T g`.

    Parameters
    ----------
    sub : Substructure
        The built (unreduced) model holding the cylinders.
    elements : sequence of CylinderElement
        As returned by :func:`add_cylinder`.

    Returns
    -------
    list of (numpy.ndarray, float)
        ``(K_e, loss_factor)`` per cylinder, ``K_e`` dense ``(n, n)``, for
        :func:`~vibtx_ros.dynamics.models.building_blocks.modal_damping`.

    Raises
    ------
    ModelError
        If an end node is not in the model.
    """
    names, T = constraint_rows(sub)
    pos = {nm: i for i, nm in enumerate(names)}
    nodes = sub.meta['nodes']
    out = []
    for e in elements:
        d = np.asarray(nodes[e.b], dtype=float) - np.asarray(nodes[e.a], dtype=float)
        d /= np.linalg.norm(d)
        g = np.zeros(sub.n)
        for node, sign in ((e.b, 1.0), (e.a, -1.0)):
            for comp, dc in zip(('x', 'y', 'z'), d, strict=True):
                key = f'{sub.name}.{node}.{comp}'
                if key not in pos:
                    if abs(dc) > 0.0 and not sub.meta.get('planar'):
                        raise ModelError(f'cylinder end DoF {key!r} is not in {sub.name!r}')
                    continue
                g += sign * dc * T[pos[key]].toarray().ravel()
        out.append((e.stiffness * np.outer(g, g), e.loss_factor))
    return out
