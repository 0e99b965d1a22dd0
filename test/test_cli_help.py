# SPDX-License-Identifier: Apache-2.0
"""
``vibtx <command> --help`` is plain text whose placeholders are the options' own metavars.

The descriptions come from the command modules' reST docstrings; the help shows them
without markup (no double back-quotes, ``:mod:`` roles or ``**strong**``), and a
placeholder the text names (``--report DIR``, ``CONFIG``) is the one the usage line
shows.
"""

import re

import pytest

from vibtx_ros.cli import build_parser, main

REST = re.compile(r'``|:[a-z]+:`|`[^`\s][^`]*`|\*\*\S')


def _subparsers():
    parser = build_parser()
    action = next(a for a in parser._actions if a.dest == 'command')
    return parser, action.choices


COMMANDS = sorted(_subparsers()[1])


def _metavars(p) -> dict[str, str]:
    """Option string (or positional dest) -> metavar as the usage line shows it."""
    out = {}
    for a in p._actions:
        if a.nargs == 0:
            continue
        shown = p._get_formatter()._metavar_formatter(a, a.dest.upper() if a.option_strings
                                                      else a.dest)(1)[0]
        for opt in a.option_strings or [a.dest]:
            out[opt] = shown
    return out


ALL_METAVARS = {m for c in COMMANDS for m in _metavars(_subparsers()[1][c]).values()
                if re.fullmatch(r'[A-Z][A-Z0-9_.]{2,}', m)}


def test_every_command_is_listed():
    assert {'analyze', 'report', 'predict', 'simulate', 'update', 'whatif', 'frf', 'modes',
            'dofs', 'figures', 'export-uff', 'bench'} <= set(COMMANDS)


@pytest.mark.parametrize('command', [None] + COMMANDS)
def test_help_is_plain_text_with_matching_placeholders(command, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(([command] if command else []) + ['--help'])
    assert exit_.value.code == 0
    text = capsys.readouterr().out
    assert text.startswith('usage: vibtx')
    bad = REST.findall(text)
    assert not bad, f'reST markup in `vibtx {command} --help`: {bad}\n{text}'
    if command is None:
        return
    p = _subparsers()[1][command]
    usage, _, rest = text.partition('\n\n')
    description = p.description or ''
    metavars = _metavars(p)
    # `--option WORD` in the prose names the metavar the option really has
    for opt, word in re.findall(r'(--[a-z][a-z-]*)[ =]([A-Z][A-Z0-9_.]*)\b', description):
        assert opt in metavars, f'{command}: the help names {opt}, which does not exist'
        assert metavars[opt] == word, (f'{command}: the help says "{opt} {word}", the usage '
                                       f'"{opt} {metavars[opt]}"')
    # a placeholder the prose uses (DIR, CONFIG, BAG ...) appears in the usage line
    for word in set(re.findall(r'\b[A-Z][A-Z0-9_]{2,}\b', description)) & ALL_METAVARS:
        assert re.search(rf'\b{word}\b', usage), (f'{command}: the help names {word}, '
                                                  f'the usage has none:\n{usage}')
