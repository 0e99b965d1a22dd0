# SPDX-License-Identifier: Apache-2.0
"""
Recompute the paper's Figures 5-10 from the model configs.

Same quantities and pairs as the paper (§4), magnitudes on log axes:

* Fig. 5: displacement transmissibilities front/rear wheel ground motion ->
  frame CoG ``z2`` and seat ``z1`` (``tractor.yaml``);
* Fig. 6: force transmissibilities, horizontal and vertical force on the
  implement CoG ``O`` -> x and z reactions at the tractor-side pivots
  ``P1, P2, P4, P6`` (one of each kind; the others mirror them), pivots
  blocked (rear linkage of ``rear_mounted.yaml``);
* Fig. 7: force on the front machine's connection point ``C`` -> reactions
  at ``A`` (``front_mounted.yaml``);
* Fig. 8: force on the trailer axle point ``D`` -> reactions at the hitch
  coupling point ``P``, trailer on its wheels (``trailed.yaml``);
* Figs 9, 10: inertances from vertical force and pitch moment at ``O`` (rear)
  and ``Q`` (front) to the accelerations of ``z1`` and ``z2`` of the coupled
  models reduced with 10 fixed-interface modes (§4.3).

A force on a dependent point (``C``, rigid with ``Q``) is applied as the
equivalent force and moment on the independent DoFs (the transpose of its
constraint row). :func:`make_figures` writes ``fig5.png`` .. ``fig10.png``
(matplotlib, Agg) and ``figures.json`` with every curve's peak frequencies.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.signal import find_peaks

from vibtx_ros.dynamics.config import load_component, load_model
from vibtx_ros.dynamics.frf import (
    displacement_transmissibility,
    force_transmissibility,
    receptance,
)
from vibtx_ros.dynamics.system import constraint_rows
from vibtx_ros.dynamics.system import Substructure
from vibtx_ros.files.jsonio import write_json

__all__ = ['Curve', 'Figure', 'compute_figures', 'make_figures', 'peak_frequencies']

#: Frequency grids, Hz (log spaced).
GRIDS = {'tractor': (0.1, 20.0), 'linkage': (0.5, 200.0), 'coupled': (0.2, 50.0)}


@dataclass(frozen=True)
class Curve:
    """One FRF magnitude curve: ``|H(f)|`` with its input/output names and unit."""

    label: str
    input: str
    output: str
    f_hz: np.ndarray
    value: np.ndarray
    unit: str

    @property
    def mag(self) -> np.ndarray:
        """Magnitude ``|H|``."""
        return np.abs(self.value)


@dataclass(frozen=True)
class Figure:
    """One paper figure: panels of curves with axis labels."""

    name: str
    title: str
    config: str
    panels: list[tuple[str, str, list[Curve]]] = field(default_factory=list)

    def curves(self) -> list[Curve]:
        """All curves of all panels."""
        return [c for _, _, cs in self.panels for c in cs]

    def curve(self, input: str, output: str) -> Curve:  # noqa: A002
        """Return the curve for an input/output pair (short names such as ``'O.z'``)."""
        for c in self.curves():
            if c.input.endswith(input) and c.output.endswith(output):
                return c
        raise KeyError(f'{self.name}: no curve {input} -> {output}')


def peak_frequencies(f_hz: np.ndarray, mag: np.ndarray, prominence: float = 0.02
                     ) -> list[float]:
    """
    Frequencies of the local maxima of a magnitude curve, Hz.

    Parameters
    ----------
    f_hz, mag : numpy.ndarray
        Frequencies and magnitudes.
    prominence : float
        Minimum prominence in decades of ``log10 mag`` (0.02: about 5 %).

    Returns
    -------
    list of float
        Peak frequencies, ascending.
    """
    y = np.log10(np.maximum(mag, 1e-300))
    idx, _ = find_peaks(y, prominence=prominence)
    return [float(f_hz[i]) for i in idx]


def _grid(kind: str, n: int) -> np.ndarray:
    lo, hi = GRIDS[kind]
    return np.logspace(np.log10(lo), np.log10(hi), n)


def _short(dof: str) -> str:
    return dof.split('.', 1)[1]


def _load_vector(sub: Substructure, dof: str) -> dict[str, float]:
    """Generalized force on ``sub``'s DoFs of a unit force on (possibly dependent) ``dof``."""
    names, T = constraint_rows(sub)
    row = T[list(names).index(dof)].toarray().ravel()
    return {sub.dofs[k]: float(v) for k, v in enumerate(row) if abs(v) > 1e-14}


