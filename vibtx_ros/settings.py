# SPDX-License-Identifier: Apache-2.0
"""
One definition per setting: the table a component's settings are built from.

A :class:`Table` lists a component's :class:`Setting` s: name, type (from the
default), default, SI unit, range or choices, description, and whether it may change
while a node runs. Everything else is generated from it:

* the settings dataclass (:meth:`Table.dataclass`: field defaults, the ``Parameters``
  section of its docstring and the checks in ``__post_init__``);
* the ``vibtx`` options (:meth:`Table.add_options`, :meth:`Table.from_args`);
* the ROS parameter declarations (``vibtx_ros.nodes.rclpy_helpers.declare_settings``:
  description, range, ``read_only`` unless :attr:`Setting.runtime`) and the checks of
  run-time changes (:meth:`Table.problem`).

One name per setting in all three worlds: the Python field ``max_gap_s`` is the ROS
parameter ``max_gap_s`` and the option ``--max-gap-s``; the one exception, kept for both
worlds' users, is the model config (:data:`vibtx_ros.resources.MODEL_CONFIG`): the ROS
parameter ``model_config`` is the option ``--config`` (:attr:`Setting.flag`). Names carry
the unit where a bare number would be ambiguous (``_s`` for durations, ``_hz`` for
frequencies); the sample rate is ``fs``, in Hz, as in :mod:`scipy.signal`. Earlier
spellings are kept as
:attr:`Setting.aliases` for one release (hidden options, and ROS parameters that are
taken with a warning). Errors are :class:`SettingError`, naming the setting as the user
wrote it (``--fs``, ``parameter fs``), never found by parsing an exception's text.
"""

from __future__ import annotations

import argparse
import dataclasses
import inspect
import math
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any

from vibtx_ros.errors import ConfigError, excerpt

__all__ = ['Setting', 'SettingError', 'Table', 'option']

#: A rule between settings: values -> ``(name, reason)`` of the first violation, or None.
Rule = Callable[[Mapping[str, Any]], 'tuple[str, str] | None']


class SettingError(ConfigError):
    """
    A setting has a value outside its table entry.

    Attributes
    ----------
    name : str
        The setting (table name).
    value : object
        The value given.
    reason : str
        What is wrong, with the allowed range or choices.
    """

    def __init__(self, label: str, name: str, value, reason: str):
        self.name, self.value, self.reason = name, value, reason
        super().__init__(f'{label}={excerpt(value)}: {reason}')


def option(name: str) -> str:
    """Return the command-line option of setting ``name`` (``max_gap_s`` -> ``--max-gap-s``)."""
    return '--' + name.replace('_', '-')


@dataclass(frozen=True)
class Setting:
    """
    One setting: what it means, its default and what values it takes.

    Parameters
    ----------
    name : str
        The one name: Python field, ROS parameter, and (``_`` as ``-``) option.
    default : object
        Default value; its type is the setting's type (``float``, ``int``, ``str`` or
        ``bool``). ``None`` for an optional setting (see ``none``), then ``kind`` says
        the type.
    description : str
        What it means, one phrase without the unit (the unit is added).
    unit : str
        SI unit (``'Hz'``, ``'s'``, ``'dB'``, ``'samples'``), ``''`` when dimensionless.
    lo, hi : float, optional
        Inclusive range of a number.
    choices : tuple of str
        Allowed values of a string.
    runtime : bool
        Whether a running node accepts a change (else its ROS parameter is read-only).
    none : str
        For an optional setting (default ``None``): what ``None`` means. In ROS the
        parameter then takes ``0`` (numbers) or ``''`` (strings) for ``None``.
    aliases : tuple of str
        Earlier names, still accepted (hidden) for one release.
    kind : type, optional
        The type when ``default`` is ``None``.
    max_len : int
        Longest string value, characters (every string setting has a bound: a value set
        over the network must not cost memory and bandwidth without limit).
    flag : str
        The command-line option when it is not the name's (``model_config``: ``--config``).
    """

    name: str
    default: Any
    description: str
    unit: str = ''
    lo: float | None = None
    hi: float | None = None
    choices: tuple[str, ...] = ()
    runtime: bool = False
    none: str = ''
    aliases: tuple[str, ...] = ()
    kind: type | None = None
    max_len: int = 4096
    flag: str = ''

    def __post_init__(self):
        if self.kind is None:
            if self.default is None:
                raise TypeError(f'setting {self.name}: default None needs kind=')
            object.__setattr__(self, 'kind', type(self.default))
        if self.kind not in (float, int, str, bool):
            raise TypeError(f'setting {self.name}: type {self.kind} is not float, int, str '
                            'or bool')
        if self.default is None and not self.none:
            raise TypeError(f'setting {self.name}: default None needs none= (what it means)')
        if self.default is not None and self.problem(self.default):
            raise TypeError(f'setting {self.name}: default {self.default!r} '
                            f'{self.problem(self.default)}')

    @property
    def optional(self) -> bool:
        """Whether ``None`` is a value (``none`` says what it means)."""
        return bool(self.none)

    @property
    def option(self) -> str:
        """The command-line option (``--max-gap-s``; :attr:`flag` when set)."""
        return self.flag or option(self.name)

    @property
    def help(self) -> str:
        """One sentence for ``--help`` and the ROS descriptor: meaning, unit, range."""
        extras = [self.unit] if self.unit else []
        if self.lo is not None or self.hi is not None:
            lo = '-inf' if self.lo is None else f'{self.lo:g}'
            extras.append(f'{lo}..{"inf" if self.hi is None else format(self.hi, "g")}')
        text = self.description + (f' ({", ".join(extras)})' if extras else '')
        if self.optional:
            text += f'; {"0" if self.kind is not str else "empty"} or unset: {self.none}'
        return text + '.'

    def problem(self, value) -> str | None:
        """
        Say what is wrong with ``value`` for this setting (None when it is allowed).

        Parameters
        ----------
        value : object
            A candidate value.

        Returns
        -------
        str or None
            The reason, naming the allowed range or choices.
        """
        if value is None:
            return None if self.optional else 'must be set'
        unit = f' {self.unit}' if self.unit else ''
        if self.kind is bool:
            return None if isinstance(value, bool) else 'must be true or false'
        if self.kind is str:
            if not isinstance(value, str):
                return 'must be a string'
            if self.choices and value not in self.choices:
                return f'must be one of {", ".join(repr(c) for c in self.choices)}'
            if len(value) > self.max_len:
                return f'is {len(value)} characters long, more than {self.max_len}'
            return None
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return f'must be a number{unit and " in" + unit}'
        if self.kind is int and value != int(value):
            return 'must be a whole number'
        lo = -math.inf if self.lo is None else self.lo
        hi = math.inf if self.hi is None else self.hi
        if not (math.isfinite(value) and lo <= value <= hi):
            return f'is outside {lo:g}..{hi:g}{unit}'
        return None

    def normalize(self, value):
        """Return the value as given (ROS, option): ``0`` / ``''`` is None if optional."""
        if self.optional and value in (0, ''):
            return None
        return value

    @property
    def ros_default(self):
        """The default as a ROS parameter value (None becomes 0 / '')."""
        if self.default is not None:
            return self.default
        return '' if self.kind is str else self.kind(0)


