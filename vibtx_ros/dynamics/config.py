# SPDX-License-Identifier: Apache-2.0
"""
Model configuration: YAML -> substructures -> reduction -> coupled model.

A model config (``config/rear_mounted.yaml`` ...) has these top-level keys:

``name``, ``description``
    Model name (the :class:`MatrixModel` name) and a sentence.
``include``
    Files merged underneath this one, in order (``tractor.yaml``,
    ``common.yaml``), so that each number lives in one place. Paths are
    relative to the including file, else looked up in the folders of
    ``VIBTX_CONFIG_PATH`` and the package ``config/``, and must stay inside the
    folder they are found in (no ``..`` or link out of it; a file elsewhere is never
    opened). Mappings merge key by key (the including file wins), lists
    of mappings with ``name`` merge by name, anything else is replaced; a list
    tagged ``!replace`` replaces the included one whole (a sensor layout's
    ``inputs: !replace [...]`` drops the wheel inputs it includes).

Hostile input is bounded before it is parsed: a config must be a regular UTF-8 file
of at most :data:`MAX_CONFIG_BYTES` (FIFOs and devices are refused without being
opened), its aliases may expand to at most :data:`MAX_YAML_VALUES` values, and
messages quote at most a short excerpt of any value.
``tractor_geometry``, ``materials``, ``hitch_categories``
    Shared data the linkage models read (frame CoG height; E, G, rho; ISO 730
    hitch-point dimensions).
``substructures``
    Name -> block with a ``type`` (``tractor``, ``rear_linkage``,
    ``front_linkage``, ``trailed``, ``matrix`` for explicit M, C, K, or
    ``frf`` for measured FRFs in a UFF 58 file) and the keys that type
    declares (its ``SCHEMA``), and optionally ``labels:`` (key -> what it is in
    words: ``{c1: seat damper, k2: rear tyres}``) which reports name the parameters by.
``couplings``
    List of ``[dof_a, dof_b]`` pairs made equal by primal assembly
    (paper eqs 6-10, :func:`~vibtx_ros.dynamics.coupling.primal_assembly`,
    same convention), or by LM-FBS where a side is a DoF of an ``frf``
    part. Either side may be a dependent DoF (the tractor's ``tractor.P.z``);
    ``dof_a`` is eliminated when it is an independent DoF.
``reduction``
    ``{method: craig_bampton | none, n_modes: 10}`` (paper §4.3: ten
    fixed-interface modes).
``inputs``, ``outputs`` (or ``output``, the one-entry form)
    The signals the nodes exchange (see :mod:`vibtx_ros.dynamics.model`):
    each input has a ``quantity`` (``ground_acceleration`` of a wheel contact
    DoF, ``prescribed_acceleration`` of a machine DoF such as the front axle
    ``tractor.z3`` or the frame point ``tractor.R.z``, ``force``); each output an
    acceleration along an ``axis`` with a ``quantity``
    (:mod:`vibtx_ros.dynamics.output_quantities`), the first the seat's vertical;
    ``output:`` beside an included ``outputs:`` list merges over its first entry.

Every problem raises :class:`~vibtx_ros.errors.ConfigError` naming the file,
line, key path and value: malformed YAML, duplicate, missing or unknown keys
(with a suggestion), non-numeric or out-of-range values, DoF names that do
not exist, non-symmetric or indefinite matrices, and couplings that leave a
rigid-body (zero-frequency) mode, named by the DoFs that move in it.
"""

from __future__ import annotations

import difflib
import re
import stat
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import scipy.linalg as sla
import yaml

from vibtx_ros.dynamics import prepared_cache
from vibtx_ros.dynamics.coupling import primal_assembly
from vibtx_ros.dynamics.craig_bampton import craig_bampton
from vibtx_ros.dynamics.frf_model import FRFModel, read_part
from vibtx_ros.dynamics.input_quantities import INPUT_QUANTITIES, input_quantity
from vibtx_ros.dynamics.model import Channel, InputSpec, MatrixModel, Model, OutputSpec
from vibtx_ros.dynamics.models import front_linkage, rear_linkage, trailed
from vibtx_ros.dynamics.output_quantities import AXES, OUTPUT_QUANTITIES, output_terms
from vibtx_ros.dynamics.models.building_blocks import add_lumped
from vibtx_ros.dynamics.system import constraint_rows
from vibtx_ros.dynamics.models.schema import (
    Choice,
    ListOf,
    MapOf,
    Number,
    Struct,
    Text,
    Vector,
    location,
    validate,
)
from vibtx_ros.dynamics.models.tractor import SCHEMA as TRACTOR_SCHEMA
from vibtx_ros.dynamics.models.tractor import TractorParams, build_tractor
from vibtx_ros.dynamics.partition import Partition
from vibtx_ros.dynamics.system import Substructure, check_psd, promote
from vibtx_ros.errors import ConfigError, ModelError, VibtxError, excerpt
from vibtx_ros.resources import CONFIG_PATH_ENV, config_dirs, config_path
from vibtx_ros.signal.mount_rules import GRAVITY_MODES, mount_label, unit_direction

__all__ = ['MODEL_TYPES', 'config_from_data', 'load_component', 'load_config', 'load_model',
           'load_substructures', 'model_from_config', 'rigid_body_modes']

# --------------------------------------------------------------------------- YAML


class _Map(dict):
    """A mapping that remembers where its keys were written (file, line)."""

    marks: dict
    mark: tuple


class _Seq(list):
    """A list that remembers where its items were written (file, line)."""

    marks: dict
    mark: tuple
    replace: bool = False  # tagged !replace: replaces an included list whole


class _Loader(getattr(yaml, 'CSafeLoader', yaml.SafeLoader)):
    """Safe loader (libyaml when present): line marks, duplicate keys, ``2e5`` as a float."""

    filename = '<string>'


_FLOAT = re.compile(r'^[-+]?[0-9][0-9_]*(?:\.[0-9_]*)?[eE][-+]?[0-9]+$')
_Loader.add_implicit_resolver('tag:yaml.org,2002:float', _FLOAT, list('-+0123456789'))

MAX_INT_DIGITS = 30
"""Most digits of an integer in a config (numbers are limited to +-1e15 anyway)."""


