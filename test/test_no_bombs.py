# SPDX-License-Identifier: Apache-2.0
"""
No tracebacks, no leaks, no bombs (issue 22).

Huge YAML numbers, a file that is not a config, memory budgets on ``--n``, paths that are
not UTF-8.
"""

import json
import os
import shutil
from pathlib import Path

import pytest

from vibtx_ros.cli import main
from vibtx_ros.errors import printable

REPO = Path(__file__).resolve().parents[1]
SECRET = 'secretHASH'


def _one_line(err: str) -> str:
    lines = [x for x in err.splitlines() if x.strip()]
    assert len(lines) == 1 and 'Traceback' not in err, err
    return lines[0]


@pytest.mark.parametrize('text', [f'root:$6${SECRET}:19000:0:99999:7:::\n',
                                  f'{SECRET}: 1\nother: 2\n'])
def test_a_file_that_is_not_a_config_is_refused_without_its_content(tmp_path, capsys, text):
    """Was: ``vibtx modes /etc/shadow`` echoed its first line in the error."""
    f = tmp_path / 'shadow'
    f.write_text(text)
    assert main(['modes', str(f)]) == 2
    line = _one_line(capsys.readouterr().err)
    assert 'not a vibtx model config' in line and SECRET not in line


def _config(tmp_path, key: str, value: str) -> Path:
    shutil.copy(REPO / 'config' / 'common.yaml', tmp_path / 'common.yaml')
    text = (REPO / 'config' / 'tractor.yaml').read_text()
    head, rest = text.split(f'\n    {key}: ', 1)
    (tmp_path / 'x.yaml').write_text(f'{head}\n    {key}: {value}  #{rest.split("#", 1)[1]}')
    return tmp_path / 'x.yaml'


@pytest.mark.parametrize('value, words', [('9' * 5000, 'an integer of 5000 digits'),
                                          ('1e400', 'beyond the largest float')])
def test_huge_yaml_numbers_are_one_line(tmp_path, capsys, value, words):
    """Was: a ValueError traceback (int of more than 4300 digits)."""
    assert main(['modes', str(_config(tmp_path, 'm1', value))]) == 2
    line = _one_line(capsys.readouterr().err)
    assert words in line and 'x.yaml:' in line and '9999999999' not in line


@pytest.mark.parametrize('argv', [
    ['frf', 'tractor', '--input', 'front_wheel', '--output', 'seat', '--n', '1000000000'],
    ['export-uff', 'tractor', '--substructure', 'tractor', '--n', '10000000', '--out', 'x.uff']])
def test_frequency_counts_beyond_the_memory_budget_are_refused(tmp_path, capsys, monkeypatch,
                                                                argv):
    """Was: frf --n 1e9 / export-uff --n 1e8 tried to allocate 7.5 / 95 GiB."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv('VIBTX_MEMORY_BUDGET', '1G')
    assert main(argv) == 2
    line = _one_line(capsys.readouterr().err)
    assert 'more than the budget of 1 GiB' in line and '--n' in line
    assert list(tmp_path.iterdir()) == []


def test_printable_keeps_utf8_and_replaces_undecodable_bytes():
    name = os.fsdecode(b'r\xe9p')  # latin-1 e-acute: a surrogate escape
    assert printable(name) == 'r\ufffdp'
    assert printable('r\u00e9p') == 'r\u00e9p'
    json.dumps(printable(name))
    printable(name).encode('utf-8')


def test_analyze_into_a_latin1_folder_from_a_latin1_bag(tmp_path, capsys):
    """Was: a traceback from matplotlib (the bag name in a title) and from write_index."""
    import numpy as np

    from analysis_support import sdof_tf, simulate, write_bag

    t, X, _, y = simulate([sdof_tf()], 8.0, 100.0, seed=1)
    root = Path(os.fsdecode(bytes(tmp_path) + b'/d\xe9j\xe0'))
    root.mkdir()
    bag = root / os.fsdecode(b'b\xe9g')
    write_bag(bag, {'rear_wheel/accel': ('sensor_msgs/msg/Imu', t, {'linear_acceleration.z':
                                                                   X[:, 0]}),
                    'front_wheel/accel': ('sensor_msgs/msg/Imu', t, {'linear_acceleration.z':
                                                                    np.roll(X[:, 0], 50)}),
                    'seat/accel': ('sensor_msgs/msg/Imu', t, {'linear_acceleration.z': y})},
              storage='mcap')
    out = root / os.fsdecode(b'r\xe9p')
    code = main(['analyze', str(bag), '--config', 'tractor', '--report', str(out),
                 '--segment-s', '1', '--no-causes'])
    err = capsys.readouterr().err
    assert code == 0 and 'Traceback' not in err, err  # complete: its metadata.yaml read
    doc = json.loads((out / 'report.json').read_text(encoding='utf-8'))
    assert doc['bag'] == printable(bag) and doc['status'] == 'ok', doc['error']
    assert 'b\ufffdg' in (out / 'index.html').read_text(encoding='utf-8')
    assert any(p.suffix == '.png' for p in out.iterdir())
    # a truncated one there: the partial analysis' error names the path, in the page too
    mcap = next(bag.glob('*.mcap'))
    mcap.write_bytes(mcap.read_bytes()[:-4000])
    code = main(['analyze', str(bag), '--config', 'tractor', '--report', str(out) + '2',
                 '--segment-s', '1', '--no-causes', '--no-plots'])
    err = capsys.readouterr().err
    assert code == 2 and 'Traceback' not in err, err  # a file read only in part: 2
    page = Path(str(out) + '2', 'index.html').read_text(encoding='utf-8')
    assert 'truncated' in page and 'd\ufffdj\ufffd' in page
