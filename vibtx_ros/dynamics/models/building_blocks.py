# SPDX-License-Identifier: Apache-2.0
"""
Building blocks shared by the linkage and trailed-machine models.

Cross-section properties from a shape description, the config keys and the
hitch geometry every three-point linkage shares, the pinned/rigid joint
helper, the start and finish of an FE model built from config points,
structural damping from a config block and lumped elements added to a
(reduced) model.
SI units: m, m^2, m^4, kg, N/m, N s/m, Pa.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from vibtx_ros.budget import check_memory
from vibtx_ros.dynamics.assembly import COMPONENTS, FEModel
from vibtx_ros.dynamics.craig_bampton import fixed_interface_modes
from vibtx_ros.dynamics.models.schema import Choice, ListOf, Number, Struct, Text, Vector
from vibtx_ros.dynamics.partition import Partition
from vibtx_ros.dynamics.system import Constraint, Substructure, as_dense, constraint_rows
from vibtx_ros.errors import ConfigError, ModelError

__all__ = [
    'COMPONENT',
    'DAMPING_SCHEMA',
    'FRACTION',
    'HOLD',
    'LENGTH',
    'SECTION_SCHEMA',
    'add_implement',
    'add_lumped',
    'add_member',
    'apply_damping',
    'attach',
    'finish_model',
    'hitch_points',
    'implement_on_pins',
    'linkage_schema',
    'material',
    'material_section',
    'member_sections',
    'mirror',
    'modal_damping',
    'section_properties',
    'start_model',
    'structural_damping',
]

#: A length that must be positive, m.
LENGTH = Number('m', gt=0.0)
#: A position along a member as a fraction of its length (a node on a lower link).
FRACTION = Number('', gt=0.0, le=0.95)
#: One DoF component of a node.
COMPONENT = Choice(COMPONENTS)
#: DoFs of the coupling node held (grounded): the planar tractor has no surge, sway,
#: roll or yaw.
HOLD = ListOf(COMPONENT, default=['x', 'y', 'rx', 'rz'])

#: Config block of a cross-section: ``shape`` and its dimensions, m.
SECTION_SCHEMA = Struct({
    'shape': Choice(('rectangle', 'solid', 'tube', 'rhs')),
    'b': Number('m', gt=0.0, default=None),
    'h': Number('m', gt=0.0, default=None),
    'd': Number('m', gt=0.0, default=None),
    't': Number('m', gt=0.0, default=None),
})

#: Structural damping: ``model: modal`` (ratio ``zeta`` on every fixed-interface mode) or
#: ``model: stiffness`` (``C = beta K`` with ratio ``zeta`` at ``f_ref_hz``).
DAMPING_SCHEMA = Struct({
    'model': Choice(('modal', 'stiffness'), default='modal'),
    'zeta': Number('', ge=0.0, le=1.0),
    'f_ref_hz': Number('Hz', gt=0.0, default=None),
})



def linkage_schema(members: Mapping, cog: str) -> dict:
    """
    Config keys of a three-point linkage with a rigid implement.

    Parameters
    ----------
    members : mapping
        Keys of the members particular to the linkage (lift rods, stabilisers,
        lift cylinders), placed after ``top_link``.
    cog : str
        Key of the implement CoG's horizontal distance from the hitch, m
        (``cog_behind_hitch`` at the rear, ``cog_ahead_of_hitch`` at the front).

    Returns
    -------
    dict
        Key -> check, for :func:`~vibtx_ros.dynamics.models.schema.validate`.
    """
    return {
        'category': Text(),
        'material': Text(),
        'joints': Choice(('pinned', 'rigid')),
        'max_element_length': LENGTH,
        'damping': DAMPING_SCHEMA,
        'lower_link': {'pivot': Vector(3, 'm'), 'length': LENGTH, 'hitch_height': LENGTH,
                       'section': SECTION_SCHEMA},
        'top_link': {'pivot_height': LENGTH, 'length': LENGTH, 'section': SECTION_SCHEMA},
        **members,
        'implement': {'name': Text(), 'mass': Number('kg', gt=0.0), cog: Number('m'),
                      'cog_height': Number('m'), 'inertia': Vector(3, 'kg m^2', ge=0.0),
                      'model': IMPLEMENT_MODEL},
        'hold': HOLD,
    }


#: ``implement.model``: ``rigid`` (its mass and inertia in the model) or ``pins`` (massless:
#: hitch-point load pins measure what it does, :func:`implement_on_pins`).
IMPLEMENT_MODEL = Choice(('rigid', 'pins'), default='rigid')

_NEEDS = {'rectangle': ('b', 'h'), 'solid': ('d',), 'tube': ('d', 't'), 'rhs': ('b', 'h', 't')}


def section_properties(sec: Mapping, where: str = 'section') -> dict[str, float]:
    r"""
    Area, second moments and torsion constant of a cross-section.

    Shapes (local ``e3`` is "up" for a member with the default reference
    vector, so ``h`` is the vertical size and ``Iy`` the vertical-bending
    moment):

    * ``rectangle`` ``b x h``: :math:`A = bh`, :math:`I_y = bh^3/12`,
      :math:`I_z = hb^3/12`, :math:`J = a c^3 (1/3 - 0.21 (c/a)(1 - c^4/(12 a^4)))`
      with :math:`a = \max(b,h)`, :math:`c = \min(b,h)` (Roark);
    * ``solid`` diameter ``d``: :math:`A = \pi d^2/4`, :math:`I = \pi d^4/64`,
      :math:`J = 2I`;
    * ``tube`` ``d x t``: the annulus, :math:`J = 2I`;
    * ``rhs`` ``b x h x t`` (rectangular hollow): gross minus hole, and Bredt's
      :math:`J = 4 A_m^2 t / p_m` on the wall mid-line.

    Parameters
    ----------
    sec : mapping
        ``shape`` and the dimensions it needs (m).
    where : str
        Key path for error messages.

    Returns
    -------
    dict
        ``A`` (m^2), ``Iy``, ``Iz``, ``J`` (m^4).

    Raises
    ------
    ConfigError
        If a needed dimension is missing or a wall is too thick.
    """
    shape = sec['shape']
    missing = [k for k in _NEEDS[shape] if sec.get(k) is None]
    if missing:
        raise ConfigError(f'{where}: a {shape!r} section needs {list(_NEEDS[shape])}; '
                          f'missing {missing}')
    if shape == 'rectangle':
        b, h = sec['b'], sec['h']
        a, c = max(b, h), min(b, h)
        J = a * c ** 3 * (1 / 3 - 0.21 * (c / a) * (1 - c ** 4 / (12 * a ** 4)))
        return {'A': b * h, 'Iy': b * h ** 3 / 12, 'Iz': h * b ** 3 / 12, 'J': J}
    if shape == 'solid':
        d = sec['d']
        i2 = np.pi * d ** 4 / 64
        return {'A': np.pi * d ** 2 / 4, 'Iy': i2, 'Iz': i2, 'J': 2 * i2}
    if shape == 'tube':
        d, t = sec['d'], sec['t']
        if not 2 * t < d:
            raise ConfigError(f'{where}.t: wall {t!r} m is too thick for d = {d!r} m')
        di = d - 2 * t
        i2 = np.pi * (d ** 4 - di ** 4) / 64
        return {'A': np.pi * (d ** 2 - di ** 2) / 4, 'Iy': i2, 'Iz': i2, 'J': 2 * i2}
    b, h, t = sec['b'], sec['h'], sec['t']
    if not (2 * t < b and 2 * t < h):
        raise ConfigError(f'{where}.t: wall {t!r} m is too thick for {b!r} x {h!r} m')
    bi, hi = b - 2 * t, h - 2 * t
    Am, pm = (b - t) * (h - t), 2 * ((b - t) + (h - t))
    return {'A': b * h - bi * hi, 'Iy': (b * h ** 3 - bi * hi ** 3) / 12,
            'Iz': (h * b ** 3 - hi * bi ** 3) / 12, 'J': 4 * Am ** 2 * t / pm}


def material(p: Mapping, ctx: Mapping, where: str) -> dict:
    """
    Return the material block named by ``p['material']``.

    Raises
    ------
    ConfigError
        If the config's ``materials`` has no such entry.
    """
    mats = ctx['materials']
    if p['material'] not in mats:
        raise ConfigError(f'{where}.material: {p["material"]!r} is not one of {sorted(mats)} '
                          f'(materials)')
    return mats[p['material']]


def material_section(sec: Mapping, material: Mapping, where: str = 'section') -> dict:
    """
    Combine a cross-section with a material into a beam section dict.

    Parameters
    ----------
    sec : mapping
        Validated :data:`SECTION_SCHEMA` block.
    material : mapping
        ``E``, ``G`` (Pa) and ``rho`` (kg/m^3).
    where : str
        Key path for error messages.

    Returns
    -------
    dict
        ``E, G, rho, A, Iy, Iz, J`` as :meth:`FEModel.add_beam` expects.
    """
    out = section_properties(sec, where)
    out.update(E=material['E'], G=material['G'], rho=material['rho'])
    return out


def member_sections(p: Mapping, material: Mapping, members: Sequence[str],
                    where: str) -> dict[str, dict]:
    """
    Return the beam section of each member block, ``p[k]['section']`` with ``material``.

    Parameters
    ----------
    p : mapping
        Validated model values.
    material : mapping
        ``E``, ``G`` (Pa) and ``rho`` (kg/m^3), see :func:`material`.
    members : sequence of str
        Keys of ``p`` whose blocks have a ``section``.
    where : str
        Key path of ``p`` for error messages.

    Returns
    -------
    dict
        Member key -> :func:`material_section` dict.
    """
    return {k: material_section(p[k]['section'], material, f'{where}.{k}.section')
            for k in members}


def structural_damping(fe: FEModel, damping: Mapping, where: str = 'damping') -> None:
    r"""
    Set stiffness-proportional damping if the config asks for ``model: stiffness``.

    .. math:: C = \beta K,\qquad \beta = \frac{2\zeta}{2\pi f_{ref}},
              \qquad \zeta(f) = \zeta\, f / f_{ref}

    Only deformation is damped (no mass-proportional term, which would damp
    the implement's ride on the tractor against the ground), but the ratio
    grows with frequency: ten times ``zeta`` a decade above ``f_ref``. The
    default ``model: modal`` is applied after assembly by :func:`apply_damping`.
    """
    if damping['model'] == 'stiffness':
        if damping['f_ref_hz'] is None:
            raise ConfigError(f'{where}.f_ref_hz: missing (needed by model: stiffness)')
        fe.set_damping(0.0, 2.0 * damping['zeta'] / (2 * np.pi * damping['f_ref_hz']))


def modal_damping(sub: Substructure, interface: Sequence[str], zeta: float,
                  losses: Sequence[tuple[np.ndarray, float]] = ()) -> Substructure:
    r"""
    Replace ``C`` by constant-ratio damping of the fixed-interface modes.

    With the ``interface`` DoFs ``g`` (where the structure is attached) held,
    the fixed-interface modes :math:`(K_{ff} - \omega_r^2 M_{ff})\phi_r = 0`,
    :math:`\Phi^T M_{ff} \Phi = I`, give

    .. math::

        C_{ff} = M_{ff}\Phi\,\mathrm{diag}(2\zeta\omega_r)\,\Phi^T M_{ff},\qquad
        C = B^T C_{ff} B,\quad B = [\,I_f \;\; K_{ff}^{-1} K_{fg}\,]

    so every mode of the structure on a rigid support has the ratio
    ``zeta`` at its own frequency (steel structures damp about equally at
    all frequencies), and the damping acts on :math:`u_f - \Phi^c u_g`,
    the motion relative to the static shape the interface imposes
    (Craig-Bampton constraint modes): a rigid-body motion of the support
    is not damped. Because ``C`` is built from the same fixed-interface
    modes whichever way the interface is later coupled or blocked, the
    coupled model and the blocked-support transmissibilities share one
    damping.

    Elements with a loss factor :math:`\eta_e` and stiffness :math:`K_e`
    (``losses``, e.g. hydraulic cylinders, :mod:`vibtx_ros.dynamics.hydraulic`)
    add their share by modal strain energy:
    :math:`\zeta_r = \zeta + \sum_e \tfrac{\eta_e}{2}\,\phi_r^T K_{e,ff}\phi_r/\omega_r^2`.

    Parameters
    ----------
    sub : Substructure
        Assembled model.
    interface : sequence of str
        Attachment DoFs (present in ``sub``).
    zeta : float
        Damping ratio, dimensionless.
    losses : sequence of (numpy.ndarray, float)
        ``(K_e, eta)``: element stiffness in ``sub``'s DoFs (dense) and its loss factor.

    Returns
    -------
    Substructure
        Same M, K and meta, ``C`` dense.

    Raises
    ------
    ModelError
        If the structure is not restrained by the interface or has massless DoFs.
    """
    part = Partition(sub, interface, sparse=False)
    f, g = part.f, part.g
    Kff, Mff = part.Kff, part.Mff
    try:
        sla.cho_factor(Mff, check_finite=False)  # massless DoFs have no modal form: refused
        # the Craig-Bampton eigen policy: its inverted form keeps the low modes accurate
        w2, Phi = fixed_interface_modes(Kff, Mff)
        Kfg = sla.solve(Kff, part.Kfg, assume_a='pos', check_finite=False)
    except (np.linalg.LinAlgError, ValueError, ModelError) as exc:
        raise ModelError(f'modal damping of {sub.name!r}: the structure with its interface '
                         f'{list(interface)[:6]} held is singular or has massless DoFs '
                         f'({exc})') from None
    w2 = np.maximum(w2, 0.0)
    ratio = np.full(len(w2), float(zeta))
    for Ke, eta in losses:
        Ke_ff = np.asarray(Ke)[np.ix_(f, f)]
        ratio += 0.5 * eta * np.einsum('ir,ij,jr->r', Phi, Ke_ff, Phi) / np.where(w2 > 0, w2, 1)
    MP = Mff @ Phi
    Cff = (MP * (2.0 * ratio * np.sqrt(w2))) @ MP.T
    B = np.zeros((len(f), sub.n))
    B[:, f] = np.eye(len(f))
    B[:, g] = Kfg
    C = B.T @ Cff @ B
    return sub.replace(C=0.5 * (C + C.T))


def apply_damping(sub: Substructure, damping: Mapping, interface: Sequence[str],
                  losses: Sequence[tuple[np.ndarray, float]] = ()) -> Substructure:
    """
    Apply ``model: modal`` damping (:func:`modal_damping`); ``stiffness`` is set earlier.

    ``losses`` are the loss-factor elements (``(K_e, eta)``) of the modal scheme.
    """
    if damping['model'] == 'modal':
        return modal_damping(sub, interface, damping['zeta'], losses)
    return sub


def _spin_axis(d: np.ndarray) -> str:
    """Return the global rotation component closest to the member axis ``d``."""
    return ('rx', 'ry', 'rz')[int(np.argmax(np.abs(d)))]


def attach(fe: FEModel, node: str, member_dir: Sequence[float], joint: str,
           end: str) -> str:
    """
    Return the node a member end should use to join ``node`` through ``joint``.

    Parameters
    ----------
    fe : FEModel
        Model being built.
    node : str
        Node of the body the member joins (tractor pivot, implement pin,
        node on another member).
    member_dir : array_like, shape (3,)
        Member axis, for the torsion-keeping end.
    joint : str
        ``'rigid'``: share all DoFs (return ``node``); ``'ball'``: a spherical
        joint, all rotations released; ``'pin'``: the two rotations across the
        member released, the rotation about the member axis kept, so that a
        member with a ball at its other end cannot spin freely about its axis
        (a zero-stiffness mechanism); ``'pin_y'``: a pin about the global y
        axis only (a lower link on a cross-shaft, laterally stiff).
    end : str
        Label for the new hinge node (``f'{node}_{end}'``).

    Returns
    -------
    str
        ``node`` or the name of the new hinge node.
    """
    if joint == 'rigid':
        return node
    if joint == 'ball':
        release = ('rx', 'ry', 'rz')
    elif joint == 'pin_y':
        release = ('ry',)
    elif joint == 'pin':
        keep = _spin_axis(np.asarray(member_dir, dtype=float))
        release = tuple(c for c in ('rx', 'ry', 'rz') if c != keep)
    else:
        raise ModelError(f'joint {joint!r} is not one of rigid, ball, pin, pin_y')
    return fe.add_hinge(node, release=release, name=f'{node}_{end}')


def add_member(fe: FEModel, a: str, b: str, section: dict, max_len: float,
               joints: tuple[str, str], label: str) -> list[str]:
    """
    Add a straight member from node ``a`` to node ``b`` with end joints.

    Parameters
    ----------
    fe : FEModel
        Model being built.
    a, b : str
        Existing end nodes.
    section : dict
        Beam section (:func:`material_section`).
    max_len : float
        Longest element, m; the member gets ``ceil(length / max_len)`` elements.
    joints : (str, str)
        Joint at ``a`` and at ``b`` (see :func:`attach`).
    label : str
        Member label: prefix of its interior and hinge nodes.

    Returns
    -------
    list of str
        Node names along the member.
    """
    xa, xb = np.asarray(fe.nodes[a]), np.asarray(fe.nodes[b])
    d = xb - xa
    na = attach(fe, a, d, joints[0], f'{label}a')
    nb = attach(fe, b, d, joints[1], f'{label}b')
    length = float(np.linalg.norm(d))
    n = max(1, int(np.ceil(length / max_len - 1e-9)))
    # Dense copies of the model matrices (reduction, eigen-solutions) dominate memory:
    # about 16 of n_dof^2 doubles, measured. Refuse before the mesh is built.
    n_dof = (len(fe.nodes) + n) * len(fe.components)
    check_memory(16 * 8.0 * n_dof ** 2,
                 f'max_element_length={max_len:g} m ({n} elements on member {label} of '
                 f'{length:.3g} m; {n_dof} DoFs so far)',
                 'use a longer max_element_length')
    return fe.add_beam(na, nb, section, n_elem=n, prefix=f'{label}_')


def mirror(xyz: Sequence[float]) -> np.ndarray:
    """Return the mirror image of a point in the vertical x-z plane (``y -> -y``)."""
    return np.array([xyz[0], -xyz[1], xyz[2]])


def hitch_points(p: Mapping, ctx: Mapping, where: str, *, ahead: bool
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """
    Left lower-link pivot and hitch ball, upper hitch pin and top-link pin of a linkage.

    The lower link reaches from its pivot (``lower_link.pivot``) to the
    implement's left lower hitch pin, ``ball_centres / 2`` to the left at
    ``hitch_height``; the upper pin is ``mast_height`` above the lower pin
    line, and the top link reaches from it to its tractor pin at
    ``top_link.pivot_height`` on the centre line.

    Parameters
    ----------
    p : mapping
        Validated :func:`linkage_schema` values.
    ctx : mapping
        ``hitch_categories`` (``ball_centres``, ``mast_height``, m).
    where : str
        Key path for error messages.
    ahead : bool
        The hitch is ahead of the pivots (a front linkage), else behind them.

    Returns
    -------
    pivot, ball, upper, top_pin : numpy.ndarray, shape (3,)
        Points in the linkage's local frame, m.

    Raises
    ------
    ConfigError
        If the category is unknown or a link is too short for the points it must join.
    """
    cats = ctx['hitch_categories']
    if p['category'] not in cats:
        raise ConfigError(f'{where}.category: {p["category"]!r} is not one of '
                          f'{sorted(cats)} (hitch_categories)')
    cat = cats[p['category']]
    ll, tl = p['lower_link'], p['top_link']
    sign = 1.0 if ahead else -1.0
    piv = np.asarray(ll['pivot'], dtype=float)
    ball = np.array([np.nan, cat['ball_centres'] / 2, ll['hitch_height']])
    dyz2 = (ball[1] - piv[1]) ** 2 + (ball[2] - piv[2]) ** 2
    if not ll['length'] ** 2 > dyz2:
        raise ConfigError(f'{where}.lower_link.length: {ll["length"]!r} m cannot reach the '
                          f'hitch ball {np.sqrt(dyz2):.3f} m aside/below the pivot')
    ball[0] = piv[0] + sign * np.sqrt(ll['length'] ** 2 - dyz2)
    upper = np.array([ball[0], 0.0, ball[2] + cat['mast_height']])
    dz = tl['pivot_height'] - upper[2]
    if not tl['length'] > abs(dz):
        raise ConfigError(f'{where}.top_link.length: {tl["length"]!r} m is shorter than the '
                          f'height difference {abs(dz):.3f} m between its pins')
    top_pin = np.array([upper[0] - sign * np.sqrt(tl['length'] ** 2 - dz ** 2), 0.0,
                        tl['pivot_height']])
    return piv, ball, upper, top_pin


def start_model(points: Mapping[str, np.ndarray], variant: str,
                variants: Sequence[str] = ('coupled', 'unheld'), skip: Sequence[str] = ()
                ) -> FEModel:
    """
    Check the variant and start an FE model with a node at each point.

    Parameters
    ----------
    points : mapping
        Node name -> ``(x, y, z)``, m.
    variant : str
        The variant asked for.
    variants : sequence of str
        The variants the model has.
    skip : sequence of str
        Points that get no node.

    Returns
    -------
    FEModel
        The model with its nodes.

    Raises
    ------
    ValueError
        If ``variant`` is not one of ``variants``.
    """
    if variant not in variants:
        raise ValueError(f'variant {variant!r}')
    fe = FEModel()
    for k, xyz in points.items():
        if k not in skip:
            fe.add_node(k, xyz)
    return fe


def add_implement(fe: FEModel, implement: Mapping, node: str, points: Sequence[str]) -> None:
    """
    Add the implement as a rigid body at its CoG node, carrying its hitch points.

    Parameters
    ----------
    fe : FEModel
        Model being built.
    implement : mapping
        ``mass`` (kg) and ``inertia`` (principal, about the CoG, kg m^2).
    node : str
        CoG node.
    points : sequence of str
        Nodes made rigid slaves of ``node`` (connection point, hitch pins).
    """
    fe.add_rigid_body(node, implement['mass'], implement['inertia'])
    for k in points:
        fe.add_rigid_link(node, k)


def implement_on_pins(sub: Substructure, implement: Mapping, node: str) -> Substructure:
    r"""
    Take the implement's inertia out of a built linkage when load pins measure it.

    With ``implement.model: pins`` the hitch-point load pins measure the
    forces the implement exerts, its inertia included
    (:mod:`vibtx_ros.dynamics.hitch_pins`): the model keeps it as a massless
    rigid frame tying the hitch points. Only its rigid-body mass
    :math:`M_O = \mathrm{diag}(m, m, m, I_x, I_y, I_z)` at the CoG node is
    subtracted; damping and stiffness stay those of the machine (the modal
    damping was set with the implement on), so the machine is this model
    plus :math:`M_O` (what :meth:`~vibtx_ros.dynamics.model.MatrixModel.road_model`
    simulates). A Craig-Bampton basis does not depend on boundary masses, so
    the same holds reduced.

    Parameters
    ----------
    sub : Substructure
        The linkage with its implement (``add_implement``), damping applied.
    implement : mapping
        ``mass``, ``inertia``, ``model``.
    node : str
        CoG node.

    Returns
    -------
    Substructure
        ``sub`` itself for ``model: rigid``; else ``M - M_O`` and
        ``meta['implement_on_pins']`` = ``{'dofs', 'mass'}`` (the six CoG DoFs
        and the diagonal taken out).
    """
    if implement.get('model', 'rigid') != 'pins':
        return sub
    dofs = tuple(f'{sub.name}.{node}.{c}' for c in COMPONENTS)
    m = np.concatenate([np.full(3, float(implement['mass'])),
                        np.asarray(implement['inertia'], dtype=float)])
    idx = sub.index(list(dofs))
    M = sp.csr_matrix(sub.M).tolil()
    for i, v in zip(idx, m, strict=True):
        M[i, i] -= v
    meta = dict(sub.meta, implement_on_pins={'dofs': dofs, 'mass': tuple(m.tolist())})
    return sub.replace(M=M.tocsr(), meta=meta)


def finish_model(fe: FEModel, p: Mapping, points: Mapping[str, np.ndarray], *, name: str,
                 variant: str, node: str, kind: str, where: str, held_too: Sequence[str] = ()
                 ) -> tuple[Substructure, list[str]]:
    """
    Set the structural damping, hold the coupling node and build the substructure.

    Parameters
    ----------
    fe : FEModel
        Model with all its members.
    p : mapping
        Validated model values (``damping``, ``hold``).
    points : mapping
        The geometry, stored as ``meta['points']``.
    name : str
        Substructure name (DoF prefix).
    variant : str
        ``'coupled'`` applies ``hold`` at ``node``; any other keeps its six DoFs.
    node : str
        Coupling node, stored as ``meta['coupling_node']``.
    kind : str
        Model type, stored as ``meta['kind']``.
    where : str
        Key path for error messages.
    held_too : sequence of str
        Further DoFs to ground (``'node.comp'``).

    Returns
    -------
    sub : Substructure
        The built model (damping ``model: modal`` still to apply, :func:`apply_damping`).
    kept : list of str
        Components of ``node`` not held.
    """
    structural_damping(fe, p['damping'], f'{where}.damping')
    held = p['hold'] if variant == 'coupled' else []
    if held:
        fe.ground([f'{node}.{c}' for c in held])
    if held_too:
        fe.ground(list(held_too))
    sub = fe.build(name)
    sub.meta.update({'points': {k: tuple(v) for k, v in points.items()}, 'kind': kind,
                     'coupling_node': node})
    return sub, [c for c in COMPONENTS if c not in held]


def add_lumped(sub: Substructure) -> Substructure:
    """
    Add the substructure's :class:`~vibtx_ros.dynamics.system.Lumped` elements (if any).

    Parameters
    ----------
    sub : Substructure
        Model to extend (dense or sparse, possibly reduced).

    Returns
    -------
    Substructure
        ``sub`` itself without lumped elements; else dense matrices with the
        DoFs appended (zero mass unless given), the springs and dampers added,
        the constraint extended with identity rows for the new DoFs, their
        prescribed DoFs added and ``lumped`` cleared; meta copied.
    """
    lumped = sub.lumped
    if lumped is None:
        return sub
    new_dofs, springs, masses = lumped.dofs, lumped.springs, lumped.masses
    n0 = sub.n
    dofs = tuple(sub.dofs) + tuple(new_dofs)
    n = len(dofs)
    mats = {}
    for key in ('M', 'C', 'K'):
        a = np.zeros((n, n))
        a[:n0, :n0] = as_dense(getattr(sub, key))
        mats[key] = a
    pos = {d: i for i, d in enumerate(dofs)}
    for dof_a, dof_b, k, c in springs:
        v = np.zeros(n)
        for d, s in ((dof_a, 1.0), (dof_b, -1.0)):
            if d is None:
                continue
            if d not in pos:
                raise ModelError(f'{sub.name!r}: lumped element on unknown DoF {d!r}')
            v[pos[d]] = s
        mats['K'] += k * np.outer(v, v)
        mats['C'] += c * np.outer(v, v)
    for d, m in (masses or {}).items():
        mats['M'][pos[d], pos[d]] += m
    names, T = constraint_rows(sub)
    k_new = len(new_dofs)
    T2 = sp.bmat([[sp.csr_matrix(T), None], [None, sp.identity(k_new)]], format='csr')
    return sub.replace(dofs=dofs, M=mats['M'], C=mats['C'], K=mats['K'], meta=dict(sub.meta),
                       constraint=Constraint(tuple(names) + tuple(new_dofs), T2),
                       prescribed=sub.prescribed + tuple(lumped.prescribed), lumped=None)
