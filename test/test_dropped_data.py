# SPDX-License-Identifier: Apache-2.0
"""
Dropped data said where the user reads (issue 22 "Half a bag dropped, one line of it").

Bags are written with rosbags (:func:`analysis_support.write_bag`); the corrupt blobs are
made with :mod:`sqlite3` and counted by it, the stamp jump is counted with numpy: those
counts are the truth the console, report.json and index.html must state.
"""

import json
import sqlite3
from dataclasses import replace

import numpy as np
import pytest

from analysis_support import sdof_model, sdof_tf, simulate, two_input_tf, write_bag
from vibtx_ros.analysis import AnalysisParams, analyze_bag
from vibtx_ros.analysis.drops import EXIT_PARTIAL, NOTE_SHARE, PARTIAL_SHARE, dropped_data
from vibtx_ros.analysis.grid import TopicCounts
from vibtx_ros.cli import main

PARAMS = AnalysisParams(segment_s=2.0)
IMU = 'sensor_msgs/msg/Imu'
Z = 'linear_acceleration.z'


@pytest.fixture(scope='module')
def sdof_drive():
    t, X, _, y = simulate([sdof_tf()], 40.0, 100.0, seed=5)
    return t, X[:, 0], y


def test_a_backward_stamp_jump_makes_the_analysis_partial(tmp_path, sdof_drive):
    t, x, y = sdof_drive
    stamps = np.where(t >= 25.0, t - 100.0, t)  # -100 s at 25 s: what follows is dropped
    lost = int(np.count_nonzero(t >= 25.0))
    write_bag(tmp_path / 'b', {'rear_wheel/accel': (IMU, stamps, {Z: x}, t),
                               'seat/accel': (IMU, stamps, {Z: y}, t)}, storage='mcap')
    res = analyze_bag(tmp_path / 'b', sdof_model(), params=PARAMS)
    assert res.status == 'partial' and 'partial' in res.error
    lines = [w for w in res.warnings if w.startswith('dropped from seat/accel')]
    assert len(lines) == 1, res.warnings
    assert f'{lost} messages after a backward stamp jump ({lost / 100:.1f} s)' in lines[0]
    assert f'{100 * lost / t.size:.1f} % of its {t.size / 100:.1f} s' in lines[0]
    assert res.to_dict()['dropped']['partial'] is True


def test_small_drops_are_stated_or_not_by_their_share():
    acc = {'a': TopicCounts(role='input', read=10000, rate_hz=100.0, gap_s=0.0,
                            dropped={'undecodable': 0, 'nonfinite': 50, 'backwards': 0})}
    d = dropped_data(acc)
    assert d.lines == () and not d.partial and not d.truncated  # 0.5 % < NOTE_SHARE
    # 5 %: stated, not partial
    acc['a'] = replace(acc['a'], dropped=dict(acc['a'].dropped, nonfinite=500))
    d = dropped_data(acc)
    assert NOTE_SHARE <= 0.05 < PARTIAL_SHARE
    assert d.lines == ('dropped from a: 500 messages with NaN or inf (5 s): 5 s, 5.0 % of '
                       'its 100.0 s',) and not d.partial
    acc['a'] = replace(acc['a'], gap_s=20.0)      # 15 s of gaps beyond the 5 s dropped
    d = dropped_data(acc)
    assert d.partial and d.seconds == pytest.approx(20.0)
    assert d.share == pytest.approx(20.0 / 115.0)
    # report.json's dropped, as it has always been written: keys, their order, the rows
    doc = d.to_dict()
    assert list(doc) == ['share', 'seconds', 'partial', 'items', 'lines']
    assert doc['items'] == [
        {'topic': 'a', 'reason': 'nonfinite', 'count': 500, 'seconds': pytest.approx(5.0),
         'share': pytest.approx(5.0 / 115.0)},
        {'topic': 'a', 'reason': 'gaps', 'count': 0, 'seconds': pytest.approx(15.0),
         'share': pytest.approx(15.0 / 115.0)}]
    assert [list(i) for i in doc['items']] == [['topic', 'reason', 'count', 'seconds',
                                                'share']] * 2
    assert doc['lines'] == list(d.lines) and json.loads(json.dumps(doc)) == doc


def test_a_sqlite3_bag_with_every_7th_blob_corrupt_is_partial_and_says_so(tmp_path, capsys):
    """Was: 14 % of the drive lost silently, status ok, exit 0."""
    t, X, _, y = simulate(two_input_tf(), 40.0, 100.0, seed=1)
    bag = tmp_path / 'bag'
    write_bag(bag, {'front_wheel/accel': (IMU, t, {Z: X[:, 0]}),
                    'rear_wheel/accel': (IMU, t, {Z: X[:, 1]}),
                    'seat/accel': (IMU, t, {Z: y})}, storage='sqlite3')
    db = next(bag.glob('*.db3'))
    with sqlite3.connect(db) as c:
        c.execute("update messages set data = x'0001' where id % 7 = 0")
        lost = dict(c.execute('select t.name, count(*) from messages m join topics t on '
                              "m.topic_id = t.id where m.data = x'0001' group by t.name"))
    rep = tmp_path / 'rep'
    code = main(['analyze', str(bag), '--config', 'tractor', '--report', str(rep),
                 '--segment-s', '2', '--no-plots', '--no-causes'])
    out = capsys.readouterr().out
    assert code == EXIT_PARTIAL == 3
    n = lost['/seat/accel']
    line = f'dropped from seat/accel: {n} undecodable messages ({n / 100:.2f} s)'
    assert line in out and f'{100 * n / t.size:.1f} %' in out
    assert 'analysis partial (' in out   # the analysis' status, not the machine's health
    doc = json.loads((rep / 'report.json').read_text())
    assert doc['status'] == 'partial'
    seat = [i for i in doc['dropped']['items'] if i['topic'] == 'seat/accel']
    assert seat == [{'topic': 'seat/accel', 'reason': 'undecodable', 'count': n,
                     'seconds': pytest.approx(n / 100), 'share': pytest.approx(n / t.size)}]
    html = (rep / 'index.html').read_text()
    assert line in html and 'analysis partial' in html
