# SPDX-License-Identifier: Apache-2.0
"""
The layers above the engines: commands and nodes parse, call a job and format (issue 25).

Jobs hold the use-cases. Read from the source with ``ast``, nothing imported, only the
files a test needs parsed:

* no function in ``vibtx_ros/commands`` or ``vibtx_ros/nodes`` is over 40 lines;
* ``vibtx_ros/jobs`` reaches no ROS package at import time (its own imports and those of
  every ``vibtx_ros`` module it imports at module level, transitively), never imports a
  command or a node, neither prints nor parses, and returns frozen dataclasses;
* commands and nodes never import each other, and a command imports from another
  command module only the shared helpers listed here;
* no two modules of ``vibtx_ros`` share a basename, but for mirrors by rule: a module in
  ``commands/`` is named after its CLI command and one in ``bench/`` (or ``bench/ros/``)
  after the subject it benchmarks, so each may repeat the name of the module it mirrors
  (at most one subject, one command, one benchmark per name); any other repeat is a
  collision.

The exemption sets name what is being changed elsewhere: each entry is a debt, and an
entry that no longer applies fails the test, so the lists only shrink.
"""

import ast
import functools
from collections import Counter

from conftest import REPO
from helpers.source import module_name, tree as parsed

PKG = REPO / 'vibtx_ros'
MAX_LINES = 40
ROS = ('rclpy', 'rosidl_runtime_py', 'rosgraph_msgs', 'sensor_msgs', 'std_msgs',
       'geometry_msgs', 'diagnostic_msgs', 'rcl_interfaces', 'builtin_interfaces')

# files allowed long functions while a branch splits them (none since the issue 25 merge)
_PENDING: set[str] = set()

# what a command may import from vibtx_ros.commands: the table and help text (the package),
# the bag/config options, and the frequency options frf shares with export-uff (parse
# helpers, not use-cases)
_SHARED_MODULES = {'vibtx_ros.commands', 'vibtx_ros.commands.bag_config'}
_SHARED_NAMES = {('vibtx_ros.commands.frf', 'add_frequency_options'),
                 ('vibtx_ros.commands.frf', 'frequency_lines')}
# one command's use-case imported by another: being moved into jobs/ on another branch
# (the lead empties this at the merge)
_PENDING_IMPORTS: set[tuple[str, str, str]] = set()
# ROS clients: their rclpy side lives in nodes/ (ROS only there and in bench/ros/),
# imported inside the function that runs it, so that the CLI runs without rclpy
_ROS_CLIENTS = {('commands/play.py', 'vibtx_ros.nodes.bag_player'),
                ('commands/topic_echo.py', 'vibtx_ros.nodes.topic_listener')}
# the layers whose modules mirror another by name on purpose (the module docstring)
_MIRRORS = ('commands/', 'bench/')


def _name(path) -> str:
    return module_name(path, REPO)


@functools.cache
def _modules() -> dict:
    """Map module names to their path relative to vibtx_ros and whether it is a package."""
    return {_name(p): (p.relative_to(PKG).as_posix(), p.name == '__init__.py')
            for p in sorted(PKG.rglob('*.py'))}


@functools.cache
def _tree(mod: str) -> ast.Module:
    return parsed(PKG / _modules()[mod][0])


def _statements(tree, *, import_time: bool):
    """
    Yield the statements of a module, at any depth (expressions hold no import).

    ``import_time``: only those that run when the module is imported (not in a def).
    """
    todo = list(tree.body)
    while todo:
        node = todo.pop()
        if import_time and isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            continue
        yield node
        for field in ('body', 'orelse', 'finalbody', 'handlers', 'cases'):
            todo.extend(getattr(node, field, None) or ())


