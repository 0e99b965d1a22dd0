# SPDX-License-Identifier: Apache-2.0
r"""
Finite-element assembly of beams, rigid bodies, springs and constraints.

:class:`FEModel` collects nodes and elements and :meth:`FEModel.build`
returns a :class:`~vibtx_ros.dynamics.system.Substructure` with sparse CSR
matrices and DoFs named ``'<name>.<node>.<x|y|z|rx|ry|rz>'`` (planar mode:
``x, z, ry`` only). Multi-point constraints (rigid links, hinges) are
eliminated by a transformation :math:`u = T q`,

.. math:: K_q = T^T K T,\quad M_q = T^T M T,\quad C_q = T^T C T,

and grounded DoFs are removed (zero displacement). Structural damping is
Rayleigh, :math:`C = C_d + \alpha M + \beta K`, where :math:`C_d` holds
the discrete dampers. SI units: m, rad, kg, kg m^2, N/m, N s/m.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np
import scipy.sparse as sp

from vibtx_ros.dynamics.beam import (
    beam_matrices,
    planar_beam_matrices,
    rigid_body_mass,
    rigid_link_matrix,
)
from vibtx_ros.dynamics.system import Constraint, Substructure
from vibtx_ros.errors import ModelError

__all__ = ['COMPONENTS', 'PLANAR_COMPONENTS', 'FEModel', 'rayleigh_coefficients']

COMPONENTS = ('x', 'y', 'z', 'rx', 'ry', 'rz')
PLANAR_COMPONENTS = ('x', 'z', 'ry')


def rayleigh_coefficients(zeta: float, f1_hz: float, f2_hz: float | None = None
                          ) -> tuple[float, float]:
    r"""
    Rayleigh coefficients giving damping ratio ``zeta`` at one or two frequencies.

    .. math:: \zeta(\omega) = \frac{\alpha}{2\omega} + \frac{\beta\omega}{2}

    With one frequency the damping is stiffness-proportional
    (:math:`\alpha = 0, \beta = 2\zeta/\omega_1`); with two,
    :math:`\zeta(\omega_1) = \zeta(\omega_2) = \zeta`.

    Parameters
    ----------
    zeta : float
        Damping ratio, dimensionless.
    f1_hz, f2_hz : float
        Frequencies, Hz.

    Returns
    -------
    alpha, beta : float
        Mass (1/s) and stiffness (s) coefficients.
    """
    w1 = 2 * np.pi * f1_hz
    if f2_hz is None:
        return 0.0, 2.0 * zeta / w1
    w2 = 2 * np.pi * f2_hz
    return 2 * zeta * w1 * w2 / (w1 + w2), 2 * zeta / (w1 + w2)


class FEModel:
    """
    Builder of a beam / rigid-body finite-element substructure.

    Parameters
    ----------
    planar : bool
        Keep only the in-plane DoFs ``x, z, ry`` of every node (all beams must
        then lie in a plane ``y = const``).

    Examples
    --------
    >>> fe = FEModel(planar=True)
    >>> fe.add_node('A', (0, 0, 0)); fe.add_node('B', (1, 0, 0))
    >>> fe.add_beam('A', 'B', steel, n_elem=4)
    >>> fe.ground('A')
    >>> sub = fe.build('arm')          # DoFs 'arm.B.x', 'arm.B.z', 'arm.B.ry', ...
    """

    def __init__(self, planar: bool = False):
        self.planar = bool(planar)
        self.components = PLANAR_COMPONENTS if self.planar else COMPONENTS
        self._nodes: dict[str, np.ndarray] = {}
        self._blocks: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {
            'M': [], 'C': [], 'K': []}
        self._dependent: dict[int, list[tuple[int, float]]] = {}
        self._fixed: set[int] = set()
        self._elements: dict = {}
        self.alpha = 0.0
        self.beta = 0.0

    # ------------------------------------------------------------------ nodes and DoFs
    @property
    def nodes(self) -> dict[str, tuple[float, float, float]]:
        """Node coordinates, m, by name (insertion order)."""
        return {k: tuple(map(float, v)) for k, v in self._nodes.items()}

    def add_node(self, name: str, xyz: Sequence[float]) -> str:
        """
        Add a node.

        Parameters
        ----------
        name : str
            Node name, unique, without ``'.'``.
        xyz : array_like, shape (3,)
            Coordinates, m.

        Returns
        -------
        str
            ``name``.

        Raises
        ------
        ModelError
            If the name is taken or malformed.
        """
        if not isinstance(name, str) or not name or '.' in name:
            raise ModelError(f'node name {name!r} must be a non-empty string without "."')
        if name in self._nodes:
            raise ModelError(f'node {name!r} already exists')
        xyz = np.asarray(xyz, dtype=float).ravel()
        if xyz.shape != (3,) or not np.all(np.isfinite(xyz)):
            raise ModelError(f'node {name!r}: coordinates {xyz.tolist()} must be 3 finite '
                             f'numbers (x, y, z), m')
        self._nodes[name] = xyz
        return name

    def node_dofs(self, node: str) -> np.ndarray:
        """Return the global indices of a node's DoFs (order of ``components``)."""
        nd = len(self.components)
        return self._node_index(node) * nd + np.arange(nd)

    def dof_index(self, dof: str | tuple[str, str]) -> int:
        """
        Return the global index of a DoF given as ``'node.comp'`` or ``(node, comp)``.

        Raises
        ------
        ModelError
            For an unknown node or a component not in ``components``.
        """
        node, comp = self._split(dof)
        if comp not in self.components:
            raise ModelError(f'DoF {dof!r}: component {comp!r} is not one of '
                             f'{self.components}' + (' (planar model)' if self.planar else ''))
        return int(self.node_dofs(node)[self.components.index(comp)])

    def _node_index(self, node: str) -> int:
        try:
            return self._index_cache()[node]
        except KeyError:
            raise ModelError(f'unknown node {node!r}; nodes are e.g. '
                             f'{list(self._nodes)[:8]}') from None

    def _index_cache(self) -> dict[str, int]:
        cache = getattr(self, '_cache', None)
        if cache is None or len(cache) != len(self._nodes):
            cache = {k: i for i, k in enumerate(self._nodes)}
            self._cache = cache
        return cache

    @staticmethod
    def _split(dof) -> tuple[str, str]:
        if isinstance(dof, tuple) and len(dof) == 2:
            return str(dof[0]), str(dof[1])
        if isinstance(dof, str) and '.' in dof:
            node, comp = dof.rsplit('.', 1)
            return node, comp
        raise ModelError(f'DoF {dof!r} must be "node.comp" or (node, comp), '
                         f'comp in x, y, z, rx, ry, rz')

    # ------------------------------------------------------------------ elements
    def add_beam(self, n1: str, n2: str, section: dict, n_elem: int = 1,
                 ref: Sequence[float] | None = None, prefix: str | None = None) -> list[str]:
        """
        Add a straight beam from ``n1`` to ``n2`` made of ``n_elem`` elements.

        Parameters
        ----------
        n1, n2 : str
            End nodes (must exist).
        section : dict
            ``E, G`` (Pa), ``rho`` (kg/m^3), ``A`` (m^2), ``Iy, Iz, J`` (m^4);
            planar models need only ``E, rho, A, Iy``.
        n_elem : int
            Number of equal elements; ``n_elem - 1`` interior nodes are created,
            named ``f'{prefix}{k}'``, k = 1 .. n_elem - 1.
        ref : array_like, optional
            Reference vector of the local x-z plane (3D only), see
            :func:`~vibtx_ros.dynamics.beam.beam_rotation`.
        prefix : str, optional
            Interior node prefix, default ``f'{n1}_{n2}_'``.

        Returns
        -------
        list of str
            All node names along the beam, ``n1`` first.
        """
        if int(n_elem) != n_elem or n_elem < 1:
            raise ModelError(f'beam {n1!r}-{n2!r}: n_elem={n_elem!r} must be an integer >= 1')
        x1, x2 = self._coords(n1), self._coords(n2)
        if self.planar and abs(x1[1] - x2[1]) > 1e-12 * (1 + np.abs(x1).max()):
            raise ModelError(f'planar model: beam {n1!r}-{n2!r} leaves the x-z plane '
                             f'(y = {x1[1]} vs {x2[1]})')
        prefix = f'{n1}_{n2}_' if prefix is None else prefix
        names = [n1]
        for k in range(1, int(n_elem)):
            names.append(self.add_node(f'{prefix}{k}', x1 + (x2 - x1) * k / n_elem))
        names.append(n2)
        K, M = self._element(x1, (x2 - x1) / n_elem, section, ref)
        ends = np.array([self.node_dofs(nd) for nd in names])
        idx = np.hstack([ends[:-1], ends[1:]])
        self._blocks['K'].append((idx, K))
        self._blocks['M'].append((idx, M))
        return names

    def _element(self, x1: np.ndarray, d: np.ndarray, section: dict, ref
                 ) -> tuple[np.ndarray, np.ndarray]:
        """Element matrices, cached: equal, parallel elements share them (grids, subdivisions)."""
        key = (tuple(np.round(d, 12)), tuple(sorted((k, float(v)) for k, v in section.items())),
               None if ref is None else tuple(np.asarray(ref, dtype=float)))
        hit = self._elements.get(key)
        if hit is None:
            if self.planar:
                hit = planar_beam_matrices(x1, x1 + d, section)
            else:
                hit = beam_matrices(x1, x1 + d, section, ref)
            self._elements[key] = hit
        return hit

    def add_rigid_body(self, node: str, mass: float, inertia,
                       offset: Sequence[float] = (0.0, 0.0, 0.0)) -> None:
        """
        Attach a rigid body (mass, inertia at its CoG) to a node.

        Parameters
        ----------
        node : str
            Node carrying the body.
        mass : float
            Mass, kg.
        inertia : float or array_like
            Inertia tensor about the CoG in global axes, kg m^2 (``(3, 3)``,
            diagonal ``(3,)`` or, planar, the scalar ``Iyy``).
        offset : array_like
            CoG position relative to the node, m.
        """
        Mn = rigid_body_mass(mass, inertia, offset, planar=self.planar)
        self._blocks['M'].append((self.node_dofs(node), Mn))

    def add_mass(self, dof, mass: float) -> None:
        """Add a lumped mass (kg) or rotary inertia (kg m^2) on one DoF."""
        if not mass >= 0.0:
            raise ModelError(f'lumped mass {mass!r} on {dof!r} must be >= 0')
        self._blocks['M'].append((np.array([self.dof_index(dof)]), np.array([[float(mass)]])))

    def add_spring(self, dof_a, dof_b=None, k: float = 0.0) -> None:
        """
        Add a linear spring between two DoFs, or from a DoF to ground.

        Parameters
        ----------
        dof_a, dof_b : str or (node, comp)
            DoFs; ``dof_b=None`` connects ``dof_a`` to the fixed ground.
        k : float
            Stiffness, N/m (N m/rad between rotations).
        """
        self._add_two_point('K', dof_a, dof_b, k, 'spring stiffness')

    def add_damper(self, dof_a, dof_b=None, c: float = 0.0) -> None:
        """
        Add a viscous damper between two DoFs, or from a DoF to ground.

        Parameters
        ----------
        dof_a, dof_b : str or (node, comp)
            DoFs; ``dof_b=None`` connects ``dof_a`` to the fixed ground.
        c : float
            Damping, N s/m (N m s/rad between rotations).
        """
        self._add_two_point('C', dof_a, dof_b, c, 'damping')

    def add_axial_spring(self, n1: str, n2: str, k: float, c: float = 0.0) -> None:
        r"""
        Add a spring and dashpot along the line from node ``n1`` to node ``n2``.

        Only the translations of the two nodes take part (a two-force member:
        a bar pinned at both ends, a locked hydraulic cylinder). With the unit
        axis :math:`d` and :math:`D = d d^T`,

        .. math:: K_e = k \begin{bmatrix} D & -D \\ -D & D \end{bmatrix}

        on ``(u_1, u_2)``, and ``C_e`` the same with ``c``.

        Parameters
        ----------
        n1, n2 : str
            End nodes (distinct positions).
        k : float
            Axial stiffness, N/m.
        c : float
            Axial damping, N s/m.

        Raises
        ------
        ModelError
            For coincident nodes or a negative value.
        """
        for what, v in (('axial stiffness', k), ('axial damping', c)):
            if not (np.isfinite(v) and v >= 0.0):
                raise ModelError(f'{what} {v!r} between {n1!r} and {n2!r} must be >= 0')
        d = self._coords(n2) - self._coords(n1)
        length = float(np.linalg.norm(d))
        if not length > 0.0:
            raise ModelError(f'axial spring {n1!r}-{n2!r}: the nodes coincide')
        trans = [i for i, comp in enumerate(self.components) if comp in ('x', 'y', 'z')]
        d = (d / length)[[('x', 'y', 'z').index(self.components[i]) for i in trans]]
        D = np.outer(d, d)
        pattern = np.block([[D, -D], [-D, D]])
        idx = np.concatenate([self.node_dofs(n1)[trans], self.node_dofs(n2)[trans]])
        for key, v in (('K', k), ('C', c)):
            if v > 0.0:
                self._blocks[key].append((idx, float(v) * pattern))

    def _add_two_point(self, key: str, dof_a, dof_b, value: float, what: str) -> None:
        if not (np.isfinite(value) and value >= 0.0):
            raise ModelError(f'{what} {value!r} between {dof_a!r} and {dof_b!r} must be >= 0')
        ia = self.dof_index(dof_a)
        if dof_b is None:
            self._blocks[key].append((np.array([ia]), np.array([[float(value)]])))
            return
        ib = self.dof_index(dof_b)
        if ia == ib:
            raise ModelError(f'{what} connects {dof_a!r} to itself')
        blk = float(value) * np.array([[1.0, -1.0], [-1.0, 1.0]])
        self._blocks[key].append((np.array([ia, ib]), blk))

    # ------------------------------------------------------------------ constraints
    def add_rigid_link(self, master: str, slave: str) -> None:
        r"""
        Make node ``slave`` follow the rigid motion of node ``master``.

        .. math:: u_s = u_m + \theta_m \times (x_s - x_m),\qquad \theta_s = \theta_m

        The slave DoFs are eliminated at :meth:`build`.
        """
        S = rigid_link_matrix(self._coords(slave) - self._coords(master), planar=self.planar)
        ms, ss = self.node_dofs(master), self.node_dofs(slave)
        for r, s_idx in enumerate(ss):
            terms = [(int(ms[c]), float(S[r, c])) for c in range(len(ms)) if S[r, c] != 0.0]
            self._set_dependent(int(s_idx), terms, slave)

    def add_hinge(self, node: str, release: Iterable[str] = ('ry',),
                  name: str | None = None) -> str:
        """
        Create a node coincident with ``node`` sharing all DoFs except ``release``.

        Connect one side of a joint to the returned node to model a pin
        (``release=('ry',)``) or a ball joint (all rotations released).

        Returns
        -------
        str
            Name of the new node (default ``f'{node}_h<k>'``).
        """
        release = tuple(release)
        bad = [c for c in release if c not in self.components]
        if bad:
            raise ModelError(f'hinge at {node!r}: cannot release {bad}; components are '
                             f'{self.components}')
        if name is None:
            k = 1
            while f'{node}_h{k}' in self._nodes:
                k += 1
            name = f'{node}_h{k}'
        self.add_node(name, self._coords(node))
        for comp in self.components:
            if comp not in release:
                self._set_dependent(self.dof_index((name, comp)),
                                    [(self.dof_index((node, comp)), 1.0)], name)
        return name

    def _set_dependent(self, idx: int, terms: list[tuple[int, float]], what: str) -> None:
        if idx in self._dependent:
            raise ModelError(f'{what!r}: DoF {self._dof_label(idx)!r} is already constrained')
        self._dependent[idx] = terms

    def ground(self, dofs: str | Iterable) -> None:
        """
        Fix DoFs to zero displacement (they are removed from the model).

        Parameters
        ----------
        dofs : str or iterable
            Node names (all their DoFs) and/or DoFs ``'node.comp'``.
        """
        if isinstance(dofs, (str, tuple)):
            dofs = [dofs]
        for d in dofs:
            if isinstance(d, str) and d in self._nodes:
                self._fixed.update(int(i) for i in self.node_dofs(d))
            else:
                self._fixed.add(self.dof_index(d))

    def set_damping(self, alpha: float = 0.0, beta: float = 0.0) -> None:
        """
        Set Rayleigh structural damping ``C += alpha M + beta K``.

        Parameters
        ----------
        alpha : float
            Mass coefficient, 1/s.
        beta : float
            Stiffness coefficient, s (``beta`` alone: stiffness-proportional).

        See Also
        --------
        rayleigh_coefficients
        """
        if not (alpha >= 0.0 and beta >= 0.0):
            raise ModelError(f'Rayleigh coefficients alpha={alpha!r}, beta={beta!r} '
                             f'must be >= 0')
        self.alpha, self.beta = float(alpha), float(beta)

    # ------------------------------------------------------------------ build
    def build(self, name: str, prune: bool = False) -> Substructure:
        """
        Assemble the substructure.

        Parameters
        ----------
        name : str
            Substructure name (DoF prefix).
        prune : bool
            Drop DoFs with no mass, damping or stiffness at all.

        Returns
        -------
        Substructure
            CSR matrices; ``meta['nodes']`` (coordinates by node),
            ``meta['planar']``, ``meta['grounded']`` (removed DoF names);
            ``constraint`` names every node DoF, ``u_all = T @ u``.

        Raises
        ------
        ModelError
            If the model is empty or a constraint is cyclic or grounded.
        """
        n_all = len(self._nodes) * len(self.components)
        if n_all == 0:
            raise ModelError(f'FE model {name!r} has no nodes')
        all_names = [f'{name}.{nd}.{c}' for nd in self._nodes for c in self.components]
        mats = {key: self._assemble(key, n_all) for key in ('M', 'C', 'K')}
        mats['C'] = mats['C'] + self.alpha * mats['M'] + self.beta * mats['K']
        T, kept = self._transformation(n_all)
        if T.shape[0] == T.shape[1]:
            red = mats
        else:
            red = {key: (T.T @ a @ T).tocsr() for key, a in mats.items()}
        if prune:
            used = np.flatnonzero(np.asarray(abs(red['M']).sum(1) + abs(red['C']).sum(1)
                                             + abs(red['K']).sum(1)).ravel() > 0)
            kept, T = kept[used], T[:, used].tocsr()
            red = {key: a[used][:, used].tocsr() for key, a in red.items()}
        for a in red.values():
            a.sum_duplicates()
            a.eliminate_zeros()
        meta = {'nodes': self.nodes, 'planar': self.planar,
                'grounded': tuple(all_names[i] for i in sorted(self._fixed)),
                'rayleigh': (self.alpha, self.beta)}
        return Substructure(name, tuple(all_names[i] for i in kept),
                            red['M'], red['C'], red['K'], meta,
                            constraint=Constraint(tuple(all_names), T.tocsr()))

    def _assemble(self, key: str, n: int) -> sp.csr_matrix:
        """Sum the element blocks: entries (indices (k, d), matrix (d, d)), grouped by matrix."""
        groups: dict[int, tuple[np.ndarray, list[np.ndarray]]] = {}
        for idx, blk in self._blocks[key]:
            groups.setdefault(id(blk), (blk, []))[1].append(np.atleast_2d(idx))
        rows, cols, vals = [], [], []
        for blk, idx_list in groups.values():
            idx = np.concatenate(idx_list, axis=0)
            d = idx.shape[1]
            rows.append(np.repeat(idx, d, axis=1).ravel())
            cols.append(np.tile(idx, (1, d)).ravel())
            vals.append(np.tile(np.reshape(blk, -1), len(idx)))
        if not rows:
            return sp.csr_matrix((n, n))
        return sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                             shape=(n, n)).tocsr()

    def _transformation(self, n_all: int) -> tuple[sp.csr_matrix, np.ndarray]:
        """Return ``T`` (n_all x n_kept) with ``u_all = T u_kept`` and the kept indices."""
        bad = sorted(set(self._dependent) & self._fixed)
        if bad:
            raise ModelError(f'constrained (slave) DoFs {[self._dof_label(i) for i in bad]} '
                             f'cannot be grounded; ground their master DoFs')
        free = np.ones(n_all, dtype=bool)
        free[list(self._dependent)] = False
        free[list(self._fixed)] = False
        kept = np.flatnonzero(free)
        if len(kept) == n_all:
            return sp.identity(n_all, format='csr'), kept
        col = dict(zip(kept.tolist(), range(len(kept)), strict=True))
        rows, cols, vals = [kept], [np.arange(len(kept))], [np.ones(len(kept))]
        memo: dict[int, dict[int, float]] = {}
        for s in self._dependent:
            terms = [(col[m], c) for m, c in self._resolve(s, memo, ()).items() if m in col]
            rows.append(np.full(len(terms), s))
            cols.append(np.array([t[0] for t in terms], dtype=int))
            vals.append(np.array([t[1] for t in terms], dtype=float))
        T = sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                          shape=(n_all, len(kept))).tocsr()
        return T, kept

    def _resolve(self, i: int, memo: dict, stack: tuple) -> dict[int, float]:
        if i not in self._dependent:
            return {i: 1.0}
        if i in memo:
            return memo[i]
        if i in stack:
            raise ModelError(f'cyclic constraints through DoF {self._dof_label(i)!r}')
        out: dict[int, float] = {}
        for m, coef in self._dependent[i]:
            for mm, c2 in self._resolve(m, memo, stack + (i,)).items():
                out[mm] = out.get(mm, 0.0) + coef * c2
        memo[i] = out
        return out

    def _dof_label(self, idx: int) -> str:
        nd = len(self.components)
        return f'{list(self._nodes)[idx // nd]}.{self.components[idx % nd]}'

    def _coords(self, node: str) -> np.ndarray:
        try:
            return self._nodes[node]
        except KeyError:
            raise ModelError(f'unknown node {node!r}; add it with add_node first') from None
