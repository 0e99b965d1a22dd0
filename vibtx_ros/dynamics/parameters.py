# SPDX-License-Identifier: Apache-2.0
"""
Physical parameters of a model config, addressed by name: the one place that maps names to values.

A parameter is a numeric leaf of one substructure block of a model config
(:func:`vibtx_ros.dynamics.config.load_config`), named
``'<substructure>.<key>[.<key>...]'``: ``'tractor.c1'`` (seat damping, N s/m),
``'tractor.k2'`` (rear tyres, N/m), ``'rear_machine.implement.mass'`` (kg).
Two shorter forms are accepted wherever a name is read:

* an alias of :data:`ALIASES` (``'seat_damping'`` is the ``c1`` of the one
  ``type: tractor`` substructure; ``'implement_mass'`` the ``implement.mass``
  of the one linkage), the names ``vibtx simulate --perturb`` has always taken;
* a key found in exactly one substructure (``'c1'``).

:func:`resolve` turns a name into a :class:`Parameter` (canonical name, value,
unit) or raises :class:`~vibtx_ros.errors.ConfigError` with the closest known
names; :func:`load_with` rebuilds the model with some parameters set to new
values, exactly as editing the YAML would (``vibtx simulate --perturb`` and
``vibtx update`` both go through it). Values are SI, in the unit of the
config's schema (:attr:`Parameter.unit`).
"""

from __future__ import annotations

import copy
import difflib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vibtx_ros.errors import ConfigError

__all__ = ['ALIASES', 'Parameter', 'label', 'load_with', 'parameter_names', 'plain', 'resolve',
           'with_values']

#: Alias -> (substructure type, key path): the names ``--perturb`` has always accepted.
ALIASES = {
    'seat_mass': ('tractor', 'm1'), 'frame_mass': ('tractor', 'm2'),
    'frame_inertia': ('tractor', 'I2'), 'front_axle_mass': ('tractor', 'm3'),
    'seat_stiffness': ('tractor', 'k1'), 'seat_damping': ('tractor', 'c1'),
    'rear_tyre_stiffness': ('tractor', 'k2'), 'rear_tyre_damping': ('tractor', 'c2'),
    'front_suspension_stiffness': ('tractor', 'k3'),
    'front_suspension_damping': ('tractor', 'c3'),
    'front_tyre_stiffness': ('tractor', 'k4'), 'front_tyre_damping': ('tractor', 'c4'),
    'trailer_tyre_stiffness': ('trailed', 'k5'), 'trailer_tyre_damping': ('trailed', 'c5'),
    'implement_mass': ('rear_linkage', 'implement.mass'),
}
#: Linkage types an ``implement_mass`` alias may mean (the rear one first).
_LINKAGES = ('rear_linkage', 'front_linkage')


@dataclass(frozen=True)
class Parameter:
    """
    One numeric config value of one substructure.

    Parameters
    ----------
    name : str
        Canonical name ``'<substructure>.<key path>'``.
    substructure : str
        Substructure name in the config.
    path : tuple of str
        Key path inside the substructure block (``('implement', 'mass')``).
    value : float
        Its value in the config, SI.
    unit : str
        Unit from the schema (``'N s/m'``; ``''`` when the schema gives none).
    kind : str
        The substructure's ``type``.
    label : str
        What it is, in words: the config's ``labels:`` entry beside the key
        (``'seat damper'``), else the words of its alias (``'seat damping'``), else ''.
    """

    name: str
    substructure: str
    path: tuple[str, ...]
    value: float
    unit: str = ''
    kind: str = ''
    label: str = ''

    @property
    def words(self) -> str:
        """The label, or the canonical name when the config gives none."""
        return self.label or self.name


def plain(obj):
    """
    Return plain dicts and lists (YAML-dumpable) from the config loader's containers.

    Parameters
    ----------
    obj : object
        A loaded config value (marked mappings and lists, numpy scalars).

    Returns
    -------
    object
        The same data as ``dict``, ``list`` and Python scalars.
    """
    if isinstance(obj, Mapping):
        return {str(k): plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [plain(v) for v in obj]
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


def _is_number(v) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool)


