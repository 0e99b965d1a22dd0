# SPDX-License-Identifier: Apache-2.0
"""
A recorder's periodic chunks read as strided runs, and every other chunk as before.

:func:`vibtx_ros.bagio.mcap_runs._periodic` reads a chunk whose records repeat one cycle of
channels (the recorder's layout) as runs checked record by record; chunks off the cycle
(a channel at another rate, a record of another length, a record whose channel id or
opcode differs from its cycle's) take the message index or the record-by-record walk.
Either way the messages must be Foxglove's ``StreamReader``'s (which walks the records
and ignores the indexes). :func:`~vibtx_ros.bagio.read.read_fields` decodes runs straight
into arrays sized from ``metadata.yaml``: right when the counts are right, too high
(a partial bag) or too low (the arrays grow), against rosbags' deserializer.
"""

import numpy as np
import pytest
import yaml
from mcap.records import Message as McapMessage
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from helpers.mcap_truth import foxglove_messages
from vibtx_ros import bagio
from vibtx_ros.bagio import mcap, mcap_records
from vibtx_ros.bagio.mcap import Batch, Walker

SIZES = {1: 40, 2: 40, 3: 13}  # payload bytes per channel: two alike, one not


def _write(path, order, *, chunk_size=1500, sizes=SIZES, compression=CompressionType.ZSTD):
    """Write ``order`` (channel ids in file order) with fixed payload sizes per channel."""
    rng = np.random.default_rng(5)
    with path.open('wb') as fh:
        w = Writer(fh, chunk_size=chunk_size, compression=compression)
        w.start('ros2', 'test')
        sid = w.register_schema('pkg/msg/Blob', 'ros2msg', b'uint8[] data\n')
        for cid in sorted(set(order)):
            assert w.register_channel(f'/c{cid}', 'cdr', sid) == cid
        for i, cid in enumerate(order):
            size = sizes[cid] if not callable(sizes) else sizes(i, cid)
            w.add_message(cid, 10**18 + 1000 * i, rng.bytes(size), 10**18 + 999 * i,
                          sequence=i)
        w.finish()
    return path


def _walk(path, **kw):
    """Return the walker, its batches and their messages; check each batch's runs."""
    walker = Walker(path, **kw)
    batches = [b for b in walker if isinstance(b, Batch)]
    for b in batches:
        if b.runs is None:
            continue
        # the records at the runs' offsets, read one by one: Message records that tile the
        # batch, each of its run's channel and length
        ops, lens, cids, _ = mcap_records._heads(b.buf, b.offsets)
        assert (ops == 0x05).all() and (b.offsets[1:] == b.offsets[:-1] + lens[:-1] + 31).all()
        for cid, start, step, n, size in b.runs:
            at = np.searchsorted(b.offsets, start + step * np.arange(n))
            assert (cids[at] == cid).all() and (lens[at] == size - 31).all()
        assert sum(r[3] for r in b.runs) == len(b) == b.offsets.size
    msgs = [tuple(m) for b in batches for m in b.messages()]
    return walker, batches, msgs


def _truth_unchecked(path):
    """Foxglove's records without its CRC check (for files edited after writing)."""
    with path.open('rb') as fh:
        return [(r.channel_id, r.sequence, r.log_time, r.publish_time, bytes(r.data))
                for r in StreamReader(fh, validate_crcs=False).records
                if isinstance(r, McapMessage)]


@pytest.mark.parametrize('chunk_size', [700, 1500, 8000])
def test_recorder_chunks_are_runs_with_foxglove_messages(tmp_path, chunk_size):
    path = _write(tmp_path / 'rr.mcap', [1, 2, 3] * 400, chunk_size=chunk_size)
    want = foxglove_messages(path)
    for crc in (True, False):
        walker, batches, got = _walk(path, verify_crc=crc)
        assert walker.complete and not walker.skipped
        assert got == want
        # runs, no per-record arrays, but for the chunk that holds the definitions
        assert sum(len(b) for b in batches if b.runs is not None) > 0.8 * 1200
        for b in batches:  # the lazy arrays, against the records
            assert b.channel_ids.tolist() == [m[0] for m in b.messages()]


