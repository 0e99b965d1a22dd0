# SPDX-License-Identifier: Apache-2.0
"""
Source files read and parsed once per test process, for the tests that inspect the code.

Several tests walk the syntax tree of every ``vibtx_ros`` module (imports, constants, calls);
parsing the package's 156 files took 1-3 s on the 2-core machine, per test. Here each file is
read and parsed once per process (an xdist worker) and the tree shared: the callers only read
it (``.body``, or :func:`walk`'s nodes, listed once too: a walk of the package costs about
as much as its parse), never change it.
"""

from __future__ import annotations

import ast
import functools
from pathlib import Path

__all__ = ['source', 'tree', 'walk']


@functools.cache
def _source(path: Path) -> str:
    return path.read_text(encoding='utf-8')


@functools.cache
def _tree(path: Path) -> ast.Module:
    return ast.parse(_source(path))


@functools.cache
def _walk(path: Path) -> tuple[ast.AST, ...]:
    return tuple(ast.walk(_tree(path)))


def source(path) -> str:
    """Return the text of file ``path`` (UTF-8), read once per process."""
    return _source(Path(path).resolve())


def tree(path) -> ast.Module:
    """Return the syntax tree of Python file ``path``, parsed once per process (read only)."""
    return _tree(Path(path).resolve())


def walk(path) -> tuple[ast.AST, ...]:
    """Return every node of :func:`tree`, in :func:`ast.walk`'s order (read only)."""
    return _walk(Path(path).resolve())


def module_name(path, root) -> str:
    """Return the dotted module name of ``path`` under ``root`` (a package is its folder)."""
    parts = list(Path(path).relative_to(root).with_suffix('').parts)
    if parts[-1] == '__init__':
        parts.pop()
    return '.'.join(parts)
