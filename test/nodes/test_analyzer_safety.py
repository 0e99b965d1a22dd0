# SPDX-License-Identifier: Apache-2.0
"""
transmissibility_analyzer (real process): signals during a bag analysis, its report folder.

Attacks of issue 16 re-run: SIGTERM during the analysis (was: acted on only after it, exit 1
with ``RCLError``), SIGINT at 4-5.5 s (was: exit 0 with 7-10 of 15 files and no
report.json), a failed run over a good report (was: report.json replaced), ``output_dir``
naming a file (was: a traceback after the whole analysis), a frf_file that is not UFF.
"""

import os
import signal
import time

import pytest

from conftest import REPO, bag_excerpt, executable, wait_for
from vibtx_ros.files.outputs import SafeOutput

pytestmark = pytest.mark.ros

BAG = REPO / 'bags' / 'rear_mounted'


@pytest.fixture(scope='module')
def bag(tmp_path_factory):
    """Cut the first 30 s of the sample bag: an analysis of seconds, the plots as for all."""
    return bag_excerpt(BAG, tmp_path_factory.mktemp('excerpt') / 'rear_mounted', 30.0)


def _tree(folder):
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob('*'))
            if p.is_file()}


def _earlier_report(target):
    with SafeOutput(target) as out:
        (out.path / 'report.json').write_text('{"status": "ok"}')
        out.commit()
    return _tree(target)


def _start(procs, tmp_path, bag, *args):
    return procs.start([executable('transmissibility_analyzer'), '--ros-args',
                        '-p', f'bag_path:={bag}', '-p', 'segment_s:=4.0', *args],
                       cwd=tmp_path)


def _phase(tmp_path, p, phase):
    """
    Wait until the analyzer ``p`` is in ``phase`` of its bag run, over the folder ``rep``.

    ``analysis``: its report is written aside (the temporary folder exists: the analysis
    runs for seconds before the first file); ``writing``: the first report file is there
    (the plots and the likely causes take seconds more before the rename into place).
    """
    def there():
        if p.poll() is not None:
            return True
        for tmp in tmp_path.glob('.rep.vibtx-tmp-*'):
            if phase == 'analysis' or any(f.suffix == '.png' for f in tmp.iterdir()):
                return True
        return False
    return wait_for(there, 120, interval=0.005) and p.poll() is None


@pytest.mark.parametrize('sig, phase', [(signal.SIGTERM, 'analysis'),
                                        (signal.SIGINT, 'writing')])
def test_signal_during_the_bag_analysis_stops_at_once_and_leaves_the_old_report(
        procs, tmp_path, bag, sig, phase):
    out_dir = tmp_path / 'rep'
    before = _earlier_report(out_dir)
    p = _start(procs, tmp_path, bag, '-p', f'output_dir:={out_dir}', '-p', 'linger:=30.0')
    assert _phase(tmp_path, p, phase), procs.stop(p)
    t0 = time.monotonic()
    os.killpg(p.pid, sig)
    text = p.communicate(timeout=30)[0]
    assert time.monotonic() - t0 < 2.0, text
    assert p.returncode == 0, text
    for bad in ('Traceback', 'RCLError', 'context is invalid'):
        assert bad not in text, text
    assert 'report written' not in text, text
    assert _tree(out_dir) == before
    assert sorted(x.name for x in tmp_path.iterdir()) == ['rep']


def test_failed_run_keeps_the_earlier_report_and_bad_output_dir_is_refused_first(
        procs, tmp_path):
    out_dir = tmp_path / 'rep'
    before = _earlier_report(out_dir)
    missing = procs.start([executable('transmissibility_analyzer'), '--ros-args',
                           '-p', f'bag_path:={tmp_path / "no_such_bag"}',
                           '-p', f'output_dir:={out_dir}', '-p', 'linger:=0.0'], cwd=tmp_path)
    (tmp_path / 'a_file').write_text('mine')
    # The same missing bag: with a folder as output_dir (``missing``) the run reads the bag
    # and fails on it; with a file, the refusal names output_dir and never the bag, so the
    # output is checked before the bag is read (no wall-clock bound: CI's load varies).
    refused = _start(procs, tmp_path, tmp_path / 'no_such_bag',
                     '-p', f'output_dir:={tmp_path / "a_file"}')
    text = refused.communicate(timeout=60)[0]
    assert refused.returncode == 2, text
    assert 'output_dir' in text and 'is a file' in text and 'Traceback' not in text, text
    assert 'no_such_bag' not in text and 'analysis' not in text, text
    assert (tmp_path / 'a_file').read_text() == 'mine'
    text = missing.communicate(timeout=60)[0]
    assert missing.returncode == 2, text
    assert 'earlier report' in text and 'Traceback' not in text, text
    assert 'no_such_bag' in text, text  # this run did read (try) the bag
    assert _tree(out_dir) == before


def test_frf_file_that_is_not_uff_is_one_line(procs, tmp_path):
    fake = tmp_path / 'fake.uff'
    fake.write_text('    -1\n    58\nnot a header\n    -1\n')
    runs = [procs.start([executable('seat_predictor'), '--ros-args', '-p',
                         'model_config:=tractor.yaml', '-p', f'frf_file:={frf}'])
            for frf in (fake, tmp_path)]   # both at once (fast)
    for p in runs:
        text = p.communicate(timeout=60)[0]
        assert p.returncode == 2, text
        assert 'UFF file' in text and 'Traceback' not in text, text
