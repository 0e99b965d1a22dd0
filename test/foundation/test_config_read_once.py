# SPDX-License-Identifier: Apache-2.0
"""A command reads its model config once, however often it rebuilds the model (issue 25)."""

from pathlib import Path

import pytest
from vibtx_ros.cli import main
from vibtx_ros.dynamics import config as config_module

from conftest import bag_excerpt

BAGS = Path(__file__).resolve().parents[2] / 'bags'


@pytest.fixture
def reads(monkeypatch):
    """List the config files each entry into the file loader reads, one list per entry."""
    entries, real_find, real_read = [], config_module._config_file, config_module._read_text

    def find(name):  # load_config's first step, looked up at call time: where it is entered
        entries.append([])
        return real_find(name)

    def read(path):
        if not entries:  # a file read that did not enter through load_config
            entries.append(['outside load_config'])
        entries[-1].append(Path(path).name)
        return real_read(path)

    monkeypatch.setattr(config_module, '_config_file', find)
    monkeypatch.setattr(config_module, '_read_text', read)
    return entries


def test_whatif_with_settings_and_bag_check_enters_the_loader_once(reads, tmp_path, capsys):
    bag = bag_excerpt(BAGS / 'rear_mounted', tmp_path / 'head', 20.0)
    code = main(['whatif', str(bag), '--config', 'rear_mounted', '--set',
                 'tractor.c1=x1.2', '--set', 'rear_machine.implement.mass=x0.8', '--json'])
    assert code == 0, capsys.readouterr().err
    # one entry, each file once (rear_mounted.yaml and what it includes); the bag check and
    # the two rebuilds (parameters.load_with) use the config loaded
    assert len(reads) == 1, reads
    assert reads[0][0] == 'rear_mounted.yaml' and len(set(reads[0])) == len(reads[0]) > 1
