# SPDX-License-Identifier: Apache-2.0
"""
Subcommands of the ``vibtx`` command line, one module each.

Each module defines ``register(subparsers)``, which adds its parser and sets
``func`` to a callable taking the parsed arguments and returning an exit code.
:data:`TABLE` lists them (command, module, one-line help) so that ``vibtx --help``
and ``vibtx COMMAND ...`` import only what the command needs (the command line
registers the chosen command's module and lists the others from the table).
"""

import re
from typing import NamedTuple

__all__ = ['COMMANDS', 'TABLE', 'Command', 'help_text', 'plain_text']


class Command(NamedTuple):
    """One ``vibtx`` subcommand: its name, its module under ``vibtx_ros.commands``, its help."""

    name: str
    module: str
    help: str


# In the order `vibtx --help` lists them; `help` is the module's add_parser help (a test
# checks that they agree).
TABLE = (
    Command('modes', 'modes', 'natural frequencies and damping ratios of a model'),
    Command('frf', 'frf', 'one FRF of a model (CSV and/or PNG)'),
    Command('dofs', 'dofs', 'list the DoFs and input channels of a model'),
    Command('figures', 'figures', "recompute the paper's Figures 5-10 (PNG + JSON)"),
    Command('export-uff', 'export_uff', "write a substructure's receptance as UFF 58"),
    Command('simulate', 'simulate', 'simulate a field test and write it as a rosbag2 bag'),
    Command('predict', 'predict', 'add seat/accel_predicted to a copy of a bag'),
    Command('analyze', 'analyze', 'measured vs predicted seat vibration of bags'),
    Command('update', 'update', 'estimate which physical parameters changed, from bags'),
    Command('whatif', 'whatif', 'replay a drive through other machine configurations'),
    Command('bench', 'bench', 'run the benchmarks (ours vs peers and limits)'),
    Command('report', 'report', 'main job: model + sample bag -> predictor -> report'),
    Command('play', 'play', 'publish a bag over DDS with its recorded timing'),
    Command('echo', 'topic_echo', 'print the messages a node publishes on a topic'),
)

# Module names under vibtx_ros.commands, in the order `vibtx --help` lists them.
COMMANDS = tuple(c.module for c in TABLE)


_ROLE = re.compile(r':[a-z]+:`(~?)([^`<]*?)\s*(?:<[^`>]*>)?`')


def plain_text(text: str) -> str:
    """
    Return reStructuredText inline markup as the plain text ``--help`` prints.

    ``:func:`~a.b.c``` -> ``a.b.c``, ``:mod:`a.b``` -> ``a.b``, double and single
    back-quoted literals and ``**strong**`` -> their text.

    Parameters
    ----------
    text : str
        A docstring paragraph.

    Returns
    -------
    str
        The text without markup.
    """
    text = _ROLE.sub(r'\2', text)   # the whole target: where to look it up
    text = re.sub(r'``(.+?)``', r'\1', text, flags=re.S)
    text = re.sub(r'`([^`]+)`', r'\1', text)
    return re.sub(r'\*\*(.+?)\*\*', r'\1', text, flags=re.S)


def help_text(doc: str, part: int = 1) -> str:
    """
    Return paragraph ``part`` of a command module's docstring as plain text for ``--help``.

    Parameters
    ----------
    doc : str
        The module docstring (reStructuredText).
    part : int
        Paragraph index (paragraphs are separated by blank lines).

    Returns
    -------
    str
        The paragraph, without reST markup.
    """
    return plain_text(doc.strip('\n').split('\n\n')[part])
