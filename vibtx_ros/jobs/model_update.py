# SPDX-License-Identifier: Apache-2.0
"""
The ``vibtx update`` use-case: fit a config's parameters to bags, write the updated config.

:func:`update_model` loads the config, checks and locks the ``--out`` file before any
work (:class:`~vibtx_ros.files.outputs.SafeOutput`), reads the bags and fits
(:func:`~vibtx_ros.updating.identify.identify_bags`), and writes the updated config
(:func:`~vibtx_ros.updating.export.write_updated_config`) only when the status is
``explained`` (or ``force``). It returns an :class:`UpdateRun`: the engine's
:class:`~vibtx_ros.updating.identify.UpdateResult` and what was written or refused.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from contextlib import nullcontext
from dataclasses import dataclass
from pathlib import Path

from vibtx_ros.dynamics.config import load_config
from vibtx_ros.errors import printable
from vibtx_ros.files.outputs import SafeOutput
from vibtx_ros.updating.export import MARKER, write_updated_config
from vibtx_ros.updating.identify import UpdateResult, identify_bags
from vibtx_ros.updating.fit_spectra import FitSettings

__all__ = ['COMMAND', 'UpdateRun', 'update_model', 'updated_config_notes']

COMMAND = 'vibtx update'
"""The writer named in the refusals of :class:`~vibtx_ros.files.outputs.SafeOutput`."""


@dataclass(frozen=True)
class UpdateRun:
    """
    What one ``vibtx update`` found and wrote.

    Parameters
    ----------
    result : UpdateResult
        The fit (:func:`~vibtx_ros.updating.identify.identify_bags`).
    config_path : str
        The model config fitted (resolved path).
    config_name : str
        Its name.
    written : pathlib.Path or None
        The updated config written, if any.
    refused : bool
        An output was asked for and not written: the status is not ``explained`` and
        ``force`` was not given.
    """

    result: UpdateResult
    config_path: str
    config_name: str
    written: Path | None = None
    refused: bool = False

    def to_dict(self) -> dict:
        """Return the JSON form (the ``vibtx update --json`` object): the fit, config, out."""
        d = self.result.to_dict()
        d['config'] = self.config_path
        d['out'] = str(self.written) if self.written else None
        return d


def updated_config_notes(res: UpdateResult) -> list[str]:
    """
    Return the comment lines of an updated config's header: status, estimates, explanation.

    Parameters
    ----------
    res : UpdateResult
        The fit.

    Returns
    -------
    list of str
        One line each.
    """
    notes = [f'status: {res.status}: {res.verdict}',
             *(f'partial record {r.record}: {r.reason}' for r in res.record_status
               if r.status != 'ok'),
             'estimates (model -> estimate, 95 % interval):']
    for p in res.parameters:
        notes.append(f'  {p.name}: ' + (
            f'{p.model:.6g} -> {p.estimate:.6g} {p.unit} (x{p.ratio:.3f}, '
            f'x{p.ci95[0] / p.model:.3f}..x{p.ci95[1] / p.model:.3f})'
            + (' changed' if p.changed else '') if p.identifiable else
            f'not identifiable ({p.reason})'))
    notes.append('explanation: ' + (', '.join(res.explanation) or 'none (no change)'))
    return notes


def _written_values(res: UpdateResult) -> dict:
    """Return the explanation's values; without one (``force``), every identifiable estimate."""
    if res.explanation_values:
        return res.explanation_values
    return {p.name: p.estimate for p in res.parameters if p.identifiable}


def update_model(bags: Sequence[str | Path], config: str | Path, *,
                 names: Sequence[str] = (), settings: FitSettings | None = None,
                 out: str | Path | None = None, force: bool = False,
                 check_inputs: Callable[[dict], object] | None = None) -> UpdateRun:
    """
    Fit the config's parameters to the bags; write the updated config to ``out``.

    Parameters
    ----------
    bags : sequence of str or pathlib.Path
        The bags (found: folders or files).
    config : str or pathlib.Path
        The model config (name or path).
    names : sequence of str
        Parameters to estimate; empty: the config's candidate set.
    settings : FitSettings, optional
        How records become fit spectra.
    out : str or pathlib.Path, optional
        The updated config to write (checked and locked before the bags are read).
    force : bool
        Write ``out`` even when the status is not ``explained``.
    check_inputs : callable, optional
        Called with the loaded config once ``out`` is checked, before any bag is read (the
        bag-config check).

    Returns
    -------
    UpdateRun
        The fit, and what was written or refused.
    """
    cfg = load_config(config)
    # checked (and locked) before the fit, not after
    output = (SafeOutput(out, kind='file', inputs=[cfg['path'], *bags], command=COMMAND,
                         first_line=MARKER) if out else nullcontext())
    with output:
        if check_inputs is not None:
            check_inputs(cfg)
        res = identify_bags(bags, cfg, list(names) or None, settings=settings)
        refused = bool(out and res.status != 'explained' and not force)
        written = None
        if out and not refused:
            write_updated_config(output.path, cfg, _written_values(res),
                                 bags=[printable(b) for b in bags],
                                 notes=updated_config_notes(res))
            output.commit()
            written = output.target
    return UpdateRun(res, cfg['path'], cfg['name'], written, refused)
