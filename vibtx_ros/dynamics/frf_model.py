# SPDX-License-Identifier: Apache-2.0
r"""
FRF models: measured or exported receptances coupled by LM-FBS, or measured FRFs to the seat.

A config substructure ``type: frf`` names a UFF 58 file holding a square
receptance matrix (m/N, rad/N m ...) over the substructure's interface DoFs,
for example one written by ``vibtx export-uff`` or measured on the implement
and linkage::

    rear_machine:
      type: frf
      file: rear_machine.uff          # relative to the config file
      dofs: {n1.z: rear_machine.P.z}  # optional renames (file name -> DoF name)
      prescribed: []                  # DoFs of the file driven by ground inputs
      behind_hitch: {}                # their distance behind the tractor's P, m (simulate)

The model-based substructures are coupled by primal assembly as usual
(:func:`vibtx_ros.dynamics.coupling.primal_assembly`); at each frequency
their receptance :math:`Y_m = T D_{ff}^{-1} T^T` (wheel contacts held,
``T`` adding dependent DoFs such as ``tractor.P.z``) and the FRF parts'
receptances (:func:`interpolate_frf`) are coupled by LM-FBS
(:func:`vibtx_ros.dynamics.coupling.lmfbs`):

.. math:: Y_c = Y - Y B^T (B Y B^T)^{-1} B Y .

Force channels give the inertance :math:`-\omega^2 Y_c`. A ground channel on
the model part acts as the load :math:`-D_{fg} e_g` (its springs and dampers
to the ground), giving the displacement transmissibility; a ground channel
on a prescribed DoF ``T`` of an FRF part (exported free, e.g. a trailer's
``zT``) is :math:`Y_c[o, T] / Y_c[T, T]` with the other prescribed DoFs held
(grounding pairs): prescribing ``T`` is applying whatever force moves it by
one unit. On the file's own lines this is exact; between lines the files
are interpolated.

The predictor's ``frf_file`` (measured FRFs from each input DoF to the seat:
displacement transmissibility for ground channels, inertance or receptance
for force channels) is an FRF model too (:func:`measured_model`).

An FRF model has no state space: ``vibtx modes`` refuses (its poles are
not known), ``vibtx simulate`` runs it through its impulse responses, and
the FIR designer uses its band (:attr:`FRFModel.band_hz`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from vibtx_ros.dynamics.coupling import lmfbs
from vibtx_ros.dynamics.frf import FRF
from vibtx_ros.dynamics.model import InputSpec, Model, OutputSpec
from vibtx_ros.dynamics.partition import Partition
from vibtx_ros.dynamics.state_space import StateSpace
from vibtx_ros.dynamics.system import Substructure, constraint_rows
from vibtx_ros.errors import ConfigError, ModelError

__all__ = ['FRFModel', 'interpolate_frf', 'measured_model', 'read_part']

_POWER = {'receptance': 0, 'mobility': 1, 'inertance': 2}


def interpolate_frf(frf: FRF, f_hz: np.ndarray) -> np.ndarray:
    """
    FRF data at ``f_hz`` by linear interpolation of re and im: the one rule for measured data.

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
        raise ModelError(f'FRF data ({frf.meta.get("source", "?")}): asked for '
                         f'{f.max():g} Hz, the data end at {src[-1]:g} Hz; export or measure '
                         f'a wider band')
    fc = np.clip(f, src[0], src[-1])
    n_o, n_i = frf.data.shape[1:]
    flat = frf.data.reshape(len(src), -1)
    out = np.empty((len(f), flat.shape[1]), dtype=complex)
    for k in range(flat.shape[1]):
        out[:, k] = np.interp(fc, src, flat[:, k].real) + 1j * np.interp(fc, src, flat[:, k].imag)
    return out.reshape(len(f), n_o, n_i)


