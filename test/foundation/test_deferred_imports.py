# SPDX-License-Identifier: Apache-2.0
"""
Every import inside a function says why it is not at the top of its module (issue 25).

The command line no longer imports every command to build its parser, so a deferred
import needs a reason of its own. Each one carries it on its first line, after the
``noqa`` that tells a linter the placement is meant::

    from scipy.signal import sosfilt  # noqa: PLC0415 -- start-up: scipy.signal

Read from the source with ``ast``, nothing imported. The reasons, and what is checked:

* ``start-up: M`` -- deferring ``M`` keeps a start-up light (``vibtx --help`` and each
  command's module, a node's first log line, ``import vibtx_ros.analysis``): ``M`` is
  the imported module or reached by it at import time (for a ``vibtx_ros`` module:
  its module-level imports, transitively), and the function's own module does not
  reach ``M`` at import time (else the deferral is pointless: hoist it);
* ``optional: P`` -- ``P`` may be absent (not installed, or an rclpy without it): the
  import sits in a ``try`` that catches ``ImportError``, or ``P`` is no install
  requirement of ``setup.py``; ``P`` is reached by the import as above;
* ``measured: M`` -- only in ``vibtx_ros/bench``: a benchmark process that times or
  measures its own imports and memory imports only what it measures (checked as
  ``start-up``).

A module ``M`` of ``vibtx_ros`` may be named without the ``vibtx_ros.`` prefix. An import
cycle is no reason: the import graph has none, deferred imports included
(``test_import_graph``). The exemption set names the files being changed elsewhere; an
entry that no longer applies fails the test, so the set only shrinks.
"""

import ast
import functools
import re

from conftest import REPO
from helpers.source import module_name, source, tree as parsed, walk

PKG = REPO / 'vibtx_ros'
REASONS = ('start-up', 'optional', 'measured')
TAG = re.compile(r'#\s*noqa:\s*PLC0415(?:,\s*[A-Z]+[0-9]+)*\s+--\s+'
                 r'(?P<reason>[a-z-]+):\s*(?P<module>[A-Za-z_][\w.]*)')

# files whose deferred imports another branch is restructuring: tag them there, list them
# here meanwhile, then empty this (empty: none is pending)
_PENDING: set[str] = set()


def _module(path) -> str:
    return module_name(path, REPO)


@functools.cache
def _modules() -> dict[str, object]:
    return {_module(p): p for p in sorted(PKG.rglob('*.py'))}


def _target(node: ast.AST) -> list[str]:
    """Return the modules an import statement names (``from pkg import mod``: ``pkg.mod``)."""
    mods = _modules()
    if isinstance(node, ast.Import):
        return [a.name for a in node.names]
    if node.level or not node.module:
        return []
    subs = [f'{node.module}.{a.name}' for a in node.names if f'{node.module}.{a.name}' in mods]
    return subs or [node.module]


def _type_checking(node: ast.AST) -> bool:
    test = getattr(node, 'test', None)
    return isinstance(node, ast.If) and 'TYPE_CHECKING' in ast.dump(test)


def _top_imports(tree: ast.Module) -> list[str]:
    """Modules imported when the module is (module level, ``if TYPE_CHECKING`` left out)."""
    out, todo = [], list(tree.body)
    while todo:
        node = todo.pop()
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            out += _target(node)
        elif isinstance(node, (ast.If, ast.Try)) and not _type_checking(node):
            todo += node.body + node.orelse + getattr(node, 'finalbody', [])
            todo += [s for h in getattr(node, 'handlers', []) for s in h.body]
    return out


def _with_parents(name: str) -> set[str]:
    parts = name.split('.')
    return {'.'.join(parts[:i]) for i in range(1, len(parts) + 1)}


@functools.cache
def _top_level(mod: str) -> tuple[str, ...]:
    return tuple(_top_imports(parsed(_modules()[mod])))


@functools.cache
def _reach(mod: str) -> frozenset[str]:
    """Every module (ours and others) importing ``mod`` imports, itself and parents included."""
    mods = _modules()
    seen, todo = set(), [mod]
    while todo:
        m = todo.pop()
        for name in _with_parents(m) - seen:
            seen.add(name)
            if name in mods:
                todo += _top_level(name)
    return frozenset(seen)


def _reach_of_tree(mod: str, tree: ast.Module) -> set[str]:
    """Return what importing module ``mod`` (parsed as ``tree``) imports, itself included."""
    out = _with_parents(mod)
    for name in _top_imports(tree):
        out |= _reach(name) if name.split('.')[0] == 'vibtx_ros' else _with_parents(name)
    return out


@functools.cache
def _requirements() -> frozenset[str]:
    text = (REPO / 'setup.py').read_text()
    block = text.split('install_requires=[', 1)[1].split(']', 1)[0]
    names = re.findall(r"^\s*'([A-Za-z0-9_.-]+)", block, re.M)
    return frozenset({'pyyaml': 'yaml'}.get(n.lower(), n.lower()) for n in names)


def _deferred(nodes) -> tuple[list[ast.AST], set[int]]:
    """Return the imports inside functions (of a module's ``nodes``) and those in a ``try``."""
    imports, funcs, tries = [], [], []
    for n in nodes:
        if isinstance(n, (ast.Import, ast.ImportFrom)):
            imports.append(n)
        elif isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)):
            funcs.append((n.body[0].lineno, n.end_lineno))
        elif isinstance(n, ast.Try) and any(
                h.type is None or re.search(r'ImportError|ModuleNotFoundError', ast.dump(h.type))
                for h in n.handlers):
            tries.append((n.body[0].lineno, n.body[-1].end_lineno))
    inside = [n for n in imports if any(a <= n.lineno <= b for a, b in funcs)]
    guarded = {id(n) for n in inside if any(a <= n.lineno <= b for a, b in tries)}
    return sorted(inside, key=lambda n: n.lineno), guarded