@pytest.mark.parametrize('layout', ['twice_the_rate', 'longer_record', 'order_changes',
                                    'mixed_in_one_group'])
def test_chunks_off_the_cycle_give_foxglove_messages(tmp_path, layout, monkeypatch):
    sizes = SIZES
    order = [1, 2, 3] * 300
    if layout == 'twice_the_rate':
        order = [1, 2, 1, 3] * 200
    elif layout == 'longer_record':
        sizes = lambda i, cid: 41 if i == 500 else SIZES[cid]  # noqa: E731
    elif layout == 'order_changes':
        order = [1, 2, 3] * 150 + [1, 3, 2] * 150
    else:  # periodic chunks, then shuffled ones, in the same 8 MiB group
        rng = np.random.default_rng(1)
        tail = [1, 2, 3] * 150
        rng.shuffle(tail)
        order = [1, 2, 3] * 150 + tail
    path = _write(tmp_path / f'{layout}.mcap', order, sizes=sizes)
    calls = []
    real = mcap._periodic
    monkeypatch.setattr(mcap, '_periodic', lambda *a: calls.append(real(*a)) or calls[-1])
    walker, batches, got = _walk(path)
    assert walker.complete and not walker.skipped
    assert got == foxglove_messages(path)
    assert any(c is None for c in calls)  # some chunk was not periodic ...
    if layout != 'twice_the_rate':
        assert any(c is not None for c in calls)  # ... and some were


