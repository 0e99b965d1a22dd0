# SPDX-License-Identifier: Apache-2.0
"""
File and topic names made from channel names (``'hitch:wrench.force.z'``).

The report names its files with :func:`channel_slug`, the analyzer node its topics with
:func:`topic_slug`.
"""

from __future__ import annotations

import re

__all__ = ['channel_slug', 'topic_slug']


def channel_slug(name: str, keep: str = '-', *, squeeze: bool = True) -> str:
    """
    File or topic name of a channel (``'hitch:wrench.force.z'`` -> ``'hitch_wrench_force_z'``).

    Characters other than ASCII letters, digits, ``_`` and those in ``keep``
    become ``_`` (a run of them one ``_`` with ``squeeze``); leading and
    trailing ``_`` are dropped.

    Parameters
    ----------
    name : str
        Channel name.
    keep : str
        Further characters kept as they are: ``'-'`` for file names; ``''`` for a
        ROS name token (letters, digits and ``_`` only).
    squeeze : bool
        Replace a run of other characters by a single ``_``, else each one.

    Returns
    -------
    str
        The slug.
    """
    run = '+' if squeeze else ''
    return re.sub(f'[^A-Za-z0-9_{re.escape(keep)}]{run}', '_', name).strip('_')


def topic_slug(name: str) -> str:
    """
    Topic-name form of a channel name (``'hitch:wrench.force.z'`` -> ``'hitch_wrench_force_z'``).

    :func:`channel_slug` keeping no ``-``, one ``_`` per other character: letters,
    digits and ``_`` only (a valid ROS name token).
    """
    return channel_slug(name, keep='', squeeze=False)