def problems(rel: str, text: str, tree: ast.Module, nodes=None) -> list[str]:
    """
    Return what is wrong with the deferred imports of one module (empty: nothing).

    Parameters
    ----------
    rel : str
        The module's path under ``vibtx_ros/`` (``analysis/compare.py``).
    text : str
        Its source.
    tree : ast.Module
        Its syntax tree.
    nodes : sequence of ast.AST, optional
        Every node of ``tree`` (:func:`helpers.source.walk`); by default walked here.

    Returns
    -------
    list of str
        One ``rel:line: what`` per problem.
    """
    mod = _module(PKG / rel)
    lines = text.splitlines()
    nodes = tuple(ast.walk(tree)) if nodes is None else nodes
    own = _reach_of_tree(mod, tree)
    out = []
    deferred, guarded = _deferred(nodes)
    for node in deferred:
        where = f'{rel}:{node.lineno}'
        m = TAG.search(lines[node.lineno - 1])
        if m is None:
            out.append(f'{where}: no reason (# noqa: PLC0415 -- start-up|optional|measured: M)')
            continue
        reason, named = m['reason'], m['module']
        if reason not in REASONS:
            out.append(f'{where}: unknown reason {reason!r} (one of {", ".join(REASONS)})')
            continue
        full = (f'vibtx_ros.{named}' if f'vibtx_ros.{named}' in _modules()
                and not named.startswith('vibtx_ros') else named)
        reached = set()
        for t in _target(node):
            reached |= _reach(t) if t.split('.')[0] == 'vibtx_ros' else _with_parents(t)
            reached.add(t)
        if not any(r == full or r.startswith(full + '.') or full.startswith(r + '.')
                   and r.split('.')[0] != 'vibtx_ros' for r in reached):
            out.append(f'{where}: {named} is not what this import reaches')
        elif reason == 'optional':
            if not (id(node) in guarded or full.split('.')[0] not in _requirements()):
                out.append(f'{where}: {named} is an install requirement and the import is '
                           'not in a try that catches ImportError')
        elif reason == 'measured' and not rel.startswith('bench/'):
            out.append(f'{where}: measured is for the benchmark processes (vibtx_ros/bench)')
        elif full in own:
            out.append(f'{where}: {named} is imported when {mod} is: hoist this import')
    return out


def test_every_deferred_import_states_a_checked_reason():
    bad, pending_used = [], set()
    for path in sorted(PKG.rglob('*.py')):
        rel = path.relative_to(PKG).as_posix()
        found = problems(rel, source(path), parsed(path), walk(path))
        if rel in _PENDING:
            pending_used |= {rel} if found else set()
            continue
        bad += found
    assert bad == []
    assert pending_used == _PENDING, f'no longer pending: {_PENDING - pending_used}'


def test_the_reasons_are_few_and_start_up_leads():
    counts = {}
    for path in sorted(PKG.rglob('*.py')):
        for line in source(path).splitlines():
            m = TAG.search(line)
            if m:
                counts[m['reason']] = counts.get(m['reason'], 0) + 1
    assert set(counts) == set(REASONS), counts
    assert counts['start-up'] > counts['optional'] + counts['measured']


def _check(src: str, rel: str = 'analysis/compare.py') -> list[str]:
    return [p.split(': ', 1)[1] for p in problems(rel, src, ast.parse(src))]


def test_the_check_sees_planted_deferred_imports():
    ok = ('def f():\n'
          '    import scipy.signal  # noqa: PLC0415 -- start-up: scipy.signal\n'
          '    from vibtx_ros.engine.predictor import SETTINGS  # noqa: PLC0415 -- '
          'start-up: scipy.fft\n'
          '    try:\n'
          '        import rclpy  # noqa: PLC0415 -- optional: rclpy\n'
          '    except ImportError:\n'
          '        pass\n')
    assert _check(ok) == []
    planted = {
        'def f():\n    import scipy.signal  # noqa: PLC0415\n': 'no reason',
        'def f():\n    import scipy.signal\n': 'no reason',
        'def f():\n    import json  # noqa: PLC0415 -- habit: json\n': 'unknown reason',
        'def f():\n    import scipy.stats  # noqa: PLC0415 -- start-up: matplotlib\n':
            'is not what this import reaches',
        'import scipy.signal\n\n\ndef f():\n'
        '    from scipy.signal import butter  # noqa: PLC0415 -- start-up: scipy.signal\n':
            'hoist this import',
        'import vibtx_ros.dynamics.config\n\n\ndef f():\n'
        '    from vibtx_ros.dynamics.model import Model  # noqa: PLC0415 -- '
        'start-up: dynamics.model\n': 'hoist this import',   # config imports it
        'def f():\n    import yaml  # noqa: PLC0415 -- optional: yaml\n':
            'install requirement',
        'def f():\n    import zstandard  # noqa: PLC0415 -- measured: zstandard\n':
            'measured is for the benchmark',
        'class A:\n    def f(self):\n        def g():\n'
        '            import difflib  # noqa: PLC0415 -- start-up: heapq\n':
            'is not what this import reaches',
    }
    for src, why in planted.items():
        found = _check(src)
        assert len(found) == 1 and why in found[0], (src, found)
    assert _check('if True:\n    import json\n') == []   # module level: not deferred
