# SPDX-License-Identifier: Apache-2.0
"""Safe output folders and bags (vibtx_ros.files.outputs): nothing of the user's is ever lost."""

import multiprocessing
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from vibtx_ros.errors import OutputError
from vibtx_ros.files.outputs import MARKER, SafeOutput, check_output, is_our_output


def _tree(folder: Path) -> dict:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob('*'))
            if p.is_file()}


def _write(out: SafeOutput, files: dict) -> None:
    for name, text in files.items():
        p = out.path / name
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text)


def test_new_folder_appears_whole_with_its_marker(tmp_path):
    target = tmp_path / 'rep'
    with SafeOutput(target) as out:
        _write(out, {'report.json': '{}', 'sub/a.csv': '1'})
        assert not target.exists()             # nothing at the target until complete
        assert out.commit()
    assert _tree(target).keys() == {MARKER, 'report.json', 'sub/a.csv'}
    assert is_our_output(target)
    assert sorted(p.name for p in tmp_path.iterdir()) == ['rep']  # no tmp, no lock left


def test_rerun_replaces_whole_and_keeps_no_stale_files(tmp_path):
    target = tmp_path / 'rep'
    for files in ({'report.json': 'one', 'frf_hitch.png': 'x'}, {'report.json': 'two'}):
        with SafeOutput(target) as out:
            _write(out, files)
            out.commit()
    assert _tree(target) == {'report.json': b'two', MARKER: (target / MARKER).read_bytes()}


@pytest.mark.parametrize('how', ['error', 'interrupt'])
def test_failed_or_interrupted_run_leaves_the_earlier_output(tmp_path, how):
    target = tmp_path / 'rep'
    with SafeOutput(target) as out:
        _write(out, {'report.json': 'good'})
        out.commit()
    before = _tree(target)
    exc = RuntimeError if how == 'error' else KeyboardInterrupt
    with pytest.raises(exc), SafeOutput(target) as out:
        _write(out, {'report.json': 'half', 'frf.png': 'trunc'})
        raise exc()
    assert _tree(target) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ['rep']


def test_failed_run_does_not_replace_but_may_fill_a_new_target(tmp_path):
    kept = tmp_path / 'kept'
    with SafeOutput(kept) as out:
        _write(out, {'report.json': 'good'})
        out.commit()
    with SafeOutput(kept) as out:
        _write(out, {'report.json': 'failed'})
        assert not out.commit(replace=False)
    assert (kept / 'report.json').read_text() == 'good'
    new = tmp_path / 'new'
    with SafeOutput(new) as out:
        _write(out, {'report.json': 'failed'})
        assert out.commit(replace=False)
    assert (new / 'report.json').read_text() == 'failed'


def test_refusals_name_the_target_and_change_nothing(tmp_path, monkeypatch):
    user = tmp_path / 'user'
    user.mkdir()
    (user / 'thesis.tex').write_text('years of work')
    (tmp_path / 'file.txt').write_text('x')
    os.symlink(tmp_path / 'nowhere', tmp_path / 'dangling')
    os.symlink(user, tmp_path / 'link')
    bag = tmp_path / 'bag'
    bag.mkdir()
    (bag / 'metadata.yaml').write_text('rosbag2_bagfile_information: {}')
    (tmp_path / 'work').mkdir()
    before = _tree(tmp_path)
    monkeypatch.chdir(tmp_path / 'work')
    cases = [
        (user, 'not empty and is not a vibtx output'),
        ('.', 'name a new folder'),
        (tmp_path / 'file.txt', 'is a file'),
        (tmp_path / 'dangling', 'dangling symbolic link'),
        (tmp_path / 'link', 'symbolic link'),
        (bag, 'is the input'),
        (bag / 'inside', 'is inside the input'),
        (tmp_path, 'current directory or one of its parents'),
        (tmp_path / 'file.txt' / 'sub', 'is a file'),
    ]
    for target, why in cases:
        with pytest.raises(OutputError, match=why):
            SafeOutput(target, inputs=[bag])
    monkeypatch.chdir(tmp_path)
    with pytest.raises(OutputError, match='holds the input'):
        SafeOutput(tmp_path / 'x', inputs=[tmp_path / 'x' / 'bag'])
    with pytest.raises(OutputError, match='exists; a bag is written to a new folder'):
        SafeOutput(bag, kind='bag')
    assert _tree(tmp_path) == before


def _chattr(flag: str, folder: Path) -> bool:
    r = subprocess.run(['chattr', flag, str(folder)], capture_output=True, text=True)
    return r.returncode == 0


def test_unwritable_parent_is_refused_up_front(tmp_path):
    with pytest.raises(OutputError, match='cannot write there'):
        SafeOutput('/proc/vibtx_report')  # even root cannot create files in /proc
    ro = tmp_path / 'ro'
    ro.mkdir()
    if os.geteuid() != 0:
        ro.chmod(0o500)
        undo = [ro.chmod, 0o700]
    elif shutil.which('chattr') and _chattr('+i', ro):
        # root writes in any mode-0500 folder (how CI runs), not in an immutable one
        undo = [_chattr, '-i', ro]
    else:
        pytest.skip('as root only an immutable folder (chattr +i) is unwritable, and chattr '
                    f'failed on {tmp_path} (no CAP_LINUX_IMMUTABLE, or not ext2/3/4)')
    try:
        with pytest.raises(OutputError, match='permission denied'):
            SafeOutput(ro / 'rep')
        assert list(ro.iterdir()) == []
    finally:
        undo[0](*undo[1:])


