# SPDX-License-Identifier: Apache-2.0
"""
The import graph of vibtx_ros: no cycles, so that each layer builds on the ones below it.

Read from the source (``ast``), not by importing: every ``import`` and
``from ... import`` of a ``vibtx_ros`` module, at module level and inside
functions (a deferred import still ties two modules together). Cycles are
found as the strongly connected components of the graph.
"""

import ast
import functools

from conftest import REPO
from helpers.source import tree as parsed, walk

PKG = REPO / 'vibtx_ros'


def _module(path) -> str:
    rel = path.relative_to(REPO).with_suffix('')
    parts = list(rel.parts)
    if parts[-1] == '__init__':
        parts.pop()
    return '.'.join(parts)


@functools.cache
def _graph(top_level_only: bool) -> dict[str, set[str]]:
    mods = {_module(p): p for p in PKG.rglob('*.py')}
    return {mod: _edges(parsed(path), mod, set(mods), top_level_only)
            for mod, path in mods.items()}


def _edges(tree: ast.Module, mod: str, mods: set[str], top_level_only: bool) -> set[str]:
    """Return the ``vibtx_ros`` modules that module ``mod`` (its parsed source) imports."""
    out = set()
    for node in (tree.body if top_level_only else ast.walk(tree)):
        names = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module] + [f'{node.module}.{a.name}' for a in node.names]
        for n in names:
            while n and n not in mods:
                n = n.rpartition('.')[0]
            if n and n != mod and n.startswith('vibtx_ros.') and not mod.startswith(n + '.'):
                out.add(n)
    return out


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))
    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_graph_is_read():
    g = _graph(top_level_only=False)
    assert 'vibtx_ros.dynamics.frf_model' in g['vibtx_ros.dynamics.config']
    assert 'vibtx_ros.dynamics.state_space' in g['vibtx_ros.dynamics.model']


def test_no_import_cycle_in_the_dynamics_core():
    """Config builds both kinds of model; frf_model never reaches back into config."""
    g = _graph(top_level_only=False)
    assert 'vibtx_ros.dynamics.config' not in g['vibtx_ros.dynamics.frf_model']
    core = {m: {n for n in e if n.startswith('vibtx_ros.dynamics')}
            for m, e in g.items() if m.startswith('vibtx_ros.dynamics')}
    assert _cycles(core) == []


def test_no_import_cycle_at_module_level_anywhere():
    assert _cycles(_graph(top_level_only=True)) == []


def _reaches(graph: dict[str, set[str]], start: str) -> set[str]:
    """Modules reachable from ``start`` (deferred imports included)."""
    seen, todo = set(), [start]
    while todo:
        for n in graph[todo.pop()] - seen:
            seen.add(n)
            todo.append(n)
    return seen


def test_the_report_builds_on_the_analysis_never_the_reverse():
    """The report imports the analysis; no analysis module reaches the report."""
    g = _graph(top_level_only=False)
    analysis = [m for m in g if _in(m, 'vibtx_ros.analysis')]
    report = [m for m in g if _in(m, 'vibtx_ros.report')]
    assert len(analysis) > 5 and len(report) > 3   # packages of small modules
    assert 'vibtx_ros.analysis' in g['vibtx_ros.report.folder']
    assert 'vibtx_ros.report.folder' in _reaches(g, 'vibtx_ros.report')
    for m in analysis:
        back = {n for n in _reaches(g, m) if _in(n, 'vibtx_ros.report')}
        assert not back, f'{m} reaches {back}'
    assert not [c for c in _cycles(g) if any('analysis' in m or 'report' in m for m in c)]


def test_no_import_cycle_anywhere_with_deferred_imports():
    """A deferred import ties two modules as a top-level one does."""
    assert _cycles(_graph(top_level_only=False)) == []


def _in(mod: str, pkg: str) -> bool:
    return mod == pkg or mod.startswith(pkg + '.')


