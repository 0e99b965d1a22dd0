# SPDX-License-Identifier: Apache-2.0
"""
The ``vibtx`` command line: one subcommand per module in :mod:`vibtx_ros.commands`.

Exit codes: 0 when the output holds what was asked; 2 with one line naming what was
wrong for library errors (:class:`vibtx_ros.errors.VibtxError`) and for results that
are not usable; 130 when interrupted (SIGINT or SIGTERM: outputs are written aside and
renamed into place only when complete, so an interrupted run leaves none half
written); 141 when the reader of stdout went away (``vibtx modes ... | head``).
Nothing else is swallowed.

Start-up: the parser lists the commands from :data:`vibtx_ros.commands.TABLE` and
imports only the chosen command's module (``vibtx --help`` imports none: no numpy,
scipy, rosbags or matplotlib). A command whose module cannot be imported says so in
one line (exit 2); a mistyped command gets the nearest names (``vibtx repot``: did
you mean report?).
"""

from __future__ import annotations

import argparse
import difflib
import errno
import importlib
import os
import sys

from vibtx_ros import __version__, blas, interrupt
from vibtx_ros.commands import TABLE
from vibtx_ros.errors import VibtxError

__all__ = ['EXIT_ERROR', 'EXIT_INTERRUPTED', 'EXIT_PIPE', 'CommandUnavailableError',
           'build_parser', 'main', 'unknown_command']

EXIT_ERROR = 2
EXIT_INTERRUPTED = 130
EXIT_PIPE = 141


def build_parser(command: str | None = None, *, lazy: bool = False
                 ) -> argparse.ArgumentParser:
    """
    Build the argument parser with every available subcommand.

    Parameters
    ----------
    command : str, optional
        With ``lazy``: the one subcommand to register (import its module); None: none.
    lazy : bool
        List the commands not registered by name and help from
        :data:`~vibtx_ros.commands.TABLE`, unimported (what :func:`main` does). By
        default every command's module is imported and registered.

    Returns
    -------
    argparse.ArgumentParser
        The ``vibtx`` parser.

    Raises
    ------
    CommandUnavailableError
        ``command``'s module (or what its parser needs) cannot be imported.
    """
    parser = argparse.ArgumentParser(
        prog='vibtx', description='Tractor-implement vibration transmission tools.')
    parser.add_argument('--version', action='version', version=f'vibtx {__version__}')
    sub = parser.add_subparsers(dest='command', metavar='COMMAND')
    for cmd in TABLE:
        if lazy and cmd.name != command:
            sub.add_parser(cmd.name, help=cmd.help)
            continue
        try:
            module = importlib.import_module(f'vibtx_ros.commands.{cmd.module}')
        except ImportError as exc:
            if lazy:
                raise CommandUnavailableError(cmd.name, exc) from exc
            if getattr(exc, 'name', None) == f'vibtx_ros.commands.{cmd.module}':
                continue  # subcommand not built yet
            raise
        try:
            module.register(sub)
        except ImportError as exc:  # what its options need (a table beside its engine)
            if not lazy:
                raise
            raise CommandUnavailableError(cmd.name, exc) from exc
    return parser


class CommandUnavailableError(VibtxError):
    """A subcommand's module, or what its parser needs, cannot be imported."""

    def __init__(self, name: str, exc: ImportError):
        self.command = name
        super().__init__(f'the command is unavailable: cannot import its module '
                         f'({type(exc).__name__}: {exc})')


def _command_word(argv: list[str]) -> str | None:
    """Return the subcommand word of ``argv`` (the first that is not an option), or None."""
    for word in argv:
        if word == '--':
            return None
        if not word.startswith('-'):
            return word
    return None


def unknown_command(word: str) -> str:
    """
    Say that ``word`` is no command, with the nearest names (``repot``: report).

    Parameters
    ----------
    word : str
        What the user typed where the command goes.

    Returns
    -------
    str
        The one-line error (without the program name).
    """
    names = [c.name for c in TABLE]
    near = difflib.get_close_matches(word, names, n=3, cutoff=0.6)
    if not near:  # a prefix or a spelling with - for _ (export_uff)
        near = [n for n in names if n.startswith(word) or n == word.replace('_', '-')][:3]
    hint = (f'; did you mean {" or ".join(near)}?' if near
            else f'; the commands are {", ".join(names)}')
    return f'{word!r} is not a vibtx command{hint}'


def _silence_stdout() -> None:
    """Point stdout at /dev/null so the interpreter's final flush cannot fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):
        pass


def main(argv: list[str] | None = None, *, program: bool = False) -> int:
    """
    Run the ``vibtx`` command.

    Parameters
    ----------
    argv : list of str, optional
        Arguments without the program name; ``sys.argv[1:]`` by default.
    program : bool
        Run as the process (:func:`run`): SIGINT and SIGTERM are ignored once the exit
        code is decided, not given back to their default action (in-process callers
        get their handlers back).

    Returns
    -------
    int
        Process exit code (see the module docstring).
    """
    blas.apply()  # the product's BLAS thread policy (vibtx_ros.blas), before any work
    name = 'vibtx'
    with interrupt.handle_signals(ignore_after=program):
        try:
            argv = sys.argv[1:] if argv is None else list(argv)
            word = _command_word(argv)
            if word is not None and word not in {c.name for c in TABLE}:
                print(f'vibtx: error: {unknown_command(word)}', file=sys.stderr)
                return EXIT_ERROR
            try:
                parser = build_parser(word, lazy=True)
            except CommandUnavailableError as exc:
                print(f'vibtx {exc.command}: error: {exc}', file=sys.stderr)
                return EXIT_ERROR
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


def run() -> int:
    """
    Run ``vibtx`` as a program: the console script (and ``python -m vibtx_ros.cli``).

    A signal after the run has decided its exit code (an output renamed into place
    whole, or none) must not end the process as killed by the signal while the
    interpreter exits: :func:`main` with ``program=True`` leaves SIGINT and SIGTERM
    ignored, and a signal in the last steps of :func:`main`, after its own handler,
    is an interruption as any other.

    Returns
    -------
    int
        Process exit code (see the module docstring).
    """
    try:
        return main(program=True)
    except KeyboardInterrupt:
        print('vibtx: interrupted; no output was left half written', file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == '__main__':
    sys.exit(run())
