# SPDX-License-Identifier: Apache-2.0
"""
Hostile and careless use of the ``vibtx`` commands (issue 16): nothing of the user's is lost.

Each test is one attack from the issue, re-run: the input bag as the output folder, ``--out
.`` in a folder of the user's, a config typo over a good report, two runs into one folder,
Ctrl-C and SIGTERM over an earlier report, a failed run, a missing ``--bag``, outputs that
are files or dangling links, ``| head``. Commands run as real processes where signals or
concurrency matter, in-process (``vibtx_ros.cli.main``) where a refusal is immediate.
"""

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import REPO, bag_excerpt, executable, loads_strict, wait_for
from vibtx_ros.cli import main
from vibtx_ros.files.outputs import MARKER, SafeOutput

BAG = REPO / 'bags' / 'tractor'
ANALYZE = ['analyze', str(BAG), '--config', 'tractor.yaml', '--segment', '4']


def _tree(folder: Path) -> dict:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob('*'))
            if p.is_file()}


def _earlier_report(target: Path, files=('report.json', 'frf_hitch_wrench_force_z.png')):
    """Write an earlier report of ours (a marker listing its files)."""
    with SafeOutput(target) as out:
        for name in files:
            (out.path / name).write_text(f'earlier {name}')
        out.commit()
    return _tree(target)


