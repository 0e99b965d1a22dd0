# SPDX-License-Identifier: Apache-2.0
"""
vibtx_ros.bagio.mcap: the one MCAP record walker, against Foxglove's writer and reader.

Files are written by Foxglove's ``mcap`` writer over its whole option matrix
(and one by hand, byte by byte from the spec, with padding inside records and
unknown records); the truth is ``mcap``'s own ``StreamReader``, which lists
every Message record in file order: the walker must give the same records bit
for bit.
"""

import itertools
import struct

import numpy as np
import pytest
from mcap.writer import CompressionType, IndexType, Writer

from helpers.mcap_truth import foxglove_messages
from vibtx_ros.bagio import mcap
from vibtx_ros.bagio.mcap import Walker, iter_messages

FLAGS = ('index', 'repeat_channels', 'repeat_schemas', 'use_statistics', 'use_summary_offsets')
STORAGE = [(False, CompressionType.NONE, 0)] + [
    (True, comp, size) for comp in (CompressionType.NONE, CompressionType.LZ4,
                                    CompressionType.ZSTD) for size in (512, 1 << 20)]


def _write(path, *, chunking, compression, chunk_size, index, repeat_channels, repeat_schemas,
           use_statistics, use_summary_offsets, n=300, seed=0):
    """Write two schemas, a schemaless and a late channel, metadata and attachments."""
    rng = np.random.default_rng(seed)
    with path.open('wb') as fh:
        w = Writer(fh, chunk_size=chunk_size or 1 << 20, compression=compression,
                   index_types=IndexType.ALL if index else IndexType.NONE,
                   repeat_channels=repeat_channels, repeat_schemas=repeat_schemas,
                   use_chunking=chunking, use_statistics=use_statistics,
                   use_summary_offsets=use_summary_offsets)
        w.start('ros2', 'test')
        s1 = w.register_schema('sensor_msgs/msg/Imu', 'ros2msg', b'# definition text\n')
        s2 = w.register_schema('std_msgs/msg/Float64', 'ros2msg', b'float64 data\n')
        chans = [w.register_channel('/a', 'cdr', s1, {'offered_qos_profiles': ''}),
                 w.register_channel('/b', 'cdr', s2),
                 w.register_channel('/raw', 'json', 0)]  # schemaless
        w.add_metadata('rosbag2', {'serialized_metadata': 'x'})
        # every message's draws at once (per message, numpy's generator calls cost more
        # than the writing): channel, size, log time, publish lag, sequence, bytes
        pick, sizes = rng.random(n), rng.integers(0, 200, n)
        logs = rng.integers(0, 2**62, n)  # out of order: file order is not time order
        lags, seqs = rng.integers(0, 1000, n), rng.integers(0, 2**32, n)
        data = rng.bytes(int(sizes.sum()))
        ends = np.cumsum(sizes).tolist()
        for i, (u, log, lag, seq) in enumerate(zip(pick.tolist(), logs.tolist(),
                                                   lags.tolist(), seqs.tolist(), strict=True)):
            if i == n // 2:
                chans.append(w.register_channel('/late', 'cdr', s1))
                w.add_attachment(1, 2, 'note.txt', 'text/plain', b'hello')
            cid = chans[int(u * len(chans))]
            w.add_message(cid, log, data[ends[i] - int(sizes[i]):ends[i]], log - lag,
                          sequence=seq)
        w.finish()
    return path


@pytest.mark.parametrize('chunking,compression,chunk_size', STORAGE,
                         ids=[f'{"chunked" if c else "unchunked"}-{p.name}-{s}'
                              for c, p, s in STORAGE])