@dataclass(eq=False)
class FRFModel(Model):
    """
    A model answered from FRF data: LM-FBS coupling of receptances, or FRFs to the seat.

    Parameters
    ----------
    inputs, output, name
        As :class:`~vibtx_ros.dynamics.model.MatrixModel`.
    system : Substructure, optional
        The model-based part, coupled by primal assembly (None: none).
    grounded : tuple of str
        Prescribed DoFs of ``system``.
    parts : dict
        FRF substructure name -> square receptance :class:`FRF`.
    part_prescribed : tuple of str
        DoFs of the FRF parts with prescribed motion (held unless driven).
    pairs : tuple of (str, str)
        Couplings that involve FRF DoFs.
    seat : FRF, optional
        Measured FRFs to the output DoF per input DoF (``frf_file``); when set,
        ``frf_to_output`` interpolates them and ``parts`` are not used.
    config : dict, optional
        The validated config.
    substructures : dict
        The model-based components.
    meta : dict
        Provenance.
    extra_outputs : tuple of OutputSpec
        The outputs after the first (:attr:`Model.outputs`); measured FRFs to the seat
        (``seat``) answer the first only.
    """

    inputs: tuple[InputSpec, ...]
    output: OutputSpec
    name: str = 'model'
    system: Substructure | None = None
    grounded: tuple[str, ...] = ()
    parts: dict = field(default_factory=dict)
    part_prescribed: tuple[str, ...] = ()
    pairs: tuple = ()
    seat: FRF | None = None
    config: dict | None = None
    substructures: dict = field(default_factory=dict)
    reduced: bool = False
    n_modes: int | None = None
    meta: dict = field(default_factory=dict)
    extra_outputs: tuple[OutputSpec, ...] = ()

    def __post_init__(self):
        self.inputs = tuple(self.inputs)
        self.extra_outputs = tuple(self.extra_outputs)
        self.grounded = tuple(self.grounded)
        self.part_prescribed = tuple(self.part_prescribed)
        ind, dep = self.dof_names()
        names = set(ind) | set(dep)
        for ch in self.channels:
            _ = ch.kind  # an unknown quantity raises here, naming the channel
            if ch.dof not in names:
                raise ModelError(f'channel {ch.name!r}: no DoF {ch.dof!r}')
            if ch.motion != (ch.dof in self.prescribed):
                raise ModelError(f'channel {ch.name!r}: a {ch.quantity} input on {ch.dof!r} '
                                 f'needs {"a prescribed" if ch.motion else "a free"}'
                                 f" DoF (FRF parts: list it under the part's prescribed)")
        if self.output.dof not in names or self.output.dof in self.prescribed:
            raise ModelError(f'output DoF {self.output.dof!r} is not a free DoF')
        for out in self.extra_outputs:
            unknown = [d for d, _ in out.terms if d not in names]
            if unknown:
                raise ModelError(f'output {out.name!r}: no DoF {unknown[0]!r} in the model')
        for a, b in self.pairs:
            for d in (a, b):
                if d not in names:
                    raise ModelError(f'coupling DoF {d!r} is not a DoF of the model or of '
                                     f'the FRF substructures {list(self.parts)}')
        if self.seat is not None:
            self._seat_columns(self.channels)

    # -- what the model is ---------------------------------------------------------------
    @property
    def prescribed(self) -> tuple[str, ...]:
        """Prescribed DoFs of the model part and of the FRF parts."""
        if self.seat is not None:
            return tuple(c.dof for c in self.channels if c.motion)
        return self.grounded + self.part_prescribed

    @property
    def frf_dofs(self) -> tuple[str, ...]:
        """DoFs of the FRF parts."""
        return tuple(d for h in self.parts.values() for d in h.outputs)

    def dof_names(self) -> tuple[tuple[str, ...], tuple[str, ...]]:
        """Model-part and FRF-part DoFs, and the model part's dependent DoFs."""
        if self.seat is not None:
            return (tuple(dict.fromkeys([self.output.dof] + [c.dof for c in self.channels])),
                    ())
        ind = (self.system.dofs if self.system is not None else ()) + self.frf_dofs
        dep = ()
        if self.system is not None:
            own = set(self.system.dofs)
            dep = tuple(d for d in constraint_rows(self.system)[0] if d not in own)
        return ind, dep

    @property
    def band_hz(self) -> tuple[float, float]:
        """Lines common to every FRF part (or the seat FRFs), Hz."""
        data = [self.seat] if self.seat is not None else list(self.parts.values())
        return (max(float(h.f_hz[0]) for h in data), min(float(h.f_hz[-1]) for h in data))

    def why_not(self, what: str) -> str:
        """Say why an FRF model cannot do ``what``, and what to run instead."""
        src = 'measured FRFs to the seat' if self.seat is not None else (
            f'FRF substructures {list(self.parts)} coupled by LM-FBS')
        if what == 'modes':
            return (f'model {self.name!r} is an FRF model ({src}): it has no matrices and its '
                    f'coupled poles are not identified; read the peaks of `vibtx frf` '
                    f'(every input to the output), or run `vibtx modes` on the model-based '
                    f'config the FRFs came from')
        return f'model {self.name!r} is an FRF model ({src}): {what} needs a matrix model'

    def kinds(self, input_dof: str) -> tuple[str, ...]:
        """Return the kinds an FRF model answers: no force transmissibility."""
        if input_dof in self.prescribed:
            return ('transmissibility',)
        return ('receptance', 'mobility', 'inertance')

    # -- FRFs ----------------------------------------------------------------------------
    def frf_to_output(self, f_hz, channels: Sequence[str] | None = None) -> np.ndarray:
        """
        FRFs from input channels to the output acceleration, ``(n_freq, n_channels)``.

        LM-FBS of the interpolated parts (or the interpolated seat FRFs); see
        :meth:`vibtx_ros.dynamics.model.Model.frf_to_output` for units.

        Raises
        ------
        ModelError
            For frequencies above the data (:func:`interpolate_frf`).
        """
        chans = self._chans(channels)
        f = np.asarray(f_hz, dtype=float).ravel()
        if self.seat is not None:
            cols = self._seat_columns(chans)
            return interpolate_frf(self.seat, f)[:, 0, cols]
        out = np.empty((len(f), len(chans)), dtype=complex)
        o = self.output.dof
        for j, ch in enumerate(chans):
            out[:, j] = self._frf(o, ch.dof, 'transmissibility' if ch.dof in self.prescribed
                                  else 'inertance', f)
        return out

    def _seat_columns(self, chans) -> list[int]:
        h = self.seat
        if self.output.dof not in h.outputs:
            raise ConfigError(f'frf_file: no FRF to the output DoF {self.output.dof!r}; it has '
                              f'outputs {list(h.outputs)}')
        cols = []
        for ch in chans:
            if ch.dof not in h.inputs:
                raise ConfigError(f'frf_file: no FRF from {ch.dof!r} (channel {ch.name!r}); it '
                                  f'has inputs {list(h.inputs)}')
            cols.append(h.inputs.index(ch.dof))
        return cols

    def _frf(self, out: str, inp: str, kind: str, f: np.ndarray) -> np.ndarray:
        if self.seat is not None:
            raise ModelError(f'model {self.name!r} holds measured FRFs to '
                             f'{self.output.dof!r} only; {out!r} is not it')
        if kind == 'transmissibility':
            if inp in self.grounded:  # the model part's ground acting through its springs
                Yc = self._coupled(f, [out], [], ground=[inp])
                return Yc[:, 0, 0]
            Yc = self._coupled(f, [out, inp], [out, inp], release=inp)
            return Yc[:, 0, 1] / Yc[:, 1, 1]
        Yc = self._coupled(f, [out], [inp])[:, 0, 0]
        with np.errstate(divide='ignore', invalid='ignore'):
            return Yc * (2j * np.pi * f) ** _POWER[kind]

    @cached_property
    def _model_part(self) -> tuple[StateSpace, np.ndarray, dict] | None:
        if self.system is None:
            return None
        ss = StateSpace(Partition(self.system, self.grounded), name=self.name)
        names, T = constraint_rows(self.system)
        return ss, T.toarray()[:, ss.part.f], {d: k for k, d in enumerate(names)}

    def _coupled(self, f: np.ndarray, outputs: Sequence[str], inputs: Sequence[str], *,
                 ground: Sequence[str] = (), release: str | None = None) -> np.ndarray:
        """
        Coupled receptance block ``(n_freq, n_out, n_in + n_ground)``.

        ``ground``: model-part prescribed DoFs whose unit motion is a load
        (appended columns); ``release``: the FRF-part prescribed DoF left free
        (the others are held).
        """
        frf_dofs = self.frf_dofs
        fset = set(frf_dofs)
        wanted = [d for pr in self.pairs for d in pr] + list(outputs) + list(inputs)
        named = list(dict.fromkeys(d for d in wanted if d not in fset))
        dofs = named + list(frf_dofs)
        n_m, n = len(named), len(dofs)
        Y = np.zeros((len(f), n, n), dtype=complex)
        loads = np.zeros((len(f), n, len(ground)), dtype=complex)
        mp = self._model_part
        if named:
            if mp is None:
                raise ModelError(f'model {self.name!r}: DoFs {named[:4]} are not DoFs of the '
                                 f'FRF substructures {list(self.parts)}')
            ss, T, pos = mp
            R = T[[pos[d] for d in named]]
            part = ss.part
            g = part.fixed_index(list(ground)) if ground else np.zeros(0, dtype=int)
            P = (np.hstack([R.T, -part.Kfg[:, g]]),
                 np.hstack([np.zeros_like(R.T), -part.Cfg[:, g]]),
                 np.hstack([np.zeros_like(R.T), -part.Mfg[:, g]]))
            X, _ = ss.solve(f, R, P)
            Y[:, :n_m, :n_m] = X[:, :, :n_m]
            loads[:, :n_m] = X[:, :, n_m:]
        k = n_m
        for h in self.parts.values():
            m = len(h.outputs)
            Y[:, k:k + m, k:k + m] = interpolate_frf(h, f)
            k += m
        pairs = list(self.pairs) + [(d, None) for d in self.part_prescribed if d != release]
        return lmfbs(Y, dofs, pairs, outputs=list(outputs), inputs=list(inputs), loads=loads)