@pytest.mark.parametrize('field', ['channel', 'opcode'])
def test_a_record_off_its_cycle_is_read_as_the_records_say(tmp_path, field):
    """A record whose channel id or opcode differs from its cycle's (in an edited file)."""
    path = _write(tmp_path / 'rr.mcap', [1, 2, 3] * 200, chunk_size=4000,
                  compression=CompressionType.NONE)  # the edited one a later chunk
    raw = bytearray(path.read_bytes())
    chunks, pos = [], 8
    while raw[pos] != 0x0F:  # DataEnd: the (uncompressed) chunks' spans
        end = pos + 9 + int.from_bytes(raw[pos + 1:pos + 9], 'little')
        if raw[pos] == 0x06:
            chunks.append((pos, end))
        pos = end
    a, b = chunks[len(chunks) // 2]  # the last channel-2 record of a middle chunk
    pos = raw.rindex(bytes([0x05]) + (40 + 22).to_bytes(8, 'little') + (2).to_bytes(2, 'little'),
                     a, b)
    if field == 'channel':
        raw[pos + 9:pos + 11] = (1).to_bytes(2, 'little')  # now a channel-1 record
    else:
        raw[pos] = 0x42  # an opcode the spec does not define: skipped by every reader
    bad = tmp_path / 'edited.mcap'
    bad.write_bytes(bytes(raw))
    want = _truth_unchecked(bad)
    assert len(want) == 600 - (field == 'opcode')
    walker, _, got = _walk(bad, verify_crc=False)
    assert got == want
    assert not walker.skipped
    walker, _, got = _walk(bad)  # with the CRC: the edited chunk is corrupt, and said
    assert any('CRC' in s for s in walker.skipped) and len(got) < len(want)


@pytest.fixture(scope='module')
def ts():
    return get_typestore(Stores.ROS2_JAZZY)


@pytest.fixture(scope='module')
def recorded(tmp_path_factory):
    """Write a recorder-like bag (our writer: zstd chunks, round robin) of three topics."""
    n = 3000
    t = 1_700_000_000 + np.arange(n) / 500
    rng = np.random.default_rng(2)
    series = {
        '/a': bagio.StampedSeries('/a', 'sensor_msgs/msg/Imu', ['linear_acceleration.z'], t,
                                  rng.standard_normal((n, 1))),
        '/b': bagio.StampedSeries('/b', 'geometry_msgs/msg/WrenchStamped',
                                  ['wrench.force.z', 'wrench.torque.y'], t,
                                  rng.standard_normal((n, 2))),
        '/c': bagio.StampedSeries('/c', 'sensor_msgs/msg/Imu', ['angular_velocity.x'], t,
                                  rng.standard_normal((n, 1)))}
    return bagio.write_topics(tmp_path_factory.mktemp('rec') / 'bag', series), series


def _expect(ts, bag, requests):
    """Decode the bag with rosbags' reader and deserializer: per topic stamps and values."""
    out = {t: ([], []) for t in requests}
    with AnyReader([bag], default_typestore=ts) as reader:
        for conn, _, raw in reader.messages():
            if conn.topic not in out:
                continue
            msg = ts.deserialize_cdr(raw, conn.msgtype)
            out[conn.topic][0].append(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)
            row = []
            for f in requests[conn.topic]:
                v = msg
                for part in f.split('.'):
                    v = getattr(v, part)
                row.append(float(v))
            out[conn.topic][1].append(row)
    return out


@pytest.mark.parametrize('listed', ['right', 'too_many', 'too_few', 'none'])
def test_arrays_sized_from_metadata_hold_exactly_the_messages(tmp_path, ts, recorded, listed):
    bag, series = recorded
    req = {'/a': ['linear_acceleration.z'], '/b': ['wrench.torque.y', 'wrench.force.z']}
    want = _expect(ts, bag, req)
    if listed != 'right':
        bag_copy = tmp_path / 'bag'
        bag_copy.mkdir()
        for f in bag.iterdir():
            (bag_copy / f.name).write_bytes(f.read_bytes())
        meta_path = bag_copy / 'metadata.yaml'
        if listed == 'none':
            meta_path.unlink()
        else:
            meta = yaml.safe_load(meta_path.read_text())
            info = meta['rosbag2_bagfile_information']
            for t in info['topics_with_message_count']:
                t['message_count'] = 10**6 if listed == 'too_many' else 7
            meta_path.write_text(yaml.safe_dump(meta))
        bag = bag_copy
    if listed == 'too_many':
        with pytest.raises(bagio.PartialBagError, match='lists 1000000 messages') as exc:
            bagio.read_fields(bag, req)
        data = exc.value.partial
    else:
        data = bagio.read_fields(bag, req)
    for topic, (stamps, rows) in want.items():
        got = data[topic]
        assert got.fast and len(got) == 3000
        np.testing.assert_array_equal(got.stamps, stamps)
        np.testing.assert_array_equal(got.values, rows)
        np.testing.assert_array_equal(got.receive_times, series[topic].stamps)
        base = got.values.base
        assert base is None or base.shape[0] < 1.2 * len(got)  # no spare rows kept alive


def test_a_truncated_recorder_bag_gives_the_messages_before_the_cut(tmp_path, ts, recorded):
    bag, _ = recorded
    cut = tmp_path / 'cut'
    cut.mkdir()
    mcap_file = next(bag.glob('*.mcap'))
    data = mcap_file.read_bytes()
    (cut / mcap_file.name).write_bytes(data[:int(len(data) * 0.6)])
    req = {'/a': ['linear_acceleration.z'], '/c': ['angular_velocity.x']}
    with pytest.raises(bagio.PartialBagError) as exc:
        bagio.read_fields(cut, req)
    part = exc.value.partial
    full = bagio.read_fields(bag, req)
    for topic in req:
        k = len(part[topic])
        assert 0 < k < 3000
        np.testing.assert_array_equal(part[topic].values, full[topic].values[:k])
        np.testing.assert_array_equal(part[topic].stamps, full[topic].stamps[:k])
