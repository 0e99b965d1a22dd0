# SPDX-License-Identifier: Apache-2.0
"""
Write an updated model config: the original included, the estimates overriding it.

The file :func:`write_updated_config` writes is an ordinary model config
(``include:`` of the original, so every other value and comment stays where it
was, plus the new values under ``substructures``), loaded and validated before it
is put in place, so ``seat_predictor`` and ``vibtx analyze`` read it unchanged.
Its first line is :data:`MARKER`: ``vibtx update --out`` writes it through
:class:`vibtx_ros.files.outputs.SafeOutput` (``kind='file'``), which replaces an existing
file only when it starts with that line and renames the new one into place when
complete, so a reader never sees half a file.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from pathlib import Path

from vibtx_ros.dynamics import parameters
from vibtx_ros.dynamics.config import load_model
from vibtx_ros.resources import UPDATED_CONFIG_MARKER, config_dirs

__all__ = ['MARKER', 'include_name', 'updated_config_text', 'write_updated_config']

#: First line of every config this module writes (its home: :mod:`vibtx_ros.resources`).
MARKER = UPDATED_CONFIG_MARKER


def _yaml_number(v: float) -> str:
    return repr(float(v))


def include_name(base: Path, folder: Path | None) -> str:
    """
    Name the original config so the updated one still finds it when the folder moves.

    Includes are looked up next to the including file, then in ``VIBTX_CONFIG_PATH`` and
    the package ``config/`` (:func:`vibtx_ros.resources.config_dirs`), and may not lead
    out of those folders with ``..``. So: the bare file name when that lookup, from
    ``folder``, finds ``base`` (a shipped config, or one beside the updated file); the
    path below ``folder`` when ``base`` lies inside it; else the absolute path (the only
    name that reaches a file elsewhere).

    Parameters
    ----------
    base : pathlib.Path
        The original config file.
    folder : pathlib.Path or None
        The folder the updated config is written to (None: unknown, absolute).

    Returns
    -------
    str
        The ``include:`` value.
    """
    base = base.resolve()
    if folder is None:
        return str(base)
    folder = folder.resolve()
    for root in [folder] + [d for d in config_dirs() if d != folder]:
        cand = root / base.name
        if cand.is_file():
            if cand.resolve() == base:
                return base.name
            break  # another file of that name would be found first
    if folder in base.parents:
        return base.relative_to(folder).as_posix()
    return str(base)


def updated_config_text(config: dict, values: Mapping[str, float], *, bags: Sequence[str],
                        notes: Sequence[str] = (), when: str | None = None,
                        folder: Path | None = None) -> str:
    """
    Return the text of an updated config.

    Parameters
    ----------
    config : dict
        The validated original config (its ``path`` is included).
    values : mapping of str to float
        Parameter name -> new value, SI.
    bags : sequence of str
        Where the values come from (named in the header).
    notes : sequence of str
        Extra comment lines (the estimates and intervals).
    when : str, optional
        Time stamp for the header (default: now, UTC, ISO 8601).
    folder : pathlib.Path, optional
        Where the updated config goes: the ``include:`` is written relative to it
        (:func:`include_name`); absolute without it.

    Returns
    -------
    str
        YAML text.
    """
    when = when or time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime())
    base = Path(config['path']).resolve()
    lines = [MARKER,
             '# (vibtx update replaces files that start with the line above, and only those)',
             f'# written {when} from {len(bags)} bag(s):']
    lines += [f'#   {b}' for b in bags]
    lines += [f'# {n}' for n in notes]
    lines += [f'include: {include_name(base, folder)}', f'name: {config["name"]}_updated',
              f'description: {config["name"]} with parameters estimated by vibtx update '
              f'({when})']
    tree: dict = {}
    for name, value in values.items():
        p = parameters.resolve(config, name)
        node = tree.setdefault(p.substructure, {})
        for part in p.path[:-1]:
            node = node.setdefault(part, {})
        node[p.path[-1]] = (float(value), p)
    if tree:
        lines.append('substructures:')

        def emit(node, indent):
            for k, v in node.items():
                if isinstance(v, dict):
                    lines.append(' ' * indent + f'{k}:')
                    emit(v, indent + 2)
                else:
                    value, p = v
                    lines.append(' ' * indent + f'{k}: {_yaml_number(value)}'
                                 f'  # {p.unit + ", " if p.unit else ""}was '
                                 f'{p.value:.6g} (x{value / p.value:.3f})')
        emit(tree, 2)
    return '\n'.join(lines) + '\n'


def write_updated_config(path: str | Path, config: dict, values: Mapping[str, float], *,
                         bags: Sequence[str], notes: Sequence[str] = ()) -> Path:
    """
    Write an updated config to ``path`` and check that it loads.

    ``path`` is where the caller writes: ``vibtx update --out`` passes the temporary
    file of a :class:`vibtx_ros.files.outputs.SafeOutput` (``kind='file'``,
    ``first_line=MARKER``), which refuses a target it must not replace and renames the
    file into place only when this returns.

    Parameters
    ----------
    path : str or pathlib.Path
        File to write, in the folder of the target (the ``include:`` is relative to it).
    config : dict
        The validated original config.
    values : mapping of str to float
        Parameter name -> new value, SI.
    bags : sequence of str
        Source bags, for the header.
    notes : sequence of str
        Extra comment lines.

    Returns
    -------
    pathlib.Path
        The file written.

    Raises
    ------
    ConfigError
        The new config does not load.
    """
    from vibtx_ros.sensors.layout import sensor_layout  # noqa: PLC0415 -- start-up: sensors.layout

    path = Path(path)
    path.write_text(updated_config_text(config, values, bags=bags, notes=notes,
                                        folder=path.parent))
    sensor_layout(load_model(path))  # validate (physics and mountings) before it replaces
    return path
