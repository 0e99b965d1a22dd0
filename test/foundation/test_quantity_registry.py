# SPDX-License-Identifier: Apache-2.0
"""
The quantity registries are the one place that switches on a quantity's name.

An input's or output's quantity (``ground_acceleration``, ``force``, ``rigid_point_acceleration``
...) decides what the model, the simulator and the reports do with it; each of those asks the
registry entry (:mod:`vibtx_ros.dynamics.input_quantities`,
:mod:`vibtx_ros.dynamics.output_quantities`) and never compares the name. Read from the source
(``ast``): a comparison with a quantity's name or a mapping keyed by one, anywhere but in the
registries, fails here with its place.
"""

import ast

from conftest import REPO
from helpers.source import source, walk

from vibtx_ros.dynamics.input_quantities import INPUT_QUANTITIES, input_quantity
from vibtx_ros.dynamics.output_quantities import OUTPUT_QUANTITIES

PKG = REPO / 'vibtx_ros'
REGISTRIES = {PKG / 'dynamics' / 'input_quantities.py', PKG / 'dynamics' / 'output_quantities.py'}
NAMES = set(INPUT_QUANTITIES) | set(OUTPUT_QUANTITIES)


def _named(node) -> bool:
    """Say whether ``node`` is a quantity's name as a literal, alone or in a literal tuple."""
    if isinstance(node, ast.Constant):
        return node.value in NAMES
    if isinstance(node, (ast.Tuple, ast.List, ast.Set)):
        return any(_named(e) for e in node.elts)
    return False


def _switches(nodes) -> list[int]:
    lines = []
    for node in nodes:
        if isinstance(node, ast.Compare) and any(map(_named, [node.left, *node.comparators])):
            lines.append(node.lineno)
        elif isinstance(node, ast.Dict) and any(k is not None and _named(k) for k in node.keys):
            lines.append(node.lineno)
        elif isinstance(node, ast.Match):
            lines += [c.pattern.lineno for c in node.cases
                      if isinstance(c.pattern, ast.MatchValue) and _named(c.pattern.value)]
    return lines


def test_nothing_outside_the_registries_switches_on_a_quantity_name():
    found = []
    for path in sorted(PKG.rglob('*.py')):
        text = source(path)
        if path in REGISTRIES or not any(n in text for n in NAMES):
            continue
        found += [f'{path.relative_to(REPO)}:{n}' for n in _switches(walk(path))]
    assert not found, f'quantity names compared outside the registries: {found}'


def test_the_check_sees_a_switch():
    # the rule finds what it forbids: the comparisons this module replaced, and a dict
    src = ("if ch.quantity == 'force': pass\n"
           "w = 3 if ch.quantity != 'ground_acceleration' else 1\n"
           "ok = q in ('ground_acceleration', 'prescribed_acceleration')\n"
           "why = {'force': 'pins'}\n"
           "if ch.motion: pass\n")
    assert sorted(_switches(ast.walk(ast.parse(src)))) == [1, 2, 3, 4]


def test_every_input_quantity_says_what_follows_from_it():
    for name, q in INPUT_QUANTITIES.items():
        assert input_quantity(name) is q
        assert q.acts_on in ('ground', 'machine', 'free')
        assert q.simulated in ('road', 'response', 'load')
        assert q.frf_kind == ('transmissibility' if q.motion else 'inertance')
        assert q.grounded == (q.acts_on == 'ground')
        assert q.meaning and q.unit and q.label and q.coherent_because
