# SPDX-License-Identifier: Apache-2.0
"""
The test suite's time budget: CI fails when the run, or one test, takes too long.

Enabled by ``VIBTX_TEST_BUDGET`` (seconds for the whole session; ``.ci/test`` sets 300 when
``CI`` is set, ``.ci/run`` always): a developer's loaded machine is not judged unless asked
(``VIBTX_TEST_BUDGET=300 bash .ci/test``). Two limits, measured as the run's own wall time
(what the CI time limit counts, not a benchmark):

* the whole session, collection and worker start-up included, within the budget;
* every test (setup + call + teardown) within ``VIBTX_TEST_LIMIT`` (20 s by default), unless
  it carries ``@pytest.mark.slow(reason='...')`` saying why it may take longer.

Over either limit the run fails (exit code 1, even when every test passed) and the summary
lists the offenders, slowest first. Under pytest-xdist the limits are checked once, in the
controller, from the workers' reports.

Where the time goes: with ``VIBTX_TEST_CPU=DIR`` every worker appends one JSON line per test
to ``DIR/<worker>.jsonl``: its wall time and the CPU seconds (user + system) of the worker and
of the child processes it reaped meanwhile (a module's node processes count in the test whose
teardown stops them). The suite is CPU-bound on two cores, so CPU is what a cut must save.
"""

import json
import os
import time

import pytest

__all__ = []

_REASON = 'vibtx_slow_reason'


def _budget() -> float | None:
    raw = os.environ.get('VIBTX_TEST_BUDGET', '').strip()
    if not raw or raw == '0':
        return None
    try:
        return float(raw)
    except ValueError:
        raise pytest.UsageError(f'VIBTX_TEST_BUDGET={raw!r}: give seconds, e.g. 300') from None


def _limit() -> float:
    return float(os.environ.get('VIBTX_TEST_LIMIT', '20'))


def _slow_reason(item) -> str:
    """Return the reason of the test's ``slow`` marker ('' when none, or no marker)."""
    mark = item.get_closest_marker('slow')
    if mark is None:
        return ''
    reason = mark.kwargs.get('reason', mark.args[0] if mark.args else '')
    return str(reason).strip()


class Budget:
    """Collect every test's duration (controller side) and judge the session at its end."""

    def __init__(self, budget: float, limit: float):
        self.budget, self.limit = budget, limit
        self.start = time.monotonic()
        self.tests: dict[str, float] = {}
        self.reasons: dict[str, str] = {}
        self.wall = 0.0
        self.offenders: list[str] = []

    def pytest_runtest_logreport(self, report):
        self.tests[report.nodeid] = self.tests.get(report.nodeid, 0.0) + report.duration
        for key, value in report.user_properties:
            if key == _REASON and value:
                self.reasons[report.nodeid] = value

    @pytest.hookimpl(tryfirst=True)
    def pytest_sessionfinish(self, session):
        self.wall = time.monotonic() - self.start
        slow = sorted(((d, n) for n, d in self.tests.items()
                       if d > self.limit and not self.reasons.get(n)), reverse=True)
        self.offenders = [f'{d:7.1f} s  {n}  (over {self.limit:g} s without '
                          "@pytest.mark.slow(reason='...'))" for d, n in slow]
        if self.wall > self.budget:
            top = sorted(((d, n) for n, d in self.tests.items()), reverse=True)[:10]
            self.offenders.insert(0, f'{self.wall:7.1f} s  the whole run (budget '
                                     f'{self.budget:g} s); its slowest tests:')
            for k, (d, n) in enumerate(top):
                self.offenders.insert(1 + k, f'{d:15.1f} s  {n}')
        if self.offenders and session.exitstatus == pytest.ExitCode.OK:
            session.exitstatus = pytest.ExitCode.TESTS_FAILED

    def pytest_terminal_summary(self, terminalreporter):
        tr = terminalreporter
        if self.offenders:
            tr.write_sep('=', 'vibtx test time budget exceeded', red=True, bold=True)
            for line in self.offenders:
                tr.write_line(line)
        else:
            tr.write_line(f'vibtx test time budget: {self.wall:.1f} s of {self.budget:g} s, '
                          f'no test over {self.limit:g} s without a slow reason')


def pytest_configure(config):
    budget = _budget()
    if budget is not None and not hasattr(config, 'workerinput'):   # controller or serial
        config.pluginmanager.register(Budget(budget, _limit()), 'vibtx_budget')


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(item, call):
    """Carry the ``slow`` reason in the report: the controller has no items under xdist."""
    report = yield
    reason = _slow_reason(item)
    if reason and (_REASON, reason) not in report.user_properties:
        report.user_properties.append((_REASON, reason))
    return report


@pytest.hookimpl(wrapper=True)
def pytest_runtest_protocol(item, nextitem):
    """Record the test's wall and CPU seconds when ``VIBTX_TEST_CPU`` names a folder."""
    folder = os.environ.get('VIBTX_TEST_CPU', '').strip()
    if not folder:
        return (yield)
    t0, w0 = os.times(), time.monotonic()
    result = yield
    t1, w1 = os.times(), time.monotonic()
    worker = os.environ.get('PYTEST_XDIST_WORKER', 'main')
    row = {'test': item.nodeid, 'wall_s': w1 - w0,
           'cpu_s': (t1.user - t0.user) + (t1.system - t0.system),
           'children_cpu_s': (t1.children_user - t0.children_user)
           + (t1.children_system - t0.children_system)}
    os.makedirs(folder, exist_ok=True)
    with open(os.path.join(folder, f'{worker}.jsonl'), 'a', encoding='utf-8') as fh:
        fh.write(json.dumps(row) + '\n')
    return result