def test_walker_equals_mcap_reader_over_the_writer_options(tmp_path, chunking, compression,
                                                            chunk_size):
    # 120 messages a file: the records and options are what is checked, not a length; at
    # 512 bytes a chunk (messages of 0-199 bytes) that is still about 25 chunks
    n = 120
    for k, flags in enumerate(itertools.product((False, True), repeat=len(FLAGS))):
        path = _write(tmp_path / f'f{k}.mcap', chunking=chunking, compression=compression,
                      chunk_size=chunk_size, seed=k, n=n,
                      **dict(zip(FLAGS, flags, strict=True)))
        want = foxglove_messages(path)
        assert len(want) == n
        got = [(m.channel_id, m.sequence, m.log_time, m.publish_time, m.data)
               for m in iter_messages(path)]
        assert got == want, (flags, len(got))
        walker = Walker(path)
        items = list(walker)
        assert walker.complete and not walker.error and not walker.skipped
        assert walker.metadata == {'rosbag2': {'serialized_metadata': 'x'}}
        channels = {c.id: c for c in items if isinstance(c, mcap.Channel)}
        assert {c.topic for c in channels.values()} == {'/a', '/b', '/raw', '/late'}
        assert {c.schema_id for c in channels.values() if c.topic == '/raw'} == {0}
        schemas = {s.id: s for s in items if isinstance(s, mcap.Schema)}
        assert schemas[1].name == 'sensor_msgs/msg/Imu' and schemas[2].data == b'float64 data\n'


def _record(op, body):
    return bytes([op]) + struct.pack('<Q', len(body)) + body


def _string(s):
    return struct.pack('<I', len(s)) + s.encode()


def _message(cid, seq, log, pub, data):
    return _record(0x05, struct.pack('<HIQQ', cid, seq, log, pub) + data)


def _hand_file(path, inner_pad: bytes):
    """Write a file by hand from the spec, every record padded past its fields."""
    pad = b'\xaa' * 7

    def schema(p):
        return _record(0x03, struct.pack('<H', 1) + _string('pkg/msg/T') + _string('ros2msg')
                       + struct.pack('<I', 3) + b'abc' + p)

    def channel(p):
        return _record(0x04, struct.pack('<HH', 1, 1) + _string('/t') + _string('cdr')
                       + struct.pack('<I', 0) + p)

    msgs = [(1, i, 100 + i, 50 + i, bytes([i]) * i) for i in range(6)]
    inner = schema(inner_pad) + channel(inner_pad) + b''.join(_message(*m) for m in msgs[3:])
    chunk = _record(0x06, struct.pack('<QQQI', 103, 105, len(inner), 0) + _string('')
                    + struct.pack('<Q', len(inner)) + inner + pad)
    path.write_bytes(mcap.MAGIC + _record(0x01, _string('ros2') + _string('hand') + pad)
                     + schema(pad) + channel(pad) + b''.join(_message(*m) for m in msgs[:3])
                     + _record(0x80, b'unknown') + chunk
                     + _record(0x0F, struct.pack('<I', 0) + pad)
                     + _record(0x02, struct.pack('<QQI', 0, 0, 0)) + mcap.MAGIC)
    return path, msgs


def test_padding_inside_records_and_unknown_opcodes(tmp_path):
    """Bytes past a record's fields and unknown opcodes are skipped (MCAP spec)."""
    path, msgs = _hand_file(tmp_path / 'hand.mcap', b'\xbb' * 5)
    assert [tuple(m) for m in iter_messages(path)] == msgs
    walker = Walker(path)
    assert [type(x).__name__ for x in walker] == ['Schema', 'Channel', 'Batch', 'Schema',
                                                  'Channel', 'Batch']
    assert walker.complete
    # mcap's reader agrees where it can: it skips padding of top-level records only.
    path, msgs = _hand_file(tmp_path / 'hand2.mcap', b'')
    assert [tuple(m) for m in iter_messages(path)] == msgs == foxglove_messages(path)


@pytest.mark.parametrize('compression', [CompressionType.NONE, CompressionType.LZ4,
                                         CompressionType.ZSTD])
@pytest.mark.parametrize('chunking', [True, False])
def test_truncated_file_yields_the_messages_before_the_cut(tmp_path, compression, chunking):
    path = _write(tmp_path / 'full.mcap', chunking=chunking, compression=compression,
                  chunk_size=4096, index=True, repeat_channels=True, repeat_schemas=True,
                  use_statistics=True, use_summary_offsets=True, n=2000)
    want = foxglove_messages(path)
    raw = path.read_bytes()
    for frac in (0.3, 0.75):
        cut = tmp_path / f'cut{frac}.mcap'
        cut.write_bytes(raw[:int(len(raw) * frac)])
        walker = Walker(cut)
        got = [(m.channel_id, m.sequence, m.log_time, m.publish_time, m.data)
               for b in walker if isinstance(b, mcap.Batch) for m in b.messages()]
        assert not walker.complete and 'ends' in walker.error
        assert 0.5 * frac * len(want) < len(got) < len(want)
        assert got == want[:len(got)]  # a prefix: nothing invented, nothing reordered