def _leaves(block, prefix: tuple[str, ...] = ()):
    """Yield (path, value) of every numeric leaf of a parameter block (no lists)."""
    for k, v in block.items():
        if k == 'type':
            continue
        if isinstance(v, Mapping):
            yield from _leaves(v, prefix + (str(k),))
        elif _is_number(v):
            yield prefix + (str(k),), float(v)


def parameter_names(config: dict) -> list[str]:
    """
    Every parameter name of a config: numeric leaves of each substructure block.

    Parameters
    ----------
    config : dict
        A validated config (:func:`~vibtx_ros.dynamics.config.load_config`).

    Returns
    -------
    list of str
        ``'<substructure>.<key path>'`` in config order.
    """
    return [f'{name}.{".".join(p)}' for name, s in config['substructures'].items()
            for p, _ in _leaves(s['params'])]


def _unit(kind: str, path: tuple[str, ...]) -> str:
    from vibtx_ros.dynamics.config import MODEL_TYPES  # noqa: PLC0415 -- start-up: dynamics.config

    spec = MODEL_TYPES.get(kind)
    for key in path:
        fields = getattr(spec, 'fields', spec)
        if not isinstance(fields, Mapping) or key not in fields:
            return ''
        spec = fields[key]
    return str(getattr(spec, 'unit', '') or '')


def _suggest(name: str, names: list[str]) -> str:
    close = difflib.get_close_matches(name, names, n=3, cutoff=0.5)
    if not close:  # a bare key: the full names that end with it
        close = [n for n in names if n.rsplit('.', 1)[-1] == name.rsplit('.', 1)[-1]][:3]
    return f'; did you mean {", ".join(repr(c) for c in close)}?' if close else ''


def resolve(config: dict, name: str) -> Parameter:
    """
    Resolve a parameter name (canonical, alias or unique key) against a config.

    Parameters
    ----------
    config : dict
        A validated config (:func:`~vibtx_ros.dynamics.config.load_config`).
    name : str
        ``'tractor.c1'``, an alias (``'seat_damping'``) or a key of exactly one
        substructure (``'c1'``).

    Returns
    -------
    Parameter
        Canonical name, value and unit.

    Raises
    ------
    ConfigError
        An unknown or ambiguous name (with the closest known names), or a
        value that is not a number.
    """
    subs = config['substructures']
    file = Path(config.get('path', '')).name or 'config'
    names = parameter_names(config)
    key = str(name).strip()
    if key in ALIASES:
        kind, dotted = ALIASES[key]
        kinds = _LINKAGES if kind in _LINKAGES else (kind,)
        hits: list[str] = []
        for k in kinds:  # rear linkage first, then front
            hits = [n for n, s in subs.items() if s['type'] == k]
            if hits:
                break
        if len(hits) != 1:
            raise ConfigError(f'{file}: parameter {key!r} (alias of {kind}.{dotted}) needs '
                              f'exactly one substructure of type {kind!r}; the config has '
                              f'{ {n: s["type"] for n, s in subs.items()} }')
        sub, path = hits[0], tuple(dotted.split('.'))
    else:
        head, _, rest = key.partition('.')
        if head in subs and rest:
            sub, path = head, tuple(rest.split('.'))
        else:
            owners = [n for n in subs if f'{n}.{key}' in names]
            if len(owners) != 1:
                why = (f'found in {owners}: write "<substructure>.{key}"' if owners else
                       f'names are "<substructure>.<key>" (substructures {list(subs)}) '
                       f'or an alias (vibtx_ros.dynamics.parameters.ALIASES)')
                raise ConfigError(f'{file}: unknown parameter {key!r}: {why}'
                                  + ('' if owners else _suggest(key, names + list(ALIASES))))
            sub, path = owners[0], tuple(key.split('.'))
    node = subs[sub]['params']
    for part in path:
        if not isinstance(node, Mapping) or part not in node:
            canon = f'{sub}.{".".join(path)}'
            raise ConfigError(f'{file}: unknown parameter {key!r}: {canon} is not in the '
                              f'config' + _suggest(canon, names))
        node = node[part]
    canon = f'{sub}.{".".join(path)}'
    if not _is_number(node):
        raise ConfigError(f'{file}: parameter {canon} = {node!r} is not a number')
    return Parameter(canon, sub, path, float(node), _unit(subs[sub]['type'], path),
                     subs[sub]['type'], _label(subs[sub], path))


