# SPDX-License-Identifier: Apache-2.0
"""
Universal File Format (UFF) dataset 58 export and import of :class:`FRF` data.

One dataset 58 (binary ``58b``, double precision, uneven abscissa so the
frequencies are stored as doubles too) is written per output/input pair.
The DoF names and the FRF kind are kept in the ID lines, so a round trip
is exact::

    ID1  vibtx_ros FRF kind=receptance
    ID2  out=<output DoF name>
    ID3  in=<input DoF name>
    ID4  o=<output index> i=<input index> n_out=<n> n_in=<n>
    ID5  units=<m/N ...>

Node numbers and directions (x=1 .. rz=6) are filled in as well, for other
UFF readers; files written elsewhere are read with names
``'n<node>.<dir>'`` taken from those fields.
"""

from __future__ import annotations

import os
import re
import secrets

import numpy as np
import pyuff

from vibtx_ros.dynamics.frf import FRF
from vibtx_ros.dynamics.model import frf_unit
from vibtx_ros.errors import ConfigError

__all__ = ['read_uff58', 'write_uff58']

_DIRS = ('x', 'y', 'z', 'rx', 'ry', 'rz')
# UFF specific data types: 8 displacement, 9 reaction force, 11 velocity,
# 12 acceleration, 13 excitation force
_TYPES = {'receptance': (8, 13, 'm/N'), 'mobility': (11, 13, 'm/s/N'),
          'inertance': (12, 13, 'm/s^2/N'), 'transmissibility': (8, 8, '1'),
          'force-transmissibility': (9, 13, '1')}
_KIND_OF_TYPE = {8: 'receptance', 11: 'mobility', 12: 'inertance'}


def write_uff58(path: str | os.PathLike, frf: FRF) -> None:
    """
    Write an FRF as binary UFF 58 datasets, one per output/input pair.

    Parameters
    ----------
    path : str or path-like
        Output file (overwritten).
    frf : FRF
        Data to write; DoF names must be at most 76 characters.

    Raises
    ------
    ConfigError
        If a DoF name is too long for an ID line or the FRF has fewer than
        two frequency lines.
    """
    if len(frf.f_hz) < 2:
        raise ConfigError(f'write_uff58({os.fspath(path)!r}): need >= 2 frequency lines')
    long = [d for d in frf.outputs + frf.inputs if len(d) > 76]
    if long:
        raise ConfigError(f'write_uff58({os.fspath(path)!r}): DoF names longer than 76 '
                          f'characters do not fit a UFF ID line: {long[:3]}')
    nodes = _node_numbers(frf.outputs + frf.inputs)
    num, den, units = _TYPES[frf.kind]
    sets = []
    for o, out in enumerate(frf.outputs):
        for i, inp in enumerate(frf.inputs):
            sets.append(pyuff.prepare_58(
                binary=1, id1=f'vibtx_ros FRF kind={frf.kind}', id2=f'out={out}',
                id3=f'in={inp}', id4=f'o={o} i={i} n_out={len(frf.outputs)} '
                                    f'n_in={len(frf.inputs)}',
                id5=f'units={frf_unit(frf.kind, out, inp) if units != "1" else units}',
                func_type=4, rsp_node=nodes[out][0],
                rsp_dir=nodes[out][1], ref_node=nodes[inp][0], ref_dir=nodes[inp][1],
                ord_data_type=6, num_pts=len(frf.f_hz), abscissa_spacing=0,
                abscissa_spec_data_type=18, ordinate_spec_data_type=num,
                orddenom_spec_data_type=den, data=np.ascontiguousarray(frf.data[:, o, i]),
                x=np.ascontiguousarray(frf.f_hz)))
    # Written beside ``path`` and renamed over it when complete: an existing file is
    # never removed or truncated first (vibtx export-uff passes the temporary file of a
    # vibtx_ros.files.outputs.SafeOutput, itself renamed into place).
    final = os.fspath(path)
    tmp = os.path.join(os.path.dirname(final) or '.',
                       f'.{os.path.basename(final)}.{secrets.token_hex(4)}.part')
    try:
        pyuff.UFF(tmp).write_sets(sets, mode='add')
        os.replace(tmp, final)
    finally:
        if os.path.lexists(tmp):
            os.unlink(tmp)


