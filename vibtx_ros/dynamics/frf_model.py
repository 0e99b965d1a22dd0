r"""
Coupled models with FRF-only substructures (measured or exported UFF 58), coupled by LM-FBS.

A config substructure ``type: frf`` names a UFF 58 file holding a square
receptance matrix (m/N, rad/N m ...) over the substructure's interface DoFs,
for example one written by ``vibtx export-uff`` or measured on the implement
and linkage::

    rear_machine:
      type: frf
      file: rear_machine.uff          # relative to the config file
      dofs: {n1.z: rear_machine.P.z}  # optional renames (file name -> DoF name)

The model-based substructures are coupled by primal assembly as usual
(:func:`vibtx_ros.dynamics.config.couple`); at each frequency their
receptance :math:`Y_m = T D_{ff}^{-1} T^T` (wheel contacts held, ``T`` adding
dependent DoFs such as ``tractor.P.z``) and the FRF substructures'
receptances, linearly interpolated from the file's lines, are coupled by
LM-FBS (:func:`vibtx_ros.dynamics.coupling.lmfbs`):

.. math:: Y_c = Y - Y B^T (B Y B^T)^{-1} B Y .

Force channels give the inertance :math:`-\omega^2 Y_c`; a ground channel
acts on the model part through :math:`-D_{fg}` (its springs and dampers to
the ground), giving the displacement transmissibility. Below the file's
lowest line its lowest line is used; above its highest line is an error.
``partition()`` (used for impulse-response length estimates) describes the
model-based part only, and the rigid-body check of ``load_model`` is not
applied (an FRF matrix has no stiffness matrix to inspect).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from vibtx_ros.dynamics.coupling import lmfbs
from vibtx_ros.dynamics.frf import FRF
from vibtx_ros.dynamics.model import QUANTITIES, CoupledModel
from vibtx_ros.dynamics.models.common import constraint_rows
from vibtx_ros.errors import ConfigError, ModelError

__all__ = ['FRFCoupledModel', 'interpolate_frf', 'load_frf_model']


def interpolate_frf(frf: FRF, f_hz: np.ndarray) -> np.ndarray:
    """
    Receptance of ``frf`` at ``f_hz`` by linear interpolation of re and im.

    Frequencies below the first line take the first line; above the last
    line raise.

    Returns
    -------
    numpy.ndarray
        ``(n_freq, n_out, n_in)`` complex.

    Raises
    ------
    ModelError
        For frequencies above the file's range.
    """
    f = np.asarray(f_hz, dtype=float)
    src = frf.f_hz
    if f.size and f.max() > src[-1] * (1 + 1e-12):
        raise ModelError(f'FRF substructure ({frf.meta.get("source", "?")}): asked for '
                         f'{f.max():g} Hz, the data end at {src[-1]:g} Hz; export or measure '
                         f'a wider band')
    fc = np.clip(f, src[0], src[-1])
    n_o, n_i = frf.data.shape[1:]
    flat = frf.data.reshape(len(src), -1)
    out = np.empty((len(f), flat.shape[1]), dtype=complex)
    for k in range(flat.shape[1]):
        out[:, k] = np.interp(fc, src, flat[:, k].real) + 1j * np.interp(fc, src, flat[:, k].imag)
    return out.reshape(len(f), n_o, n_i)


@dataclass
class FRFCoupledModel(CoupledModel):
    """
    A :class:`CoupledModel` whose ``frf_to_output`` couples FRF substructures by LM-FBS.

    Parameters
    ----------
    system, grounded, inputs, output, name, meta
        As :class:`CoupledModel`, ``system`` being the model-based part.
    parts : dict
        FRF substructure name -> receptance :class:`FRF` (square).
    pairs : tuple of (str, str)
        Couplings that involve FRF DoFs.
    """

    parts: dict = field(default_factory=dict)
    pairs: tuple = ()

    def __post_init__(self):
        self.grounded = tuple(self.grounded)
        self.inputs = tuple(self.inputs)
        self.meta = {} if self.meta is None else self.meta
        frf_dofs = {d for h in self.parts.values() for d in h.outputs}
        names = set(constraint_rows(self.system)[0]) | set(self.system.dofs) | frf_dofs
        for ch in self.channels:
            if ch.quantity not in QUANTITIES:
                raise ModelError(f'channel {ch.name!r}: quantity {ch.quantity!r}')
            if ch.dof not in names:
                raise ModelError(f'channel {ch.name!r}: no DoF {ch.dof!r}')
        if self.output.dof not in names or self.output.dof in self.grounded:
            raise ModelError(f'output DoF {self.output.dof!r} is not a free DoF')
        for a, b in self.pairs:
            for d in (a, b):
                if d not in names:
                    raise ModelError(f'coupling DoF {d!r} is not a DoF of the model or of '
                                     f'the FRF substructures {list(self.parts)}')

    def frf_to_output(self, f_hz, channels=None) -> np.ndarray:
        """
        FRFs from each input channel to the output acceleration, by LM-FBS.

        See :meth:`CoupledModel.frf_to_output` for units and shapes.
        """
        chans = self.channels if channels is None else [self.channel(c) for c in channels]
        f = np.asarray(f_hz, dtype=float).ravel()
        w = 2 * np.pi * f
        p = self.partition()
        free = list(self.free)
        frf_dofs = [d for h in self.parts.values() for d in h.outputs]
        names, T = constraint_rows(self.system)
        pos = {d: k for k, d in enumerate(names)}
        fidx = p['free']
        model_named = list(free)
        for d in [x for pr in self.pairs for x in pr] + [c.dof for c in chans] + [
                self.output.dof]:
            if d not in frf_dofs and d not in model_named:
                model_named.append(d)
        Tn = np.zeros((len(model_named), len(free)))
        for r, d in enumerate(model_named):
            if d in free:
                Tn[r, free.index(d)] = 1.0
            else:
                Tn[r] = T[pos[d]].toarray().ravel()[fidx]
        D = (-(w[:, None, None] ** 2) * p['Mff'] + 1j * w[:, None, None] * p['Cff']
             + p['Kff'])
        Ym = Tn @ np.linalg.inv(D) @ Tn.T
        dofs = model_named + frf_dofs
        n_m = len(model_named)
        Y = np.zeros((len(f), len(dofs), len(dofs)), dtype=complex)
        Y[:, :n_m, :n_m] = Ym
        k = n_m
        for h in self.parts.values():
            n = len(h.outputs)
            Y[:, k:k + n, k:k + n] = interpolate_frf(h, f)
            k += n
        ins = list(dict.fromkeys(free + [c.dof for c in chans if c.quantity == 'force']))
        Yc = lmfbs(Y, dofs, self.pairs, outputs=[self.output.dof], inputs=ins)[:, 0, :]
        col = {d: i for i, d in enumerate(ins)}
        out = np.empty((len(f), len(chans)), dtype=complex)
        gi = {d: i for i, d in enumerate(self.grounded)}
        nf = len(free)
        for j, ch in enumerate(chans):
            if ch.quantity == 'force':
                out[:, j] = -(w ** 2) * Yc[:, col[ch.dof]]
            else:
                g = gi[ch.dof]
                rhs = -(-(w[:, None] ** 2) * p['Mfg'][:, g] + 1j * w[:, None] * p['Cfg'][:, g]
                        + p['Kfg'][:, g])
                out[:, j] = np.einsum('fi,fi->f', Yc[:, :nf], rhs)
        return out


def _read_part(cfg: dict, name: str):
    from vibtx_ros.dynamics.uff import read_uff58  # noqa: PLC0415

    s = cfg['substructures'][name]
    p = s['params']
    path = Path(p['file'])
    if not path.is_absolute():
        path = Path(cfg['path']).parent / path
    where = f'{s["where"]}: substructures.{name}.file'
    try:
        h = read_uff58(path)
    except ConfigError as exc:
        raise ConfigError(f'{where}: {exc}') from None
    if h.kind != p['kind'] and {h.kind, p['kind']} <= {'receptance', 'mobility', 'inertance'}:
        h = h.convert(p['kind'])
    if h.kind not in ('receptance', 'mobility', 'inertance'):
        raise ConfigError(f'{where}: {str(path)!r} holds {h.kind} data; a substructure needs '
                          f'a receptance (or mobility/inertance) matrix')
    h = h.to_receptance()
    ren = p['dofs']
    outs = [ren.get(d, d) for d in h.outputs]
    ins = [ren.get(d, d) for d in h.inputs]
    if outs != ins:
        raise ConfigError(f'{where}: the FRF matrix must be square over one DoF list '
                          f'(outputs {outs[:4]}..., inputs {ins[:4]}...)')
    bad = [d for d in outs if not d.startswith(f'{name}.')]
    if bad:
        raise ConfigError(f'{where}: DoFs {bad[:4]} do not start with {name + "."!r}; rename '
                          f'them with substructures.{name}.dofs')
    return FRF(h.f_hz, h.data, outs, ins, 'receptance', dict(h.meta))


def load_frf_model(cfg: dict, *, reduce: bool = True, n_modes: int | None = None
                   ) -> FRFCoupledModel:
    """
    Build an :class:`FRFCoupledModel` from a validated config with ``type: frf`` parts.

    Parameters
    ----------
    cfg : dict
        :func:`vibtx_ros.dynamics.config.load_config` result.
    reduce, n_modes
        For the model-based substructures, as in ``load_model``.

    Returns
    -------
    FRFCoupledModel
        The model.

    Raises
    ------
    ConfigError
        For unreadable files, bad DoF names or couplings.
    """
    from vibtx_ros.dynamics.config import _io, couple, load_substructures  # noqa: PLC0415

    parts = {n: _read_part(cfg, n) for n, s in cfg['substructures'].items()
             if s['type'] == 'frf'}
    frf_dofs = {d for h in parts.values() for d in h.outputs}
    subs = load_substructures(cfg, reduce=reduce, n_modes=n_modes)
    prescribed = tuple(d for s in subs.values() for d in s.meta.get('prescribed', ()))
    inner = [tuple(pr) for pr in cfg['couplings'] if not (set(pr) & frf_dofs)]
    outer = tuple(tuple(pr) for pr in cfg['couplings'] if set(pr) & frf_dofs)
    try:
        system = couple(list(subs.values()), inner, name=cfg['name'], keep=prescribed)
    except ModelError as exc:
        raise ConfigError(f'{cfg["path"]}: couplings: {exc}') from None
    inputs, output = _io(cfg, system, prescribed, extra=sorted(frf_dofs))
    meta = {'config': cfg, 'substructures': subs, 'frf_parts': parts, 'reduced': bool(reduce),
            'path': cfg['path']}
    try:
        return FRFCoupledModel(system, prescribed, inputs, output, cfg['name'], meta,
                               parts=parts, pairs=outer)
    except ModelError as exc:
        raise ConfigError(f'{Path(cfg["path"]).name}: {exc}') from None