def _label(sub: dict, path: tuple[str, ...]) -> str:
    """Return a parameter's words: its ``labels:`` entry, else its alias's words."""
    dotted = '.'.join(path)
    given = (sub.get('labels') or {}).get(dotted)
    if given:
        return given
    for alias, (kind, key) in ALIASES.items():
        if key == dotted and (kind == sub['type'] or (kind in _LINKAGES
                                                      and sub['type'] in _LINKAGES)):
            return alias.replace('_', ' ')
    return ''


def label(config: dict, name: str) -> str:
    """
    Name a parameter in words for a report.

    Parameters
    ----------
    config : dict
        A validated config (:func:`~vibtx_ros.dynamics.config.load_config`).
    name : str
        A parameter name (as :func:`resolve` takes it).

    Returns
    -------
    str
        The config's ``labels:`` entry (``'seat damper'``), else the words of the
        alias (``'seat damping'``), else the canonical name (``'tractor.c1'``).
    """
    try:
        return resolve(config, name).words
    except ConfigError:
        return str(name)


def with_values(config: dict, values: Mapping[str, float]) -> dict:
    """
    Return the merged raw config with some parameters set to new values.

    Parameters
    ----------
    config : dict
        A validated config (with its merged ``'_raw'`` YAML data).
    values : mapping of str to float
        Parameter name (any form :func:`resolve` takes) -> new value, SI.

    Returns
    -------
    dict
        Plain, YAML-dumpable config data (``include`` already merged).

    Raises
    ------
    ConfigError
        An unknown name or a non-finite value.
    """
    return _set_values(config, plain(_raw_of(config)), values)


def _raw_of(config: dict):
    if '_raw' not in config:
        raise ConfigError('with_values needs a config from load_config (no merged data)')
    return config['_raw']


def _set_values(config: dict, raw, values: Mapping[str, float]):
    """Set parameter values in (a copy of) a config's merged data, in place; return it."""
    for name, value in values.items():
        p = resolve(config, name)
        v = float(value)
        if not np.isfinite(v):
            raise ConfigError(f'parameter {p.name}: value {value!r} is not finite')
        node = raw['substructures'][p.substructure]
        for part in p.path[:-1]:
            node = node.setdefault(part, {})
        node[p.path[-1]] = v
    return raw


def load_with(config: dict | str | Path, values: Mapping[str, float], *, reduce: bool = True,
              n_modes: int | None = None):
    """
    Build the model of a config with some parameters set to new values.

    The loaded config's merged data, copied with the values replaced, is validated
    and built as the file would be (:func:`~vibtx_ros.dynamics.config.config_from_data`,
    :func:`~vibtx_ros.dynamics.config.model_from_config`): the model is exactly the one an
    edited YAML file gives, and an error names the line of the original file. A config
    name or path is read once here; a fit passes the loaded config and rebuilds dozens
    of times without entering the file loader again.

    Parameters
    ----------
    config : dict, str or pathlib.Path
        A validated config, or a config name or path.
    values : mapping of str to float
        Parameter name -> value, SI.
    reduce : bool
        Craig-Bampton reduction of the FE substructures.
    n_modes : int, optional
        Fixed-interface modes (default: the config's).

    Returns
    -------
    Model
        The rebuilt model; ``meta['path']`` is the original config file.
    """
    from vibtx_ros.dynamics.config import (  # noqa: PLC0415 -- start-up: dynamics.config
        config_from_data,
        load_config,
        model_from_config,
    )

    cfg = config if isinstance(config, dict) else load_config(config)
    # a deep copy keeps the loader's line marks (errors and substructure 'where' as loaded)
    raw = _set_values(cfg, copy.deepcopy(_raw_of(cfg)), values)
    return model_from_config(config_from_data(raw, cfg['path']), reduce=reduce,
                             n_modes=n_modes)
