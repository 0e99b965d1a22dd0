"""
The ``vibtx`` command line: one subcommand per module in :mod:`vibtx_ros.commands`.

Exit codes: 0 when the output holds what was asked; 2 with one line naming what was
wrong for library errors (:class:`vibtx_ros.errors.VibtxError`) and for results that
are not usable; 130 when interrupted (SIGINT or SIGTERM: outputs are written aside and
renamed into place only when complete, so an interrupted run leaves none half
written); 141 when the reader of stdout went away (``vibtx modes ... | head``).
Nothing else is swallowed.
"""

from __future__ import annotations

import argparse
import errno
import importlib
import os
import sys

from vibtx_ros import __version__, blas, interrupt
from vibtx_ros.commands import COMMANDS
from vibtx_ros.errors import VibtxError

__all__ = ['EXIT_ERROR', 'EXIT_INTERRUPTED', 'EXIT_PIPE', 'build_parser', 'main']

EXIT_ERROR = 2
EXIT_INTERRUPTED = 130
EXIT_PIPE = 141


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


def _silence_stdout() -> None:
    """Point stdout at /dev/null so the interpreter's final flush cannot fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):
        pass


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
        Process exit code (see the module docstring).
    """
    blas.apply()  # the product's BLAS thread policy (vibtx_ros.blas), before any work
    name = 'vibtx'
    with interrupt.handle_signals():
        try:
            parser = build_parser()
            args = parser.parse_args(argv)
            if not getattr(args, 'func', None):
                parser.print_help()
                return 1
            name = f'vibtx {args.command}'
            try:
                code = int(args.func(args) or 0)
            except VibtxError as exc:
                print(f'{name}: error: {exc}', file=sys.stderr)
                code = EXIT_ERROR
            except BrokenPipeError:
                raise
            except OSError as exc:  # the machine refused a read or write (disk full, ulimit)
                what = f' {exc.filename!r}' if exc.filename else ''
                code_name = errno.errorcode.get(exc.errno or 0, '')
                print(f'{name}: error: cannot read or write{what}: {exc.strerror or exc}'
                      f'{f" ({code_name})" if code_name else ""}; no output was left half '
                      'written', file=sys.stderr)
                code = EXIT_ERROR
            except Exception:
                # A C extension that calls back into Python may turn the KeyboardInterrupt
                # of a signal into an error of its own (matplotlib's Agg renderer: 'Invalid
                # bounding box'); after a stop request, that error is the interruption.
                if interrupt.requested():
                    raise KeyboardInterrupt from None
                raise
            sys.stdout.flush()
            return code
        except KeyboardInterrupt:
            print(f'{name}: interrupted; no output was left half written', file=sys.stderr)
            return EXIT_INTERRUPTED
        except BrokenPipeError:
            _silence_stdout()
            return EXIT_PIPE


if __name__ == '__main__':
    sys.exit(main())
