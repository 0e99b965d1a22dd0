# SPDX-License-Identifier: Apache-2.0
"""
Bag data quality in the analysis: counts, bad samples, gaps, truncation, missing topics.

Bags are written with :mod:`rosbags` directly (``analysis_support.write_bag``, which
can give log times that differ from the header stamps) or with
:func:`vibtx_ros.bagio.write_topics`; the truths are what was written.
"""

import numpy as np
import pytest
from analysis_support import imu, sdof_model, sdof_tf, simulate, write_bag
from scipy import signal
from scipy.stats import norm

from vibtx_ros import bagio
from vibtx_ros.analysis import AnalysisParams, PartialAnalysisError, analyze_bag
from vibtx_ros.errors import BagError
from vibtx_ros.settings import SettingError

FS = 200.0
NOISE = 0.05
Z95 = float(norm.ppf(0.975))


def _tf(tf, f):
    return signal.freqresp(tf, 2 * np.pi * np.asarray(f))[1]


def _bad_bag(path, storage='sqlite3'):
    """40 s bag with NaN samples, duplicated stamps, a backwards jump and a seat gap."""
    t, X, _, y = simulate([sdof_tf(0.3)], 40.0, FS, seed=3, noise=NOISE)
    x = X[:, 0].copy()
    nan_at = [1000, 1500, 4001]
    x[nan_at] = np.nan
    # Rear wheel: 7 duplicated messages (same stamp, sent twice) ...
    dup = np.array([2000, 2500, 3000, 3500, 5000, 5500, 6000])
    order = np.sort(np.concatenate([np.arange(t.size), dup]))
    ts, xs = t[order], x[order]
    logt = ts.copy()
    # ... and 50 messages whose stamps jump 5 s back (log times keep going).
    jump = slice(7000, 7050)
    ts = ts.copy()
    ts[jump] -= 5.0
    # Seat: 1.0 s of messages lost (a gap longer than max_gap_s = 0.05 s).
    keep = np.ones(t.size, bool)
    keep[6000:6200] = False
    streams = {
        'rear_wheel/accel': ('sensor_msgs/msg/Imu', ts, {'linear_acceleration.z': xs}, logt),
        'seat/accel': ('sensor_msgs/msg/Imu', t[keep], {'linear_acceleration.z': y[keep]}),
    }
    written = write_bag(path, streams, storage)
    return written, {'nan': len(nan_at), 'dup': dup.size, 'back': 50, 'gap_rows': 200}


def test_bad_samples_are_counted_and_excluded(tmp_path):
    written, bad = _bad_bag(tmp_path / 'bad')
    res = analyze_bag(tmp_path / 'bad', sdof_model(0.3), params=AnalysisParams(segment_s=4.0))
    rw, seat = res.topics['rear_wheel/accel'], res.topics['seat/accel']
    for topic, c in res.topics.items():
        assert c.read == written[topic]
        assert c.used + sum(c.dropped.values()) == c.read
    assert rw.dropped['nonfinite'] == bad['nan']
    assert rw.dropped['duplicates'] == bad['dup']
    assert rw.dropped['backwards'] == bad['back']
    assert rw.backwards_jumps == 1
    assert seat.long_gaps == 1 and seat.longest_gap_s == pytest.approx(1.005, abs=1e-3)
    assert seat.dropped_total == 0
    # The seat gap and the hole the excluded backwards jump leaves (50 samples = 0.25 s)
    # are longer than max_gap_s: not bridged, their rows are invalid. Single NaN drops
    # (10 ms) are bridged.
    invalid = res.grid.n_rows - res.grid.n_valid
    expected = bad['gap_rows'] + bad['back']
    assert expected - 2 <= invalid <= expected + 2
    assert rw.long_gaps == 1 and rw.gaps == bad['nan']
    assert any('invalid' in w for w in res.warnings)
    # Excluded, not used: the estimate still matches the analytic transmissibility.
    ch = res.channel('rear_wheel')
    T = _tf(sdof_tf(0.3), res.f)
    sel = ch.coherence > 0.9
    assert np.mean(np.abs(np.abs(ch.H[sel] / T[sel]) - 1) <= Z95 * ch.rel_error[sel]) > 0.7
    for b in ch.bands:
        if b.coherence > 0.9:
            assert abs(b.mag_error_db) < 0.5, b
    assert not res.flagged