def fig5(n: int) -> Figure:
    """Displacement transmissibilities wheels -> z2, z1 (tractor alone)."""
    f = _grid('tractor', n)
    sub = load_component('tractor', 'tractor')
    T = displacement_transmissibility(sub, f, ['tractor.z2', 'tractor.z1'],
                                      ['tractor.zF', 'tractor.zR'])
    fig = Figure('fig5', 'Fig. 5: displacement transmissibility, wheels to frame and seat',
                 'tractor')
    for out, lab in (('tractor.z2', 'frame CoG z2'), ('tractor.z1', 'seat z1')):
        cs = [Curve(f'{w} wheel -> {_short(out)}', b, out, f, T.get(out, b), '-')
              for w, b in (('front', 'tractor.zF'), ('rear', 'tractor.zR'))]
        fig.panels.append((f'to {lab}', '|T^d| (-)', cs))
    return fig


def fig6(n: int) -> Figure:
    """Force transmissibilities O (x, z) -> reactions at P1, P2, P4, P6 (x, z)."""
    f = _grid('linkage', n)
    sub = load_component('rear_mounted', 'rear_machine', variant='pivots')
    name = sub.name
    blocked = [f'{name}.P{i}.{c}' for i in range(1, 8)
               for c in ('x', 'y', 'z', 'rx', 'ry', 'rz')]
    T = force_transmissibility(sub, f, blocked, [f'{name}.O.x', f'{name}.O.z'])
    fig = Figure('fig6', 'Fig. 6: force transmissibility, implement CoG O to pivots P_i',
                 'rear_mounted')
    for fin, lab in (('x', 'horizontal'), ('z', 'vertical')):
        cs = [Curve(f'O.{fin} -> P{i}.{c}', f'{name}.O.{fin}', f'{name}.P{i}.{c}', f,
                    T.get(f'{name}.P{i}.{c}', f'{name}.O.{fin}'), '-')
              for i in (1, 2, 4, 6) for c in ('x', 'z')]
        fig.panels.append((f'{lab} force on O', '|T^F| (-)', cs))
    return fig


def _dependent_force_transmissibility(sub: Substructure, f: np.ndarray, blocked: list[str],
                                      forces: list[str], grounded=()) -> dict:
    """T^F for forces on possibly dependent DoFs: (reaction, force) -> (n_freq,) complex."""
    loads = {d: _load_vector(sub, d) for d in forces}
    real = sorted({k for v in loads.values() for k in v} - set(blocked))
    T = force_transmissibility(sub, f, blocked, real, grounded=grounded)
    out = {}
    for d, vec in loads.items():
        for b in blocked:
            out[(b, d)] = sum(c * T.get(b, k) for k, c in vec.items() if k in real)
    return out


def fig7(n: int, config: str = 'front_mounted') -> Figure:
    """Force transmissibilities C (x, z) -> A (x, z), front linkage of ``config``."""
    f = _grid('linkage', n)
    sub = load_component(config, 'front_machine', variant='unheld')
    name = sub.name
    blocked = [f'{name}.A.{c}' for c in ('x', 'y', 'z', 'rx', 'ry', 'rz')]
    T = _dependent_force_transmissibility(sub, f, blocked, [f'{name}.C.x', f'{name}.C.z'])
    fig = Figure('fig7', 'Fig. 7: force transmissibility, front implement point C to A',
                 config)
    for fin, lab in (('x', 'horizontal'), ('z', 'vertical')):
        cs = [Curve(f'C.{fin} -> A.{c}', f'{name}.C.{fin}', f'{name}.A.{c}', f,
                    T[(f'{name}.A.{c}', f'{name}.C.{fin}')], '-') for c in ('x', 'z')]
        fig.panels.append((f'{lab} force on C', '|T^F| (-)', cs))
    return fig


def fig8(n: int) -> Figure:
    """Force transmissibilities D (x, z) -> P (x, z), trailed machine on its wheels."""
    f = _grid('linkage', n)
    sub = load_component('trailed', 'trailed', variant='unheld')
    name = sub.name
    blocked = [f'{name}.P.{c}' for c in ('x', 'y', 'z', 'rx', 'ry', 'rz')]
    T = force_transmissibility(sub, f, blocked, [f'{name}.D.x', f'{name}.D.z'],
                               grounded=sub.prescribed)
    fig = Figure('fig8', 'Fig. 8: force transmissibility, trailer axle point D to hitch P',
                 'trailed')
    for fin, lab in (('x', 'horizontal'), ('z', 'vertical')):
        cs = [Curve(f'D.{fin} -> P.{c}', f'{name}.D.{fin}', f'{name}.P.{c}', f,
                    T.get(f'{name}.P.{c}', f'{name}.D.{fin}'), '-') for c in ('x', 'z')]
        fig.panels.append((f'{lab} force on D', '|T^F| (-)', cs))
    return fig