def _vibtx(*args, **kw):
    return subprocess.Popen([executable('vibtx'), *map(str, args)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True, **kw)


def _writing(folder: Path, name: str, p: subprocess.Popen, timeout: float = 60.0) -> bool:
    """
    Wait until run ``p`` writes its output ``folder/name`` aside (its temporary folder).

    From then until the rename into place the run analyses and draws for seconds: a signal
    sent now arrives in the middle of the run, whatever the machine's load.
    """
    return wait_for(lambda: p.poll() is not None or any(folder.glob(f'.{name}.vibtx-tmp-*')),
                    timeout, interval=0.005) and p.poll() is None


def _running(p: subprocess.Popen) -> bool:
    """Whether ``p`` has not exited yet (without reaping it: its exit code stays)."""
    return os.waitid(os.P_PID, p.pid, os.WEXITED | os.WNOHANG | os.WNOWAIT) is None


def _one_line_error(err: str, *words: str) -> None:
    lines = [x for x in err.splitlines() if x.strip()]
    assert len(lines) == 1 and 'Traceback' not in err, err
    for w in words:
        assert w in lines[0], err


def _png_ok(path: Path) -> bool:
    data = path.read_bytes()
    return data.startswith(b'\x89PNG\r\n\x1a\n') and data.endswith(b'IEND\xaeB`\x82')


def _consistent(folder: Path) -> None:
    """Assert a whole report: report.json lists exactly the files there, PNGs complete."""
    doc = loads_strict((folder / 'report.json').read_text())
    have = {p.name for p in folder.iterdir()} - {MARKER}
    assert have == set(doc['files']), (have, doc['files'])
    assert all(_png_ok(p) for p in folder.glob('*.png'))


# --------------------------------------------------------------------------- group 1


def test_report_into_its_own_input_bag_is_refused(tmp_path, capsys):
    """Attack: ``cp -r bags/x copy && vibtx report --bag copy --out copy`` (was: bag erased)."""
    copy = tmp_path / 'copy'
    shutil.copytree(REPO / 'bags' / 'rear_mounted', copy)
    before = _tree(copy)
    assert main(['report', '--bag', str(copy), '--out', str(copy)]) == 2
    _one_line_error(capsys.readouterr().err, 'is the input', '--out')
    assert _tree(copy) == before


def test_report_out_dot_in_a_folder_of_the_users_is_refused(tmp_path, monkeypatch, capsys):
    """Attack: ``cd folder_with_files; vibtx report --config bad.yaml --out .`` (was: emptied)."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / 'thesis.tex').write_text('years of work')
    (tmp_path / 'bad.yaml').write_text('name: [unclosed\n')
    before = _tree(tmp_path)
    for config in ('bad.yaml', 'tractor.yaml'):
        assert main(['report', '--config', config, '--out', '.']) == 2
        capsys.readouterr()
    assert main(['report', '--config', 'tractor.yaml', '--out', str(tmp_path)]) == 2
    _one_line_error(capsys.readouterr().err, 'current directory')
    assert _tree(tmp_path) == before


def test_config_typo_keeps_the_earlier_report(tmp_path, capsys):
    """Attack: a config typo over a good report (was: the report erased first)."""
    rep = tmp_path / 'rep'
    before = _earlier_report(rep)
    typo = tmp_path / 'typo.yaml'
    typo.write_text('include: tractor.yaml\nname: typo\nreductoin: {n_modes: 4}\n')
    assert main(['report', '--config', str(typo), '--bag', 'tractor', '--out', str(rep)]) == 2
    _one_line_error(capsys.readouterr().err, 'reductoin', 'typo.yaml')
    assert _tree(rep) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ['rep', 'typo.yaml']


# --------------------------------------------------------------------------- group 3


def test_report_with_a_bag_that_does_not_exist_is_an_error(tmp_path, monkeypatch, capsys):
    """Attack: ``vibtx report --bag data/run1_typo`` (was: exit 0 with simulated data)."""
    monkeypatch.chdir(tmp_path)
    assert main(['report', '--bag', 'data/run1_typo', '--out', 'rep']) == 2
    _one_line_error(capsys.readouterr().err, "'data/run1_typo'", 'no such bag',
                    'rear_mounted')
    assert not (tmp_path / 'rep').exists()


# --------------------------------------------------------------------------- group 4


def test_rerun_with_another_model_leaves_no_stale_files(tmp_path, capsys):
    """Attack: the tractor's report over the rear machine's (was: its hitch plots stayed)."""
    rep = tmp_path / 'rep'
    _earlier_report(rep)
    assert main([*ANALYZE, '--report', str(rep), '--no-plots']) == 0
    capsys.readouterr()
    _consistent(rep)
    assert not list(rep.glob('*hitch*'))


def test_failed_run_keeps_the_earlier_report(tmp_path, capsys):
    """Attack: a truncated bag analysed into a good report's folder (was: report.json replaced)."""
    rep = tmp_path / 'rep'
    before = _earlier_report(rep)
    cut = tmp_path / 'cut'
    shutil.copytree(BAG, cut)
    [f] = cut.glob('*.mcap')
    f.write_bytes(f.read_bytes()[:f.stat().st_size // 2])
    rc = main(['analyze', str(cut), '--config', 'tractor.yaml', '--report', str(rep),
               '--segment', '4', '--no-plots'])
    assert rc == 2
    assert 'earlier report' in capsys.readouterr().err
    assert _tree(rep) == before


@pytest.mark.parametrize('kind', ['file', 'dangling', 'unwritable'])
def test_report_target_that_cannot_be_written_is_refused_before_the_analysis(
        tmp_path, capsys, kind):
    """Attack: ``--report`` a file / dangling link / unwritable place (was: traceback at end)."""
    target = tmp_path / 'target'
    if kind == 'file':
        target.write_text('mine')
    elif kind == 'dangling':
        os.symlink(tmp_path / 'nowhere', target)
    else:
        target = Path('/proc/vibtx_report')
    t0 = time.monotonic()
    assert main([*ANALYZE, '--report', str(target)]) == 2
    _one_line_error(capsys.readouterr().err, '--report')
    assert time.monotonic() - t0 < 3.0  # refused before the analysis (about 2 s)
    if kind == 'file':
        assert target.read_text() == 'mine'


@pytest.mark.parametrize('command', ['figures', 'report', 'simulate', 'predict'])
def test_out_naming_a_file_or_a_dangling_link_is_one_line(tmp_path, capsys, command):
    """Attack: ``--out`` a file or a dangling link for every command writing a folder."""
    (tmp_path / 'file').write_text('mine')
    os.symlink(tmp_path / 'nowhere', tmp_path / 'dangling')
    args = {'figures': ['figures'], 'report': ['report', '--bag', 'tractor'],
            'simulate': ['simulate', 'tractor', '--duration', '2'],
            'predict': ['predict', str(BAG), '--config', 'tractor.yaml']}[command]
    for target in ('file', 'dangling'):
        assert main([*args, '--out', str(tmp_path / target)]) == 2
        _one_line_error(capsys.readouterr().err, '--out')
    assert (tmp_path / 'file').read_text() == 'mine'
    assert sorted(p.name for p in tmp_path.iterdir()) == ['dangling', 'file']


@pytest.mark.slow(reason='two vibtx analyze processes that must overlap')
def test_two_concurrent_runs_into_one_folder_give_one_whole_report(tmp_path):
    """Attack: two ``vibtx analyze`` into one ``--report`` (was: mixed files, both exit 0)."""
    overlapped = 0
    for trial in range(1):
        rep = tmp_path / f'rep{trial}'
        # different file sets (PNGs or not), so a mixed folder cannot look whole
        first = _vibtx(*ANALYZE, '--report', rep)
        assert _writing(tmp_path, rep.name, first), first.communicate()  # holds the lock
        second = _vibtx(*ANALYZE, '--report', rep, '--no-plots')
        out2, err2 = second.communicate(timeout=120)
        running = first.poll() is None     # the second ended while the first was running
        out1, err1 = first.communicate(timeout=120)
        runs = [(first.returncode, err1), (second.returncode, err2)]
        refused = [err for code, err in runs if code != 0]
        if refused:                        # whichever took the lock first wins whole
            overlapped += 1
            assert len(refused) == 1, runs
            _one_line_error(refused[0], 'another vibtx run is writing it now')
        else:
            assert not running, f'both wrote into {rep} at once and both exit 0'
        _consistent(rep)
        assert sorted(p.name for p in tmp_path.iterdir()) == [f'rep{i}' for i in
                                                              range(trial + 1)]
    assert overlapped, 'the runs never overlapped: nothing was tested'


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_interrupt_over_an_earlier_report_leaves_it_whole(tmp_path, sig):
    """Attack: Ctrl-C / SIGTERM during ``vibtx analyze`` over a report (was: mixed, traceback)."""
    rep = tmp_path / 'rep'
    before = _earlier_report(rep)
    p = _vibtx(*ANALYZE, '--report', rep)
    assert _writing(tmp_path, 'rep', p), ('the run ended before it wrote', p.communicate())
    t0 = time.monotonic()
    os.killpg(p.pid, sig)
    out, err = p.communicate(timeout=30)
    assert time.monotonic() - t0 < 2.0
    assert p.returncode == 130, (p.returncode, out, err)
    _one_line_error(err, 'interrupted')
    assert _tree(rep) == before
    assert sorted(x.name for x in tmp_path.iterdir()) == ['rep']


def test_signal_after_the_report_is_written_does_not_kill_the_run(tmp_path):
    """
    SIGTERM once the new report is in place: exit 0 or 130, never killed (was: -15, 1 in 10).

    The run's handlers were given back to the default action when ``main`` returned, and
    the interpreter's exit (a fraction of a second with numpy, scipy and matplotlib
    loaded) met the signal: killed by SIGTERM after a whole report.
    """
    tested = 0
    for trial in range(3):
        rep = tmp_path / f'rep{trial}'
        before = _earlier_report(rep)
        p = _vibtx(*ANALYZE, '--report', rep, '--no-plots')

        def replaced(rep=rep, before=before, p=p):
            try:
                changed = (rep / 'report.json').read_bytes() != before['report.json']
            except OSError:
                changed = False     # between the renames of the commit
            return changed or p.poll() is not None
        assert wait_for(replaced, 60, interval=0.001)
        alive = _running(p)
        os.killpg(p.pid, signal.SIGTERM)
        out, err = p.communicate(timeout=30)
        assert p.returncode in (0, 130), (p.returncode, out, err)
        if p.returncode == 130:
            _one_line_error(err, 'interrupted')
        _consistent(rep)           # the new report, whole
        assert (rep / 'report.json').read_bytes() != before['report.json']
        tested += alive
        if tested:
            break
    assert tested, 'every run had ended before the signal: nothing was tested'


SIGNAL_AT_EXIT = """
import os, signal, sys
from vibtx_ros import cli
sys.argv = ['vibtx', 'dofs', 'tractor']
code = cli.run()
os.kill(os.getpid(), signal.SIGTERM)    # the exit code is decided: the interpreter exits
print('after the signal', flush=True)
sys.exit(code)
"""


def test_signal_when_the_exit_code_is_decided_is_ignored():
    """The console script's ``run``: a SIGTERM after ``main`` returned changes nothing."""
    r = subprocess.run([sys.executable, '-c', SIGNAL_AT_EXIT], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 0, (r.returncode, r.stderr)
    assert 'tractor.z1' in r.stdout and 'after the signal' in r.stdout, r.stdout


def test_a_signal_that_comes_back_as_another_error_is_an_interruption(monkeypatch, capsys):
    """SIGTERM while matplotlib draws surfaced as 'ValueError: Invalid bounding box'."""
    from vibtx_ros.commands import dofs

    def run(args):
        try:
            signal.raise_signal(signal.SIGTERM)
        except KeyboardInterrupt:
            pass        # swallowed, as a C extension calling back into Python may
        raise ValueError('Invalid bounding box')

    monkeypatch.setattr(dofs, 'run', run)
    assert main(['dofs', 'tractor']) == 130
    _one_line_error(capsys.readouterr().err, 'vibtx dofs: interrupted')
    monkeypatch.setattr(dofs, 'run', lambda args: int('x'))    # no request: a plain bug
    with pytest.raises(ValueError, match='invalid literal'):
        main(['dofs', 'tractor'])


# --------------------------------------------------------------------------- group 8


def test_stdout_closed_early_is_not_a_traceback():
    """Attack: ``vibtx modes ... | head`` (was: BrokenPipeError traceback)."""
    r, w = os.pipe()
    os.close(r)  # the reader is gone before the first line
    p = subprocess.run([executable('vibtx'), 'dofs', 'trailed'], stdout=w,
                       stderr=subprocess.PIPE, text=True, timeout=60)
    os.close(w)
    assert 'Traceback' not in p.stderr and 'BrokenPipe' not in p.stderr, p.stderr
    assert p.returncode == 141


def test_python_m_cli_interrupt_exit_code(tmp_path):
    """SIGINT before any output exists: exit 130, one line, nothing created."""
    p = subprocess.Popen([sys.executable, '-m', 'vibtx_ros.cli', 'figures', '--out',
                          str(tmp_path / 'figs')], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, start_new_session=True)
    assert _writing(tmp_path, 'figs', p), ('the run ended before it wrote', p.communicate())
    os.killpg(p.pid, signal.SIGINT)
    out, err = p.communicate(timeout=30)
    assert p.returncode == 130, (p.returncode, err)
    _one_line_error(err, 'interrupted')
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------- group 10


def _rewrite_bag(src: Path, dst: Path, edit=None, extra=()):
    """Copy a bag with rosbags; ``edit(topic, stamps) -> stamps`` rewrites header stamps."""
    import struct

    import numpy as np
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    with AnyReader([src], default_typestore=store) as reader:
        msgs = [(c.topic, c.msgtype, ns, bytearray(raw)) for c, ns, raw in reader.messages()]
    if edit is not None:
        for topic in {m[0] for m in msgs}:
            idx = [i for i, m in enumerate(msgs) if m[0] == topic]
            st = np.array([struct.unpack_from('<iI', msgs[i][3], 4) for i in idx], float)
            new = edit(topic.lstrip('/'), st[:, 0] + 1e-9 * st[:, 1])
            for i, t in zip(idx, new, strict=True):
                struct.pack_into('<iI', msgs[i][3], 4, *divmod(round(t * 1e9), 10 ** 9))
    with Writer(dst, version=9) as w:
        conns = {}
        for topic, msgtype, ns, raw in list(msgs) + list(extra):
            key = (topic, msgtype)
            if key not in conns:
                conns[key] = w.add_connection(topic, msgtype, typestore=store)
            w.write(conns[key], ns, bytes(raw))


@pytest.mark.parametrize('which', ['all', 'front_wheel/accel'])
def test_reversed_stamps_are_an_error_not_ok(tmp_path, capsys, which):
    """Attack: header stamps in reverse (was: "ok" with 139.7 % r.m.s. error, exit 0)."""
    bag = tmp_path / 'reversed'
    # the first 5 s of the bag (the stamps' order, not the numbers; the run stops at the
    # alignment, before any analysis): 3750 messages, 1249 stamps backwards per topic
    head = bag_excerpt(BAG, tmp_path / 'head', 5.0)
    _rewrite_bag(head, bag, edit=lambda topic, t: t[::-1] if which in ('all', topic) else t)
    rc = main([*ANALYZE[:1], str(bag), *ANALYZE[2:], '--report', str(tmp_path / 'rep'),
               '--no-plots'])
    assert rc == 2
    err = capsys.readouterr().err
    _one_line_error(err, 'step backwards', 'run in reverse')
    assert not (tmp_path / 'rep').exists()


def test_a_second_message_type_on_an_input_topic_is_named(tmp_path, capsys):
    """Attack: String messages on front_wheel/accel (was: dropped without a word)."""
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    raw = store.serialize_cdr(store.types['std_msgs/msg/String'](data='x'),
                              'std_msgs/msg/String')
    bag = tmp_path / 'two_types'
    head = bag_excerpt(BAG, tmp_path / 'head', 30.0)  # its first 30 s: --segment 4 analyses it
    _rewrite_bag(head, bag, extra=[('/front_wheel/accel', 'std_msgs/msg/String', 10 ** 9 + k,
                                   raw) for k in range(7)])
    rep = tmp_path / 'rep'
    assert main([*ANALYZE[:1], str(bag), *ANALYZE[2:], '--report', str(rep), '--no-plots']) == 0
    out = capsys.readouterr().out
    want = ("topic 'front_wheel/accel' also carries 7 messages of type std_msgs/msg/String; "
            'only sensor_msgs/msg/Imu is read, those are ignored')
    assert want in out
    assert want in loads_strict((rep / 'report.json').read_text())['warnings']


def test_write_error_is_one_line_and_leaves_no_half_written_bag(tmp_path):
    """Attack: ``ulimit -f`` while writing a bag (was: traceback and a half-written bag)."""
    # 8 s of the tractor (a 560 KB bag) against bash's 200 KB file limit
    p = subprocess.run(['bash', '-c', f'ulimit -f 200; exec {executable("vibtx")} simulate '
                        f'tractor --duration 8 --out {tmp_path / "bag"}'],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2, p.stderr
    _one_line_error(p.stderr, 'File too large', 'no output was left half written')
    assert list(tmp_path.iterdir()) == []


def _whole_main_job_folder(rep: Path) -> None:
    """Assert a whole ``vibtx report`` folder: all files, only those listed, final paths."""
    have = {p.relative_to(rep).as_posix() for p in rep.rglob('*') if p.is_file()}
    assert {'report.json', 'summary.json', 'index.html', MARKER} <= have
    assert any(h.startswith('predicted/') for h in have)
    assert set(loads_strict((rep / MARKER).read_text())['files']) | {MARKER} == have
    assert loads_strict((rep / 'summary.json').read_text())['index'] == str(rep / 'index.html')
    for doc in rep.glob('*.json'):
        assert 'vibtx-tmp' not in doc.read_text(), doc


@pytest.mark.slow(reason='the main job (shared), then once more over a copy of it')
def test_report_main_job_writes_a_whole_folder_that_names_itself(main_job, tmp_path, capsys):
    """
    The rewritten ``vibtx report``: complete folder, final paths only, replaced whole.

    Written into a new folder: the session's main job (conftest.main_job; its numbers:
    test_report_main_job.py). Replaced: the tractor's report over a copy of it, on the
    first 15 s of the tractor's demo bag (every file of a report, not the numbers); the
    rear machine's hitch files of the earlier report must be gone.
    """
    code, text, first = main_job
    assert code == 0 and f'report: {first / "index.html"}' in text, text
    _whole_main_job_folder(first)
    assert sorted(p.name for p in first.parent.iterdir()) == ['report']
    assert list(first.glob('*hitch*'))
    rep = tmp_path / 'rep'
    shutil.copytree(first, rep, symlinks=True)
    bag = bag_excerpt(BAG, tmp_path / 'tractor', 15.0)   # the same files as from 30 s
    assert main(['report', '--bag', str(bag), '--config', 'tractor.yaml', '--out',
                 str(rep)]) == 0
    assert f'report: {rep}' in capsys.readouterr().out
    _whole_main_job_folder(rep)
    assert not list(rep.rglob('*hitch*'))
    assert loads_strict((rep / 'summary.json').read_text())['model'] != \
        loads_strict((first / 'summary.json').read_text())['model']
    assert sorted(p.name for p in tmp_path.iterdir()) == ['rep', 'tractor']
