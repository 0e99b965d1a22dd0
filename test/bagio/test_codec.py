# SPDX-License-Identifier: Apache-2.0
"""
vibtx_ros.bagio.codec and series: one message codec, checked against rosbags' serializer.

Truth: ``typestore.serialize_cdr`` / ``deserialize_cdr`` of rosbags for the
bytes, and exact integer arithmetic (:class:`fractions.Fraction`) for the
splitting of float seconds into header stamps.
"""

from fractions import Fraction

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from vibtx_ros.bagio import StampedSeries
from vibtx_ros.bagio.codec import (Decoder, Template, add_definition, ns_to_s, split_stamp,
                                   split_stamps)
from vibtx_ros.errors import BagError

IMU = 'sensor_msgs/msg/Imu'
WRENCH = 'geometry_msgs/msg/WrenchStamped'


@pytest.fixture(scope='module')
def ts():
    return get_typestore(Stores.ROS2_JAZZY)


def test_split_stamps_is_the_nearest_nanosecond():
    rng = np.random.default_rng(0)
    t = np.concatenate([rng.uniform(0, 2e9, 2000), 1.7e9 + rng.uniform(0, 1, 2000),
                        [0.0, 1.0, 0.9999999999, 2.9999999996, 1e-10, 1.7e9 + 0.9999999999]])
    sec, nsec = split_stamps(t)
    assert ((nsec >= 0) & (nsec < 10**9)).all()
    for ti, s, n in zip(t.tolist(), sec.tolist(), nsec.tolist(), strict=True):
        exact = Fraction(ti) * 10**9  # the float's exact value, ns
        assert abs(Fraction(s * 10**9 + n) - exact) <= Fraction(1, 2)
        assert split_stamp(ti) == (s, n)  # the scalar path: the same rule
    with pytest.raises(BagError, match='finite'):
        split_stamps([np.inf])
    with pytest.raises(BagError, match=r'\[0, 2\*\*31\)'):
        split_stamps([-1.0])


@pytest.mark.parametrize('msgtype,fields', [
    (IMU, ['linear_acceleration.z']), (IMU, ['orientation.w', 'angular_velocity.y']),
    (WRENCH, ['wrench.force.z', 'wrench.force.x', 'wrench.torque.y'])])
def test_template_rows_messages_and_decoder_agree_with_rosbags(ts, msgtype, fields):
    rng = np.random.default_rng(1)
    t = 1.7e9 + np.cumsum(rng.uniform(1e-3, 1e-2, 40))
    v = rng.standard_normal((40, len(fields))) * 10.0 ** rng.integers(-200, 200, (40, 1))
    v[3, 0] = np.nan
    for frame in ('', 'a', 'seven77', 'eight888'):
        tpl = Template(ts, msgtype, fields, frame)
        rows = tpl.rows(t, v)
        msgs = list(tpl.messages(t.tolist(), v.tolist()))
        assert [r.tobytes() for r in rows] == msgs
        dec = Decoder(ts, msgtype, fields)
        ok, stamps, values = dec.many(msgs)
        assert ok.all() and dec.fast
        sec, nsec = split_stamps(t)
        for i, raw in enumerate(msgs):
            msg = ts.deserialize_cdr(raw, msgtype)
            assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (sec[i], nsec[i])
            assert msg.header.frame_id == frame
            st, got = dec.one(raw)
            assert st == stamps[i] == sec[i] + nsec[i] * 1e-9
            np.testing.assert_array_equal(got, values[i])
            np.testing.assert_array_equal(got, v[i])
            assert bytes(ts.serialize_cdr(msg, msgtype)) == raw  # canonical bytes


def test_decoder_rejects_what_rosbags_rejects(ts):
    raw = list(Template(ts, IMU, ['linear_acceleration.z'], 'front').messages([1.0], [2.0]))[0]
    dec = Decoder(ts, IMU, ['linear_acceleration.z'])
    for cut in (0, 3, 10, 20, len(raw) // 2, len(raw) - 1):
        with pytest.raises(BagError, match='does not deserialize'):
            dec.one(raw[:cut])
    ok, _, _ = dec.many([raw, raw[:20], raw + bytes(8)])
    assert ok.tolist() == [True, False, False]
    assert dec.frame_id(raw) == 'front' and dec.frame_id(b'') == ''


def test_add_definition_says_why_a_schema_does_not_parse(ts):
    store = get_typestore(Stores.EMPTY)
    assert add_definition(store, 'pkg/msg/Ok', 'ros2msg', 'float64 x\n') == ''
    assert 'pkg/msg/Ok' in store.fielddefs
    why = add_definition(store, 'pkg/srv/S_Event', 'ros2msg', 'int64 a\n---\nint64 b\n')
    assert why and 'pkg/srv/S_Event' not in store.fielddefs
    assert 'encoding' in add_definition(store, 'a/msg/B', 'protobuf', 'x')


def test_stamped_series_shapes_columns_and_selection():
    s = StampedSeries('/t', IMU, ['a.x', 'a.y'], [1.0, 2.0], [[1.0, 2.0], [3.0, 4.0]],
                      n_bad=3)
    assert len(s) == 2 and s.n_read == 5 and s.counts == {'read': 5, 'decoded': 2, 'bad': 3}
    np.testing.assert_array_equal(s.receive_times, s.stamps)
    np.testing.assert_array_equal(s.column('a.y'), [2.0, 4.0])
    sel = s.select(['a.y'])
    assert sel.fields == ('a.y',) and sel.values.shape == (2, 1) and sel.n_bad == 3
    with pytest.raises(BagError, match="field 'a.z' was not read"):
        s.column('a.z')
    with pytest.raises(BagError, match='2 receive times for 1 stamps'):
        StampedSeries('/t', IMU, ['a.x'], [1.0], [1.0], [1.0, 2.0])
    empty = StampedSeries('/t', IMU, ['a.x'], [], [])
    assert empty.values.shape == (0, 1)


def test_ns_to_s_is_sec_plus_nanosec_of_the_floor_split():
    """Log times (int ns, any sign, the int64 extremes) as Python's exact floor split gives."""
    rng = np.random.default_rng(7)
    ns = np.concatenate([rng.integers(-2**63, 2**63 - 1, 2000, dtype=np.int64),
                         rng.integers(-10**12, 10**12, 2000),
                         [-2**63, 2**63 - 1, 0, -1, 1, -10**9, 10**9, -10**9 - 1, 10**9 - 1,
                          1_700_000_000_123_456_789]])
    want = [float(n // 10**9) + float(n % 10**9) * 1e-9 for n in ns.tolist()]
    assert np.array_equal(ns_to_s(ns), np.array(want))
    assert ns_to_s(5) == 5e-9
