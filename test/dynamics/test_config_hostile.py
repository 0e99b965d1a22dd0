# SPDX-License-Identifier: Apache-2.0
"""
Hostile configs and arguments are refused up front, in one line, without reading foreign files.

Attacks of issue 16 (groups 6-8) re-run through the ``vibtx`` command line (in-process),
each with the outcome before this change in its docstring.
"""

import os
import threading
import time

import pytest

from conftest import REPO
from vibtx_ros.cli import main

BOMB = '\n'.join(['include: tractor.yaml',
                  'a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
                 + [f'{x}: &{x} [' + ','.join([f'*{p}'] * 9) + ']'
                    for p, x in zip('abcdefgh', 'bcdefghi', strict=True)]
                 + ['name: *i', ''])


def _run(capsys, *args, timeout=20.0):
    """Run ``vibtx ARGS`` in-process; (exit code, stdout, stderr, seconds)."""
    t0 = time.monotonic()
    code = main([str(a) for a in args])
    dt = time.monotonic() - t0
    out, err = capsys.readouterr()
    assert dt < timeout, (dt, err)
    return code, out, err, dt


def _one_line(err: str, *words: str) -> str:
    lines = [x for x in err.splitlines() if x.strip()]
    assert len(lines) == 1 and 'Traceback' not in err, err
    for w in words:
        assert w in lines[0], err
    return lines[0]


def test_alias_bomb_as_a_value_is_refused_in_a_second(tmp_path, capsys):
    """Was: 3 GB and 40-87 s, then MemoryError (the value's repr in the message)."""
    cfg = tmp_path / 'bomb.yaml'
    cfg.write_text(BOMB)
    code, _, err, dt = _run(capsys, 'modes', cfg, timeout=5.0)
    assert code == 2
    line = _one_line(err, 'bomb.yaml', 'aliases expand to more than')
    assert len(line) < 300


def test_non_regular_files_are_refused_without_being_opened(tmp_path, capsys):
    """Was: ``include: /dev/zero`` read forever; a FIFO as config blocked forever."""
    (tmp_path / 'zero.yaml').write_text('include: /dev/zero\nname: x\n')
    os.mkfifo(tmp_path / 'fifo.yaml')
    inc = tmp_path / 'inc'
    inc.mkdir()
    os.mkfifo(inc / 'pipe.yaml')
    (inc / 'uses_fifo.yaml').write_text('include: pipe.yaml\nname: x\n')
    for cfg, words in ((tmp_path / 'zero.yaml', ('outside the folders', 'not read')),
                       (tmp_path / 'fifo.yaml', ('not a regular file',)),
                       (inc / 'uses_fifo.yaml', ('not a regular file',))):
        code, _, err, _ = _run(capsys, 'modes', cfg, timeout=5.0)
        assert code == 2
        _one_line(err, *words)


def test_include_outside_the_allowed_folders_is_never_read(tmp_path, capsys, monkeypatch):
    """Was: ``include: ../../../../etc/shadow`` printed that file's first line."""
    secret = tmp_path / 'secret.txt'
    secret.write_text('root:SECRET-HASH:19000:0:99999:7:::\n')
    cfgdir = tmp_path / 'cfg'
    cfgdir.mkdir()
    for name, inc in (('up.yaml', '../secret.txt'), ('abs.yaml', str(secret)),
                      ('far.yaml', '../../../../../../../../etc/shadow')):
        (cfgdir / name).write_text(f'include: {inc}\nname: x\n')
        code, _, err, _ = _run(capsys, 'modes', cfgdir / name)
        assert code == 2
        _one_line(err, name, 'outside the folders includes may come from')
        assert 'SECRET' not in err and 'root:' not in err
    os.symlink(secret, cfgdir / 'link.yaml')           # a link out of the folder, too
    (cfgdir / 'vialink.yaml').write_text('include: link.yaml\nname: x\n')
    code, _, err, _ = _run(capsys, 'modes', cfgdir / 'vialink.yaml')
    assert code == 2 and 'SECRET' not in err
    # a folder named in VIBTX_CONFIG_PATH is allowed
    site = tmp_path / 'site'
    site.mkdir()
    (site / 'my_tractor.yaml').write_text('include: tractor.yaml\nname: my_tractor\n')
    (cfgdir / 'mine.yaml').write_text('include: my_tractor.yaml\n')
    code, _, err, _ = _run(capsys, 'modes', cfgdir / 'mine.yaml')
    assert code == 2 and 'not found next to mine.yaml' in err
    monkeypatch.setenv('VIBTX_CONFIG_PATH', str(site))
    code, out, err, _ = _run(capsys, 'modes', cfgdir / 'mine.yaml')
    assert code == 0, err
    assert '1.59' in out  # the tractor's first coupled mode, Hz


def test_size_and_encoding_bounds(tmp_path, capsys):
    """Was: a non-UTF-8 byte gave a UnicodeDecodeError traceback (CLI)."""
    big = tmp_path / 'big.yaml'
    big.write_text('name: x\ndescription: "' + 'x' * (5 * 1024 * 1024) + '"\n')
    code, _, err, _ = _run(capsys, 'modes', big)
    assert code == 2
    _one_line(err, 'big.yaml', 'bytes')
    latin = tmp_path / 'latin1.yaml'
    latin.write_bytes(b'include: tractor.yaml\nname: caf\xe9\n')
    code, _, err, _ = _run(capsys, 'modes', latin)
    assert code == 2
    _one_line(err, 'latin1.yaml:2', 'not UTF-8', '0xe9')


@pytest.mark.parametrize('text, words', [
    ('substructures:\n  tractor:\n    m1: 1.0e308\n', ('tractor.m1', '1e+308', 'beyond')),
    ('substructures:\n  tractor:\n    m1: -0.0\n', ('tractor.m1: -0.0 must be > 0',)),
])
def test_absurd_numbers_are_one_line(tmp_path, capsys, text, words):
    """Was: mass 1e308 gave an overflow traceback; messages said ``np.float64(-0.0)``."""
    cfg = tmp_path / 'bad.yaml'
    cfg.write_text('include: tractor.yaml\n' + text)
    code, _, err, _ = _run(capsys, 'modes', cfg)
    assert code == 2
    line = _one_line(err, *words)
    assert 'np.float64' not in line


def test_no_inputs_is_one_line_for_report(tmp_path, capsys):
    """Was: ``inputs: []`` gave a zero-size reduction traceback in ``vibtx report``."""
    cfg = tmp_path / 'noinputs.yaml'
    cfg.write_text('include: tractor.yaml\ninputs: []\n')
    code, _, err, _ = _run(capsys, 'report', '--config', cfg, '--bag', 'tractor', '--out',
                           tmp_path / 'rep', timeout=60)
    assert code == 2
    _one_line(err, 'declares no inputs')
    assert not (tmp_path / 'rep').exists()


def test_mesh_beyond_the_memory_budget_is_refused_up_front(tmp_path, capsys):
    """Was: ``max_element_length: 1.0e-5`` ran into a 621 MiB allocation failure."""
    cfg = tmp_path / 'mesh.yaml'
    cfg.write_text('include: rear_mounted.yaml\nsubstructures:\n  rear_machine:\n'
                   '    max_element_length: 1.0e-5\n')
    code, _, err, _ = _run(capsys, 'modes', cfg, timeout=10.0)
    assert code == 2
    _one_line(err, 'max_element_length=1e-05 m', 'memory', 'VIBTX_MEMORY_BUDGET',
              'use a longer max_element_length')


def test_memory_budget_is_settable(tmp_path, capsys, monkeypatch):
    cfg = tmp_path / 'fine.yaml'
    cfg.write_text('include: rear_mounted.yaml\nsubstructures:\n  rear_machine:\n'
                   '    max_element_length: 0.05\n')
    monkeypatch.setenv('VIBTX_MEMORY_BUDGET', '10M')
    code, _, err, _ = _run(capsys, 'modes', cfg)
    assert code == 2 and 'budget of 10 MiB' in err, err
    monkeypatch.setenv('VIBTX_MEMORY_BUDGET', 'lots')
    code, _, err, _ = _run(capsys, 'modes', cfg)
    assert code == 2
    _one_line(err, 'VIBTX_MEMORY_BUDGET', 'not a size')


def test_sampling_settings_beyond_the_budget_or_the_node_ranges(tmp_path, capsys, monkeypatch):
    """Was: ``analyze --fs 1e6`` (111 GiB), ``predict --sample-rate 1e9`` (277 GiB) accepted."""
    bag = REPO / 'bags' / 'tractor'
    code, _, err, _ = _run(capsys, 'analyze', bag, '--config', 'tractor.yaml', '--report',
                           tmp_path / 'rep', '--fs', '1e6', timeout=30)
    assert code == 2
    _one_line(err, '--fs=1000000.0: is outside 1..100000 Hz')
    code, _, err, _ = _run(capsys, 'analyze', bag, '--config', 'tractor.yaml', '--report',
                           tmp_path / 'rep', '--fs', '9e4', timeout=30)
    assert code == 2  # within the analysis range, beyond the offline prediction's
    _one_line(err, 'fs=90000 Hz) is outside 100..10000 Hz, the range of the offline prediction')
    monkeypatch.setenv('VIBTX_MEMORY_BUDGET', '20M')
    code, _, err, _ = _run(capsys, 'analyze', bag, '--config', 'tractor.yaml', '--report',
                           tmp_path / 'rep', '--fs', '5000', timeout=30)
    assert code == 2
    _one_line(err, 'fs=5000 Hz', 'memory', 'lower --fs')
    monkeypatch.delenv('VIBTX_MEMORY_BUDGET')
    for opt in ('--fs', '--sample-rate'):  # the earlier spelling: a hidden alias
        code, _, err, _ = _run(capsys, 'predict', bag, '--config', 'tractor.yaml', '--out',
                               tmp_path / 'pred', opt, '1e9')
        assert code == 2
        _one_line(err, '--fs=1000000000.0: is outside 100..10000 Hz')
    code, _, err, _ = _run(capsys, 'simulate', 'tractor', '--duration', '1e7', '--out',
                           tmp_path / 'sim')
    assert code == 2
    _one_line(err, 'simulating 1e+07 s', 'memory', 'shorten --duration')
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_deep_nesting_is_one_line(tmp_path, capsys):
    cfg = tmp_path / 'deep.yaml'
    cfg.write_text('name: ' + '[' * 50000 + ']' * 50000 + '\n')
    result = {}
    t = threading.Thread(target=lambda: result.update(code=main(['modes', str(cfg)])))
    t.start()   # in a thread: a default 8 MB stack, as the CLI has
    t.join(30)
    err = capsys.readouterr().err
    assert result.get('code') == 2, err
    _one_line(err, 'deep.yaml')
