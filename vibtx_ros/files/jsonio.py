# SPDX-License-Identifier: Apache-2.0
"""
Strict JSON for every file and ``--json`` output vibtx writes.

JSON has no ``NaN`` or ``Infinity`` (RFC 8259); Python's :mod:`json` writes them by
default and strict parsers refuse the file. Here a non-finite number becomes ``null``
(its meaning, "no value", is said next to it where a reader needs the reason), numpy
scalars and arrays become numbers and lists, tuples lists, complex numbers
``[re, im]``; :func:`dumps` then refuses anything that is still not JSON.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

__all__ = ['dumps', 'jsonable', 'number', 'write_json']


def number(x) -> float | None:
    """
    Return ``x`` as a float, or None when it is None, NaN or infinite.

    Parameters
    ----------
    x : float or None
        A number.

    Returns
    -------
    float or None
        The JSON value.
    """
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def jsonable(obj):
    """
    Return ``obj`` with numpy values, tuples and non-finite floats made JSON-ready.

    Parameters
    ----------
    obj : object
        Nested dicts, lists, tuples, numbers, numpy scalars and arrays, strings.

    Returns
    -------
    object
        The same data with dict keys as ``str``, numpy values as Python ones,
        NaN and infinities as None and complex numbers as ``[re, im]``.
    """
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, (np.integer, int)):
        return int(obj)
    if isinstance(obj, (np.floating, float)):
        return number(obj)
    if isinstance(obj, (complex, np.complexfloating)):
        return [number(obj.real), number(obj.imag)]
    if isinstance(obj, Path):
        return str(obj)
    return obj


def dumps(obj, *, indent: int | None = 1, sort_keys: bool = False) -> str:
    """
    Serialize ``obj`` as strict JSON (:func:`jsonable` first; no NaN, no Infinity).

    Parameters
    ----------
    obj : object
        The data.
    indent : int or None
        Indentation (None: one line).
    sort_keys : bool
        Sort the keys of every object.

    Returns
    -------
    str
        The JSON text.

    Raises
    ------
    TypeError
        If something in ``obj`` has no JSON form.
    """
    return json.dumps(jsonable(obj), indent=indent, allow_nan=False, sort_keys=sort_keys)


def write_json(path: str | Path, obj, *, indent: int | None = 1) -> Path:
    """
    Write ``obj`` as strict JSON (:func:`dumps`) with a final newline.

    Parameters
    ----------
    path : str or pathlib.Path
        The file.
    obj : object
        The data.
    indent : int or None
        Indentation.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    path = Path(path)
    path.write_text(dumps(obj, indent=indent) + '\n')
    return path
