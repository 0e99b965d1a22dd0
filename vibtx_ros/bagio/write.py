# SPDX-License-Identifier: Apache-2.0
"""
Writing rosbag2 bags other tools keep: MCAP (Foxglove's ``mcap`` writer) or SQLite.

:class:`BagWriter` writes one storage file and ``metadata.yaml``
(:func:`vibtx_ros.bagio.metadata.write_metadata`, every key rosbag2's parser
requires). MCAP files are written by Foxglove's ``mcap`` library with the
``ros2`` profile: chunks compressed with zstd by default (``lz4`` or none on
request), chunk CRCs, message and chunk indexes, statistics and summary
offsets; each channel carries its topic's offered QoS profiles
(``offered_qos_profiles``) and type hash, each schema the message definition
(``ros2msg`` or ``ros2idl``). SQLite files follow rosbag2's schema 4
(``topics`` with QoS and type hashes, ``message_definitions``, ``messages``
indexed by time, the ``metadata`` row written on close); their compression
is per message (zstd), as rosbag2's.

:func:`write_topics` writes :class:`~vibtx_ros.bagio.series.StampedSeries`
of header + float64 types as real messages
(:class:`vibtx_ros.bagio.codec.Template`).
"""

from __future__ import annotations

import shutil
import sqlite3
import struct
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np
import yaml
import zstandard
from rosbags.typesys import Stores, get_typestore

from vibtx_ros.bagio.codec import Template, split_stamps
from vibtx_ros.bagio.metadata import FileInfo, TopicInfo, qos_yaml, write_metadata
from vibtx_ros.bagio.series import StampedSeries
from vibtx_ros.errors import BagError

__all__ = ['COMPRESSIONS', 'STORAGES', 'BagWriter', 'write_topics']

STORAGES = ('mcap', 'sqlite3')
COMPRESSIONS = ('none', 'lz4', 'zstd')
_SQLITE_SCHEMA = """
CREATE TABLE schema(schema_version INTEGER PRIMARY KEY, ros_distro TEXT NOT NULL);
CREATE TABLE metadata(id INTEGER PRIMARY KEY, metadata_version INTEGER NOT NULL,
                      metadata TEXT NOT NULL);
CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL,
                    serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL,
                    type_description_hash TEXT NOT NULL);
CREATE TABLE message_definitions(id INTEGER PRIMARY KEY, topic_type TEXT NOT NULL,
                                 encoding TEXT NOT NULL,
                                 encoded_message_definition TEXT NOT NULL,
                                 type_description_hash TEXT NOT NULL);
CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL,
                      timestamp INTEGER NOT NULL, data BLOB NOT NULL);
CREATE INDEX timestamp_idx ON messages (timestamp ASC);
"""


def _check_options(storage: str, compression: str | None) -> str:
    if storage not in STORAGES:
        raise BagError(f'storage {storage!r} is not one of {list(STORAGES)}')
    if compression is None:
        return 'zstd' if storage == 'mcap' else 'none'
    if compression not in COMPRESSIONS:
        raise BagError(f'compression {compression!r} is not one of {list(COMPRESSIONS)}')
    if storage == 'sqlite3' and compression == 'lz4':
        raise BagError('sqlite3 bags compress per message with zstd only (rosbag2 has no lz4 '
                       'message compressor); use --compression zstd or none, or mcap')
    return compression


_MCAP_MESSAGE = struct.Struct('<BQHIQQ')  # opcode, record length, channel, sequence, times
_MCAP_INDEX_HEAD = struct.Struct('<BQHI')  # opcode, record length, channel, entries' length
_BATCH = 8192  # messages :func:`write_topics` serializes and writes per call


