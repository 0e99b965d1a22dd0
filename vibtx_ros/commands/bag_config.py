# SPDX-License-Identifier: Apache-2.0
"""
The model config options of the commands, and ``--accept-mismatch``.

The config is one setting, :data:`vibtx_ros.resources.MODEL_CONFIG`.

``report``, ``analyze``, ``predict``, ``update`` and ``whatif`` declare ``--config`` with
:func:`add_options` and call :func:`resolve` before any work: without ``--config`` the
bag's own config (its recorded provenance) is used, else the setting's default with a
note; a bag that does not belong to the config is refused in one line naming the config
to use (:func:`vibtx_ros.analysis.provenance.check_bag_config`). The model commands
(``modes``, ``dofs``, ``frf``, ``export-uff``, ``simulate``) take it as ``CONFIG`` or
``--config`` (:func:`add_config`), with the same default.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Mapping, Sequence

from vibtx_ros.resources import MODEL_CONFIG

__all__ = ['add_config', 'add_options', 'check', 'resolve']


def add_options(p, *, what: str = 'model config') -> None:
    """Add ``--config`` (default: the bag's own) and ``--accept-mismatch`` to parser ``p``."""
    p.add_argument(MODEL_CONFIG.option, dest='config', default=None,
                   help=f'{what}, name or path (default: the one the bag records, else '
                        f'{MODEL_CONFIG.default})')
    p.add_argument('--accept-mismatch', action='store_true',
                   help='read a bag that names another config or carries sensor topics the '
                        'config does not use (a warning instead of a refusal)')


def add_config(p, *, what: str = 'model config') -> None:
    """
    Add the model config to parser ``p`` as positional ``CONFIG`` or ``--config``.

    Both set ``args.config`` (the one given last wins); neither: the setting's default.
    """
    p.add_argument('config', metavar='CONFIG', nargs='?', default=argparse.SUPPRESS,
                   help=f'{what}, name or path (or {MODEL_CONFIG.option} CONFIG; default '
                        f'{MODEL_CONFIG.default})')
    p.add_argument(MODEL_CONFIG.option, dest='config', metavar='CONFIG',
                   default=MODEL_CONFIG.default, help='the same as CONFIG')


def resolve(args, bags: Sequence, *, checked: bool = True) -> list[str]:
    """
    Set ``args.config`` to the config to use and (``checked``) check every bag against it.

    Parameters
    ----------
    args : argparse.Namespace
        With ``config`` (None: not given) and ``accept_mismatch``.
    bags : sequence of path-like
        The bags the command reads (the first one chooses the config).
    checked : bool
        Also run :func:`check` (False: the caller checks after its outputs).

    Returns
    -------
    list of list of str
        With ``checked``: :func:`check`'s notes, one list per bag (also printed to
        stderr); else empty.

    Raises
    ------
    BagConfigError
        A bag does not belong to the config (see
        :func:`~vibtx_ros.analysis.provenance.check_bag_config`).
    """
    from vibtx_ros.analysis.provenance import (  # noqa: PLC0415 -- start-up: analysis
        DEFAULT_CONFIG, choose_config)

    if not bags:
        args.config = args.config or DEFAULT_CONFIG
        return []
    args.config, args.config_note = choose_config(bags[0], args.config)
    return check(args, bags) if checked else []


def check(args, bags: Sequence, config: Mapping | None = None) -> list[list[str]]:
    """
    Check every bag against ``args.config``; print and return what it says of each bag.

    The note of :func:`resolve` (which config was chosen, and why) is printed first.
    ``config``: that config already loaded (:func:`~vibtx_ros.dynamics.config.load_config`),
    so that it is not read again. Returned: one list per bag, in order, of the check's
    notes (an accepted mismatch, a config that builds on the bag's), for the analysis to
    record (``analyze_bag(..., notes=...)``) instead of checking again.

    Raises
    ------
    BagConfigError
        A bag does not belong to the config.
    """
    from vibtx_ros.analysis.provenance import (  # noqa: PLC0415 -- start-up: analysis
        check_bag_config)

    note = getattr(args, 'config_note', None)
    if note:  # said once the outputs are checked (a refusal stays one line), on stderr:
        print(note, file=sys.stderr)  # stdout opens with the verdict (or is JSON)
        args.config_note = None
    notes = [check_bag_config(bag, args.config if config is None else config,
                              accept_mismatch=getattr(args, 'accept_mismatch', False))
             for bag in bags]
    for w in (w for each in notes for w in each):
        print(f'warning: {w}', file=sys.stderr)
    return notes
