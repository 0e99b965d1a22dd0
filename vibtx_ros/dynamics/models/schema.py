# SPDX-License-Identifier: Apache-2.0
"""
Declarative checks for model parameters read from config YAML.

A schema is a nested ``dict`` of field name -> spec (:class:`Number`,
:class:`Vector`, :class:`Choice`, :class:`Text`, :class:`Struct`,
:class:`MapOf`, :class:`ListOf`). :func:`validate` walks a parsed YAML value
against it and returns plain Python values, or raises
:class:`~vibtx_ros.errors.ConfigError` naming the key path, the offending
value and, when the YAML loader recorded it, the file and line
(``'rear_mounted.yaml:42: substructures.rear_machine.implement.mass: -1600.0
must be > 0 (kg)'``). Unknown keys are errors (typo detection), with the
closest known key suggested.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from vibtx_ros.errors import ConfigError, did_you_mean, excerpt

__all__ = ['MAGNITUDE', 'MISSING', 'Choice', 'ListOf', 'MapOf', 'Number', 'Struct', 'Text',
           'Vector', 'location', 'validate']


class _Missing:
    def __repr__(self) -> str:
        return 'MISSING'


#: Marker for "no default: the key is required".
MISSING: Any = _Missing()

#: Largest magnitude a config number may have (SI units; E of steel is 2.1e11 Pa):
#: beyond it the model matrices overflow or lose every digit.
MAGNITUDE = 1e15


def location(container: Any, key: Any = None) -> str:
    """
    Return ``'file:line'`` of ``container[key]`` (or of ``container``) if known.

    The config loader attaches ``marks`` (key -> ``(file, line)``) and
    ``mark`` (its own start) to the mappings and lists it creates.
    """
    marks = getattr(container, 'marks', None)
    if marks and key in marks:
        f, line = marks[key]
        return f'{f}:{line}'
    mark = getattr(container, 'mark', None)
    if mark:
        return f'{mark[0]}:{mark[1]}'
    return ''


def _key(path: str, key: Any) -> str:
    """Dotted key path: ``materials.steel.E`` (no leading dot at the top level)."""
    return f'{path}.{key}' if path else str(key)


def _fail(container: Any, key: Any, path: str, msg: str) -> ConfigError:
    loc = location(container, key)
    return ConfigError(f'{loc + ": " if loc else ""}{path + ": " if path else ""}{msg}')


@dataclass(frozen=True)
class Number:
    """
    A finite real number with optional bounds.

    Parameters
    ----------
    unit : str
        Unit shown in messages.
    gt, ge : float, optional
        Strict / non-strict lower bound.
    le : float, optional
        Upper bound.
    integer : bool
        Require an integer.
    default : float
        Value when the key is absent; required when :data:`MISSING`.
    """

    unit: str = ''
    gt: float | None = None
    ge: float | None = None
    le: float | None = None
    integer: bool = False
    default: Any = MISSING

    def check(self, v: Any, container: Any, key: Any, path: str) -> float | int:
        """Return ``v`` as float (int if ``integer``) or raise ConfigError."""
        unit = f' ({self.unit})' if self.unit else ''
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise _fail(container, key, path, f'{excerpt(v)} is not a finite number{unit}')
        if abs(v) > MAGNITUDE:
            raise _fail(container, key, path, f'{excerpt(v)} is beyond +-{MAGNITUDE:g}{unit}: '
                                              'no quantity of these models is that large '
                                              'in SI units')
        if self.integer and int(v) != v:
            raise _fail(container, key, path, f'{excerpt(v)} must be an integer')
        if self.gt is not None and not v > self.gt:
            raise _fail(container, key, path, f'{excerpt(v)} must be > {self.gt:g}{unit}')
        if self.ge is not None and not v >= self.ge:
            raise _fail(container, key, path, f'{excerpt(v)} must be >= {self.ge:g}{unit}')
        if self.le is not None and not v <= self.le:
            raise _fail(container, key, path, f'{excerpt(v)} must be <= {self.le:g}{unit}')
        return int(v) if self.integer else float(v)


@dataclass(frozen=True)
class Vector:
    """A list of ``n`` finite numbers (e.g. coordinates, m)."""

    n: int = 3
    unit: str = ''
    ge: float | None = None
    default: Any = MISSING

    def check(self, v: Any, container: Any, key: Any, path: str) -> tuple[float, ...]:
        """Return ``v`` as a tuple of floats or raise ConfigError."""
        if isinstance(v, (str, bytes)) or not isinstance(v, Sequence) or len(v) != self.n:
            raise _fail(container, key, path,
                        f'{excerpt(v)} must be a list of {self.n} numbers ({self.unit})')
        item = Number(self.unit, ge=self.ge)
        return tuple(item.check(x, v, i, f'{path}[{i}]') for i, x in enumerate(v))


@dataclass(frozen=True)
class Choice:
    """One of a fixed set of strings."""

    options: tuple[str, ...]
    default: Any = MISSING

    def check(self, v: Any, container: Any, key: Any, path: str) -> str:
        """Return ``v`` or raise ConfigError."""
        if v not in self.options:
            raise _fail(container, key, path, f'{excerpt(v)} is not one of {list(self.options)}')
        return v


@dataclass(frozen=True)
class Text:
    """A non-empty string."""

    default: Any = MISSING

    def check(self, v: Any, container: Any, key: Any, path: str) -> str:
        """Return ``v`` or raise ConfigError."""
        if not isinstance(v, str) or not v:
            raise _fail(container, key, path, f'{excerpt(v)} must be a non-empty string')
        return v


@dataclass(frozen=True)
class Struct:
    """A mapping with a fixed set of keys, each with its own spec."""

    fields: Mapping[str, Any]
    default: Any = MISSING

    def check(self, v: Any, container: Any, key: Any, path: str) -> dict:
        """Return the validated dict or raise ConfigError."""
        if not isinstance(v, Mapping):
            raise _fail(container, key, path, f'{excerpt(v)} must be a mapping with keys '
                                              f'{list(self.fields)}')
        for k in v:
            if k not in self.fields:
                hint = did_you_mean(k, self.fields)
                raise _fail(v, k, _key(path, k if isinstance(k, str) else excerpt(k))[:200],
                            f'unknown key {excerpt(k)}{"; " + hint if hint else ""} '
                            f'(known: {sorted(self.fields)})')
        out = {}
        for k, spec in self.fields.items():
            if k in v:
                out[k] = validate(v[k], spec, _key(path, k), v, k)
            elif getattr(spec, 'default', MISSING) is not MISSING:
                out[k] = spec.default
            else:
                raise _fail(v, None, _key(path, k), 'missing required key')
        return out


@dataclass(frozen=True)
class MapOf:
    """A mapping with free keys, every value following ``item``."""

    item: Any
    default: Any = field(default_factory=dict)

    def check(self, v: Any, container: Any, key: Any, path: str) -> dict:
        """Return the validated dict or raise ConfigError."""
        if not isinstance(v, Mapping):
            raise _fail(container, key, path, f'{excerpt(v)} must be a mapping')
        return {k: validate(x, self.item, _key(path, k), v, k) for k, x in v.items()}


@dataclass(frozen=True)
class ListOf:
    """A list whose items follow ``item``."""

    item: Any
    default: Any = MISSING

    def check(self, v: Any, container: Any, key: Any, path: str) -> list:
        """Return the validated list or raise ConfigError."""
        if isinstance(v, (str, bytes, Mapping)) or not isinstance(v, Sequence):
            raise _fail(container, key, path, f'{excerpt(v)} must be a list')
        return [validate(x, self.item, f'{path}[{i}]', v, i) for i, x in enumerate(v)]


def validate(value: Any, spec: Any, path: str, container: Any = None, key: Any = None) -> Any:
    """
    Check ``value`` against ``spec`` and return it as plain Python values.

    Parameters
    ----------
    value : object
        Parsed YAML value.
    spec : spec object or dict
        A spec, or a dict (shorthand for :class:`Struct`).
    path : str
        Dotted key path used in messages.
    container, key : object, optional
        Where ``value`` sits, for the file and line in messages.

    Returns
    -------
    object
        The validated value (floats, tuples, dicts, lists, str).

    Raises
    ------
    ConfigError
        Naming the key path and value.
    """
    if isinstance(spec, Mapping):
        spec = Struct(spec)
    return spec.check(value, container, key, path)