def read_part(cfg: dict, name: str) -> FRF:
    """Read the receptance of FRF substructure ``name`` of a validated config (renamed DoFs)."""
    from vibtx_ros.dynamics.uff import read_uff58  # noqa: PLC0415 -- start-up: dynamics.uff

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
    pres = [d if d.startswith(f'{name}.') else f'{name}.{d}' for d in p.get('prescribed', [])]
    missing = [d for d in pres if d not in outs]
    if missing:
        raise ConfigError(f'{s["where"]}: substructures.{name}.prescribed: {missing} are not '
                          f'DoFs of {str(path)!r} ({outs[:6]}...)')
    meta = dict(h.meta, source=str(path), prescribed=tuple(pres))
    return FRF(h.f_hz, h.data, outs, ins, 'receptance', meta)


def measured_model(model: Model, frf: FRF) -> FRFModel:
    """
    Build the FRF model of measured FRFs to the seat, with the inputs and output of ``model``.

    Parameters
    ----------
    model : Model
        Declares the channels (their DoFs), their topics and the output.
    frf : FRF
        Seat acceleration per unit input, per input DoF: displacement
        transmissibility for ground channels, inertance (or receptance or
        mobility, converted) for force channels.

    Returns
    -------
    FRFModel
        Answers ``frf_to_output`` by :func:`interpolate_frf`.

    Raises
    ------
    ConfigError
        If the file lacks the output or a channel's DoF, or gives a receptance
        for a ground channel.
    """
    kind = frf.kind
    if kind in ('receptance', 'mobility'):
        grounds = [c.name for c in model.channels if c.motion]
        if grounds:
            raise ConfigError(f'frf_file: channels {grounds} need a transmissibility, the '
                              f'file holds a {kind}')
        frf = frf.to_inertance()
    elif kind not in ('inertance', 'transmissibility'):
        raise ConfigError(f'frf_file: {kind} data; give transmissibilities (ground '
                          f'channels) and inertances (force channels) to the seat')
    return FRFModel(model.inputs, model.output, model.name, seat=frf, config=model.config,
                    meta={'frf_file': frf.meta.get('source', '')})