def _coupled(config: str, machine: str, node: str, title: str, fname: str, n: int) -> Figure:
    f = _grid('coupled', n)
    model = load_model(config, n_modes=10)
    ins = [f'{machine}.{node}.z', f'{machine}.{node}.ry']
    outs = ['tractor.z1', 'tractor.z2']
    H = receptance(model.system, f, outs, ins, grounded=model.grounded).to_inertance()
    fig = Figure(fname, title, config)
    for inp, lab, unit in ((ins[0], f'vertical force on {node}', '(m/s^2)/N'),
                           (ins[1], f'pitch moment on {node}', '(m/s^2)/(N m)')):
        cs = [Curve(f'{node}.{inp.rsplit(".", 1)[1]} -> {_short(o)}', inp, o, f, H.get(o, inp),
                    unit) for o in outs]
        fig.panels.append((lab, f'|A| {unit}', cs))
    return fig


def fig9(n: int) -> Figure:
    """Inertances O (z, ry) -> z1, z2 of tractor + rear-mounted machine."""
    return _coupled('rear_mounted', 'rear_machine', 'O',
                    'Fig. 9: inertance, tractor + rear-mounted machine', 'fig9', n)


def fig10(n: int) -> Figure:
    """Inertances Q (z, ry) -> z1, z2 of tractor + front-mounted machine."""
    return _coupled('front_mounted', 'front_machine', 'Q',
                    'Fig. 10: inertance, tractor + front-mounted machine', 'fig10', n)


def compute_figures(n_freq: int = 1200) -> dict[str, Figure]:
    """
    Compute the data of Figures 5-10.

    Parameters
    ----------
    n_freq : int
        Points per curve (log-spaced grids of :data:`GRIDS`).

    Returns
    -------
    dict
        ``'fig5'`` .. ``'fig10'`` -> :class:`Figure`.
    """
    return {fn.__name__: fn(n_freq) for fn in (fig5, fig6, fig7, fig8, fig9, fig10)}


def _plot(fig: Figure, path: Path) -> None:
    import matplotlib  # noqa: PLC0415 -- start-up: matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt  # noqa: PLC0415 -- start-up: matplotlib

    from vibtx_ros.report.plots import _ticks_once  # noqa: PLC0415 -- start-up: report.plots

    k = len(fig.panels)
    pf, axes = plt.subplots(1, k, figsize=(5.2 * k, 4.0), squeeze=False)
    for ax, (title, ylabel, curves) in zip(axes[0], fig.panels, strict=True):
        for c in curves:
            ax.loglog(c.f_hz, np.maximum(c.mag, 1e-12), label=c.label)
        ax.set_title(title, fontsize=10)
        ax.set_xlabel('frequency (Hz)')
        ax.set_ylabel(ylabel)
        ax.grid(True, which='both', alpha=0.3)
        # below the axes: eight curves crossing over two decades leave no free corner
        ax.legend(fontsize=7, loc='upper center', bbox_to_anchor=(0.5, -0.2),
                  ncols=min(4, len(curves)), frameon=False)
    pf.suptitle(f'{fig.title} ({fig.config}.yaml)', fontsize=11)
    # each axis' ticks located and measured once per drawing (the layout's, then the
    # saving's), not at every ask: the same PNG byte for byte (report.plots._ticks_once)
    with _ticks_once(pf):
        pf.tight_layout()
    with _ticks_once(pf):
        pf.savefig(path, dpi=110, bbox_inches='tight')
    plt.close(pf)


def make_figures(out_dir: str | Path, n_freq: int = 1200) -> dict:
    """
    Write the paper's Figures 5-10 as PNGs and their peak frequencies as JSON.

    Parameters
    ----------
    out_dir : str or pathlib.Path
        Output directory (created).
    n_freq : int
        Points per curve.

    Returns
    -------
    dict
        The content of ``figures.json``: per figure its title, config, PNG
        file and, per curve, label, input and output DoFs, unit, the
        frequency range (Hz), the maximum magnitude and where it is, and the
        peak frequencies (Hz).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    summary = {}
    for name, fig in compute_figures(n_freq).items():
        png = out / f'{name}.png'
        _plot(fig, png)
        curves = []
        for c in fig.curves():
            k = int(np.argmax(c.mag))
            curves.append({
                'label': c.label, 'input': c.input, 'output': c.output, 'unit': c.unit,
                'f_range_hz': [float(c.f_hz[0]), float(c.f_hz[-1])],
                'max': float(c.mag[k]), 'f_max_hz': float(c.f_hz[k]),
                'peaks_hz': [round(p, 4) for p in peak_frequencies(c.f_hz, c.mag)],
            })
        summary[name] = {'title': fig.title, 'config': f'{fig.config}.yaml', 'file': png.name,
                         'curves': curves}
    write_json(out / 'figures.json', summary, indent=2)
    return summary