def _construct_int(loader: _Loader, node: yaml.ScalarNode) -> int:
    digits = sum(ch.isdigit() for ch in str(node.value))
    if digits > MAX_INT_DIGITS:
        raise ConfigError(f'{loader.filename}:{node.start_mark.line + 1}: an integer of '
                          f'{digits} digits; numbers are limited to +-1e15')
    return yaml.constructor.SafeConstructor.construct_yaml_int(loader, node)


def _construct_float(loader: _Loader, node: yaml.ScalarNode) -> float:
    text = str(node.value)
    if len(text) > 400:
        raise ConfigError(f'{loader.filename}:{node.start_mark.line + 1}: a number written '
                          f'with {len(text)} characters; numbers are limited to +-1e15')
    value = yaml.constructor.SafeConstructor.construct_yaml_float(loader, node)
    if value in (float('inf'), float('-inf')) and 'inf' not in text.lower():
        raise ConfigError(f'{loader.filename}:{node.start_mark.line + 1}: a number beyond the '
                          'largest float (1.8e308); numbers are limited to +-1e15')
    return value


_Loader.add_constructor('tag:yaml.org,2002:int', _construct_int)
_Loader.add_constructor('tag:yaml.org,2002:float', _construct_float)


def _construct_map(loader: _Loader, node: yaml.MappingNode) -> _Map:
    loader.flatten_mapping(node)
    out = _Map()
    out.mark = (loader.filename, node.start_mark.line + 1)
    out.marks = {}
    for knode, vnode in node.value:
        key = loader.construct_object(knode, deep=True)
        line = knode.start_mark.line + 1
        if key in out:
            raise ConfigError(f'{loader.filename}:{line}: duplicate key {key!r} (first at line '
                              f'{out.marks[key][1]})')
        out[key] = loader.construct_object(vnode, deep=True)
        out.marks[key] = (loader.filename, line)
    return out


def _construct_seq(loader: _Loader, node: yaml.SequenceNode) -> _Seq:
    out = _Seq(loader.construct_object(v, deep=True) for v in node.value)
    out.mark = (loader.filename, node.start_mark.line + 1)
    out.marks = {i: (loader.filename, v.start_mark.line + 1) for i, v in enumerate(node.value)}
    return out


def _construct_replace(loader: _Loader, node: yaml.Node) -> _Seq:
    if not isinstance(node, yaml.SequenceNode):
        raise ConfigError(f'{loader.filename}:{node.start_mark.line + 1}: !replace must tag a '
                          f'list')
    out = _construct_seq(loader, node)
    out.replace = True
    return out


_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_map)
_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_SEQUENCE_TAG, _construct_seq)
_Loader.add_constructor('!replace', _construct_replace)


MAX_CONFIG_BYTES = 4 * 1024 * 1024
"""Largest config file read, bytes (the shipped ones are a few kB)."""
MAX_YAML_VALUES = 1_000_000
"""Most values a config may hold once its aliases are expanded (a 'billion laughs' guard)."""


def _read_text(path: Path) -> str:
    """Read the UTF-8 text of a regular config file of bounded size; ConfigError otherwise."""
    name = path.name
    try:
        st = path.stat()
    except OSError as exc:
        raise ConfigError(f'cannot read config {str(path)[:200]!r}: {exc.strerror}') from None
    if stat.S_ISDIR(st.st_mode):
        raise ConfigError(f'config {str(path)[:200]!r} is a folder, not a YAML file')
    if not stat.S_ISREG(st.st_mode):
        raise ConfigError(f'config {str(path)[:200]!r} is not a regular file (a FIFO, socket '
                          'or device); give a YAML file')
    if st.st_size > MAX_CONFIG_BYTES:
        raise ConfigError(f'{name}: {st.st_size} bytes, more than the {MAX_CONFIG_BYTES} a '
                          'config may have')
    try:
        with path.open('rb') as fh:
            data = fh.read(MAX_CONFIG_BYTES + 1)
    except OSError as exc:
        raise ConfigError(f'cannot read config {str(path)[:200]!r}: {exc.strerror}') from None
    if len(data) > MAX_CONFIG_BYTES:
        raise ConfigError(f'{name}: more than the {MAX_CONFIG_BYTES} bytes a config may have')
    try:
        return data.decode('utf-8')
    except UnicodeDecodeError as exc:
        line = data[:exc.start].count(b'\n') + 1
        raise ConfigError(f'{name}:{line}: not UTF-8 text (byte 0x{data[exc.start]:02x} at '
                          f'offset {exc.start}); save the file as UTF-8') from None


def _expanded_size(node: yaml.Node, limit: int, name: str) -> int:
    """Values the node graph holds with every alias expanded; ConfigError beyond ``limit``."""
    sizes: dict[int, int] = {}
    stack = [(node, False)]
    while stack:   # iterative post-order: no recursion limit on deep nesting
        n, done = stack.pop()
        if id(n) in sizes:
            continue
        if isinstance(n, yaml.ScalarNode):
            sizes[id(n)] = 1
            continue
        kids = ([c for kv in n.value for c in kv] if isinstance(n, yaml.MappingNode)
                else list(n.value))
        if done:
            total = 1 + sum(sizes[id(c)] for c in kids)
            if total > limit:
                raise ConfigError(f'{name}:{n.start_mark.line + 1}: its aliases '
                                  f'expand to more than {limit} values; a config holds far '
                                  'fewer (is it an alias bomb?)')
            sizes[id(n)] = total
        else:
            stack.append((n, True))
            stack.extend((c, False) for c in kids if id(c) not in sizes)
    return sizes[id(node)]


