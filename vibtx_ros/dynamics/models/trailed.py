# SPDX-License-Identifier: Apache-2.0
"""
Trailed machine: drawbar, frame and axle as 3D beams, wheel spring (paper §3.4, Fig. 4).

A single-axle trailed machine (default: a manure spreader) hangs on the
tractor hitch and rests on its wheels. FE members: the drawbar from the
hitch eye to the front cross-member, two side rails, front and rear
cross-members and the axle beam; the machine body (bin, floor, beaters) is
lumped on the rail nodes. ``D`` is the trace of the axle (centre of the axle
beam). The wheels are the paper's spring ``k5`` parallel to the damper
``c5`` between ``D.z`` and the prescribed ground DoF ``<name>.zT``, added to
the *reduced* model as the paper does (or to the full one with
``reduce=False``).

Local frame: x forward, y left, z up, origin on the ground directly below
the coupling node ``P`` (frame CoG height, see
:mod:`vibtx_ros.dynamics.models.rear_linkage`). The tractor-side hitch
point ``H`` is a rigid slave of ``P``; the drawbar eye joins it through a
ball joint (piton-fix / ball coupling; a clevis pin with its play behaves
alike), so the hitch transmits forces but no moments and the machine pitches
freely about it. The tractor model is planar, so ``P.x, P.y, P.rx, P.rz``
are held (``hold``) and ``P.z, P.ry`` couple; the trailer's own out-of-plane
motions (sway, roll, yaw), which real tyres restrain with their lateral and
twin-wheel roll stiffness, are held at ``D`` (``hold_axle``: ``y, rx,
rz``): the paper's single spring at ``D`` is a planar model.
Boundary DoFs: ``P.z, P.ry`` and ``D.x, D.z, D.ry``. Structural damping
(:func:`~vibtx_ros.dynamics.models.building_blocks.modal_damping`) uses the modes with
the hitch and ``D.z`` held, the statically determinate support: the machine's
rigid pitch and bounce on its wheels are damped by ``c5`` alone.
"""

from __future__ import annotations

import numpy as np

from vibtx_ros.dynamics.assembly import COMPONENTS
from vibtx_ros.dynamics.models.building_blocks import (
    COMPONENT,
    DAMPING_SCHEMA,
    HOLD,
    LENGTH,
    SECTION_SCHEMA,
    add_member,
    apply_damping,
    finish_model,
    material,
    member_sections,
    start_model,
)
from vibtx_ros.dynamics.models.schema import Choice, ListOf, Number, Text
from vibtx_ros.dynamics.system import Lumped, Substructure
from vibtx_ros.errors import ConfigError

__all__ = ['SCHEMA', 'build_trailed', 'trailed_geometry']

#: Config keys of a ``type: trailed`` substructure and their checks.
SCHEMA = {
    'material': Text(),
    'max_element_length': LENGTH,
    'damping': DAMPING_SCHEMA,
    'hitch': {'height': LENGTH, 'joint': Choice(('ball', 'pin_y', 'rigid'))},
    'drawbar': {'length': LENGTH, 'rise': Number('m'), 'section': SECTION_SCHEMA},
    'frame': {'length': LENGTH, 'half_width': LENGTH, 'section': SECTION_SCHEMA},
    'axle': {'behind_hitch': LENGTH, 'section': SECTION_SCHEMA},
    'body_mass': Number('kg', ge=0.0),
    'k5': Number('N/m', gt=0.0),
    'c5': Number('N s/m', ge=0.0),
    'hold': HOLD,
    'hold_axle': ListOf(COMPONENT, default=['y', 'rx', 'rz']),
}


def trailed_geometry(p: dict, ctx: dict) -> dict[str, np.ndarray]:
    """
    Node coordinates of the trailed machine, m, local frame (module docstring).

    Returns
    -------
    dict
        ``P`` (coupling node), ``H`` (hitch point), ``F0`` (front
        cross-member centre), ``FL, FR`` (front rail ends), ``AL, AR`` (rails at
        the axle), ``D`` (axle centre), ``RL, RR`` (rear rail ends).
    """
    zh = p['hitch']['height']
    xf = -p['drawbar']['length']
    zf = zh + p['drawbar']['rise']
    xr = xf - p['frame']['length']
    xd = -p['axle']['behind_hitch']
    w = p['frame']['half_width']
    return {
        'P': np.array([0.0, 0.0, ctx['tractor_geometry']['cog_height']]),
        'H': np.array([0.0, 0.0, zh]),
        'F0': np.array([xf, 0.0, zf]),
        'FL': np.array([xf, w, zf]), 'FR': np.array([xf, -w, zf]),
        'AL': np.array([xd, w, zf]), 'AR': np.array([xd, -w, zf]),
        'D': np.array([xd, 0.0, zf]),
        'RL': np.array([xr, w, zf]), 'RR': np.array([xr, -w, zf]),
    }