def test_only_the_benchmark_and_vibtx_play_import_the_nodes():
    """
    Only the nodes, the benchmark and ``vibtx play`` use ``vibtx_ros.nodes``.

    ``vibtx_ros.nodes`` holds the product nodes. ``vibtx play`` hosts the bag player node
    (its rclpy wiring lives with the other nodes), importing it only when it runs, so the
    ``vibtx`` command line imports without rclpy.
    """
    g = _graph(top_level_only=False)
    users = sorted(m for m, e in g.items()
                   if not (_in(m, 'vibtx_ros.nodes') or _in(m, 'vibtx_ros.bench'))
                   and any(_in(n, 'vibtx_ros.nodes') for n in e))
    assert users == ['vibtx_ros.commands.play', 'vibtx_ros.commands.topic_echo']  # + echo
    assert g['vibtx_ros.commands.play'] & set(g) >= {'vibtx_ros.nodes.bag_player',
                                                     'vibtx_ros.bagio.playback'}
    top = _graph(top_level_only=True)
    assert not [n for n in top['vibtx_ros.commands.play'] if _in(n, 'vibtx_ros.nodes')]
    assert not [n for n in top['vibtx_ros.commands.topic_echo'] if _in(n, 'vibtx_ros.nodes')]
    assert not [n for n in _reaches(g, 'vibtx_ros.bagio.playback') if _in(n, 'vibtx_ros.nodes')]


def test_the_product_never_imports_the_benchmark():
    """Only the benchmark (and ``vibtx bench``, by module name) reaches ``vibtx_ros.bench``."""
    g = _graph(top_level_only=False)
    users = sorted(m for m, e in g.items() if not _in(m, 'vibtx_ros.bench')
                   and any(_in(n, 'vibtx_ros.bench') for n in e))
    assert users == []
    text = (PKG / 'commands' / 'bench.py').read_text()
    assert "import_module(f'vibtx_ros.bench.{name}')" in text


def test_nodes_holds_only_the_product_nodes_and_their_wiring():
    names = sorted(p.stem for p in (PKG / 'nodes').glob('*.py'))
    assert names == ['__init__', 'bag_player', 'cdr', 'entry', 'params_files', 'qos_checks',
                     'rclpy_helpers', 'seat_predictor', 'seat_predictor_lifecycle',
                     'topic_listener', 'transmissibility_analyzer']
    scripts = (REPO / 'setup.py').read_text()
    assert 'vibtx_ros.bench' not in scripts  # benchmark processes run as python -m, not scripts


def test_the_benchmark_uses_public_names_only():
    """No ``from vibtx_ros.x import _private`` and no ``module._private`` of the product."""
    bad = []
    for path in (PKG / 'bench').rglob('*.py'):
        tree = parsed(path)
        aliases = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and (node.module or '').startswith('vibtx_ros'):
                for a in node.names:
                    if a.name.startswith('_'):
                        bad.append(f'{path.name}: from {node.module} import {a.name}')
                    aliases.add(a.asname or a.name)
            elif isinstance(node, ast.Import):
                aliases.update(a.asname or a.name for a in node.names
                               if a.name.startswith('vibtx_ros'))
        for node in ast.walk(tree):
            if (isinstance(node, ast.Attribute) and node.attr.startswith('_')
                    and not node.attr.startswith('__') and isinstance(node.value, ast.Name)
                    and node.value.id in aliases):
                bad.append(f'{path.name}: {node.value.id}.{node.attr}')
    assert bad == []


def test_only_the_nodes_and_the_benchmark_processes_import_ros():
    """ROS (rclpy, message packages) stays in ``nodes/`` and ``bench/ros/`` (never imported)."""
    ros = ('rclpy', 'rosidl_runtime_py', 'rosgraph_msgs', 'sensor_msgs', 'std_msgs',
           'geometry_msgs', 'diagnostic_msgs', 'rcl_interfaces')
    users = []
    for path in sorted(PKG.rglob('*.py')):
        rel = path.relative_to(PKG).as_posix()
        if rel.startswith(('nodes/', 'bench/ros/')):
            continue
        for n in walk(path):
            names = ([a.name for a in n.names] if isinstance(n, ast.Import) else
                     [n.module or ''] if isinstance(n, ast.ImportFrom) and not n.level else [])
            users += [f'{rel}: {m}' for m in names if m.split('.')[0] in ros]
    assert users == []