class _McapMessages:
    """
    Append Message records to the open chunk of a Foxglove ``mcap`` Writer, fast.

    The bytes, statistics, message indexes and chunk boundaries are those of
    ``Writer.add_message`` (one record packed with one ``struct`` call instead of a
    Message object and six writes); :meth:`attach` gives None when the installed
    ``mcap`` keeps its state differently, and the writer's own method is used.
    """

    def __init__(self, writer, stats, chunk, index_type, finalize, chunk_size: int):
        self._stats, self._chunk, self._index = stats, chunk, index_type
        self._finalize, self._size = finalize, chunk_size
        self._writer = writer

    @classmethod
    def attach(cls, writer) -> _McapMessages | None:
        from mcap import records as _records  # noqa: PLC0415 -- start-up: mcap

        try:
            stats = writer._Writer__statistics
            chunk = writer._Writer__chunk_builder
            finalize = writer._Writer__finalize_chunk
            size = int(writer._Writer__chunk_size)
            chunk.record_writer._buffer.write  # noqa: B018
            chunk.message_indices, chunk.num_messages  # noqa: B018
            stats.channel_message_counts, stats.message_count  # noqa: B018
        except (AttributeError, TypeError, ValueError):
            return None
        if chunk is None or not hasattr(_records, 'MessageIndex'):
            return None
        return cls(writer, stats, chunk, _fast_index_type(_records.MessageIndex), finalize,
                   size)

    def add(self, channel_id: int, t: int, data: bytes, sequence: int) -> None:
        """Write one message, ``log_time = publish_time = t``."""
        st = self._stats
        if st.message_count == 0 or t < st.message_start_time:
            st.message_start_time = t
        if t > st.message_end_time:
            st.message_end_time = t
        st.channel_message_counts[channel_id] += 1
        st.message_count += 1
        ch = self._chunk
        if ch.num_messages == 0 or t < ch.message_start_time:
            ch.message_start_time = t
        if t > ch.message_end_time:
            ch.message_end_time = t
        buf = ch.record_writer._buffer
        index = ch.message_indices.get(channel_id)
        if not index:
            index = ch.message_indices[channel_id] = self._index(channel_id=channel_id,
                                                                 records=[])
        at = buf.tell()
        index.records.append((t, at))
        ch.num_messages += 1
        # the record in one write: its header (22 bytes of fields) and the data
        buf.write(_MCAP_MESSAGE.pack(0x05, 22 + len(data), channel_id, sequence, t, t) + data)
        if at + 31 + len(data) > self._size:   # buf.tell(): the 9-byte opcode and length
            self._finalize()

    def add_many(self, channel_ids, times, datas, sequences) -> None:
        """
        Write messages in order: :meth:`add` of each, the same bytes and state.

        The counters and time ranges of the statistics and of the open chunk are kept in
        locals and stored before each chunk is closed and at the end.
        """
        st, ch = self._stats, self._chunk
        counts, index_type, size = st.channel_message_counts, self._index, self._size
        pack = _MCAP_MESSAGE.pack
        s_n, s_lo, s_hi = st.message_count, st.message_start_time, st.message_end_time
        c_n, c_lo, c_hi = ch.num_messages, ch.message_start_time, ch.message_end_time
        buf, indices = ch.record_writer._buffer, ch.message_indices
        at = buf.tell()
        for cid, t, data, seq in zip(channel_ids, times, datas, sequences, strict=True):
            if s_n == 0 or t < s_lo:
                s_lo = t
            if t > s_hi:
                s_hi = t
            counts[cid] += 1
            s_n += 1
            if c_n == 0 or t < c_lo:
                c_lo = t
            if t > c_hi:
                c_hi = t
            index = indices.get(cid)
            if not index:
                index = indices[cid] = index_type(channel_id=cid, records=[])
            index.records.append((t, at))
            c_n += 1
            buf.write(pack(0x05, 22 + len(data), cid, seq, t, t) + data)
            at += 31 + len(data)
            if at > size:
                st.message_count, st.message_start_time, st.message_end_time = s_n, s_lo, s_hi
                ch.num_messages, ch.message_start_time, ch.message_end_time = c_n, c_lo, c_hi
                self._finalize()
                c_n, c_lo, c_hi = ch.num_messages, ch.message_start_time, ch.message_end_time
                buf, indices = ch.record_writer._buffer, ch.message_indices
                at = buf.tell()
        st.message_count, st.message_start_time, st.message_end_time = s_n, s_lo, s_hi
        ch.num_messages, ch.message_start_time, ch.message_end_time = c_n, c_lo, c_hi


def _fast_index_type(base):
    """
    Return a subclass of ``mcap``'s MessageIndex record that writes its entries at once.

    ``MessageIndex.write`` packs each (time, offset) pair with two calls (a chunk's index
    of a few thousand messages: most of the time of closing the chunk); this one packs
    all of them with one ``struct`` call into the same bytes: opcode, record length,
    channel id, the entries' byte length, then the little-endian u64 pairs.
    """
    def write(self, stream) -> None:
        n = len(self.records)
        stream.write(_MCAP_INDEX_HEAD.pack(0x07, 6 + 16 * n, self.channel_id, 16 * n))
        stream.write(struct.pack(f'<{2 * n}Q', *[v for pair in self.records for v in pair]))

    return type('FastMessageIndex', (base,), {'write': write, '__module__': __name__})