def test_counts_equal_what_was_written_in_both_storages(tmp_path):
    t, X, _, y = simulate([sdof_tf(0.3)], 30.0, FS, seed=4)
    streams = {'rear_wheel/accel': ('sensor_msgs/msg/Imu', t, {'linear_acceleration.z': X[:, 0]}),
               'seat/accel': ('sensor_msgs/msg/Imu', t[:-7], {'linear_acceleration.z': y[:-7]})}
    p = AnalysisParams(segment_s=8.0)
    out = {}
    for storage in ('sqlite3', 'mcap'):
        written = write_bag(tmp_path / storage, streams, storage)
        res = analyze_bag(tmp_path / storage, sdof_model(0.3), params=p)
        for topic, n in written.items():
            c = res.topics[topic]
            assert c.read == n, (storage, topic)
            assert c.dropped_total == c.read - c.used
        # The rear wheel runs 7 samples past the seat: outside the common span.
        assert res.topics['rear_wheel/accel'].dropped['outside_overlap'] == 7
        assert res.topics['seat/accel'].used == written['seat/accel']
        d = res.to_dict()
        d.pop('bag')
        out[storage] = d
    assert out['sqlite3'] == out['mcap']


@pytest.mark.parametrize('storage,ext', [('mcap', '.mcap'), ('sqlite3', '.db3')])
def test_truncated_bag_gives_bag_error_and_partial_report(tmp_path, storage, ext):
    t, X, _, y = simulate([sdof_tf(0.3)], 60.0, FS, seed=5)
    bag = bagio.write_topics(tmp_path / 'cut', {'rear_wheel/accel': imu(t, X[:, 0]),
                                                'seat/accel': imu(t, y)}, storage=storage)
    [file] = list(bag.glob('*' + ext))
    data = file.read_bytes()
    file.write_bytes(data[:int(len(data) * 0.6)])
    with pytest.raises(BagError, match=file.name) as info:
        analyze_bag(bag, sdof_model(0.3))
    exc = info.value
    assert isinstance(exc, PartialAnalysisError)
    res = exc.result
    assert res.status == 'partial' and res.error == str(exc)
    n_read = sum(c.read for c in res.topics.values())
    assert 0 < n_read < 2 * t.size
    assert 'messages' in str(exc)
    for c in res.topics.values():
        assert str(c.read) in str(exc)
    d = res.to_dict()
    assert d['status'] == 'partial'
    assert res.dropped.truncated and d['dropped']['truncated'] is True  # typed, and in the JSON
    assert list(d['dropped']) == ['share', 'seconds', 'partial', 'items', 'lines', 'truncated']


def test_missing_topic_is_named(tmp_path):
    t, _, _, y = simulate([sdof_tf(0.3)], 20.0, FS, seed=6)
    bag = bagio.write_topics(tmp_path / 'seat_only', {'seat/accel': imu(t, y)})
    with pytest.raises(BagError, match=r"missing topic.*'rear_wheel/accel'.*input"):
        analyze_bag(bag, sdof_model(0.3))


def test_no_overlap_between_inputs_and_seat_says_so(tmp_path):
    t, X, _, y = simulate([sdof_tf(0.3)], 20.0, FS, seed=7)
    bag = bagio.write_topics(tmp_path / 'apart', {'rear_wheel/accel': imu(t, X[:, 0]),
                                                  'seat/accel': imu(t + 30.0, y)})
    with pytest.raises(BagError, match=r"no time overlap between the inputs.*'seat/accel'"):
        analyze_bag(bag, sdof_model(0.3))


def test_bad_parameters_are_named():
    with pytest.raises(SettingError, match=r'overlap=1.2: is outside 0\.\.0\.9'):
        AnalysisParams(overlap=1.2)
    with pytest.raises(SettingError, match="prediction='maybe': must be one of 'auto'"):
        AnalysisParams(prediction='maybe')


def test_missing_bag_is_named(tmp_path):
    with pytest.raises(BagError, match='nothere'):
        analyze_bag(tmp_path / 'nothere', sdof_model(0.3))
