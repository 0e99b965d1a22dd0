# SPDX-License-Identifier: Apache-2.0
"""
``vibtx update --out`` writes a relative ``include:`` (issue 24): the folder can move.

Truth: the config loader itself, reading the updated file after its folder was moved
(``shutil.move``), and the include line as written.
"""

import shutil

from vibtx_ros.dynamics.config import load_config
from vibtx_ros.updating.export import write_updated_config


def _include(path):
    return next(ln for ln in path.read_text().splitlines() if ln.startswith('include:'))


def test_an_updated_shipped_config_includes_it_by_name_and_survives_a_move(tmp_path):
    cfg = load_config('tractor')
    out = tmp_path / 'a' / 'tractor_updated.yaml'
    out.parent.mkdir()
    write_updated_config(out, cfg, {'tractor.c1': 427.2}, bags=['bags/x'])
    assert _include(out) == 'include: tractor.yaml'
    moved = tmp_path / 'elsewhere'
    shutil.move(out.parent, moved)
    again = load_config(moved / out.name)
    assert again['substructures']['tractor']['params']['c1'] == 427.2
    assert again['substructures']['tractor']['params']['k2'] == \
        cfg['substructures']['tractor']['params']['k2']


def test_an_updated_own_config_beside_it_moves_with_its_folder(tmp_path):
    mine = tmp_path / 'cfgs' / 'mine.yaml'
    mine.parent.mkdir()
    mine.write_text('include: tractor.yaml\nname: mine\nsubstructures:\n  tractor:\n'
                    '    c1: 700.0\n')
    cfg = load_config(mine)
    out = mine.parent / 'mine_updated.yaml'
    write_updated_config(out, cfg, {'tractor.c1': 420.0}, bags=['bags/x'])
    assert _include(out) == 'include: mine.yaml'
    moved = tmp_path / 'moved'
    shutil.move(mine.parent, moved)
    assert load_config(moved / out.name)['substructures']['tractor']['params']['c1'] == 420.0