def _read_yaml(path: Path) -> _Map:
    """Parse one YAML file into marked mappings; ConfigError with file:line on bad YAML."""
    text = _read_text(path)
    loader = _Loader(text)
    loader.filename = path.name
    try:
        node = loader.get_single_node()
        if node is not None:
            _expanded_size(node, MAX_YAML_VALUES, path.name)
        data = loader.construct_document(node) if node is not None else None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = f':{mark.line + 1}' if mark is not None else ''
        raise ConfigError(f'{path.name}{line}: malformed YAML: '
                          f'{excerpt(exc.problem or "", 120).strip(chr(39))}') from None
    except yaml.YAMLError as exc:
        raise ConfigError(f'{path.name}: malformed YAML: {excerpt(str(exc), 120)}') from None
    except RecursionError:
        raise ConfigError(f'{path.name}: nested too deeply to be a config') from None
    finally:
        loader.dispose()
    if data is None:
        data = _Map()
        data.mark, data.marks = (path.name, 1), {}
    if not isinstance(data, Mapping):
        kind = ('a list' if isinstance(data, list) else 'a string' if isinstance(data, str)
                else 'a number' if isinstance(data, (int, float)) else 'a value')
        raise ConfigError(f'{path.name}:1: the config must be a mapping of keys, got {kind}')
    return data


def _named_list(s: Any) -> bool:
    return isinstance(s, list) and bool(s) and all(isinstance(x, Mapping) and 'name' in x
                                                   for x in s)


def _merge(base: Any, top: Any) -> Any:
    """Merge ``top`` over ``base`` (see module docstring)."""
    if getattr(top, 'replace', False):
        return top
    if isinstance(base, Mapping) and isinstance(top, Mapping):
        out = _Map(base)
        out.marks = dict(getattr(base, 'marks', {}))
        out.mark = getattr(top, 'mark', getattr(base, 'mark', None))
        for k, v in top.items():
            out[k] = _merge(base[k], v) if k in base else v
            if k in getattr(top, 'marks', {}):
                out.marks[k] = top.marks[k]
        return out
    if _named_list(base) and _named_list(top):
        out = _Seq(base)
        out.marks = dict(getattr(base, 'marks', {}))
        out.mark = getattr(top, 'mark', None)
        names = [x['name'] for x in out]
        for i, x in enumerate(top):
            if x['name'] in names:
                j = names.index(x['name'])
                out[j] = _merge(out[j], x)
            else:
                j = len(out)
                out.append(x)
                names.append(x['name'])
            if i in getattr(top, 'marks', {}):
                out.marks[j] = top.marks[i]
        return out
    return top


def _resolve(path: Path, stack: tuple[Path, ...] = ()) -> _Map:
    path = path.resolve()
    if path in stack:
        chain = ' -> '.join(p.name for p in stack + (path,))
        raise ConfigError(f'{path.name}: include cycle {chain}')
    data = _read_yaml(path)
    if data and not (set(data) & (set(_TOP) | {'include'})):
        # not a config at all (/etc/shadow): name the file, never its content
        raise ConfigError(f'{path.name}: not a vibtx model config (none of its {len(data)} '
                          f'top-level keys is one of {sorted(_TOP)}); its content is not '
                          'shown')
    inc = data.pop('include', None)
    if inc is None:
        return data
    if isinstance(inc, str):
        inc = [inc]
    if not isinstance(inc, list) or not all(isinstance(i, str) for i in inc):
        raise ConfigError(f'{location(data, "include")}: include: {excerpt(inc)} must be a file '
                          'name or a list of file names')
    base: Any = _Map()
    base.mark, base.marks = data.mark, {}
    for i, name in enumerate(inc):
        cand = _include_file(name, path, f'{location(inc, i) or path.name}: include[{i}]')
        base = _merge(base, _resolve(cand, stack + (path,)))
    return _merge(base, data)


def _include_file(name: str, including: Path, where: str) -> Path:
    """
    Find the file an ``include:`` names, only inside the allowed folders.

    Allowed: the including file's folder, the folders of ``VIBTX_CONFIG_PATH`` and the
    package's ``config/`` (:func:`vibtx_ros.resources.config_dirs`), searched in that
    order; ``..`` or a symbolic link may not lead out of them, and a file outside them is
    never opened (so its content can never appear in a message).
    """
    roots = [including.parent.resolve()] + [d for d in config_dirs()
                                            if d != including.parent.resolve()]
    outside = False
    for root in roots:
        cand = (root / name).resolve()
        if root != cand and root not in cand.parents:
            outside = True   # decided on the name alone: the file is not even looked at
            continue
        if cand.exists() and not cand.is_dir():
            return cand
    shown = excerpt(name, 80)
    if outside:
        raise ConfigError(f'{where}: {shown} lies outside the folders includes may come from '
                          f'(the folder of {including.name}, {CONFIG_PATH_ENV} and the '
                          'package config/); it was not read')
    raise ConfigError(f'{where}: file {shown} not found next to {including.name}, in '
                      f'{CONFIG_PATH_ENV} or in the package config/')


def _config_file(name: str) -> Path:
    """Resolve a config name or path (:func:`vibtx_ros.resources.config_path`)."""
    return Path(config_path(name))


# --------------------------------------------------------------------------- schema

_MATERIAL = Struct({'E': Number('Pa', gt=0.0), 'G': Number('Pa', gt=0.0),
                    'rho': Number('kg/m^3', gt=0.0)})
_CATEGORY = Struct({'ball_centres': Number('m', gt=0.0), 'mast_height': Number('m', gt=0.0)})
# Mounting (vibtx_ros.sensors.layout builds and checks it): scale and direction per
# channel, gravity per input.
_MOUNT = {'scale': Number(default=1.0), 'direction': Vector(3, default=None)}
_GRAVITY = Choice(GRAVITY_MODES, default='none')
_CHANNEL = Struct({'field': Text(), 'dof': Text(), **_MOUNT})
_INPUT = Struct({'name': Text(), 'topic': Text(), 'msg_type': Text(),
                 'quantity': Choice(tuple(INPUT_QUANTITIES)), 'channels': ListOf(_CHANNEL),
                 'gravity': _GRAVITY})
