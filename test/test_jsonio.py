# SPDX-License-Identifier: Apache-2.0
"""
Strict JSON: what vibtx writes parses with a strict parser (no NaN, no Infinity).

The command-level checks parse the real outputs (test_report_main_job.py: every JSON
file of the main job; the --json tests of each command through ``loads_strict``); this
checks the converter on the values that break strict parsers and that no product module
writes JSON past it.
"""

import ast
import math

import numpy as np
import pytest
from conftest import REPO, loads_strict
from helpers.source import walk

from vibtx_ros.files.jsonio import dumps, jsonable, number, write_json

# JSON that is not a file or --json output of a command: the benchmark's messages between
# its own processes, and the text hashed for a config's fingerprint
NOT_OUTPUT = {'vibtx_ros/bench/bag.py', 'vibtx_ros/bench/ros/probe.py',
              'vibtx_ros/dynamics/prepared_cache.py',   # a cache key, not a document
              'vibtx_ros/sim/simulated_model.py'}


def test_non_finite_numbers_become_null_and_numpy_plain():
    doc = {'a': math.nan, 'b': np.inf, 'c': -np.float32('inf'), 'd': np.float64(1.5),
           'e': np.arange(3), 'f': (1, np.nan), 'g': np.bool_(True), 'h': 2 + 3j,
           4: np.array([[np.nan, 1.0]]), 'i': np.int64(7)}
    back = loads_strict(dumps(doc))
    assert back == {'a': None, 'b': None, 'c': None, 'd': 1.5, 'e': [0, 1, 2],
                    'f': [1, None], 'g': True, 'h': [2.0, 3.0], '4': [[None, 1.0]], 'i': 7}
    assert number(None) is None and number(float('-inf')) is None and number(3) == 3.0
    assert jsonable({'x': [np.float32(0.25)]}) == {'x': [0.25]}


def test_strict_parser_refuses_what_python_writes_by_default(tmp_path):
    import json

    with pytest.raises(ValueError, match='not JSON'):
        loads_strict(json.dumps({'x': math.nan}))
    path = write_json(tmp_path / 'a.json', {'x': math.nan, 'y': [math.inf]})
    assert loads_strict(path.read_text()) == {'x': None, 'y': [None]}
    with pytest.raises(TypeError):
        dumps({'x': object()})


def test_no_product_module_writes_json_around_jsonio():
    calls = []
    for path in sorted((REPO / 'vibtx_ros').rglob('*.py')):
        rel = path.relative_to(REPO).as_posix()
        if rel in NOT_OUTPUT | {'vibtx_ros/files/jsonio.py'}:
            continue
        for node in walk(path):
            if isinstance(node, ast.Attribute) and node.attr in ('dump', 'dumps') and \
                    isinstance(node.value, ast.Name) and node.value.id == 'json':
                calls.append(f'{rel}:{node.lineno}')
    assert calls == [], f'json.dump(s) outside vibtx_ros.files.jsonio: {calls}'
