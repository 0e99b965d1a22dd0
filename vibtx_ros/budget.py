# SPDX-License-Identifier: Apache-2.0
"""
The memory budget: settings that would need more memory are refused before any work.

A mesh (``max_element_length``), an analysis grid (``fs``, ``--fs``) or a
simulation (``--fs`` x ``--duration``) implies arrays whose size is known before they
are allocated; :func:`check_memory` compares a conservative estimate with the budget and
raises the caller's error type with the reason and the fix, instead of an allocation
failure minutes later (or the machine swapping).

The budget is ``VIBTX_MEMORY_BUDGET`` (bytes, or with a ``K``/``M``/``G`` suffix, e.g.
``8G``); by default half the physical memory, at most 4 GiB.
"""

from __future__ import annotations

import os

from vibtx_ros.errors import ConfigError, VibtxError

__all__ = ['BUDGET_ENV', 'check_memory', 'memory_budget']

BUDGET_ENV = 'VIBTX_MEMORY_BUDGET'
_DEFAULT_MAX = 4 * 1024 ** 3
_UNITS = {'': 1, 'K': 1024, 'M': 1024 ** 2, 'G': 1024 ** 3, 'T': 1024 ** 4}


def _physical() -> int | None:
    try:
        return os.sysconf('SC_PAGE_SIZE') * os.sysconf('SC_PHYS_PAGES')
    except (ValueError, OSError, AttributeError):
        return None


def memory_budget() -> int:
    """
    Return the memory budget, bytes.

    Returns
    -------
    int
        ``VIBTX_MEMORY_BUDGET`` if set, else ``min(4 GiB, physical memory / 2)``.

    Raises
    ------
    ConfigError
        If ``VIBTX_MEMORY_BUDGET`` is not a positive size.
    """
    text = os.environ.get(BUDGET_ENV, '').strip().upper().removesuffix('B')
    if not text:
        phys = _physical()
        return min(_DEFAULT_MAX, phys // 2) if phys else _DEFAULT_MAX
    unit = text[-1] if text[-1] in _UNITS else ''
    try:
        value = float(text[:-1] if unit else text) * _UNITS[unit]
    except ValueError:
        value = -1.0
    if not value > 0:
        raise ConfigError(f'{BUDGET_ENV}={os.environ[BUDGET_ENV][:40]!r}: not a size (e.g. '
                          '8G, 500M or a number of bytes)')
    return int(value)


def _size(n: float) -> str:
    for unit, k in (('GiB', 1024 ** 3), ('MiB', 1024 ** 2), ('KiB', 1024)):
        if n >= k:
            return f'{n / k:.3g} {unit}'
    return f'{n:.0f} bytes'


def check_memory(nbytes: float, what: str, fix: str,
                 error: type[VibtxError] = ConfigError) -> None:
    """
    Raise ``error`` if ``nbytes`` exceeds the memory budget.

    Parameters
    ----------
    nbytes : float
        Estimated peak memory, bytes (may be huge or infinite).
    what : str
        What needs it, in the user's words (``'max_element_length=1e-05 m'``).
    fix : str
        What to change.
    error : type
        Error class raised (a :class:`~vibtx_ros.errors.VibtxError`).
    """
    budget = memory_budget()
    if not nbytes <= budget:
        raise error(f'{what} needs about {_size(nbytes)} of memory, more than the budget '
                    f'of {_size(budget)} ({BUDGET_ENV}); {fix}')