# An output (vibtx_ros.dynamics.output_quantities): a DoF, or a point of a rigid body.
_OUTPUT_FIELDS = {
    'name': Text(), 'dof': Text(default=''), 'topic': Text(), 'measured_topic': Text(),
    'msg_type': Text(default='sensor_msgs/msg/Imu'),
    'field': Text(default=''), **_MOUNT, 'gravity': _GRAVITY,   # field: linear_acceleration.<axis>
    'axis': Choice(AXES, default='z'),
    'quantity': Choice(tuple(OUTPUT_QUANTITIES), default='acceleration'),
    'body': Struct({'heave': Text(), 'pitch': Text(), 'surge': Text(default='')}, default=None),
    'point': Struct({'x': Number('m'), 'z': Number('m')}, default=None),
    'std': Number('m/s^2', gt=0.0, default=None),
}
_OUTPUT = Struct(_OUTPUT_FIELDS)
_REDUCTION = Struct({'method': Choice(('craig_bampton', 'none'), default='craig_bampton'),
                     'n_modes': Number('', ge=0, integer=True, default=10)},
                    default={'method': 'craig_bampton', 'n_modes': 10})
_MATRIX = {
    'dofs': ListOf(Text()),
    'M': ListOf(ListOf(Number())), 'C': ListOf(ListOf(Number())), 'K': ListOf(ListOf(Number())),
    'prescribed': ListOf(Text(), default=[]),
}
_FRF = {
    'file': Text(),
    'dofs': MapOf(Text()),
    'kind': Choice(('receptance', 'mobility', 'accelerance'), default='receptance'),
    'prescribed': ListOf(Text(), default=[]),
    'behind_hitch': MapOf(Number('m')),  # prescribed DoF -> distance behind the tractor's P
}

#: Substructure type -> its schema (validated key by key).
MODEL_TYPES: dict[str, dict] = {
    'tractor': TRACTOR_SCHEMA,
    'rear_linkage': rear_linkage.SCHEMA,
    'front_linkage': front_linkage.SCHEMA,
    'trailed': trailed.SCHEMA,
    'matrix': _MATRIX,
    'frf': _FRF,
}

_TOP = {
    'name': Text(),
    'description': Text(default=''),
    'tractor_geometry': Struct({'cog_height': Number('m', gt=0.0)}, default=None),
    'materials': MapOf(_MATERIAL),
    'hitch_categories': MapOf(_CATEGORY),
    'substructures': None,  # validated per type below
    'couplings': ListOf(ListOf(Text()), default=[]),
    'reduction': _REDUCTION,
    'inputs': ListOf(_INPUT),
    'output': Struct(_OUTPUT_FIELDS, default=None),   # the one-entry form of outputs
    'outputs': ListOf(_OUTPUT, default=[]),
}


def _validate_substructures(raw: Any, container: Any) -> dict[str, dict]:
    if not isinstance(raw, Mapping) or not raw:
        raise ConfigError(f'{location(container, "substructures")}: substructures: {raw!r} '
                          f'must be a non-empty mapping of name -> block')
    out = {}
    for name, block in raw.items():
        path = f'substructures.{name}'
        if not isinstance(name, str) or not re.fullmatch(r'[A-Za-z_][A-Za-z0-9_]*', name):
            raise ConfigError(f'{location(raw, name)}: {path}: substructure names must be '
                              f'identifiers (they prefix DoF names)')
        if not isinstance(block, Mapping) or 'type' not in block:
            raise ConfigError(f'{location(raw, name)}: {path}.type: missing (one of '
                              f'{sorted(MODEL_TYPES)})')
        kind = block['type']
        if kind not in MODEL_TYPES:
            raise ConfigError(f'{location(block, "type")}: {path}.type: {kind!r} is not one of '
                              f'{sorted(MODEL_TYPES)}')
        body = _Map({k: v for k, v in block.items() if k not in ('type', 'labels')})
        body.marks, body.mark = getattr(block, 'marks', {}), getattr(block, 'mark', None)
        params = validate(body, MODEL_TYPES[kind], path, raw, name)
        labels = _labels(block, params, path) if 'labels' in block else {}
        out[name] = {'type': kind, 'params': params, 'where': location(raw, name),
                     'labels': labels}
    return out


def _labels(block: Mapping, params: dict, path: str) -> dict[str, str]:
    """
    Validate a substructure's ``labels:``: parameter key (path) -> what it is, in words.

    ``labels: {c1: seat damper, k2: rear tyres}`` beside the keys they name; reports
    name the parameters by them (``vibtx_ros.dynamics.parameters.Parameter.label``). A key
    the type does not have is an error (with the closest keys); a label of a key this
    config does not set (an including file replaced the block, ``implement: {model:
    pins}``) is dropped.
    """
    raw = block['labels']
    labels = validate(raw, MapOf(Text()), f'{path}.labels', block, 'labels')
    schema = MODEL_TYPES[block['type']]
    fields = getattr(schema, 'fields', schema)
    out = {}
    for key, words in labels.items():
        head = str(key).split('.')[0]
        if isinstance(fields, Mapping) and head not in fields:
            close = difflib.get_close_matches(head, [str(k) for k in fields], n=3, cutoff=0.5)
            hint = f'; did you mean {", ".join(repr(c) for c in close)}?' if close else ''
            raise ConfigError(f'{location(raw, key)}: {path}.labels.{key}: {head!r} is not a '
                              f'key of a {block["type"]} substructure{hint}')
        if not words.strip():
            raise ConfigError(f'{location(raw, key)}: {path}.labels.{key}: empty label')
        node: Any = params
        for part in str(key).split('.'):
            node = node.get(part) if isinstance(node, Mapping) else None
        if node is not None:  # a key an including file removed keeps no label
            out[str(key)] = str(words).strip()
    return out


def load_config(name_or_path: str | Path) -> dict:
    """
    Read, merge (``include``) and validate a model config.

    Parameters
    ----------
    name_or_path : str or pathlib.Path
        A config name (``'rear_mounted'``, ``'rear_mounted.yaml'``) in the
        package ``config/`` or a path.

    Returns
    -------
    dict
        Validated values: the top-level keys of the module docstring, with
        ``substructures`` mapping name -> ``{'type', 'params', 'where'}`` and
        ``'path'`` the file read.

    Raises
    ------
    ConfigError
        Naming file, line, key path and value.
    """
    path = _config_file(str(name_or_path))
    return config_from_data(_resolve(path), path)