def _imports(mod: str, *, import_time: bool) -> list[tuple[str, str | None]]:
    """
    List the imports of ``mod`` as ``(module, name)``: ``name`` None for a whole module.

    ``from a.b import c`` is ``('a.b.c', None)`` when ``a.b.c`` is one of our modules,
    else ``('a.b', 'c')``; relative imports are made absolute.
    """
    package = _modules()[mod][1]
    tree = _tree(mod)
    out = []
    for node in _statements(tree, import_time=import_time):
        if isinstance(node, ast.Import):
            out += [(a.name, None) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ''
            if node.level:
                parts = mod.split('.')[:len(mod.split('.')) - node.level + package]
                base = '.'.join(parts + ([base] if base else []))
            for a in node.names:
                sub = f'{base}.{a.name}'
                out.append((sub, None) if sub in _modules() else (base, a.name))
    return out


def _owner(module: str) -> str | None:
    """Return the vibtx_ros module that ``module`` names (or one of its packages)."""
    mods = _modules()
    while module and module not in mods:
        module = module.rpartition('.')[0]
    return module or None


def _in(mod: str, pkg: str) -> bool:
    return mod == pkg or mod.startswith(pkg + '.')


def long_functions(tree) -> list[tuple[str, int]]:
    """``(name, lines)`` of every function (nested ones too) over :data:`MAX_LINES` lines."""
    return [(n.name, n.end_lineno - n.lineno + 1) for n in ast.walk(tree)
            if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))
            and n.end_lineno - n.lineno + 1 > MAX_LINES]


def test_the_line_count_is_the_def_to_its_last_line():
    body = '\n'.join(f'    x{i} = {i}' for i in range(39))
    code = f'@staticmethod\ndef short():\n{body}\n\n\ndef long():\n{body}\n    y = 1\n'
    assert long_functions(ast.parse(code)) == [('long', 41)]   # the decorator not counted


def test_no_function_in_commands_or_nodes_is_over_40_lines():
    found, still = [], set()
    for mod, (rel, _) in _modules().items():
        if not rel.startswith(('commands/', 'nodes/')):
            continue
        long = long_functions(_tree(mod))
        if rel in _PENDING:
            still.update([rel] if long else [])
            continue
        found += [f'{rel}: {name} {n} lines' for name, n in long]
    assert found == [], 'split these (helpers whose names say what they do)'
    assert still == _PENDING, f'remove {sorted(_PENDING - still)} from _PENDING: none is long'


def test_jobs_reach_no_ros_at_import_time():
    jobs = [m for m in _modules() if _in(m, 'vibtx_ros.jobs')]
    assert {'vibtx_ros.jobs.model_update', 'vibtx_ros.jobs.whatif_replay'} <= set(jobs)
    seen, todo, ros = set(), list(jobs), []
    while todo:
        mod = todo.pop()
        seen.add(mod)
        for target, _ in _imports(mod, import_time=True):
            if target.split('.')[0] in ROS:
                ros.append(f'{mod}: {target}')
            owner = _owner(target) if _in(target, 'vibtx_ros') else None
            if owner and owner not in seen:
                todo.append(owner)
    assert 'vibtx_ros.updating.identify' in seen and 'vibtx_ros.files.outputs' in seen  # read
    assert ros == []


def test_jobs_import_no_command_and_no_node():
    bad = [f'{m}: {t}' for m in _modules() if _in(m, 'vibtx_ros.jobs')
           for t, _ in _imports(m, import_time=False)
           if _in(t, 'vibtx_ros.commands') or _in(t, 'vibtx_ros.nodes')]
    assert bad == []


def _is_error(cls: ast.ClassDef) -> bool:
    """Whether ``cls`` derives from an exception (``...Error``, ``...Exception``)."""
    return any(getattr(b, 'id', getattr(b, 'attr', '')).endswith(('Error', 'Exception'))
               for b in cls.bases)


def test_jobs_neither_print_nor_parse_and_their_results_are_frozen():
    """No ``print``, ``sys.stdout``/``stderr`` or argparse in jobs; classes (but errors) frozen."""
    bad = []
    for mod, (rel, _) in _modules().items():
        if not _in(mod, 'vibtx_ros.jobs'):
            continue
        tree = _tree(mod)
        bad += [f'{rel}: imports {t}' for t, _ in _imports(mod, import_time=False)
                if t.split('.')[0] == 'argparse']
        for n in ast.walk(tree):
            if isinstance(n, ast.Call) and isinstance(n.func, ast.Name) and n.func.id == 'print':
                bad.append(f'{rel}:{n.lineno}: print')
            if (isinstance(n, ast.Attribute) and n.attr in ('stdout', 'stderr')
                    and isinstance(n.value, ast.Name) and n.value.id == 'sys'):
                bad.append(f'{rel}:{n.lineno}: sys.{n.attr}')
            if isinstance(n, ast.ClassDef) and not _is_error(n) and not any(
                    isinstance(d, ast.Call) and getattr(d.func, 'id', '') == 'dataclass'
                    and any(k.arg == 'frozen' and getattr(k.value, 'value', False) is True
                            for k in d.keywords) for d in n.decorator_list):
                bad.append(f'{rel}: class {n.name} is not a frozen dataclass')
    assert bad == []