def test_an_earlier_output_with_files_a_user_added_is_not_replaced(tmp_path):
    target = tmp_path / 'rep'
    with SafeOutput(target) as out:
        _write(out, {'report.json': 'good'})
        out.commit()
    (target / 'my_notes.txt').write_text('mine')
    with pytest.raises(OutputError, match='files vibtx did not write .*my_notes.txt'):
        SafeOutput(target)
    assert (target / 'my_notes.txt').read_text() == 'mine'


def test_bag_output_is_renamed_into_place_under_its_own_name(tmp_path):
    target = tmp_path / 'out_bag'
    with SafeOutput(target, kind='bag') as out:
        assert out.path.name == 'out_bag' and not out.path.exists()
        out.path.mkdir()
        (out.path / 'out_bag.mcap').write_text('data')
        out.commit()
    assert sorted(p.name for p in target.iterdir()) == ['out_bag.mcap']
    assert sorted(p.name for p in tmp_path.iterdir()) == ['out_bag']


def _hold(target, ready, release):
    with SafeOutput(target) as out:
        (out.path / 'report.json').write_text('first')
        ready.set()
        release.wait(10)
        out.commit()


def test_a_concurrent_run_is_refused_while_the_first_wins_whole(tmp_path):
    target = tmp_path / 'rep'
    ctx = multiprocessing.get_context('fork')
    ready, release = ctx.Event(), ctx.Event()
    first = ctx.Process(target=_hold, args=(target, ready, release))
    first.start()
    try:
        assert ready.wait(10)
        with pytest.raises(OutputError, match='another vibtx run is writing it now'):
            SafeOutput(target)
    finally:
        release.set()
        first.join(10)
    assert first.exitcode == 0
    assert (target / 'report.json').read_text() == 'first'
    with SafeOutput(target) as out:   # the lock is free again
        out.commit()


def test_stale_temporary_folders_of_a_killed_run_are_cleaned(tmp_path):
    target = tmp_path / 'rep'
    out = SafeOutput(target)
    (out.path / 'half.png').write_text('trunc')
    out._unlock()              # as if the process had been killed: lock gone, tmp left
    out._tmp = out._dir = None
    assert len(list(tmp_path.iterdir())) == 1
    with SafeOutput(target) as again:
        again.commit()
    assert sorted(p.name for p in tmp_path.iterdir()) == ['rep']


def test_check_output_returns_an_absolute_path(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert check_output('rep') == tmp_path.resolve() / 'rep'


def test_a_file_replaces_only_a_file_of_ours_and_appears_whole(tmp_path):
    """kind='file' (vibtx update --out): written aside, renamed in; a foreign file is kept."""
    marker = '# written by us'
    target = tmp_path / 'updated.yaml'
    with SafeOutput(target, kind='file', first_line=marker, command='vibtx update') as out:
        out.path.write_text(marker + '\none\n')
        assert not target.exists() and out.path.parent == tmp_path
        assert out.commit()
    assert target.read_text() == marker + '\none\n'
    with SafeOutput(target, kind='file', first_line=marker) as out:  # ours: replaced
        out.path.write_text(marker + '\ntwo\n')
        out.commit()
    assert target.read_text().endswith('two\n')
    with SafeOutput(target, kind='file', first_line=marker) as out:  # a failed run
        out.path.write_text(marker + '\nhalf')
    assert target.read_text().endswith('two\n')
    assert sorted(p.name for p in tmp_path.iterdir()) == ['updated.yaml']  # no leftovers
    mine = tmp_path / 'mine.yaml'
    mine.write_text('# my notes\n')
    with pytest.raises(OutputError, match=r'mine\.yaml: exists and was not written by '
                                          r'vibtx update; refusing'):
        SafeOutput(mine, kind='file', first_line=marker, command='vibtx update')
    with pytest.raises(OutputError, match='is a directory; give a file name'):
        SafeOutput(tmp_path, kind='file', first_line=marker)
    with pytest.raises(OutputError, match='is the input'):
        SafeOutput(mine, kind='file', first_line='# my notes', inputs=[mine])
    assert mine.read_text() == '# my notes\n'


def test_a_signal_before_the_with_block_leaves_no_lock_or_temporary(tmp_path):
    """
    A stop between ``SafeOutput()`` and its ``with`` leaves nothing behind at exit.

    Seen under load (``test_cli_safety``, SIGTERM): the signal landed in ``__enter__``'s first
    bytecode, after the temporary folder and the lock existed and before ``__exit__`` could
    run; the run exited 130 and left ``.rep.vibtx-lock`` and ``.rep.vibtx-tmp-*``.
    """
    code = ('from vibtx_ros.files.outputs import SafeOutput\n'
            f'out = SafeOutput({str(tmp_path / "rep")!r})\n'
            'assert out.path.is_dir()\n'
            'raise KeyboardInterrupt\n')
    run = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=60)
    assert 'KeyboardInterrupt' in run.stderr, run.stderr  # it was interrupted, not failed
    assert sorted(p.name for p in tmp_path.iterdir()) == []