def config_from_data(raw: Mapping, path: str | Path) -> dict:
    """
    Validate merged config data: what :func:`load_config` does once a file is read.

    For data already in memory, e.g. a loaded config with some parameters set to new
    values (:func:`~vibtx_ros.dynamics.parameters.load_with`): no file is written or
    read again, and an error names the line of the file the data came from when ``raw``
    keeps the loader's marks.

    Parameters
    ----------
    raw : mapping
        The merged document (``include`` resolved), as in a loaded config's ``'_raw'``.
    path : str or pathlib.Path
        The file the data stand for (``'path'`` of the result).

    Returns
    -------
    dict
        As :func:`load_config`.

    Raises
    ------
    ConfigError
        Naming key path and value (and file and line where known).
    """
    path = Path(path)
    top = {k: v for k, v in _TOP.items() if k != 'substructures'}
    body = _Map({k: v for k, v in raw.items() if k != 'substructures'})
    body.marks, body.mark = getattr(raw, 'marks', {}), getattr(raw, 'mark', (path.name, 1))
    for k in ('materials', 'hitch_categories'):
        body.setdefault(k, {})
    keys = _one_output_form(body)
    cfg = validate(body, Struct(top), '')
    _output_entries(cfg, body, keys)
    if 'substructures' not in raw:
        raise ConfigError(f'{Path(path).name}: substructures: missing required key')
    cfg['substructures'] = _validate_substructures(raw['substructures'], raw)
    cfg['path'] = str(path)
    cfg['_raw'] = raw
    for i, pair in enumerate(cfg['couplings']):
        if len(pair) != 2:
            raise ConfigError(f'{location(raw.get("couplings"), i)}: couplings[{i}]: {pair!r} '
                              f'must be a pair [dof_a, dof_b]')
    return cfg


def _one_output_form(body: _Map) -> list[str]:
    """
    Turn ``output:`` into the first entry of ``outputs:`` (raw, before validation).

    ``output: {...}`` is the one-entry form of ``outputs: [{...}]``; beside an ``outputs:``
    list (a config that includes ``tractor.yaml`` and sets ``output:``) it merges over the
    first entry key by key, as includes merge. Returns the key path of each entry for
    messages (``'output'`` for the first when it came from ``output:``).
    """
    one = body.pop('output', None)
    many = body.get('outputs')
    if one is None:
        return [f'outputs[{i}]' for i in range(len(many) if isinstance(many, list) else 0)]
    if not isinstance(many, list) or not many:
        seq = _Seq([one])
    else:
        seq = _Seq([_merge(many[0], one)] + list(many[1:]))
        seq.marks = dict(getattr(many, 'marks', {}))
    seq.mark = getattr(one, 'mark', None)
    body['outputs'] = seq
    return ['output'] + [f'outputs[{i}]' for i in range(1, len(seq))]


def _output_entries(cfg: dict, body: _Map, keys: list[str]) -> None:
    """
    Complete the validated outputs: the terms of each, the field from its axis.

    Sets ``cfg['outputs']`` (each entry with ``'terms'``, ``'key'`` and ``'raw'``, its
    config block) and ``cfg['output']``, the first (the seat's vertical).
    """
    outs = cfg['outputs']
    if not outs:
        raise ConfigError(f'{body.mark[0] if body.mark else "config"}: outputs: missing '
                          '(give outputs: [...] or output: {...})')
    names = set()
    for i, (o, key) in enumerate(zip(outs, keys, strict=True)):
        raw_o = body['outputs'][i]
        where = f'{location(raw_o, "name")}: {key}'
        if o['name'] in names:
            raise ConfigError(f'{where}.name: {o["name"]!r} is declared twice')
        names.add(o['name'])
        o['field'] = o['field'] or f'linear_acceleration.{o["axis"]}'
        o['terms'] = output_terms(o, where)
        o['key'], o['raw'] = key, raw_o
    cfg['output'] = outs[0]


# --------------------------------------------------------------------------- building


def _context(cfg: dict) -> dict:
    return {'materials': cfg['materials'], 'hitch_categories': cfg['hitch_categories'],
            'tractor_geometry': cfg['tractor_geometry']}


def _needs_geometry(cfg: dict, name: str) -> None:
    if cfg['tractor_geometry'] is None:
        raise ConfigError(f'{cfg["substructures"][name]["where"]}: tractor_geometry: missing '
                          f'(needed by substructure {name!r}: the coupling node sits at the '
                          f'frame CoG height)')


def _check_matrix(a: np.ndarray, key: str, where: str) -> None:
    """Raise ConfigError if ``a`` is not symmetric positive semi-definite (:func:`check_psd`)."""
    try:
        check_psd(a, key, rtol=1e-9, hint='; mass, damping and stiffness matrices must be '
                                          'positive semi-definite')
    except ModelError as exc:
        raise ConfigError(f'{where}: {exc}') from None


def _build_matrix(name: str, p: dict, where: str) -> Substructure:
    n = len(p['dofs'])
    mats = {}
    for key in ('M', 'C', 'K'):
        a = np.asarray(p[key], dtype=float) if p[key] else np.zeros((0, 0))
        if a.shape != (n, n):
            raise ConfigError(f'{where}: substructures.{name}.{key}: shape {list(a.shape)} does '
                              f'not match the {n} dofs {p["dofs"]}')
        _check_matrix(a, f'substructures.{name}.{key}', where)
        mats[key] = a
    dofs = tuple(d if d.startswith(f'{name}.') else f'{name}.{d}' for d in p['dofs'])
    pres = tuple(d if d.startswith(f'{name}.') else f'{name}.{d}' for d in p['prescribed'])
    bad = [d for d in pres if d not in dofs]
    if bad:
        raise ConfigError(f'{where}: substructures.{name}.prescribed: {bad} are not among its '
                          f'dofs {list(dofs)}')
    try:
        return Substructure(name, dofs, mats['M'], mats['C'], mats['K'], {'kind': 'matrix'},
                            prescribed=pres)
    except ModelError as exc:
        raise ConfigError(f'{where}: substructures.{name}: {exc}') from None