def read_uff58(path: str | os.PathLike) -> FRF:
    """
    Read the dataset-58 FRFs of a UFF file into one :class:`FRF`.

    Parameters
    ----------
    path : str or path-like
        UFF file (ASCII or binary 58).

    Returns
    -------
    FRF
        Outputs/inputs in the written order (vibtx_ros files) or in order of
        appearance (others); missing pairs raise.

    Raises
    ------
    ConfigError
        If the file is missing, has no dataset 58, mixes frequency lines or
        lacks output/input pairs.
    """
    p = os.fspath(path)
    if not os.path.exists(p):
        raise ConfigError(f'UFF file {p!r} does not exist')
    if not os.path.isfile(p):
        raise ConfigError(f'UFF file {p!r} is not a regular file (a folder or device)')
    try:
        sets = pyuff.UFF(p).read_sets()
        sets = [sets] if isinstance(sets, dict) else list(sets)
        sets = [s for s in sets if int(s.get('type', 0)) == 58]
    except Exception as exc:  # noqa: BLE001 - pyuff raises anything on a damaged file
        raise ConfigError(f'UFF file {p!r} cannot be read as universal file format '
                          f'({type(exc).__name__}: {str(exc)[:80]})') from None
    if not sets:
        raise ConfigError(f'UFF file {p!r} holds no dataset 58')
    try:
        entries = [_entry(s) for s in sets]
    except (KeyError, ValueError, TypeError, IndexError) as exc:
        raise ConfigError(f'UFF file {p!r}: a dataset 58 lacks a field or value '
                          f'({type(exc).__name__}: {str(exc)[:80]})') from None
    f = entries[0]['x']
    for e in entries:
        if e['x'].shape != f.shape or not np.array_equal(e['x'], f):
            raise ConfigError(f'UFF file {p!r}: datasets have different frequency lines')
    outputs = _ordered(entries, 'out', 'o')
    inputs = _ordered(entries, 'in', 'i')
    oi = {d: k for k, d in enumerate(outputs)}
    ii = {d: k for k, d in enumerate(inputs)}
    data = np.full((len(f), len(outputs), len(inputs)), np.nan + 0j)
    for e in entries:
        data[:, oi[e['out']], ii[e['in']]] = e['data']
    if np.isnan(data.real).any():
        raise ConfigError(f'UFF file {p!r}: some output/input pairs are missing')
    kinds = {e['kind'] for e in entries}
    if len(kinds) != 1:
        raise ConfigError(f'UFF file {p!r} mixes FRF kinds {sorted(kinds)}')
    return FRF(f, data, outputs, inputs, kinds.pop(), {'source': p})


def _node_numbers(names) -> dict[str, tuple[int, int]]:
    """Map DoF names to (node number, UFF direction); node = name up to the last dot."""
    nodes: dict[str, int] = {}
    out = {}
    for d in names:
        node, _, comp = d.rpartition('.')
        if comp not in _DIRS:
            node, comp = d, ''
        nodes.setdefault(node, len(nodes) + 1)
        out[d] = (nodes[node], _DIRS.index(comp) + 1 if comp else 0)
    return out


def _entry(s: dict) -> dict:
    id1, id2, id3, id4 = (str(s.get(k, '')).strip() for k in ('id1', 'id2', 'id3', 'id4'))
    m = re.match(r'vibtx_ros FRF kind=(\S+)', id1)
    if m and id2.startswith('out=') and id3.startswith('in='):
        idx = dict(re.findall(r'(\w+)=(\d+)', id4))
        return {'x': np.asarray(s['x'], dtype=float), 'data': np.asarray(s['data']),
                'out': id2[4:], 'in': id3[3:], 'kind': m.group(1),
                'o': int(idx.get('o', -1)), 'i': int(idx.get('i', -1))}
    def name(node, d):
        d = int(d)
        return f'n{int(node)}.{_DIRS[d - 1]}' if 1 <= abs(d) <= 6 else f'n{int(node)}'
    kind = _KIND_OF_TYPE.get(int(s.get('ordinate_spec_data_type', 8)), 'receptance')
    return {'x': np.asarray(s['x'], dtype=float), 'data': np.asarray(s['data']),
            'out': name(s['rsp_node'], s['rsp_dir']), 'in': name(s['ref_node'], s['ref_dir']),
            'kind': kind, 'o': -1, 'i': -1}


def _ordered(entries: list[dict], key: str, idx: str) -> list[str]:
    order: dict[str, int] = {}
    for n, e in enumerate(entries):
        rank = e[idx] if e[idx] >= 0 else len(entries) + n
        order[e[key]] = min(order.get(e[key], rank), rank)
    return sorted(order, key=order.get)
