# SPDX-License-Identifier: Apache-2.0
"""
One-line messages in the user's words: they name the topic, file and key (issue 16, group 11).

Each was a message a user could not act on: "a contains non-finite samples" (which topic?),
"the data is in .partial" (a Python attribute), "got _Seq", ``zero_E.yaml.materials.steel.E``,
``np.float64(-0.0)``, the seat-at-100 Hz error without the topic.
"""

import shutil

import numpy as np
import pytest

from conftest import REPO
from vibtx_ros import bagio
from vibtx_ros.cli import main
from vibtx_ros.errors import excerpt

BAG = REPO / 'bags' / 'tractor'
TOPICS = ('front_wheel/accel', 'rear_wheel/accel', 'seat/accel')


def _err(capsys, *args) -> tuple[int, str, str]:
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    assert 'Traceback' not in err
    return code, out, err


def _bag_like_tractor(dst, edit):
    d = bagio.read_fields(BAG, {t: ['linear_acceleration.z'] for t in TOPICS})
    series = {}
    for t in TOPICS:
        s, v = edit(t, d[t].stamps.copy(), d[t].values.copy())
        series[t] = bagio.StampedSeries(t, 'sensor_msgs/msg/Imu', d[t].fields, s, v)
    bagio.write_topics(dst, series)


def test_seat_topic_at_50_hz_is_named_with_the_fix(tmp_path, capsys):
    bag = tmp_path / 'seat50'     # every 5th sample of the 250 Hz sample bag's seat
    _bag_like_tractor(bag, lambda t, s, v: (s[::5], v[::5]) if t == 'seat/accel' else (s, v))
    code, _, err = _err(capsys, 'analyze', bag, '--config', 'tractor.yaml', '--report',
                        tmp_path / 'rep', '--segment', '4', '--no-plots')
    assert code == 2
    assert "(50 Hz, the rate of the measured seat topic 'seat/accel')" in err
    assert 'is outside 100..10000 Hz' in err and 'give --fs 100' in err
    code, out, _ = _err(capsys, 'analyze', bag, '--config', 'tractor.yaml', '--report',
                        tmp_path / 'rep', '--segment', '4', '--no-plots', '--fs', '200')
    assert code == 0, out


def test_absurd_input_values_are_dropped_and_counted_on_their_topic(tmp_path, capsys):
    """Was: 'a contains non-finite samples' (or an SVD traceback), no topic named."""
    def edit(t, s, v):
        if t == 'front_wheel/accel':
            v[3000:3010] = 1e306
        return s, v
    bag = tmp_path / 'huge'
    _bag_like_tractor(bag, edit)
    code, out, err = _err(capsys, 'analyze', bag, '--config', 'tractor.yaml', '--report',
                          tmp_path / 'rep', '--segment', '4', '--no-plots')
    assert code == 0, err
    line = next(x for x in out.splitlines() if 'front_wheel/accel' in x)
    assert "dropped {'nonfinite': 10}" in line, line


def test_truncated_bag_message_names_no_python_attribute(tmp_path, capsys):
    cut = tmp_path / 'cut'
    shutil.copytree(BAG, cut)
    [f] = cut.glob('*.mcap')
    f.write_bytes(f.read_bytes()[:f.stat().st_size // 2])
    code, _, err = _err(capsys, 'predict', cut, '--config', 'tractor.yaml', '--out',
                        tmp_path / 'out')
    assert code == 2
    assert f.name in err and '.partial' not in err, err


@pytest.mark.parametrize('text, want, never', [
    ('- a\n- b\n', 'list.yaml:1: the config must be a mapping of keys, got a list', '_Seq'),
    ('include: tractor.yaml\nmaterials:\n  steel: {E: -0.0, G: 8.1e10, rho: 7850}\n',
     'list.yaml:3: materials.steel.E: -0.0 must be > 0 (Pa)', 'list.yaml.materials'),
])
def test_config_messages_name_file_line_and_key(tmp_path, capsys, text, want, never):
    cfg = tmp_path / 'list.yaml'
    cfg.write_text(text)
    code, _, err = _err(capsys, 'modes', cfg)
    assert code == 2
    assert want in err and never not in err, err


def test_excerpt_never_walks_a_huge_value():
    big: list = ['lol'] * 9
    for _ in range(9):
        big = [big] * 9          # 9**10 leaves, shared: repr() would need gigabytes
    assert len(excerpt(big)) <= 60
    assert excerpt(np.float64(-0.0)) == '-0.0'
    assert excerpt('x' * 1000).endswith('...')