class BagWriter:
    """
    Write a new rosbag2 bag folder.

    Parameters
    ----------
    path : str or pathlib.Path
        New bag folder (must not exist).
    storage : {'mcap', 'sqlite3'}
        Storage plugin.
    compression : {None, 'none', 'lz4', 'zstd'}
        MCAP: chunk compression; SQLite: ``'zstd'`` compresses each message.
        None: zstd chunks for MCAP, none for SQLite.
    custom_data : mapping of str to str, optional
        ``custom_data`` of ``metadata.yaml`` (provenance).
    chunk_size : int
        Uncompressed MCAP chunk size, bytes.

    Raises
    ------
    BagError
        Bad options, or a path that exists.

    Notes
    -----
    Use as a context manager: on leaving, the bag is closed (storage and
    ``metadata.yaml`` written); if the block raised, the folder it created is
    removed.
    """

    def __init__(self, path: str | Path, *, storage: str = 'mcap',
                 compression: str | None = None,
                 custom_data: Mapping[str, str] | None = None, chunk_size: int = 1 << 20):
        self.path = Path(path)
        self.storage = storage
        self.compression = _check_options(storage, compression)
        for key, value in (custom_data or {}).items():
            if not isinstance(value, str):
                raise BagError(f'custom_data[{key!r}] must be a str, got {type(value).__name__}')
        self.custom_data = dict(custom_data or {})
        if self.path.exists():
            raise BagError(f'{self.path} exists; a bag is written to a new folder')
        self.path.mkdir(parents=True)
        suffix = 'mcap' if storage == 'mcap' else 'db3'
        self.file = self.path / f'{self.path.name}_0.{suffix}'
        self._topics: list[list] = []  # [topic, msgtype, qos, hash, count]
        self._types: dict[str, int] = {}
        self._lo, self._hi = None, None
        self._zstd = zstandard.ZstdCompressor() if (
            storage == 'sqlite3' and self.compression == 'zstd') else None
        if storage == 'mcap':
            from mcap.writer import CompressionType, Writer  # noqa: PLC0415 -- start-up: mcap

            self._fh = self.file.open('wb')
            kind = {'none': CompressionType.NONE, 'lz4': CompressionType.LZ4,
                    'zstd': CompressionType.ZSTD}[self.compression]
            self._mcap = Writer(self._fh, chunk_size=chunk_size, compression=kind)
            self._mcap.start(profile='ros2', library='vibtx_ros')
            self._fast = _McapMessages.attach(self._mcap)
        else:
            self._db = sqlite3.connect(self.file)
            self._db.executescript(_SQLITE_SCHEMA)
            self._db.execute('INSERT INTO schema VALUES (4, ?)', ('jazzy',))

    def add_connection(self, topic: str, msgtype: str, *, typestore=None,
                       qos: Sequence[dict] = (), definition: tuple[str, str] | None = None,
                       type_hash: str = '') -> int:
        """
        Declare a topic; return its connection id for :meth:`write`.

        Parameters
        ----------
        topic : str
            Topic name (a relative name is written under ``/``).
        msgtype : str
            Message type.
        typestore : rosbags.typesys.store.Typestore, optional
            Gives the definition and hash when ``definition`` is not given.
        qos : sequence of dict
            Offered QoS profiles (rosbag2 v9 form, :mod:`vibtx_ros.bagio.metadata`).
        definition : tuple of str, optional
            ``(encoding, text)`` of the message definition, as stored in an
            input bag (``'ros2msg'`` or ``'ros2idl'``).
        type_hash : str
            RIHS01 type hash, if known.

        Returns
        -------
        int
            The connection id.
        """
        name = topic if topic.startswith('/') else '/' + topic
        if definition is None or not definition[1]:
            if typestore is None:
                raise BagError(f'{name}: no definition of {msgtype!r} to store; pass a '
                               'typestore or the definition')
            text, _ = typestore.generate_msgdef(msgtype, ros_version=2)
            encoding = 'ros2idl' if text.startswith('=' * 80 + '\nIDL: ') else 'ros2msg'
            definition = (encoding, text)
            type_hash = type_hash or typestore.hash_rihs01(msgtype)
        encoding, text = definition
        profiles = qos_yaml(qos)
        if self.storage == 'mcap':
            if msgtype not in self._types:
                self._types[msgtype] = self._mcap.register_schema(msgtype, encoding,
                                                                  text.encode())
            meta = {'offered_qos_profiles': profiles}
            if type_hash:
                meta['topic_type_hash'] = type_hash
            cid = self._mcap.register_channel(name, 'cdr', self._types[msgtype], meta)
        else:
            cid = len(self._topics) + 1
            self._db.execute('INSERT INTO topics VALUES (?, ?, ?, ?, ?, ?)',
                             (cid, name, msgtype, 'cdr', profiles, type_hash))
            if msgtype not in self._types:
                self._types[msgtype] = cid
                self._db.execute('INSERT INTO message_definitions (topic_type, encoding, '
                                 'encoded_message_definition, type_description_hash) '
                                 'VALUES (?, ?, ?, ?)', (msgtype, encoding, text, type_hash))
        self._topics.append([name, msgtype, list(qos), type_hash, 0, cid])
        return len(self._topics) - 1

    def write(self, connection: int, log_time_ns: int, data: bytes) -> None:
        """
        Write one message.

        Parameters
        ----------
        connection : int
            From :meth:`add_connection`.
        log_time_ns : int
            Receive time, ns (also the MCAP publish time).
        data : bytes
            Serialized (CDR) message.
        """
        entry = self._topics[connection]
        entry[4] += 1
        t = int(log_time_ns)
        self._lo = t if self._lo is None or t < self._lo else self._lo
        self._hi = t if self._hi is None or t > self._hi else self._hi
        if self.storage == 'mcap':
            if self._fast is not None:
                self._fast.add(entry[5], t, data, entry[4] - 1)
            else:
                self._mcap.add_message(entry[5], t, data, t, sequence=entry[4] - 1)
        else:
            blob = self._zstd.compress(data) if self._zstd is not None else data
            self._db.execute('INSERT INTO messages (topic_id, timestamp, data) VALUES (?, ?, ?)',
                             (entry[5], t, blob))

    def write_many(self, connections: Sequence[int], log_times_ns: Sequence[int],
                   datas: Sequence[bytes]) -> None:
        """
        Write messages in this order: :meth:`write` of each, in one call (the same bag).

        Parameters
        ----------
        connections : sequence of int
            From :meth:`add_connection`, one per message.
        log_times_ns : sequence of int
            Receive times, ns.
        datas : sequence of bytes
            Serialized (CDR) messages.
        """
        if self.storage != 'mcap' or self._fast is None:
            for conn, t, data in zip(connections, log_times_ns, datas, strict=True):
                self.write(conn, t, data)
            return
        times = [int(t) for t in log_times_ns]
        if len(times) != len(connections) or len(datas) != len(connections):
            raise BagError(f'write_many: {len(connections)} connections, {len(times)} times '
                           f'and {len(datas)} messages')
        if not times:
            return
        topics, cids, seqs = self._topics, [], []
        for conn in connections:
            entry = topics[conn]
            seqs.append(entry[4])
            entry[4] += 1
            cids.append(entry[5])
        lo, hi = min(times), max(times)
        self._lo = lo if self._lo is None or lo < self._lo else self._lo
        self._hi = hi if self._hi is None or hi > self._hi else self._hi
        self._fast.add_many(cids, times, datas, seqs)

    def close(self) -> Path:
        """Finish the storage file and write ``metadata.yaml``; return the bag folder."""
        lo = self._lo or 0
        count = sum(t[4] for t in self._topics)
        topics = [TopicInfo(n, typ, k, q, h) for n, typ, q, h, k, _ in self._topics]
        info = FileInfo(self.file.name, lo, (self._hi or lo) - lo, count)
        mode, fmt = ('message', 'zstd') if self._zstd is not None else ('', '')
        if self.storage == 'mcap':
            self._mcap.finish()
            self._fh.close()
        else:
            self._db.execute('INSERT INTO metadata (metadata_version, metadata) VALUES (?, ?)',
                             (9, yaml.safe_dump({'storage_identifier': 'sqlite3',
                                                 'message_count': count})))
            self._db.commit()
            self._db.close()
        write_metadata(self.path, storage=self.storage, files=[info], topics=topics,
                       compression_mode=mode, compression_format=fmt,
                       custom_data=self.custom_data)
        return self.path

    def abort(self) -> None:
        """Close the files and remove the folder this writer created."""
        try:
            if self.storage == 'mcap':
                self._fh.close()
            else:
                self._db.close()
        finally:
            shutil.rmtree(self.path, ignore_errors=True)

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


