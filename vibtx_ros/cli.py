"""
The ``vibtx`` command line: one subcommand per module in :mod:`vibtx_ros.commands`.

Library errors (:class:`vibtx_ros.errors.VibtxError`) are printed as one line
naming what was wrong and give exit code 2; nothing else is swallowed.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from vibtx_ros import __version__
from vibtx_ros.commands import COMMANDS
from vibtx_ros.errors import VibtxError

__all__ = ['build_parser', 'main']


def build_parser() -> argparse.ArgumentParser:
    """
    Build the argument parser with every available subcommand.

    Returns
    -------
    argparse.ArgumentParser
        The ``vibtx`` parser.
    """
    parser = argparse.ArgumentParser(
        prog='vibtx', description='Tractor-implement vibration transmission tools.')
    parser.add_argument('--version', action='version', version=f'vibtx {__version__}')
    sub = parser.add_subparsers(dest='command', metavar='COMMAND')
    for name in COMMANDS:
        try:
            module = importlib.import_module(f'vibtx_ros.commands.{name}')
        except ModuleNotFoundError as exc:
            if exc.name == f'vibtx_ros.commands.{name}':
                continue  # subcommand not built yet
            raise
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """
    Run the ``vibtx`` command.

    Parameters
    ----------
    argv : list of str, optional
        Arguments without the program name; ``sys.argv[1:]`` by default.

    Returns
    -------
    int
        Process exit code.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, 'func', None):
        parser.print_help()
        return 1
    try:
        return int(args.func(args) or 0)
    except VibtxError as exc:
        print(f'vibtx {args.command}: error: {exc}', file=sys.stderr)
        return 2


if __name__ == '__main__':
    sys.exit(main())