def build_trailed(p: dict, ctx: dict, *, name: str = 'trailed', variant: str = 'coupled',
                  where: str = 'trailed') -> Substructure:
    """
    Build the full (unreduced) FE model of the trailed machine.

    Parameters
    ----------
    p : dict
        Validated :data:`SCHEMA` values (``config/trailed.yaml``).
    ctx : dict
        ``materials`` and ``tractor_geometry`` blocks.
    name : str
        Substructure name (DoF prefix).
    variant : str
        ``'coupled'`` (``hold`` applied at ``P``) or ``'unheld'`` (all six DoFs
        of ``P`` kept: block them to get the reactions of Fig. 8).
    where : str
        Key path for error messages.

    Returns
    -------
    Substructure
        Sparse M, C, K without the wheel; ``lumped`` holds the wheel (DoF
        ``'<name>.zT'``, prescribed, spring/damper ``k5, c5`` on ``D.z - zT``)
        for :func:`~vibtx_ros.dynamics.models.building_blocks.add_lumped`.

    Raises
    ------
    ConfigError
        If the axle is not on the frame.
    """
    mat = material(p, ctx, where)
    g = trailed_geometry(p, ctx)
    if not g['RL'][0] < g['D'][0] < g['FL'][0]:
        raise ConfigError(f'{where}.axle.behind_hitch: {p["axle"]["behind_hitch"]!r} m puts the '
                          f'axle off the frame (frame from {-g["FL"][0]:.2f} to '
                          f'{-g["RL"][0]:.2f} m behind the hitch)')
    fe = start_model(g, variant)
    fe.add_rigid_link('P', 'H')
    h = p['max_element_length']
    sec = member_sections(p, mat, ('drawbar', 'frame', 'axle'), where)
    s_bar, s_fr, s_ax = sec['drawbar'], sec['frame'], sec['axle']
    add_member(fe, 'H', 'F0', s_bar, h, (p['hitch']['joint'], 'rigid'), 'DB')
    add_member(fe, 'FL', 'F0', s_fr, h, ('rigid', 'rigid'), 'XFl')
    add_member(fe, 'F0', 'FR', s_fr, h, ('rigid', 'rigid'), 'XFr')
    rails = []
    for side in ('L', 'R'):
        rails += add_member(fe, f'F{side}', f'A{side}', s_fr, h, ('rigid', 'rigid'), f'R{side}1')
        rails += add_member(fe, f'A{side}', f'R{side}', s_fr, h, ('rigid', 'rigid'), f'R{side}2')
    add_member(fe, 'AL', 'D', s_ax, h, ('rigid', 'rigid'), 'AXl')
    add_member(fe, 'D', 'AR', s_ax, h, ('rigid', 'rigid'), 'AXr')
    add_member(fe, 'RL', 'RR', s_fr, h, ('rigid', 'rigid'), 'XR')
    rails = list(dict.fromkeys(rails))
    share = p['body_mass'] / len(rails)
    for nd in rails:
        for c in ('x', 'y', 'z'):
            fe.add_mass(f'{nd}.{c}', share)
    sub, kept = finish_model(fe, p, g, name=name, variant=variant, node='P', kind='trailed',
                             where=where, held_too=[f'D.{c}' for c in p['hold_axle']])
    boundary = ([f'{name}.P.{c}' for c in kept]
                + [f'{name}.D.{c}' for c in COMPONENTS if c not in p['hold_axle']])
    zT = f'{name}.zT'
    sub = sub.replace(boundary=tuple(boundary), lumped=Lumped(
        (zT,), ((f'{name}.D.z', zT, p['k5'], p['c5']),), prescribed=(zT,)))
    # structural damping on the modes with the machine statically determinately supported
    # (hitch and the axle's vertical): its rigid pitch on the wheels is left to c5
    interface = [f'{name}.P.{c}' for c in kept] + [f'{name}.D.z']
    return apply_damping(sub, p['damping'], interface)