def write_topics(path: str | Path, series: Iterable[StampedSeries] | Mapping[str, StampedSeries],
                 *, storage: str = 'mcap', compression: str | None = None, typestore=None,
                 frame_id: str = '', custom_data: Mapping[str, str] | None = None,
                 qos: Mapping[str, Sequence[dict]] | None = None) -> Path:
    """
    Write stamped series as a rosbag2 bag of real ROS messages.

    Parameters
    ----------
    path : str or pathlib.Path
        New bag directory (must not exist).
    series : iterable or mapping of StampedSeries
        One per topic (a mapping's keys name the topics), each of a header +
        float64 type; the stamps are also the receive times unless the series
        has its own. Fields not given are zero (quaternions: identity); for a
        ``sensor_msgs/msg/Imu`` a vector without any given field gets
        ``covariance[0] = -1`` ("no estimate", REP 145), the others an
        all-zero ("unknown") covariance (:class:`~vibtx_ros.bagio.codec.Template`).
    storage : {'mcap', 'sqlite3'}
        Storage plugin.
    compression : {None, 'none', 'lz4', 'zstd'}
        As :class:`BagWriter` (None: zstd chunks for MCAP, none for SQLite).
    typestore : rosbags.typesys.store.Typestore, optional
        Message definitions; ``get_typestore(Stores.ROS2_JAZZY)`` by default.
    frame_id : str
        ``header.frame_id`` for series that give none.
    custom_data : mapping of str to str, optional
        Stored in ``metadata.yaml`` (``custom_data``), e.g. how the bag was made.
    qos : mapping of str to list of dict, optional
        Offered QoS profiles per topic.

    Returns
    -------
    pathlib.Path
        The bag directory.

    Raises
    ------
    BagError
        Bad arguments, an unsupported message type or field, mismatched
        shapes, or a path that exists.
    """
    pairs = list(series.items()) if isinstance(series, Mapping) else [
        (getattr(s, 'topic', ''), s) for s in series]
    items = []
    for topic, s in pairs:
        if not isinstance(s, StampedSeries):
            raise BagError(f'write_topics takes StampedSeries, got {type(s).__name__} for '
                           f'{topic!r}')
        if s.topic and s.topic.lstrip('/') != topic.lstrip('/'):
            raise BagError(f'series of topic {s.topic!r} given as {topic!r}')
        if not topic:
            raise BagError('a series without a topic name')
        items.append(replace(s, topic=topic) if s.topic != topic else s)
    compression = _check_options(storage, compression)
    if Path(path).exists():
        raise BagError(f'{path} exists; a bag is written to a new folder')
    if typestore is None:
        typestore = get_typestore(Stores.ROS2_JAZZY)
    topics = []
    for s in items:
        template = Template(typestore, s.msg_type, s.fields, s.frame_id or frame_id)
        rows = template.rows(s.stamps, s.values)
        sec, nsec = split_stamps(s.receive_times, f'topic {s.topic!r} receive times')
        topics.append((s, rows, sec * 1_000_000_000 + nsec))
    times = np.concatenate([t[2] for t in topics]) if topics else np.zeros(0, np.int64)
    which = np.concatenate([np.full(len(t[0]), k) for k, t in enumerate(topics)]
                           ) if topics else np.zeros(0, int)
    row = np.concatenate([np.arange(len(t[0])) for t in topics]) if topics else np.zeros(0, int)
    order = np.lexsort((row, which, times))
    qos = qos or {}
    with BagWriter(path, storage=storage, compression=compression,
                   custom_data=custom_data) as writer:
        conns = [writer.add_connection(s.topic, s.msg_type, typestore=typestore,
                                       qos=qos.get(s.topic, qos.get(s.topic.lstrip('/'), ())))
                 for s, _, _ in topics]
        rows_of = [t[1] for t in topics]
        ks, rs, ts = which[order].tolist(), row[order].tolist(), times[order].tolist()
        for a in range(0, len(ks), _BATCH):   # in batches: never the whole bag serialized
            kb = ks[a:a + _BATCH]
            writer.write_many([conns[k] for k in kb], ts[a:a + _BATCH],
                              [rows_of[k][i].tobytes() for k, i in zip(kb, rs[a:a + _BATCH],
                                                                        strict=True)])
    return Path(path)