def test_commands_and_nodes_never_import_each_other():
    bad, used = [], set()
    for mod, (rel, _) in _modules().items():
        if not (_in(mod, 'vibtx_ros.nodes') or _in(mod, 'vibtx_ros.commands')):
            continue
        for target, _ in _imports(mod, import_time=False):
            if _in(mod, 'vibtx_ros.nodes') and _in(target, 'vibtx_ros.commands'):
                bad.append(f'{rel}: {target}')
            if _in(mod, 'vibtx_ros.commands') and _in(target, 'vibtx_ros.nodes'):
                if (rel, target) in _ROS_CLIENTS:
                    used.add((rel, target))
                else:
                    bad.append(f'{rel}: {target}')
    assert bad == []
    assert used == _ROS_CLIENTS, f'not imported any more: {_ROS_CLIENTS - used}'


def test_a_command_imports_only_the_shared_helpers_of_another():
    bad, pending = [], set()
    g_update = _imports('vibtx_ros.commands.update', import_time=True)
    assert ('vibtx_ros.jobs.model_update', 'update_model') in g_update  # the graph is read
    for mod, (rel, _) in _modules().items():
        if not _in(mod, 'vibtx_ros.commands') or mod == 'vibtx_ros.commands':
            continue
        for target, name in _imports(mod, import_time=False):
            if not _in(target, 'vibtx_ros.commands') or target == mod:
                continue
            if target in _SHARED_MODULES or (target, name) in _SHARED_NAMES:
                continue
            if (rel, target, name) in _PENDING_IMPORTS:
                pending.add((rel, target, name))
                continue
            bad.append(f'{rel}: from {target} import {name or "(module)"}')
    assert bad == [], 'a use-case goes into vibtx_ros/jobs, a shared helper into the lists'
    assert pending == _PENDING_IMPORTS, f'remove {_PENDING_IMPORTS - pending}: gone'


def _cli_modules() -> set[str]:
    """Return the command modules named after their CLI command (``commands.TABLE``, by ast)."""
    out = set()
    for node in ast.walk(_tree('vibtx_ros.commands')):
        if (isinstance(node, ast.Call) and getattr(node.func, 'id', '') == 'Command'
                and len(node.args) >= 2):
            name, module = (a.value for a in node.args[:2])
            if name.replace('-', '_') == module:
                out.add(module)
    return out


def _collisions(rels, cli: set[str]) -> list[str]:
    """
    Return the repeated basenames that the mirror rule does not allow, one line each.

    Per basename at most one module outside the mirror layers (the subject), one in
    ``commands/`` (named after its CLI command: in ``cli``) and one in ``bench/`` (its
    ``ros/`` included).
    """
    by: dict[str, list[str]] = {}
    for rel in rels:
        by.setdefault(rel.rsplit('/', 1)[-1][:-3], []).append(rel)
    bad = []
    for name, where in sorted(by.items()):
        if len(where) < 2:
            continue
        layers = Counter(next((m for m in _MIRRORS if r.startswith(m)), '') for r in where)
        if max(layers.values()) > 1:
            bad.append(f'{name}: {sorted(where)}')
        elif layers['commands/'] and name not in cli:
            bad.append(f'{name}: commands/{name}.py is named after no CLI command: '
                       f'{sorted(where)}')
    return bad


def test_no_repeated_module_basenames_but_mirrors():
    rels = [rel for rel, package in _modules().values() if not package]
    cli = _cli_modules()
    assert {'analyze', 'update', 'whatif', 'frf'} <= cli and 'topic_echo' not in cli
    assert _collisions(rels, cli) == [], 'rename the colliding module after what it holds'
    # the rule sees what it forbids: a planted repeat of each kind
    planted = ['jobs/identify.py',          # a second subject beside updating/identify.py
               'bench/ros/convolver.py',    # a second benchmark beside bench/convolver.py
               'commands/coupling.py']      # a command module named after no command
    assert [line.split(':')[0] for line in _collisions(rels + planted, cli)] == [
        'convolver', 'coupling', 'identify']
    # and allows what it is for: the mirrors of today stay repeats
    names = Counter(rel.rsplit('/', 1)[-1][:-3] for rel in rels)
    assert {'frf', 'update', 'whatif', 'convolver'} <= {n for n, k in names.items() if k > 1}
