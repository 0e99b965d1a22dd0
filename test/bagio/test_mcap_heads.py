# SPDX-License-Identifier: Apache-2.0
"""
vibtx_ros.bagio.mcap: the indexed chunks' fast path reads each message's head from its record.

The MessageIndex records after a chunk give each channel's message offsets; the walker uses
them to find the records (checked to tile the chunk) and reads every record's channel id,
log time and length from the record itself, so an index that lies about those is harmless.
The truth is Foxglove's ``StreamReader``, which walks the records and ignores the indexes.
"""

import numpy as np
from mcap.writer import CompressionType, IndexType, Writer

from helpers.mcap_truth import foxglove_messages
from vibtx_ros.bagio import mcap
from vibtx_ros.bagio.mcap import Batch, Walker, iter_messages


def _write(path, n=2000):
    """Two channels, round robin like a recorder, payloads of 0-20 bytes, small zstd chunks."""
    rng = np.random.default_rng(3)
    with path.open('wb') as fh:
        w = Writer(fh, chunk_size=2048, compression=CompressionType.ZSTD,
                   index_types=IndexType.ALL)
        w.start('ros2', 'test')
        sid = w.register_schema('std_msgs/msg/Float64', 'ros2msg', b'float64 data\n')
        chans = [w.register_channel('/a', 'cdr', sid), w.register_channel('/b', 'cdr', sid)]
        for i in range(n):
            log = 10**18 + 1000 * i + int(rng.integers(0, 1000))
            w.add_message(chans[i % 2], log, rng.bytes(int(rng.integers(0, 21))), log,
                          sequence=i)
        w.finish()
    return path


def _top_level(raw):
    """Yield ``(opcode, body start)`` of each record of the data section."""
    pos = 8
    while raw[pos] != 0x0F:  # DataEnd
        yield raw[pos], pos + 9
        pos += 9 + int.from_bytes(raw[pos + 1:pos + 9], 'little')


def _lie(raw: bytearray) -> int:
    """Swap the channel ids of every MessageIndex record and zero its log times; count them."""
    n = 0
    for op, body in list(_top_level(raw)):
        if op == 0x07:
            cid = int.from_bytes(raw[body:body + 2], 'little')
            raw[body:body + 2] = (3 - cid).to_bytes(2, 'little')  # 1 <-> 2
            k = int.from_bytes(raw[body + 2:body + 6], 'little') // 16
            for e in range(k):  # (u64 log_time, u64 offset) pairs
                raw[body + 6 + 16 * e:body + 14 + 16 * e] = bytes(8)
            n += 1
    return n


def test_heads_come_from_the_records_not_from_an_index_that_lies(tmp_path, monkeypatch):
    path = _write(tmp_path / 'f.mcap')
    want = foxglove_messages(path)
    assert len(want) == 2000 and {w[0] for w in want} == {1, 2}
    walker = Walker(path)
    batches = [b for b in walker if isinstance(b, Batch)]
    assert walker.complete and not walker.skipped
    raw = bytearray(path.read_bytes())
    n_chunks = sum(op == 0x06 for op, _ in _top_level(raw))
    assert len(batches) < n_chunks / 4  # small messages too take the grouped index path
    got = [m for b in batches for m in b.messages()]
    assert [tuple(m) for m in got] == want
    for b in batches:  # the arrays the decoder uses, against the records
        assert b.data_starts.dtype == b.channel_ids.dtype == b.log_times.dtype == np.int64
    assert _lie(raw) > 20
    bad = tmp_path / 'lying.mcap'
    bad.write_bytes(bytes(raw))
    used = []
    real = mcap._indexed
    monkeypatch.setattr(mcap, '_indexed', lambda *a: used.append(real(*a)) or used[-1])
    assert [tuple(m) for m in iter_messages(bad)] == want  # ids and times of the records
    assert len(used) > 20 and all(u is not None for u in used)  # the offsets were still used
