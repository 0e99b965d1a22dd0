"""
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
cross-shaft and are laterally stiff, hence the y-only pivot. The cylinders
are steel members like the others (as in the paper's FE model): the
compliance of the oil column is not modelled. ``joints: rigid`` welds all
joints instead.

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

from vibtx_ros.dynamics.assembly import COMPONENTS, FEModel
from vibtx_ros.dynamics.models.common import (
    DAMPING_SCHEMA,
    SECTION_SCHEMA,
    add_member,
    material,
    material_section,
    structural_damping,
    apply_damping,
)
from vibtx_ros.dynamics.models.schema import Choice, ListOf, Number, Text, Vector
from vibtx_ros.dynamics.system import Substructure
from vibtx_ros.errors import ConfigError

__all__ = ['PIVOTS', 'SCHEMA', 'build_front_linkage', 'front_geometry']

_LEN = Number('m', gt=0.0)
_HELD = Choice(('x', 'y', 'z', 'rx', 'ry', 'rz'))

#: Config keys of a ``type: front_linkage`` substructure and their checks.
SCHEMA = {
    'category': Text(),
    'material': Text(),
    'joints': Choice(('pinned', 'rigid')),
    'max_element_length': _LEN,
    'damping': DAMPING_SCHEMA,
    'lower_link': {'pivot': Vector(3, 'm'), 'length': _LEN, 'hitch_height': _LEN,
                   'section': SECTION_SCHEMA},
    'top_link': {'pivot_height': _LEN, 'length': _LEN, 'section': SECTION_SCHEMA},
    'lift_cylinder': {'at': Number('', gt=0.0, le=0.95), 'anchor': Vector(3, 'm'),
                      'section': SECTION_SCHEMA},
    'implement': {'name': Text(), 'mass': Number('kg', gt=0.0),
                  'cog_ahead_of_hitch': Number('m'), 'cog_height': Number('m'),
                  'inertia': Vector(3, 'kg m^2', ge=0.0)},
    'hold': ListOf(_HELD, default=['x', 'y', 'rx', 'rz']),
}

#: Tractor-side points and what they are.
PIVOTS = {
    'A1': 'top-link pin', 'A2': 'left lower-link pivot', 'A3': 'right lower-link pivot',
    'A4': 'left lift-cylinder anchor', 'A5': 'right lift-cylinder anchor',
}


def _mirror(p) -> np.ndarray:
    return np.array([p[0], -p[1], p[2]])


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
    cats = ctx['hitch_categories']
    if p['category'] not in cats:
        raise ConfigError(f'{where}.category: {p["category"]!r} is not one of '
                          f'{sorted(cats)} (hitch_categories)')
    cat = cats[p['category']]
    ll, tl = p['lower_link'], p['top_link']
    piv = np.asarray(ll['pivot'], dtype=float)
    ball = np.array([np.nan, cat['ball_centres'] / 2, ll['hitch_height']])
    dyz2 = (ball[1] - piv[1]) ** 2 + (ball[2] - piv[2]) ** 2
    if not ll['length'] ** 2 > dyz2:
        raise ConfigError(f'{where}.lower_link.length: {ll["length"]!r} m cannot reach the '
                          f'hitch ball {np.sqrt(dyz2):.3f} m aside/below the pivot')
    ball[0] = piv[0] + np.sqrt(ll['length'] ** 2 - dyz2)  # hitch ahead of the pivot
    hu = np.array([ball[0], 0.0, ball[2] + cat['mast_height']])
    dz = tl['pivot_height'] - hu[2]
    if not tl['length'] > abs(dz):
        raise ConfigError(f'{where}.top_link.length: {tl["length"]!r} m is shorter than the '
                          f'height difference {abs(dz):.3f} m between its pins')
    a1 = np.array([hu[0] - np.sqrt(tl['length'] ** 2 - dz ** 2), 0.0, tl['pivot_height']])
    lc = piv + p['lift_cylinder']['at'] * (ball - piv)
    a4 = np.asarray(p['lift_cylinder']['anchor'], dtype=float)
    imp = p['implement']
    return {
        'A': np.array([0.0, 0.0, ctx['tractor_geometry']['cog_height']]),
        'A1': a1, 'A2': piv, 'A3': _mirror(piv), 'A4': a4, 'A5': _mirror(a4),
        'HL': ball, 'HR': _mirror(ball), 'HU': hu,
        'C': np.array([ball[0], 0.0, ball[2]]),
        'Q': np.array([ball[0] + imp['cog_ahead_of_hitch'], 0.0, imp['cog_height']]),
        'LCl': lc, 'LCr': _mirror(lc),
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
        Sparse M, C, K with ``meta['constraint']``, ``meta['boundary']``,
        ``meta['points']``.
    """
    if variant not in ('coupled', 'unheld'):
        raise ValueError(f'variant {variant!r}')
    mat = material(p, ctx, where)
    g = front_geometry(p, ctx, where)
    fe = FEModel()
    for k, xyz in g.items():
        fe.add_node(k, xyz)
    imp = p['implement']
    fe.add_rigid_body('Q', imp['mass'], imp['inertia'])
    for k in ('C', 'HL', 'HR', 'HU'):
        fe.add_rigid_link('Q', k)
    for k in PIVOTS:
        fe.add_rigid_link('A', k)
    pinned = p['joints'] == 'pinned'
    j_trac, j_far, j_piv = ('pin', 'ball', 'pin_y') if pinned else ('rigid',) * 3
    h = p['max_element_length']
    sec = {k: material_section(p[k]['section'], mat, f'{where}.{k}.section')
           for k in ('lower_link', 'top_link', 'lift_cylinder')}
    for side, piv, hitch, lc, anchor in (('l', 'A2', 'HL', 'LCl', 'A4'),
                                         ('r', 'A3', 'HR', 'LCr', 'A5')):
        add_member(fe, piv, lc, sec['lower_link'], h, (j_piv, 'rigid'), f'LL{side}1')
        add_member(fe, lc, hitch, sec['lower_link'], h, ('rigid', j_far), f'LL{side}2')
        add_member(fe, anchor, lc, sec['lift_cylinder'], h, (j_trac, j_far), f'CY{side}')
    add_member(fe, 'A1', 'HU', sec['top_link'], h, (j_trac, j_far), 'TL')
    structural_damping(fe, p['damping'], f'{where}.damping')
    held = p['hold'] if variant == 'coupled' else []
    if held:
        fe.ground([f'A.{c}' for c in held])
    sub = fe.build(name)
    kept = [c for c in COMPONENTS if c not in held]
    boundary = [f'{name}.A.{c}' for c in kept] + [f'{name}.Q.{c}' for c in COMPONENTS]
    sub.meta.update({'boundary': tuple(boundary), 'points': {k: tuple(v) for k, v in g.items()},
                     'kind': 'front_linkage', 'pivots': dict(PIVOTS), 'coupling_node': 'A',
                     'cog_node': 'Q', 'connection_node': 'C'})
    return apply_damping(sub, p['damping'], [f'{name}.A.{c}' for c in kept])
