# SPDX-License-Identifier: Apache-2.0
"""
Library error types.

Every error the library raises on bad input derives from :class:`VibtxError`,
so callers can catch one type; the subclasses say which stage failed. Messages
name the offending field or file, its value and, where possible, the fix.
"""

import difflib
import numbers
from collections.abc import Mapping
from itertools import islice

__all__ = ['BagError', 'ConfigError', 'ModelError', 'OutputError', 'SignalError', 'VibtxError',
           'did_you_mean', 'excerpt', 'printable']


class VibtxError(Exception):
    """Base class of all vibtx_ros errors."""


class ConfigError(VibtxError):
    """A configuration file or value is missing, malformed or inconsistent."""


class ModelError(VibtxError):
    """A structural model is singular, unconnected or otherwise unusable."""


class SignalError(VibtxError):
    """A signal-processing input is invalid (wrong shape, rate, NaN, ...)."""


class BagError(VibtxError):
    """A bag cannot be read or lacks what the analysis needs."""


class OutputError(VibtxError):
    """An output folder or bag cannot be written safely (exists, is an input, locked ...)."""


def printable(text) -> str:
    """
    Return text that can be shown and written as UTF-8 (a path of undecodable bytes).

    A file name that is not UTF-8 (a latin-1 e-acute) reaches Python as a string with
    surrogate escapes, which UTF-8 files, JSON and matplotlib refuse: each such byte is
    shown as U+FFFD. The path itself is kept for opening files; this is for display.

    Parameters
    ----------
    text : object
        A path or string.

    Returns
    -------
    str
        ``str(text)`` with every undecodable byte replaced.
    """
    s = str(text)
    try:
        s.encode('utf-8')
    except UnicodeEncodeError:
        return s.encode('utf-8', 'surrogateescape').decode('utf-8', 'replace')
    return s


def excerpt(value, limit: int = 60) -> str:
    """
    Short printable form of a user-supplied value for an error message.

    Numbers print plainly (``-0.0``, ``1e+308``; never ``np.float64(...)``), strings and
    containers as a repr cut to ``limit`` characters; nested containers are summarized
    without being walked (a YAML alias bomb is never expanded into a message).

    Parameters
    ----------
    value : object
        What the user gave.
    limit : int
        Longest result, characters.

    Returns
    -------
    str
        The excerpt.
    """
    text = _brief(value, 0)
    return text if len(text) <= limit else text[:limit - 3] + '...'


def _brief(v, depth: int) -> str:
    if isinstance(v, bool) or v is None:
        return repr(v)
    if isinstance(v, numbers.Integral):
        return str(int(v))
    if isinstance(v, numbers.Real):
        return repr(float(v))
    if isinstance(v, (str, bytes)):
        return repr(v[:80])
    if depth >= 2 and isinstance(v, (Mapping, list, tuple)):
        return '{...}' if isinstance(v, Mapping) else '[...]'
    if isinstance(v, Mapping):
        items = [f'{_brief(k, depth + 1)}: {_brief(x, depth + 1)}'
                 for k, x in islice(v.items(), 3)]
        return '{' + ', '.join(items + (['...'] if len(v) > 3 else [])) + '}'
    if isinstance(v, (list, tuple)):
        items = [_brief(x, depth + 1) for x in islice(v, 3)]
        return '[' + ', '.join(items + (['...'] if len(v) > 3 else [])) + ']'
    return f'<{type(v).__name__}>'


def did_you_mean(name: str, known) -> str:
    """
    ``"did you mean 'max_gap'?"`` for the closest of ``known`` to ``name``, else ``''``.

    Parameters
    ----------
    name : str
        An unknown name.
    known : iterable of str
        The names that exist.

    Returns
    -------
    str
        The hint (the caller puts the separator before it).
    """
    close = difflib.get_close_matches(str(name), [str(k) for k in known], 1)
    return f'did you mean {close[0]!r}?' if close else ''
