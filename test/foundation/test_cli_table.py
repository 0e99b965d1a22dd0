# SPDX-License-Identifier: Apache-2.0
"""
The ``vibtx`` command table: the lean parser lists what the full parser registers.

``vibtx --help`` and ``vibtx COMMAND`` import only the chosen command's module; the
table (:data:`vibtx_ros.commands.TABLE`) must name every command with the help its
module registers. A mistyped command is answered with the nearest names, and a command
whose module cannot be imported says so in one line.
"""

import sys

import pytest

from vibtx_ros import cli
from vibtx_ros.commands import TABLE


def _choices(parser):
    action = next(a for a in parser._actions if a.dest == 'command')
    return action.choices, {c.dest: c.help for c in action._choices_actions}


def test_table_lists_every_registered_command_with_its_help():
    full, full_help = _choices(cli.build_parser())
    lean, lean_help = _choices(cli.build_parser(lazy=True))
    assert list(lean) == list(full) == [c.name for c in TABLE]
    assert lean_help == full_help


def test_lean_parser_registers_only_the_chosen_command():
    choices, _ = _choices(cli.build_parser('modes', lazy=True))
    assert any(a.dest == 'config' for a in choices['modes']._actions)
    assert [a.dest for a in choices['frf']._actions] == ['help']  # listed, not registered


@pytest.mark.parametrize(('typed', 'meant'), [('repot', 'report'), ('predcit', 'predict'),
                                              ('export_uff', 'export-uff'), ('sim', 'simulate')])
def test_mistyped_command_gets_a_suggestion(typed, meant, capsys):
    assert cli.main([typed, '--config', 'x']) == cli.EXIT_ERROR
    err = capsys.readouterr().err.strip()
    assert '\n' not in err
    assert err.startswith(f"vibtx: error: '{typed}' is not a vibtx command; did you mean ")
    assert meant in err.split('did you mean ')[1]


def test_unknown_word_lists_the_commands(capsys):
    assert cli.main(['xyzzy']) == cli.EXIT_ERROR
    err = capsys.readouterr().err.strip()
    assert all(c.name in err for c in TABLE)


def test_command_that_cannot_be_imported_says_so_in_one_line(monkeypatch, capsys):
    monkeypatch.delitem(sys.modules, 'vibtx_ros.commands.frf', raising=False)
    monkeypatch.setitem(sys.modules, 'vibtx_ros.commands.frf', None)  # import fails
    assert cli.main(['frf', 'rear_mounted', '--input', 'a', '--output', 'b']) == cli.EXIT_ERROR
    err = capsys.readouterr().err.strip()
    assert '\n' not in err and 'Traceback' not in err
    assert err.startswith('vibtx frf: error: the command is unavailable: cannot import')
