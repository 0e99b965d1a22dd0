# SPDX-License-Identifier: Apache-2.0
"""
Rear three-point linkage with a rigid mounted implement (paper §3.2, Fig. 2).

Members (3D Euler-Bernoulli beams, :class:`~vibtx_ros.dynamics.assembly.FEModel`):
two lower links (paper component 1), the top link (2), two lift rods (3) and
two stabilisers/struts (5); the implement (4) is a rigid body at its CoG
``O``. The linkage meets the tractor frame at seven points, numbered so that
the paper's Fig. 6 selection ``P1, P2, P4, P6`` is one of each kind (the
others are the mirror images):

====  ==============================================  ======================
node  point                                           joint of the member
====  ==============================================  ======================
P1    top-link pin on the tractor                     pin (axial spin kept)
P2/3  left/right lower-link pivots                    pin (spin kept)
P4/5  left/right lift-arm ends (top of lift rods)     pin (spin kept)
P6/7  left/right stabiliser anchors                   pin (spin kept)
====  ==============================================  ======================

The far ends are ball joints: lower links on the implement's lower hitch
pins ``HL, HR``, the top link on the upper pin ``HU``, lift rods and
stabilisers on nodes of the lower links. With ``joints: pinned`` the linkage
is the mechanism it is in reality, locked by the lift rods (lower links in
the vertical plane), the top link (implement pitch) and the stabilisers
(sway); keeping the axial rotation at one end of each member removes the
free spin a ball at both ends would leave. ``joints: rigid`` welds every
joint instead (stiffer; for comparison).

The lift (``lift_arm.model``): with ``steel`` the lift-arm ends ``P4, P5``
are points of the rigid frame, as in the paper's FE model (a locked lift as
stiff as the steel). With ``hydraulic`` they belong to one rigid body: the
rockshaft and both lift arms, node ``RS``, which turns about the rockshaft
axis (``ry`` at ``R``, a point of the frame). Two external lift cylinders,
from anchors ``CAl, CAr`` on the axle housing to ``CBl, CBr`` on the arms,
hold it as locked oil columns (:mod:`vibtx_ros.dynamics.hydraulic`). The
oil then sets the stiffness of the implement's bounce. The rockshaft couples
the two arms, so the implement's roll stays on the steel, as on a tractor.
The arms' and rockshaft's inertia about the axis is ``lift_arm.inertia``.
The ``pivots`` variant blocks ``P4, P5`` and has no lift hydraulics.

Local frame: x forward, y left, z up, origin on the ground directly below
the coupling node ``P``, which sits at the tractor frame's CoG height so that
holding ``P.x`` is exactly the no-surge assumption of the planar tractor
model. ``P1..P7`` are rigid slaves of ``P`` (the frame is rigid): pitching
the frame by ``ry`` moves a pivot at height ``h`` above ``P`` by
``dx = h ry`` and one at ``x`` by ``dz = -x ry``. The tractor model is
planar (no surge, sway, roll or yaw), so ``P.x, P.y, P.rx, P.rz`` are held
(grounded, config ``hold``) and ``P.z, P.ry`` couple to ``tractor.P.z,
tractor.P.ry``. ``E`` (centre of the lower hitch pin line, the implement's
connection point) and the hitch points are rigid slaves of ``O``: their DoFs
are exact functions of ``O``'s and are kept as dependent DoFs
(the substructure's ``constraint``) rather than as separate, linearly dependent,
boundary DoFs. Boundary (Craig-Bampton) DoFs: ``P.z, P.ry`` and the six of
``O``.
"""

from __future__ import annotations

import numpy as np