def _build_full(cfg: dict, name: str, variant: str = 'coupled') -> Substructure:
    """Build one substructure unreduced (FE models: the full mesh)."""
    if name not in cfg['substructures']:
        raise ConfigError(f'{Path(cfg["path"]).name}: no substructure {name!r}; it has '
                          f'{list(cfg["substructures"])}')
    s = cfg['substructures'][name]
    kind, p, where = s['type'], s['params'], f'substructures.{name}'
    try:
        if kind == 'tractor':
            return build_tractor(TractorParams.from_mapping(p, where), name)
        if kind == 'matrix':
            return _build_matrix(name, p, s['where'])
        if kind == 'frf':
            raise ConfigError(f'{s["where"]}: {where}: an frf substructure has no matrices; '
                              f'it is coupled by LM-FBS in the frequency domain')
        _needs_geometry(cfg, name)
        builder = {'rear_linkage': rear_linkage.build_rear_linkage,
                   'front_linkage': front_linkage.build_front_linkage,
                   'trailed': trailed.build_trailed}[kind]
        return builder(p, _context(cfg), name=name, where=where, variant=variant)
    except ConfigError as exc:
        if s['where'] and not str(exc).startswith(s['where'].split(':')[0]):
            raise ConfigError(f'{s["where"]}: {exc}') from None
        raise


def _referenced(cfg: dict, name: str) -> list[str]:
    """DoFs of substructure ``name`` named by couplings, inputs or the output."""
    refs = [d for pair in cfg['couplings'] for d in pair]
    refs += [ch['dof'] for inp in cfg['inputs'] for ch in inp['channels']]
    refs.append(cfg['output']['dof'])
    refs += [d for o in cfg['outputs'][1:] for d, _ in o['terms'] if d not in refs]
    return [d for d in refs if d.startswith(f'{name}.')]


def _prepare(cfg: dict, name: str, reduce: bool, n_modes: int) -> Substructure:
    """
    Build, reduce (FE models) and finish (lumped additions) one substructure.

    A pure function of the substructure's config, the shared context, the reduction and
    the DoFs referenced elsewhere: kept for reuse under that content
    (:mod:`vibtx_ros.dynamics.prepared_cache`; a FE build with its modal damping and
    Craig-Bampton reduction takes seconds, at every node start and command).
    """
    entry = cfg['substructures'][name]
    parts = ['substructure', entry, _context(cfg), bool(reduce), int(n_modes),
             _referenced(cfg, name)]
    # On disk only what takes long to build (FE linkages): a parameter fit's rebuilds make
    # dozens of tractor variants, cheap to build and never asked for again.
    return prepared_cache.cached(parts, lambda: _prepare_uncached(cfg, name, reduce, n_modes),
                                 disk=entry['type'] not in ('tractor', 'matrix'))


def _prepare_uncached(cfg: dict, name: str, reduce: bool, n_modes: int) -> Substructure:
    """Build, reduce and finish one substructure (:func:`_prepare` without the memo)."""
    sub = _build_full(cfg, name)
    boundary = sub.boundary
    if reduce and boundary:
        own = set(sub.dofs)
        extra = [d for d in _referenced(cfg, name) if d in own and d not in boundary]
        try:
            sub = craig_bampton(sub, list(boundary) + extra, n_modes)
        except ModelError as exc:
            raise ConfigError(f'{cfg["substructures"][name]["where"]}: substructures.{name}: '
                              f'Craig-Bampton reduction failed: {exc}') from None
    return add_lumped(sub)


def load_component(name_or_path: str | Path | dict, substructure: str, *,
                   variant: str = 'coupled') -> Substructure:
    """
    Build one substructure of a config, unreduced, in a chosen variant.

    Parameters
    ----------
    name_or_path : str, pathlib.Path or dict
        Config name or path, or the result of :func:`load_config`.
    substructure : str
        Its name in ``substructures``.
    variant : str
        ``'coupled'`` (as coupled: ``hold`` applied), ``'unheld'`` (all six
        DoFs of the coupling node kept, to block them for force
        transmissibilities) or, for a rear linkage, ``'pivots'`` (tractor-side
        pivots as independent nodes). Ignored by lumped and matrix types.

    Returns
    -------
    Substructure
        Full model, lumped additions (trailer wheel) included.
    """
    cfg = name_or_path if isinstance(name_or_path, dict) else load_config(name_or_path)
    if variant != 'coupled' and cfg['substructures'].get(substructure, {}).get('type') in (
            'tractor', 'matrix', 'frf'):
        variant = 'coupled'
    return add_lumped(_build_full(cfg, substructure, variant))


def load_substructures(name_or_path: str | Path | dict, *, reduce: bool = True,
                       n_modes: int | None = None) -> dict[str, Substructure]:
    """
    Build every substructure of a config, ready for coupling.

    Parameters
    ----------
    name_or_path : str, pathlib.Path or dict
        Config name or path, or the result of :func:`load_config`.
    reduce : bool
        Apply the config's reduction (Craig-Bampton) to the FE substructures.
    n_modes : int, optional
        Fixed-interface modes per FE substructure; default the config's
        ``reduction.n_modes``.

    Returns
    -------
    dict
        Substructure name -> :class:`Substructure` (config order).
    """
    cfg = name_or_path if isinstance(name_or_path, dict) else load_config(name_or_path)
    red = cfg['reduction']
    do_reduce = reduce and red['method'] == 'craig_bampton'
    m = red['n_modes'] if n_modes is None else int(n_modes)
    if m < 0:
        raise ConfigError(f'n_modes: {n_modes!r} must be >= 0')
    return {name: _prepare(cfg, name, do_reduce, m) for name in cfg['substructures']
            if cfg['substructures'][name]['type'] != 'frf'}


# --------------------------------------------------------------------------- coupling


