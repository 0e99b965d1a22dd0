# SPDX-License-Identifier: Apache-2.0
r"""
Front three-point linkage with a rigid mounted machine (paper §3.3, Fig. 3).

Members (3D Euler-Bernoulli beams): two lower links (paper component 1),
the top link (2) and two lift cylinders (3); the front-mounted machine (4,
a front weight or mower) is a rigid body at its CoG ``Q``. Tractor-side
points, rigid slaves of the coupling node ``A``:

====  ===========================================  ==================================
node  point                                        joint of the member
====  ===========================================  ==================================
A1    top-link pin                                 pin (axial spin kept)
A2/3  left/right lower-link pivots                 pin about y only (cross-shaft)
A4/5  left/right lift-cylinder anchors             pin (spin kept)
====  ===========================================  ==================================

The far ends are ball joints (lower links on the machine's lower hitch pins
``HL, HR``, the top link on ``HU``, the cylinders on nodes of the lower
links). A front linkage has no stabilisers: its lower links sit on a
cross-shaft and are laterally stiff, hence the y-only pivot. The lift
cylinders are either steel members like the others (``lift_cylinder.model:
steel``, as in the paper's FE model) or locked oil columns
(``model: hydraulic``): an axial spring :math:`A^2 \beta_{eff} / V` from the
anchor to the lower link with the cylinder's mass at its ends
(:mod:`vibtx_ros.dynamics.hydraulic`). Each cylinder's column is taken as
closed on its own (both cylinders share the feed hose's volume for bounce,
but no oil flows from one to the other when the implement rolls: a
load-holding valve at each cylinder, or the fluid inertia of the tee at
these frequencies). ``joints: rigid`` welds all joints instead (the
hydraulic cylinders stay springs).

Local frame: x forward, y left, z up, origin on the ground directly below
``A``, which sits at the frame CoG height (see
:mod:`vibtx_ros.dynamics.models.rear_linkage` for why). ``A.x, A.y, A.rx,
A.rz`` are held (planar tractor), ``A.z, A.ry`` couple to ``tractor.A.z,
tractor.A.ry``. ``C`` (centre of the lower hitch pin line, the machine's
connection point) and the hitch points are rigid slaves of ``Q``.
Boundary DoFs: ``A.z, A.ry`` and the six of ``Q``.
"""

from __future__ import annotations

import numpy as np

from vibtx_ros.dynamics import hydraulic
from vibtx_ros.dynamics.assembly import COMPONENTS
from vibtx_ros.dynamics.models.building_blocks import (
    FRACTION,
    SECTION_SCHEMA,
    add_implement,
    implement_on_pins,
    add_member,
    apply_damping,
    finish_model,
    hitch_points,
    linkage_schema,
    material,
    member_sections,
    mirror,
    start_model,
)
from vibtx_ros.dynamics.models.schema import Vector
from vibtx_ros.dynamics.system import Substructure

__all__ = ['PIVOTS', 'SCHEMA', 'build_front_linkage', 'front_geometry']

#: Config keys of a ``type: front_linkage`` substructure and their checks.
SCHEMA = linkage_schema({
    'lift_cylinder': {'at': FRACTION, 'anchor': Vector(3, 'm'), 'section': SECTION_SCHEMA,
                      'model': hydraulic.LIFT_MODEL, 'hydraulic': hydraulic.OPTIONAL_CYLINDER},
}, cog='cog_ahead_of_hitch')

#: Tractor-side points and what they are.
PIVOTS = {
    'A1': 'top-link pin', 'A2': 'left lower-link pivot', 'A3': 'right lower-link pivot',
    'A4': 'left lift-cylinder anchor', 'A5': 'right lift-cylinder anchor',
}