def test_the_jobs_sit_under_the_commands_and_the_nodes():
    """
    The use-cases live in ``vibtx_ros.jobs``; the commands and the nodes call them.

    A job reaches no command and no node (deferred imports included) and imports
    neither ROS nor argparse; the commands and the node that run a job import its
    module, and no other command's (``bag_config`` is the commands' shared option).
    """
    g = _graph(top_level_only=False)
    jobs = sorted(m for m in g if _in(m, 'vibtx_ros.jobs'))
    assert {'vibtx_ros.jobs.bag_prediction', 'vibtx_ros.jobs.bag_analysis',
            'vibtx_ros.jobs.main_job'} <= set(jobs)
    for m in jobs:
        up = {n for n in _reaches(g, m)
              if _in(n, 'vibtx_ros.commands') or _in(n, 'vibtx_ros.nodes')}
        assert not up, f'{m} reaches {up}'
    for path in sorted((PKG / 'jobs').glob('*.py')):
        for n in walk(path):
            names = ([a.name for a in n.names] if isinstance(n, ast.Import) else
                     [n.module or ''] if isinstance(n, ast.ImportFrom) else [])
            assert not [m for m in names if m.split('.')[0] in ('rclpy', 'argparse')], path
            assert not (isinstance(n, ast.Call) and getattr(n.func, 'id', '') == 'print'), path
    callers = {'vibtx_ros.commands.predict': 'vibtx_ros.jobs.bag_prediction',
               'vibtx_ros.commands.analyze': 'vibtx_ros.jobs.bag_analysis',
               'vibtx_ros.commands.report': 'vibtx_ros.jobs.main_job',
               'vibtx_ros.nodes.transmissibility_analyzer': 'vibtx_ros.jobs.bag_analysis'}
    for adapter, job in callers.items():
        assert job in g[adapter], adapter
        others = {n for n in g[adapter] if _in(n, 'vibtx_ros.commands')
                  and n not in ('vibtx_ros.commands', 'vibtx_ros.commands.bag_config')}
        assert not others, f'{adapter} imports {others}'
        # the steps of a job are called in the job only (each use-case written once)
        tree = parsed(REPO / (adapter.replace('.', '/') + '.py'))
        steps = {'analyze_bag', 'write_report', 'write_report_folder', 'likely_causes',
                 'replay', 'read_fields', 'identify_bags'}
        called = {getattr(n.func, 'id', getattr(n.func, 'attr', '')) for n in ast.walk(tree)
                  if isinstance(n, ast.Call)}
        assert not called & steps, f'{adapter} calls {called & steps}'


#: What the physics never reaches, deferred imports and imports of imports included: the
#: bags, the mounting layer and the sensor layout (issue 26: sensors apart from the physics).
NOT_PHYSICS = ('vibtx_ros.bagio', 'vibtx_ros.signal.mounting', 'vibtx_ros.sensors')


def _physics_leaks(graph: dict[str, set[str]]) -> dict[str, list[str]]:
    """Return each ``dynamics`` module that reaches one of :data:`NOT_PHYSICS`, and what."""
    leaks = {}
    for m in sorted(graph):
        if _in(m, 'vibtx_ros.dynamics'):
            bad = sorted(n for n in _reaches(graph, m) if any(_in(n, p) for p in NOT_PHYSICS))
            if bad:
                leaks[m] = bad
    return leaks


def test_the_physics_imports_neither_the_bags_nor_the_mounting():
    """``dynamics/`` reaches no ``bagio``, ``signal.mounting`` or ``sensors`` module."""
    g = _graph(top_level_only=False)
    assert len([m for m in g if _in(m, 'vibtx_ros.dynamics')]) > 20
    assert _physics_leaks(g) == {}
    # the readers join the two: the layout builds on both, the predictor on the layout
    assert {'vibtx_ros.signal.mounting', 'vibtx_ros.dynamics.models.schema'} <= g[
        'vibtx_ros.sensors.layout']
    assert 'vibtx_ros.sensors.layout' in _reaches(g, 'vibtx_ros.engine.predictor')


def test_the_physics_check_sees_a_planted_import():
    # the check finds what it forbids: a deferred import, a module-level one, the
    # ``from package import module`` form, and one through an imported module
    g = _graph(top_level_only=False)
    mods = set(g)
    planted = {
        'def f():\n    from vibtx_ros.bagio.fields import resolve\n': ['vibtx_ros.bagio.fields'],
        'import vibtx_ros.signal.mounting as m\n': ['vibtx_ros.signal.mounting'],
        'from vibtx_ros.signal import mounting\n': ['vibtx_ros.signal.mounting'],
        'from vibtx_ros.sensors.layout import sensor_layout\n': ['vibtx_ros.sensors.layout',
                                                               'vibtx_ros.signal.mounting'],
    }
    for src, reached in planted.items():
        mod = 'vibtx_ros.dynamics.config'
        edges = g[mod] | _edges(ast.parse(src), mod, mods, top_level_only=False)
        leaks = _physics_leaks({**g, mod: edges})
        assert set(reached) <= set(leaks.get(mod, ())), src
        assert 'vibtx_ros.dynamics.parameters' in leaks   # and config's importers, through it
    top = _edges(ast.parse('def f():\n    import vibtx_ros.bagio\n'), 'vibtx_ros.dynamics.x',
                 mods, top_level_only=True)
    assert top == set()                       # deferred: only the full walk sees it