def rigid_body_modes(K: np.ndarray, dofs: Sequence[str], rtol: float = 1e-9
                     ) -> list[list[str]]:
    """
    Zero-stiffness motions of a stiffness matrix, named by the DoFs that move.

    The null space of :math:`D^{-1/2} K D^{-1/2}` (``D = diag K``, so that
    soft tyres and stiff steel compare) below ``rtol`` of its largest
    eigenvalue; a DoF with no stiffness at all is a null vector by itself.

    Parameters
    ----------
    K : ndarray
        Stiffness matrix of the unconstrained (free) DoFs.
    dofs : sequence of str
        Their names.
    rtol : float
        Relative eigenvalue threshold.

    Returns
    -------
    list of list of str
        One list per null vector: the DoFs with at least 30 % of its largest
        component, largest first.
    """
    K = 0.5 * (K + K.T)
    d = np.diag(K).copy()
    out = [[dofs[i]] for i in np.flatnonzero(d <= 0.0)]
    ok = np.flatnonzero(d > 0.0)
    if ok.size:
        s = 1.0 / np.sqrt(d[ok])
        Ks = K[np.ix_(ok, ok)] * s[:, None] * s[None, :]
        if not out and len(ok) > 40:
            # fast path: a singular PSD matrix has a zero Cholesky pivot (in floating
            # point a round-off-sized one, or the factorization fails); only then is
            # the eigendecomposition needed to name the DoFs
            try:
                R = sla.cholesky(Ks, check_finite=False)
                if (np.diag(R) ** 2).min() > 1e3 * rtol:
                    return out
            except np.linalg.LinAlgError:
                pass
        ev, V = np.linalg.eigh(Ks)
        for k in np.flatnonzero(ev < rtol * max(ev.max(), 1e-300)):
            v = np.abs(V[:, k] * s)
            order = np.argsort(-v)
            out.append([dofs[ok[i]] for i in order if v[i] >= 0.3 * v[order[0]]][:8])
    return out


# --------------------------------------------------------------------------- model


def _io(cfg: dict, system: Substructure | None, prescribed: tuple[str, ...],
        extra: Sequence[str] = ()):
    raw = cfg['_raw']
    have = set(system.dofs if system is not None else ()) | set(extra)
    named = set(constraint_rows(system)[0]) if system is not None else set()
    out_dof = cfg['output']['dof']
    inputs = []
    moving: dict[str, str] = {}  # DoF -> the input key that prescribes it
    pres: list[str] = []
    for i, inp in enumerate(cfg['inputs']):
        chans = []
        single = len(inp['channels']) == 1
        for j, ch in enumerate(inp['channels']):
            key = f'inputs[{i}].channels[{j}].dof'
            where = location(raw['inputs'][i]['channels'][j], 'dof')
            dof, quantity = ch['dof'], inp['quantity']
            kind = input_quantity(quantity, where)
            if kind.acts_on == 'machine':
                _check_prescribed(system, dof, prescribed, pres, out_dof, named, extra,
                                  f'{where}: {key}')
                pres.append(dof)
            else:
                if dof not in have and not (not kind.motion and dof in named):
                    raise ConfigError(f'{where}: {key}: {dof!r} is not a DoF of the coupled '
                                      f'model (ground inputs drive independent DoFs; e.g. '
                                      f'{sorted(have)[:6]})')
                grounded = dof in prescribed
                if kind.grounded != grounded:
                    need = 'a prescribed ground' if not grounded else 'a free'
                    raise ConfigError(f'{where}: {key}: {quantity} input on {dof!r} needs '
                                      f'{need} DoF')
            if kind.motion:
                if dof in moving:
                    raise ConfigError(f'{where}: {key}: {dof!r} is prescribed by '
                                      f'{moving[dof]} already: two inputs cannot prescribe '
                                      f'one DoF')
                moving[dof] = f'inputs[{i}] ({inp["name"]})'
            chans.append(Channel(inp['name'], inp['name'], ch['field'], dof, quantity))
        if not single:  # '<input>:<field>', or with the mounting where fields repeat
            part = ('field' if len({c.field for c in chans}) == len(chans) else 'label')
            chans = [replace(c, name=f'{inp["name"]}:'
                             f'{c.field if part == "field" else _label(ch, inp["gravity"])}')
                     for c, ch in zip(chans, inp['channels'], strict=True)]
            if len({c.name for c in chans}) < len(chans):
                raise ConfigError(f'{location(raw["inputs"][i], "channels")}: inputs[{i}].'
                                  f'channels: two channels of {inp["name"]} read the same '
                                  'value (same field and mounting)')
        inputs.append(InputSpec(inp['name'], inp['topic'], inp['msg_type'], inp['quantity'],
                                tuple(chans)))
    return tuple(inputs), _outputs(cfg, have | named, prescribed)


def _outputs(cfg: dict, have: set, prescribed: tuple[str, ...]) -> tuple[OutputSpec, ...]:
    """
    Build the :class:`OutputSpec` of every output (the first, the seat, a free DoF).

    The terms' DoFs must exist (DoFs or dependent DoFs); the model checks what reaches them.
    """
    specs = []
    for k, o in enumerate(cfg['outputs']):
        raw, key = o['raw'], o['key']
        one_dof = OUTPUT_QUANTITIES[o['quantity']].one_dof
        if k == 0 and (not o['dof'] or not one_dof):
            raise ConfigError(f'{location(raw, "name")}: {key}: the first output is the seat '
                              f'(quantity acceleration of one DoF, e.g. dof: tractor.z1)')
        if k == 0 and (o['dof'] not in have or o['dof'] in prescribed):
            raise ConfigError(f'{location(raw, "dof")}: {key}.dof: {o["dof"]!r} is not a '
                              f'free DoF of the coupled model')
        for dof, _ in o['terms']:
            if dof not in have:
                raise ConfigError(f'{location(raw, "name")}: {key}: {dof!r} is not a DoF of '
                                  f'the coupled model (see `vibtx dofs CONFIG --all`)')
        dof = o['dof'] if one_dof else ''
        specs.append(OutputSpec(o['name'], dof, o['topic'], o['measured_topic'], o['msg_type'],
                                o['field'], o['axis'], o['quantity'], o['terms'], o['std']))
    return tuple(specs)


def _label(ch: Mapping, gravity: str) -> str:
    """
    Name a channel by how it is read, where two channels of its input read one field.

    The mounting's label (:func:`~vibtx_ros.signal.mount_rules.mount_label`), from the
    channel's config block: the layout (:mod:`vibtx_ros.sensors.layout`) builds and checks
    the mounting itself.
    """
    direction = None if ch['direction'] is None else unit_direction(ch['direction'])
    return mount_label(ch['field'], ch['scale'], direction, gravity)