def front_geometry(p: dict, ctx: dict, where: str = 'front_linkage') -> dict[str, np.ndarray]:
    """
    Node coordinates of the front linkage, m, local frame (module docstring).

    Returns
    -------
    dict
        Point name -> ``(x, y, z)``: ``A, A1..A5, HL, HR, HU, C, Q`` and the
        cylinder attachment points ``LCl, LCr`` on the lower links.

    Raises
    ------
    ConfigError
        If a link is too short for the points it must join, or the category
        is unknown.
    """
    piv, ball, hu, a1 = hitch_points(p, ctx, where, ahead=True)
    lc = piv + p['lift_cylinder']['at'] * (ball - piv)
    a4 = np.asarray(p['lift_cylinder']['anchor'], dtype=float)
    imp = p['implement']
    return {
        'A': np.array([0.0, 0.0, ctx['tractor_geometry']['cog_height']]),
        'A1': a1, 'A2': piv, 'A3': mirror(piv), 'A4': a4, 'A5': mirror(a4),
        'HL': ball, 'HR': mirror(ball), 'HU': hu,
        'C': np.array([ball[0], 0.0, ball[2]]),
        'Q': np.array([ball[0] + imp['cog_ahead_of_hitch'], 0.0, imp['cog_height']]),
        'LCl': lc, 'LCr': mirror(lc),
    }


def build_front_linkage(p: dict, ctx: dict, *, name: str = 'front_machine',
                        variant: str = 'coupled', where: str = 'front_linkage') -> Substructure:
    """
    Build the full (unreduced) FE model of the front linkage and machine.

    Parameters
    ----------
    p : dict
        Validated :data:`SCHEMA` values (``config/front_mounted.yaml``).
    ctx : dict
        ``materials``, ``hitch_categories``, ``tractor_geometry`` blocks.
    name : str
        Substructure name (DoF prefix).
    variant : str
        ``'coupled'`` (``hold`` applied) or ``'unheld'`` (all six DoFs of
        ``A`` kept: block them to get the reactions of Fig. 7).
    where : str
        Key path for error messages.

    Returns
    -------
    Substructure
        Sparse M, C, K with ``constraint``, ``boundary``, ``meta['points']`` and,
        with hydraulic cylinders, ``meta['cylinders']``
        (:class:`~vibtx_ros.dynamics.hydraulic.Cylinder` by member label).
    """
    mat = material(p, ctx, where)
    g = front_geometry(p, ctx, where)
    fe = start_model(g, variant)
    add_implement(fe, p['implement'], 'Q', ('C', 'HL', 'HR', 'HU'))
    for k in PIVOTS:
        fe.add_rigid_link('A', k)
    pinned = p['joints'] == 'pinned'
    j_trac, j_far, j_piv = ('pin', 'ball', 'pin_y') if pinned else ('rigid',) * 3
    h = p['max_element_length']
    sec = member_sections(p, mat, ('lower_link', 'top_link', 'lift_cylinder'), where)
    hyd = hydraulic.hydraulic_block(p['lift_cylinder'], f'{where}.lift_cylinder')
    elements, cylinders = [], {}
    for side, piv, hitch, lc, anchor in (('l', 'A2', 'HL', 'LCl', 'A4'),
                                         ('r', 'A3', 'HR', 'LCr', 'A5')):
        add_member(fe, piv, lc, sec['lower_link'], h, (j_piv, 'rigid'), f'LL{side}1')
        add_member(fe, lc, hitch, sec['lower_link'], h, ('rigid', j_far), f'LL{side}2')
        if hyd is None:
            add_member(fe, anchor, lc, sec['lift_cylinder'], h, (j_trac, j_far), f'CY{side}')
            continue
        cylinders[f'CY{side}'], el = hydraulic.place_cylinder(
            fe, anchor, lc, hyd, mat, p['damping'], f'{where}.lift_cylinder.hydraulic')
        elements.append(el)
    add_member(fe, 'A1', 'HU', sec['top_link'], h, (j_trac, j_far), 'TL')
    sub, kept = finish_model(fe, p, g, name=name, variant=variant, node='A',
                             kind='front_linkage', where=where)
    boundary = [f'{name}.A.{c}' for c in kept] + [f'{name}.Q.{c}' for c in COMPONENTS]
    sub.meta.update({'pivots': dict(PIVOTS), 'cog_node': 'Q', 'connection_node': 'C',
                     'cylinders': cylinders})
    sub = sub.replace(boundary=tuple(boundary))
    sub = apply_damping(sub, p['damping'], [f'{name}.A.{c}' for c in kept],
                        hydraulic.loss_stiffness(sub, elements))
    return implement_on_pins(sub, p['implement'], 'Q')
