# SPDX-License-Identifier: Apache-2.0
"""
The test-time budget CI enforces (test/budget_plugin.py), run on a tiny suite of its own.

A session over ``VIBTX_TEST_BUDGET`` seconds, or a test over ``VIBTX_TEST_LIMIT`` seconds
without ``@pytest.mark.slow(reason=...)``, must make pytest exit non-zero, also when every
test passed, and name the offenders; under pytest-xdist (as ``.ci/test`` runs) too.
"""

import os
import subprocess
import sys

import pytest

from conftest import REPO

SUITE = """
import time
import pytest

def test_quick():
    pass

def test_over_the_limit():
    time.sleep(0.6)

@pytest.mark.slow(reason='waits on purpose')
def test_slow_with_a_reason():
    time.sleep(0.6)

@pytest.mark.slow
def test_slow_without_a_reason():
    time.sleep(0.6)
"""


def _run(tmp_path, *args, **env):
    (tmp_path / 'test_tiny.py').write_text(SUITE)
    (tmp_path / 'pytest.ini').write_text('[pytest]\nmarkers =\n    slow(reason): slow\n')
    run_env = {k: v for k, v in os.environ.items() if not k.startswith('VIBTX_TEST_')}
    run_env.update(env, PYTHONPATH=str(REPO / 'test'))
    return subprocess.run([sys.executable, '-m', 'pytest', '-p', 'budget_plugin', '-q',
                           '-p', 'no:cacheprovider', '-p', 'no:randomly', *args],
                          cwd=tmp_path, env=run_env, capture_output=True, text=True,
                          timeout=120)


def test_a_test_over_the_limit_without_a_reason_fails_the_run_under_xdist(tmp_path):
    r = _run(tmp_path, '-n', '2', VIBTX_TEST_BUDGET='120', VIBTX_TEST_LIMIT='0.4')
    out = r.stdout
    assert r.returncode == 1, out
    assert '4 passed' in out, out
    assert 'vibtx test time budget exceeded' in out, out
    bad = out[out.index('budget exceeded'):]
    assert 'test_over_the_limit' in bad and 'test_slow_without_a_reason' in bad, out
    assert 'test_slow_with_a_reason' not in bad and 'test_quick' not in bad, out


@pytest.mark.parametrize('budget, code', [('0.5', 1), ('120', 0)])
def test_the_whole_run_over_the_budget_fails(tmp_path, budget, code):
    r = _run(tmp_path, '-k', 'quick or with_a_reason', VIBTX_TEST_BUDGET=budget,
             VIBTX_TEST_LIMIT='0.4')
    # a budget of 0.5 s: the 0.6 s test alone goes over it
    assert r.returncode == code, r.stdout
    assert ('the whole run (budget 0.5 s)' in r.stdout) == (code == 1), r.stdout
    assert 'vibtx test time budget' in r.stdout, r.stdout