def _check_prescribed(system: Substructure | None, dof: str, ground: tuple[str, ...],
                      before: list[str], out_dof: str, named: set, extra: Sequence[str],
                      where: str) -> None:
    """Raise ConfigError unless an input can prescribe ``dof`` (after ``before``)."""
    if extra or system is None:
        raise ConfigError(f'{where}: prescribed_acceleration of {dof!r} needs a matrix model; '
                          f"this config couples FRF parts (prescribe their DoFs in the part's "
                          f'prescribed: list instead)')
    if dof not in named:
        raise ConfigError(f'{where}: {dof!r} is not a DoF of the coupled model (see '
                          f'`vibtx dofs CONFIG --all`; e.g. tractor.z3, tractor.R.z)')
    if dof in ground:
        raise ConfigError(f'{where}: {dof!r} is a ground DoF: give it quantity: '
                          f'ground_acceleration')
    if dof == out_dof:
        raise ConfigError(f'{where}: {dof!r} is the output: it cannot be an input too')
    try:
        promote(system, before + [dof], keep=ground + (out_dof,))
    except ModelError as exc:
        raise ConfigError(f'{where}: {exc}') from None


def load_model(name_or_path: str | Path, *, reduce: bool = True,
               n_modes: int | None = None) -> Model:
    """
    Load a model: build, reduce and couple the substructures of a config.

    Parameters
    ----------
    name_or_path : str or pathlib.Path
        Config name (``'rear_mounted'``) or path.
    reduce : bool
        Craig-Bampton reduction of the FE substructures (config
        ``reduction``); ``False`` keeps the full FE meshes (time-domain truth).
    n_modes : int, optional
        Fixed-interface modes per FE substructure (default: config, 10).

    Returns
    -------
    Model
        A :class:`~vibtx_ros.dynamics.model.MatrixModel` (``system`` the
        assembled substructure, wheel DoFs included, ``grounded`` the
        prescribed DoFs), or, when a substructure is ``type: frf``, a
        :class:`~vibtx_ros.dynamics.frf_model.FRFModel`; inputs and output
        from the config, ``config`` (validated values), ``substructures``,
        ``reduced`` and ``n_modes``.

    Raises
    ------
    ConfigError
        See the module docstring.
    """
    return model_from_config(load_config(name_or_path), reduce=reduce, n_modes=n_modes)


def model_from_config(cfg: dict, *, reduce: bool = True, n_modes: int | None = None) -> Model:
    """
    Build the model of a validated config: :func:`load_model` without reading a file.

    Parameters
    ----------
    cfg : dict
        A validated config (:func:`load_config`, :func:`config_from_data`).
    reduce, n_modes
        As :func:`load_model`.

    Returns
    -------
    Model
        As :func:`load_model`.
    """
    subs = load_substructures(cfg, reduce=reduce, n_modes=n_modes)
    return _assemble_model(cfg, subs, reduce, n_modes)


def _assemble_model(cfg: dict, subs: dict[str, Substructure], reduce: bool,
                    n_modes: int | None) -> Model:
    raw = cfg['_raw']
    parts = {n: read_part(cfg, n) for n, s in cfg['substructures'].items()
             if s['type'] == 'frf'}
    frf_dofs = {d: n for n, h in parts.items() for d in h.outputs}
    prescribed = tuple(d for s in subs.values() for d in s.prescribed)
    part_prescribed = tuple(d for h in parts.values() for d in h.meta['prescribed'])
    named = dict(frf_dofs)
    for s in subs.values():
        for d in constraint_rows(s)[0]:
            named[d] = s.name
    for i, (a, b) in enumerate(cfg['couplings']):
        for side, d in enumerate((a, b)):
            if d not in named:
                sub = d.split('.')[0]
                hint = (f'substructure {sub!r} has e.g. '
                        f'{[x for x in named if x.startswith(sub + ".")][:8]}'
                        if sub in subs or sub in parts else
                        f'substructures are {list(cfg["substructures"])}')
                raise ConfigError(f'{location(raw["couplings"], i)}: couplings[{i}][{side}]: '
                                  f'{d!r} is not a DoF; {hint}')
        if named[a] == named[b]:
            raise ConfigError(f'{location(raw["couplings"], i)}: couplings[{i}]: {a!r} and '
                              f'{b!r} belong to the same substructure')
    inner = [tuple(p) for p in cfg['couplings'] if not set(p) & set(frf_dofs)]
    outer = tuple(tuple(p) for p in cfg['couplings'] if set(p) & set(frf_dofs))
    system = None
    if subs:
        try:
            system = primal_assembly(list(subs.values()), inner, cfg['name'],
                                     keep=prescribed).dense()
        except ModelError as exc:
            raise ConfigError(f'{cfg["path"]}: couplings: {exc}') from None
    if not parts:
        _check_restrained(cfg, system, prescribed)
    inputs, (output, *extra) = _io(cfg, system, prescribed + part_prescribed,
                                   extra=sorted(frf_dofs))
    common = {'config': cfg, 'substructures': subs, 'reduced': bool(reduce),
              'n_modes': cfg['reduction']['n_modes'] if n_modes is None else int(n_modes),
              'meta': {'path': cfg['path']}}
    try:
        if parts:
            return FRFModel(inputs, output, cfg['name'], system, prescribed, parts,
                            part_prescribed, outer, **common, extra_outputs=tuple(extra))
        return MatrixModel(system, prescribed, inputs, output, cfg['name'], **common,
                           extra_outputs=tuple(extra))
    except VibtxError as exc:
        raise ConfigError(f'{Path(cfg["path"]).name}: {exc}') from None


def _check_restrained(cfg: dict, system: Substructure, prescribed: tuple[str, ...]) -> None:
    """Raise ConfigError naming the DoFs of a rigid-body (zero-frequency) mode."""
    part = Partition(system, prescribed)
    null = rigid_body_modes(part.Kff, part.free_names)
    if null:
        raise ConfigError(
            f'{Path(cfg["path"]).name}: couplings: the coupled model has {len(null)} '
            f'rigid-body (zero-frequency) mode(s); unconstrained DoFs: '
            + '; '.join(', '.join(v) for v in null)
            + ' - add couplings or hold these DoFs')
