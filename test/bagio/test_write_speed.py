# SPDX-License-Identifier: Apache-2.0
"""
The MCAP writer's fast message path writes the bytes of Foxglove's ``Writer.add_message``.

Truth: the same messages written through the ``mcap`` library's own ``add_message``
(the fast path switched off); the files must be equal byte for byte, and the library's
reader must give the messages back.
"""

import numpy as np
from mcap.reader import make_reader

from vibtx_ros.bagio import BagWriter


def _write(path, fast: bool, chunk_size: int, many: int = 0) -> bytes:
    """Write 3000 messages by ``write``, or by ``write_many`` in calls of ``many``."""
    rng = np.random.default_rng(7)
    with BagWriter(path, chunk_size=chunk_size) as w:
        assert w._fast is not None  # the installed mcap keeps the state the path needs
        if not fast:
            w._fast = None
        ids = [w.add_connection(f'/t{k}', 'std_msgs/msg/String', definition=(
            'ros2msg', 'string data'), type_hash='') for k in range(3)]
        t = 1_700_000_000_000_000_000
        msgs = []
        for i in range(3000):
            t += int(rng.integers(-1000, 5_000_000))  # a few out of order
            msgs.append((ids[i % 3 if i % 7 else 0], t, rng.bytes(int(rng.integers(0, 300)))))
        if many:
            for a in range(0, len(msgs), many):
                w.write_many(*zip(*msgs[a:a + many], strict=True))
        else:
            for conn, ns, data in msgs:
                w.write(conn, ns, data)
    [f] = path.glob('*.mcap')
    return f.read_bytes()


def test_fast_path_is_byte_identical(tmp_path):
    for chunk_size in (4096, 1 << 20):
        fast = _write(tmp_path / f'fast{chunk_size}', True, chunk_size)
        slow = _write(tmp_path / f'slow{chunk_size}', False, chunk_size)
        assert fast == slow, chunk_size
        for many in (1, 333, 3000):   # write_many: the same bytes, however the calls split
            assert _write(tmp_path / f'many{chunk_size}_{many}', True, chunk_size,
                          many) == slow, (chunk_size, many)
    [f] = (tmp_path / 'fast4096').glob('*.mcap')
    with f.open('rb') as fh:
        reader = make_reader(fh)
        stats = reader.get_summary().statistics
        n = sum(1 for _ in reader.iter_messages())
    assert n == stats.message_count == 3000 and stats.chunk_count > 10