from vibtx_ros.dynamics import hydraulic
from vibtx_ros.dynamics.assembly import COMPONENTS
from vibtx_ros.dynamics.models.building_blocks import (
    FRACTION,
    LENGTH,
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
from vibtx_ros.dynamics.models.schema import Number, Struct, Vector
from vibtx_ros.dynamics.system import Substructure
from vibtx_ros.errors import ConfigError

__all__ = ['PIVOTS', 'SCHEMA', 'build_rear_linkage', 'rear_geometry']

_STEEL_LIFT = {'model': 'steel', 'rockshaft': None, 'inertia': None, 'cylinder': None,
               'hydraulic': None}
_HYDRAULIC_KEYS = ('rockshaft', 'inertia', 'cylinder')

#: Config keys of a ``type: rear_linkage`` substructure and their checks.
SCHEMA = linkage_schema({
    'lift_rod': {'at': FRACTION, 'length': LENGTH, 'section': SECTION_SCHEMA},
    'stabiliser': {'at': FRACTION, 'anchor': Vector(3, 'm'), 'section': SECTION_SCHEMA},
    'lift_arm': Struct({
        'model': hydraulic.LIFT_MODEL,
        'rockshaft': Vector(2, 'm', default=None),
        'inertia': Number('kg m^2', gt=0.0, default=None),
        'cylinder': Struct({'anchor': Vector(3, 'm'), 'at': FRACTION}, default=None),
        'hydraulic': hydraulic.OPTIONAL_CYLINDER,
    }, default=_STEEL_LIFT),
}, cog='cog_behind_hitch')

#: Tractor-side points and what they are.
PIVOTS = {
    'P1': 'top-link pin', 'P2': 'left lower-link pivot', 'P3': 'right lower-link pivot',
    'P4': 'left lift-arm end', 'P5': 'right lift-arm end',
    'P6': 'left stabiliser anchor', 'P7': 'right stabiliser anchor',
}


def rear_geometry(p: dict, ctx: dict, where: str = 'rear_linkage') -> dict[str, np.ndarray]:
    """
    Node coordinates of the rear linkage, m, local frame (see module docstring).

    Parameters
    ----------
    p : dict
        Validated :data:`SCHEMA` values.
    ctx : dict
        ``hitch_categories`` (``ball_centres``, ``mast_height``, m) and
        ``tractor_geometry`` (``cog_height``, m).
    where : str
        Key path for error messages.

    Returns
    -------
    dict
        Point name -> ``(x, y, z)``: ``P, P1..P7, HL, HR, HU, E, O`` and the
        lower-link attachment points ``LRl, LRr`` (lift rods), ``LSl, LSr``
        (stabilisers); with a hydraulic lift also the rockshaft axis point
        ``R`` and the cylinder eyes ``CAl, CAr`` (frame), ``CBl, CBr`` (arms).

    Raises
    ------
    ConfigError
        If a link is too short for the points it must join.
    """
    piv, ball, hu, p1 = hitch_points(p, ctx, where, ahead=False)
    if abs(p['lift_rod']['at'] - p['stabiliser']['at']) < 1e-3:
        raise ConfigError(f'{where}.stabiliser.at: {p["stabiliser"]["at"]!r} must differ from '
                          f'lift_rod.at (two members on one lower-link node)')
    lr = piv + p['lift_rod']['at'] * (ball - piv)
    p4 = lr + np.array([0.0, 0.0, p['lift_rod']['length']])
    ls = piv + p['stabiliser']['at'] * (ball - piv)
    p6 = np.asarray(p['stabiliser']['anchor'], dtype=float)
    imp = p['implement']
    g = {
        'P': np.array([0.0, 0.0, ctx['tractor_geometry']['cog_height']]),
        'P1': p1, 'P2': piv, 'P3': mirror(piv), 'P4': p4, 'P5': mirror(p4),
        'P6': p6, 'P7': mirror(p6),
        'HL': ball, 'HR': mirror(ball), 'HU': hu,
        'E': np.array([ball[0], 0.0, ball[2]]),
        'O': np.array([ball[0] - imp['cog_behind_hitch'], 0.0, imp['cog_height']]),
        'LRl': lr, 'LRr': mirror(lr), 'LSl': ls, 'LSr': mirror(ls),
    }
    arm = p['lift_arm']
    if arm['model'] == 'hydraulic':
        missing = [k for k in _HYDRAULIC_KEYS if arm[k] is None]
        if missing:
            raise ConfigError(f'{where}.lift_arm: model: hydraulic needs {missing}')
        r = np.array([arm['rockshaft'][0], 0.0, arm['rockshaft'][1]])
        ca = np.asarray(arm['cylinder']['anchor'], dtype=float)
        cb = r + arm['cylinder']['at'] * (p4 - r)
        cb[1] = ca[1]
        g.update({'R': r, 'CAl': ca, 'CAr': mirror(ca), 'CBl': cb, 'CBr': mirror(cb)})
    return g


def build_rear_linkage(p: dict, ctx: dict, *, name: str = 'rear_machine',
                       variant: str = 'coupled', where: str = 'rear_linkage') -> Substructure:
    """
    Build the full (unreduced) FE model of the rear linkage and implement.

    Parameters
    ----------
    p : dict
        Validated :data:`SCHEMA` values (``config/rear_mounted.yaml``).
    ctx : dict
        ``materials``, ``hitch_categories``, ``tractor_geometry`` blocks.
    name : str
        Substructure name (DoF prefix).
    variant : str
        ``'coupled'``: ``P1..P7`` are rigid slaves of ``P`` and ``hold`` is
        applied (the model to couple); ``'unheld'``: the same without
        ``hold`` (all six DoFs of ``P``); ``'pivots'``: no ``P``, the pivots
        are independent nodes (block them to get the reactions of Fig. 6).
    where : str
        Key path for error messages.

    Returns
    -------
    Substructure
        Sparse M, C, K; ``constraint`` names every node DoF including
        dependent ones (``E``, hitch points, pivots), ``boundary`` the
        Craig-Bampton boundary DoFs, ``meta['points']`` the geometry and,
        with a hydraulic lift, ``meta['cylinders']``
        (:class:`~vibtx_ros.dynamics.hydraulic.Cylinder` by label).
    """
    mat = material(p, ctx, where)
    g = rear_geometry(p, ctx, where)
    hyd = hydraulic.hydraulic_block(p['lift_arm'], f'{where}.lift_arm')
    lift = hyd is not None and variant != 'pivots'
    skip = ('P', 'R', 'CAl', 'CAr', 'CBl', 'CBr') if variant == 'pivots' else ()
    fe = start_model(g, variant, ('coupled', 'unheld', 'pivots'), skip=skip)
    add_implement(fe, p['implement'], 'O', ('E', 'HL', 'HR', 'HU'))
    elements, cylinders = [], {}
    if lift:
        # rockshaft + lift arms: one body turning about the rockshaft axis (y at R)
        fe.add_rigid_link('P', 'R')
        fe.add_hinge('R', release=('ry',), name='RS')
        fe.add_rigid_body('RS', 0.0, (0.0, p['lift_arm']['inertia'], 0.0))
        for k in ('P4', 'P5', 'CBl', 'CBr'):
            fe.add_rigid_link('RS', k)
        for k in ('CAl', 'CAr'):
            fe.add_rigid_link('P', k)
        for side in ('l', 'r'):
            cylinders[f'CY{side}'], el = hydraulic.place_cylinder(
                fe, f'CA{side}', f'CB{side}', hyd, mat, p['damping'],
                f'{where}.lift_arm.hydraulic')
            elements.append(el)
    if variant != 'pivots':
        for k in PIVOTS:
            if not (lift and k in ('P4', 'P5')):
                fe.add_rigid_link('P', k)
    pinned = p['joints'] == 'pinned'
    j_trac = 'pin' if pinned else 'rigid'
    j_far = 'ball' if pinned else 'rigid'
    h = p['max_element_length']
    sec = member_sections(p, mat, ('lower_link', 'top_link', 'lift_rod', 'stabiliser'), where)
    for side, piv, hitch, lr, ls, arm, anchor in (('l', 'P2', 'HL', 'LRl', 'LSl', 'P4', 'P6'),
                                                  ('r', 'P3', 'HR', 'LRr', 'LSr', 'P5', 'P7')):
        # lower link: pivot -> lift-rod node -> stabiliser node -> hitch ball
        pts = sorted([(0.0, piv), (p['lift_rod']['at'], lr), (p['stabiliser']['at'], ls),
                      (1.0, hitch)])
        for (_, a), (_, b) in zip(pts[:-1], pts[1:], strict=True):
            ja = j_trac if a == piv else 'rigid'
            jb = j_far if b == hitch else 'rigid'
            add_member(fe, a, b, sec['lower_link'], h, (ja, jb), f'LL{side}_{a}')
        add_member(fe, arm, lr, sec['lift_rod'], h, (j_trac, j_far), f'LR{side}')
        add_member(fe, anchor, ls, sec['stabiliser'], h, (j_trac, j_far), f'ST{side}')
    add_member(fe, 'P1', 'HU', sec['top_link'], h, (j_trac, j_far), 'TL')
    sub, kept = finish_model(fe, p, g, name=name, variant=variant, node='P',
                             kind='rear_linkage', where=where)
    if variant == 'pivots':
        kept = []
    boundary = [f'{name}.P.{c}' for c in kept] + [f'{name}.O.{c}' for c in COMPONENTS]
    sub.meta.update({'pivots': dict(PIVOTS), 'cog_node': 'O', 'connection_node': 'E',
                     'cylinders': cylinders})
    sub = sub.replace(boundary=tuple(boundary))
    if variant == 'pivots':
        interface = [f'{name}.{k}.{c}' for k in PIVOTS for c in COMPONENTS]
    else:
        interface = [f'{name}.P.{c}' for c in kept]
    sub = apply_damping(sub, p['damping'], interface, hydraulic.loss_stiffness(sub, elements))
    return implement_on_pins(sub, p['implement'], 'O')
