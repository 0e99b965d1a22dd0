# SPDX-License-Identifier: Apache-2.0
"""
The ``vibtx whatif`` use-case: replay one bag's inputs through other configurations.

:func:`replay_bag` loads the bag's config, checks and locks the plot file before any
work (:class:`~vibtx_ros.files.outputs.SafeOutput`), builds the configurations (the bag's
own first, then each other config, then the config with each setting applied),
refuses one the bag cannot drive before reading it, reads the bag and replays it
(:func:`~vibtx_ros.updating.whatif.replay`), and draws the plot
(:func:`~vibtx_ros.report.write_whatif_plot`). It returns a :class:`WhatifRun`: the
engine's :class:`~vibtx_ros.updating.whatif.ReplayResult` and the plot written.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path

from vibtx_ros.analysis import read_aligned
from vibtx_ros.dynamics.config import load_config, model_from_config
from vibtx_ros.dynamics.parameters import load_with, resolve
from vibtx_ros.files.outputs import PNG_SIGNATURE, SafeOutput
from vibtx_ros.report import write_whatif_plot
from vibtx_ros.resources import config_path
from vibtx_ros.updating.whatif import (
    Configuration,
    ReplayResult,
    channel_map,
    parse_setting,
    replay,
)

__all__ = ['COMMAND', 'WhatifRun', 'configurations', 'replay_bag', 'setting_label']

COMMAND = 'vibtx whatif'
"""The writer named in the refusals of :class:`~vibtx_ros.files.outputs.SafeOutput`."""


@dataclass(frozen=True)
class WhatifRun:
    """
    What one ``vibtx whatif`` replayed and drew.

    Parameters
    ----------
    result : ReplayResult
        Exposure and seat PSD per configuration (:func:`~vibtx_ros.updating.whatif.replay`).
    plot : pathlib.Path or None
        The plot written, if any.
    """

    result: ReplayResult
    plot: Path | None = None

    def to_dict(self) -> dict:
        """Return the JSON form (the ``vibtx whatif --json`` object): the replay's."""
        return self.result.to_dict()


def setting_label(config: dict, values: dict) -> str:
    """
    Name a configuration by its settings: ``tractor.c1 x1.20`` (or ``= value`` from zero).

    Parameters
    ----------
    config : dict
        The validated config the values apply to.
    values : dict
        Parameter name -> value, SI (:func:`~vibtx_ros.updating.whatif.parse_setting`).

    Returns
    -------
    str
        The label.
    """
    parts = []
    for n, v in values.items():
        p = resolve(config, n)
        parts.append(f'{n} x{v / p.value:.2f}' if p.value else f'{n} = {v:g}')
    return ', '.join(parts)


def configurations(cfg: dict, base, compare: Sequence[str | Path] = (),
                   settings: Sequence[str] = ()) -> list[Configuration]:
    """
    Build what to replay: ``cfg`` itself, each other config, ``cfg`` with each setting.

    Parameters
    ----------
    cfg : dict
        The bag's validated config.
    base : Model
        Its model.
    compare : sequence of str or pathlib.Path
        Other configs (names or paths); a repeated name is labelled by its file stem.
    settings : sequence of str
        ``NAME=VALUE[,NAME=VALUE...]`` texts, one configuration each.

    Returns
    -------
    list of Configuration
        The bag's own first.
    """
    confs = [Configuration(cfg['name'], base, cfg['path'])]
    for other in compare:
        c = load_config(other)
        confs.append(Configuration(c['name'] if c['name'] not in [x.label for x in confs]
                                   else Path(c['path']).stem, model_from_config(c),
                                   c['path']))
    for text in settings:
        values = parse_setting(cfg, text)
        confs.append(Configuration(setting_label(cfg, values), load_with(cfg, values),
                                   cfg['path'] + ' with ' + text))
    return confs


def _plot_output(plot: str | Path | None, inputs: list, stack: ExitStack):
    """Check and lock the plot file (None: none asked)."""
    if not plot:
        return None
    return stack.enter_context(SafeOutput(plot, kind='file', inputs=inputs, option='--plot',
                                          command=COMMAND, signature=PNG_SIGNATURE,
                                          suffixes=('.png',)))


def replay_bag(bag: str | Path, config: str | Path, *, compare: Sequence[str | Path] = (),
               settings: Sequence[str] = (), exposure_s: float | None = None,
               plot: str | Path | None = None,
               check_inputs: Callable[[dict], object] | None = None) -> WhatifRun:
    """
    Replay the bag's measured inputs through its config and the other configurations.

    Parameters
    ----------
    bag : str or pathlib.Path
        The bag (folder or file).
    config : str or pathlib.Path
        The bag's model config (name or path).
    compare : sequence of str or pathlib.Path
        Other model configs.
    settings : sequence of str
        ``NAME=VALUE[,...]`` texts: ``config`` with these values, one configuration each.
    exposure_s : float, optional
        Daily exposure for A(8) and VDV(8), s (default: the replay's).
    plot : str or pathlib.Path, optional
        The PNG to draw (checked and locked before any work).
    check_inputs : callable, optional
        Called with the loaded config once the plot is checked, before any configuration
        is built (the bag-config check).

    Returns
    -------
    WhatifRun
        The replay and the plot written.
    """
    cfg = load_config(config)
    inputs = [cfg['path'], bag, *(config_path(c) for c in compare)]
    with ExitStack() as stack:  # the plot checked and locked before any work
        out = _plot_output(plot, inputs, stack)
        if check_inputs is not None:
            check_inputs(cfg)
        base = model_from_config(cfg)
        confs = configurations(cfg, base, compare, settings)
        for c in confs:  # refuse what the bag cannot drive before reading it
            channel_map(base, c.model, c.label)
        options = {} if exposure_s is None else {'exposure_s': exposure_s}
        res = replay(read_aligned(bag, base), base, confs, **options)
        if out is not None:
            write_whatif_plot(res, out.path)
            out.commit()
    return WhatifRun(res, out.target if out is not None else None)