def test_corrupt_chunk_is_skipped_and_the_rest_read(tmp_path):
    path = _write(tmp_path / 'f.mcap', chunking=True, compression=CompressionType.NONE,
                  chunk_size=4096, index=True, repeat_channels=True, repeat_schemas=True,
                  use_statistics=True, use_summary_offsets=True, n=2000)
    want = foxglove_messages(path)
    raw = bytearray(path.read_bytes())
    pos, chunks = 8, []
    while raw[pos] != 0x0F:
        size = int.from_bytes(raw[pos + 1:pos + 9], 'little')
        if raw[pos] == 0x06:
            chunks.append((pos, size))
        pos += 9 + size
    at, size = chunks[2]
    raw[at + 9 + size - 5] ^= 0xFF  # a byte of the last record's data: only the CRC sees it
    path.write_bytes(bytes(raw))
    walker = Walker(path)
    got = [tuple(m) for b in walker if isinstance(b, mcap.Batch) for m in b.messages()]
    assert not walker.complete and walker.skipped == [f'chunk at byte {at}: CRC mismatch '
                                                      '(corrupt)']
    assert len(want) - 100 < len(got) < len(want)
    assert set(got) < set(want)


def test_not_mcap_and_empty(tmp_path):
    p = tmp_path / 'x.mcap'
    p.write_bytes(b'hello world, not mcap')
    w = Walker(p)
    assert list(w) == [] and 'bad magic' in w.error and not w.complete
    p.write_bytes(b'')
    w = Walker(p)
    assert list(w) == [] and 'shorter than the MCAP magic' in w.error


def test_message_indexes_are_used_only_when_they_account_for_every_byte(tmp_path,
                                                                        monkeypatch):
    """Chunks are read through their MessageIndex records, checked to tile the chunk."""
    path = _write(tmp_path / 'f.mcap', chunking=True, compression=CompressionType.ZSTD,
                  chunk_size=4096, index=True, repeat_channels=True, repeat_schemas=True,
                  use_statistics=True, use_summary_offsets=True, n=3000)
    want = foxglove_messages(path)
    used = []
    real = mcap._indexed
    monkeypatch.setattr(mcap, '_indexed', lambda *a: used.append(real(*a)) or used[-1])
    assert [tuple(m) for m in iter_messages(path)] == want
    assert sum(u is not None for u in used) > 0.8 * len(used) > 10  # the index path
    raw = bytearray(path.read_bytes())
    pos, found, after_chunk = 8, [], False
    while raw[pos] != 0x0F:  # the first MessageIndex of two entries or more after each chunk
        size = int.from_bytes(raw[pos + 1:pos + 9], 'little')
        after_chunk = raw[pos] == 0x06 or (after_chunk and raw[pos] == 0x07)
        if (after_chunk and raw[pos] == 0x07
                and int.from_bytes(raw[pos + 11:pos + 15], 'little') >= 32):
            found.append(pos)
            after_chunk = False
        pos += 9 + size
    for k, at in enumerate(found[:6]):  # a wrong offset, or one message listed twice
        first = at + 9 + 6 + 8  # record body: u16 channel, u32 length, (u64 time, u64 offset)
        if k % 2:
            raw[first:first + 8] = (int.from_bytes(raw[first:first + 8], 'little') + 9
                                    ).to_bytes(8, 'little')
        else:
            raw[first:first + 8] = raw[first + 16:first + 24]
    bad = tmp_path / 'lying.mcap'
    bad.write_bytes(bytes(raw))
    used.clear()
    assert [tuple(m) for m in iter_messages(bad)] == want  # the records were walked instead
    assert sum(u is None for u in used) >= 6