class Table:
    """
    The settings of one component, in order.

    Parameters
    ----------
    component : str
        What they set (``'predictor'``), named in messages.
    settings : iterable of Setting
        The entries; names must be unique.
    rules : iterable of callable
        Rules between settings: ``rule(values) -> (name, reason) or None``.
    """

    def __init__(self, component: str, settings: Iterable[Setting],
                 rules: Iterable[Rule] = ()):
        self.component = component
        self._by_name: dict[str, Setting] = {}
        for s in settings:
            if s.name in self._by_name:
                raise TypeError(f'{component}: setting {s.name} is defined twice')
            self._by_name[s.name] = s
        self.rules = tuple(rules)

    # -- a table as a collection ---------------------------------------------------------
    def __iter__(self) -> Iterator[Setting]:
        return iter(self._by_name.values())

    def __len__(self) -> int:
        return len(self._by_name)

    def __contains__(self, name: str) -> bool:
        return name in self._by_name

    def __getitem__(self, name: str) -> Setting:
        return self._by_name[name]

    @property
    def names(self) -> list[str]:
        """Setting names, in order."""
        return list(self._by_name)

    def __add__(self, other: Table) -> Table:
        return Table(f'{self.component}+{other.component}', [*self, *other],
                     self.rules + other.rules)

    def only(self, *names: str, component: str | None = None) -> Table:
        """Return a table of the named settings (in the order given) and the same rules."""
        return Table(component or self.component, [self[n] for n in names], self.rules)

    def without(self, *names: str) -> Table:
        """Return a table without the named settings."""
        return Table(self.component, [s for s in self if s.name not in names], self.rules)

    def fixed(self) -> Table:
        """Return the table with every setting read at start only (``runtime`` False)."""
        return Table(self.component, [dataclasses.replace(s, runtime=False) for s in self],
                     self.rules)

    def unfixed(self) -> Table:
        """Return the table with every setting changeable (``runtime`` True)."""
        return Table(self.component, [dataclasses.replace(s, runtime=True) for s in self],
                     self.rules)

    def defaults(self) -> dict[str, Any]:
        """Every setting's default."""
        return {s.name: s.default for s in self}

    # -- checks --------------------------------------------------------------------------
    def problem(self, values: Mapping[str, Any]) -> tuple[str, str] | None:
        """
        Return ``(name, reason)`` for the first setting of ``values`` that is not allowed.

        Parameters
        ----------
        values : mapping
            Setting name -> value; settings this table lacks are ignored, and the rules
            see only what is given.

        Returns
        -------
        tuple of str or None
            The setting and the reason, or None when every value is allowed.
        """
        for name, value in values.items():
            if name in self._by_name:
                why = self._by_name[name].problem(value)
                if why:
                    return name, why
        for rule in self.rules:
            bad = rule(values)
            if bad:
                return bad
        return None

    def check(self, values: Mapping[str, Any],
              label: Callable[[str], str] = str) -> None:
        """
        Raise :class:`SettingError` for the first value that is not allowed.

        Parameters
        ----------
        values : mapping
            Setting name -> value.
        label : callable
            Setting name -> how the user wrote it (``option``, ``'parameter ' + name``).
        """
        bad = self.problem(values)
        if bad:
            name, why = bad
            raise SettingError(label(name), name, values.get(name), why)

    def dataclass(self, cls: type) -> type:
        """
        Make ``cls`` the frozen settings dataclass of this table (a class decorator).

        ``cls`` lists the fields with their types, in table order, and nothing else;
        the defaults, the ``Parameters`` section of the docstring and ``__post_init__``
        (every value checked, :class:`SettingError` naming the field) come from the table.
        """
        fields = list(cls.__dict__.get('__annotations__', {}))
        if fields != self.names:
            raise TypeError(f'{cls.__name__}: fields {fields} differ from the {self.component} '
                            f'settings {self.names}')
        for s in self:
            setattr(cls, s.name, s.default)
        table = self

        def post_init(obj):
            table.check({n: getattr(obj, n) for n in table.names})

        cls.__post_init__ = post_init
        cls.__doc__ = (cls.__doc__ or '').rstrip() + '\n\n' + self.numpydoc(indent=4) + '\n'
        cls.SETTINGS = self
        return dataclasses.dataclass(frozen=True)(cls)

    def keywords(self, func: Callable) -> Callable:
        """
        Make the table the keyword settings of ``func`` (a function decorator).

        Every setting must be a keyword-only parameter of ``func`` with the table's
        default (else ``TypeError`` at import: the table is the one definition); their
        entries are added to the end of the docstring's ``Parameters`` section.
        """
        sig = inspect.signature(func)
        for s in self:
            p = sig.parameters.get(s.name)
            if p is None or p.kind is not p.KEYWORD_ONLY or p.default != s.default:
                raise TypeError(f'{func.__name__}: keyword {s.name}={s.default!r} of the '
                                f'{self.component} settings is missing or differs')
        entries = '\n'.join(self.numpydoc(indent=4).split('\n')[2:])
        doc = func.__doc__ or ''
        at = doc.find('\n\n    Returns\n')
        func.__doc__ = (doc[:at] + '\n' + entries + doc[at:] if at >= 0 else
                        doc.rstrip() + '\n\n' + self.numpydoc(indent=4) + '\n')
        func.SETTINGS = self
        return func

    def numpydoc(self, indent: int = 0) -> str:
        """Return the numpydoc ``Parameters`` section of every setting."""
        pad = ' ' * indent
        lines = ['Parameters', '----------']
        for s in self:
            kind = s.kind.__name__ + (' or None' if s.optional else '')
            lines += [f'{s.name} : {kind}', f'    {s.help}']
        return '\n'.join(pad + line for line in lines)

    # -- command line ----------------------------------------------------------------------
    def add_options(self, parser: argparse.ArgumentParser,
                    defaults: Mapping[str, Any] | None = None) -> None:
        """
        Add one option per setting to ``parser`` (``dest`` = the setting name).

        Parameters
        ----------
        parser : argparse.ArgumentParser
            The (sub)command's parser.
        defaults : mapping, optional
            Command-specific defaults that differ from the table's (say why at the call).

        Notes
        -----
        Numbers and strings take a value (strings with choices list them); booleans get
        ``--name`` / ``--no-name``. Each alias is a hidden option with the same ``dest``.
        """
        defaults = dict(defaults or {})
        for s in self:
            default = defaults.pop(s.name, s.default)
            kw: dict[str, Any] = {'dest': s.name}
            if s.kind is bool:
                kw['action'] = argparse.BooleanOptionalAction
            else:
                kw['type'] = s.kind
                if s.choices:
                    kw['choices'] = s.choices
                else:
                    kw['metavar'] = s.unit.replace(' ', '') or {int: 'N', float: 'X'}.get(
                        s.kind, 'TEXT')
            text = s.help.replace('%', '%%')  # argparse formats help with %
            parser.add_argument(s.option, default=default,
                                help=text + ('' if default is None else
                                             ' Default: %(default)s.'), **kw)
            for alias in s.aliases:
                parser.add_argument(option(alias), default=argparse.SUPPRESS,
                                    help=argparse.SUPPRESS, **kw)
        if defaults:
            raise TypeError(f'defaults for settings the table lacks: {sorted(defaults)}')

    def from_args(self, args: argparse.Namespace) -> dict[str, Any]:
        """
        Return the settings' values from parsed options, checked (errors name the option).

        Parameters
        ----------
        args : argparse.Namespace
            What :meth:`add_options`' parser returned.

        Returns
        -------
        dict
            Setting name -> value.
        """
        values = {s.name: s.normalize(getattr(args, s.name)) for s in self}
        self.check(values, label=option)
        return values
