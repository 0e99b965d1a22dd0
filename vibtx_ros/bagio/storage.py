# SPDX-License-Identifier: Apache-2.0
"""
A bag's storage files read in file order: connections and blocks of messages.

A bag is a folder with ``metadata.yaml`` and its storage files (``.mcap`` or
``.db3``, several for a split bag, ``.zstd``-compressed files for rosbag2's
old file compression), a folder with storage files but no ``metadata.yaml``
(how Foxglove's writer and many loggers deliver), or one bare ``.mcap`` /
``.db3`` file. The storage is read directly: MCAP with
:class:`vibtx_ros.bagio.mcap.Walker` (chunked or not, any chunk compression),
SQLite with :mod:`sqlite3` (truncated SQLite files scanned page by page,
:mod:`vibtx_ros.bagio.recover`). :class:`Bag` yields each file's
:class:`Connection` s and its messages a :class:`_Block` (or an MCAP
:class:`~vibtx_ros.bagio.mcap.Batch`) at a time, and lists in :attr:`Bag.problems`
why the bag is not complete: an MCAP file not read to its DataEnd/Footer or with a
chunk skipped, an SQLite file without its ``metadata`` row (written when rosbag2 closes
a bag) nor a ``metadata.yaml`` beside it.
"""

from __future__ import annotations

import sqlite3
import tempfile
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np
import zstandard

from vibtx_ros.bagio import mcap
from vibtx_ros.bagio.buffers import join
from vibtx_ros.bagio.metadata import qos_profiles, read_metadata, topics_of
from vibtx_ros.bagio.recover import scan_sqlite
from vibtx_ros.errors import BagError

__all__ = ['STORAGE_SUFFIXES', 'Bag', 'Connection']

BATCH = 16384  # SQLite rows fetched and decoded at once
STORAGE_SUFFIXES = ('.mcap', '.db3', '.mcap.zstd', '.db3.zstd')


@dataclass(frozen=True)
class Connection:
    """
    One topic of one storage file: a channel (MCAP) or a topics row (SQLite).

    Parameters
    ----------
    topic : str
        Topic name.
    msgtype : str
        Message type (``''`` if the file names none).
    qos : list of dict
        Offered QoS profiles (rosbag2 v9 form).
    encoding : str
        Encoding of ``definition`` (``'ros2msg'``, ``'ros2idl'``).
    definition : str
        Message definition stored in the bag (``''`` if none).
    type_hash : str
        ``type_description_hash`` (RIHS01) if stored.
    """

    topic: str
    msgtype: str
    qos: list = field(default_factory=list, compare=False)
    encoding: str = ''
    definition: str = ''
    type_hash: str = ''


class _Block(NamedTuple):
    """
    Messages of one file that lie in one buffer (see codec.decode_block).

    An MCAP file's blocks are :class:`vibtx_ros.bagio.mcap.Batch` es, which have these
    attributes too, and their ``runs`` when the messages lie in strided runs.
    """

    channel_ids: np.ndarray
    log_times: np.ndarray
    buf: np.ndarray
    starts: np.ndarray
    lens: np.ndarray
    runs: None = None


class _BrokenError(Exception):
    """An SQLite file broke under SQL: read the bag again, scanning its pages."""


def _unzstd(raw: bytes) -> bytes:
    try:
        return zstandard.ZstdDecompressor().decompress(raw)
    except zstandard.ZstdError:  # a frame without its content size
        return zstandard.ZstdDecompressor().decompressobj().decompress(raw)


class Bag:
    """
    A bag opened for reading: its storage files, metadata and what reading found.

    Parameters
    ----------
    path : str or pathlib.Path
        Bag folder, or one ``.mcap`` / ``.db3`` file.
    verify_crc : bool
        Check MCAP chunk CRCs (:class:`vibtx_ros.bagio.mcap.Walker`: on by default).

    Raises
    ------
    BagError
        The path does not exist or holds no storage file.

    Notes
    -----
    After iterating :meth:`events`, :attr:`problems` lists why the bag is not
    complete (empty when it is).
    """

    def __init__(self, path: str | Path, *, verify_crc: bool = True):
        self.path = path = Path(path)
        self.verify_crc = verify_crc
        if not path.exists():
            raise BagError(f'bag {str(path)!r} does not exist')
        self.problems: list[str] = []
        try:
            self.metadata = read_metadata(path)
        except BagError as exc:  # read the storage anyway; the bag is not whole
            self.metadata = None
            self.problems.append(str(exc))
        if path.is_file():
            self.files = [path]
        elif self.metadata is not None and self.metadata.get('relative_file_paths'):
            self.files = []
            for name in self.metadata['relative_file_paths']:
                file = path / str(name)
                if file.exists():
                    self.files.append(file)
                else:
                    self.problems.append(f'{file.name}, listed in metadata.yaml, is missing')
        else:
            self.files = sorted(p for p in path.iterdir()
                                if p.name.endswith(STORAGE_SUFFIXES) and p.is_file())
        if not self.files:
            raise BagError(f'{path}: no .mcap or .db3 storage file to read'
                           + (f' ({"; ".join(self.problems)})' if self.problems else ''))
        meta = self.metadata or {}
        mode = str(meta.get('compression_mode') or '').lower()
        self.message_compression = mode == 'message'
        self.listed = {(t.name, t.msgtype): t for t in topics_of(meta)}
        self.storage = 'sqlite3' if self.files[0].name.endswith(('.db3', '.db3.zstd')) \
            else 'mcap'

    def events(self, *, recover: bool = False) -> Iterator[tuple]:
        """
        Yield what the storage files hold, in file order.

        Parameters
        ----------
        recover : bool
            Read SQLite files page by page (after SQL failed on one).

        Yields
        ------
        tuple
            ``('connection', key, Connection)`` before the messages of that
            connection, and ``('block', file_index, _Block)``; ``key`` is
            ``(file_index, channel or topic id)``.

        Raises
        ------
        _BrokenError
            An SQLite file failed under SQL (only when not ``recover``).
        """
        for fi, file in enumerate(self.files):
            with _plain(file) as real:
                if real.suffix == '.mcap':
                    gen = self._mcap(fi, real)
                elif recover:
                    gen = self._scan(fi, real)
                else:
                    gen = self._sqlite(fi, real)
                for ev in gen:
                    if self.message_compression and ev[0] == 'block':
                        ev = ('block', fi, self._decompressed(ev[2]))
                    yield ev

    def _decompressed(self, b: _Block) -> _Block:
        raws = []
        for a, n in zip(b.starts.tolist(), b.lens.tolist(), strict=True):
            try:
                raws.append(_unzstd(b.buf[a:a + n].tobytes()))
            except zstandard.ZstdError:
                raws.append(b'')  # counted as undecodable
        buf, starts, lens = join(raws)
        return _Block(b.channel_ids, b.log_times, buf, starts, lens)

    def _connection(self, topic: str, msgtype: str, qos, encoding: str, definition: str,
                    type_hash: str) -> Connection:
        if not msgtype:  # a schemaless channel: metadata.yaml may name its type
            listed = [t for (name, _), t in self.listed.items() if name == topic]
            msgtype = listed[0].msgtype if len(listed) == 1 else ''
        info = self.listed.get((topic, msgtype))
        profiles = qos_profiles(qos) or (info.qos if info else [])
        return Connection(topic, msgtype, profiles, encoding, definition,
                          type_hash or (info.type_hash if info else ''))

    def _mcap(self, fi: int, file: Path) -> Iterator[tuple]:
        walker = mcap.Walker(file, verify_crc=self.verify_crc)
        schemas: dict[int, mcap.Schema] = {}
        seen: set[int] = set()
        for item in walker:
            if isinstance(item, mcap.Batch):
                yield 'block', fi, item  # its arrays are built when asked for (not runs)
            elif isinstance(item, mcap.Schema):
                schemas.setdefault(item.id, item)
            elif item.id not in seen:
                seen.add(item.id)
                sc = schemas.get(item.schema_id)
                yield 'connection', (fi, item.id), self._connection(
                    item.topic, sc.name if sc else '',
                    item.metadata.get('offered_qos_profiles', ''),
                    sc.encoding if sc else '',
                    sc.data.decode(errors='replace') if sc else '',
                    item.metadata.get('topic_type_hash', ''))
        if not walker.complete:
            why = walker.error or '; '.join(walker.skipped)
            self.problems.append(f'{file.name}: {why}')

    def _sqlite(self, fi: int, file: Path) -> Iterator[tuple]:
        try:
            con = sqlite3.connect(f'file:{file}?mode=ro', uri=True)
        except sqlite3.DatabaseError as exc:
            raise _BrokenError(f'{file.name}: {exc}') from exc
        try:
            tables = {r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE "
                                                "type = 'table'")}
            cols = {r[1] for r in con.execute('PRAGMA table_info(topics)')}
            qos = 'offered_qos_profiles' if 'offered_qos_profiles' in cols else "''"
            hsh = 'type_description_hash' if 'type_description_hash' in cols else "''"
            topics = con.execute(f'SELECT id, name, type, {qos}, {hsh} FROM topics').fetchall()
            defs = {}
            if 'message_definitions' in tables:
                defs = {t: (enc, text) for t, enc, text in con.execute(
                    'SELECT topic_type, encoding, encoded_message_definition '
                    'FROM message_definitions')}
            closed = self.metadata is not None or (
                'metadata' in tables
                and con.execute('SELECT COUNT(*) FROM metadata').fetchone()[0] > 0)
            for tid, name, typ, q, h in topics:
                enc, text = defs.get(typ, ('', ''))
                yield 'connection', (fi, tid), self._connection(name, typ, q, enc, text, h)
            cur = con.execute('SELECT topic_id, timestamp, data FROM messages ORDER BY id')
            while rows := cur.fetchmany(BATCH):
                yield 'block', fi, _rows_block(rows)
        except sqlite3.DatabaseError as exc:
            raise _BrokenError(f'{file.name}: {exc}') from exc
        finally:
            con.close()
        if not closed:
            self.problems.append(f'{file.name}: the recording was not closed (no metadata.yaml '
                                 'and no metadata row; `ros2 bag reindex` rebuilds it)')

    def _scan(self, fi: int, file: Path) -> Iterator[tuple]:
        scan = scan_sqlite(file)
        rows = scan.rows()
        first = next(rows, None)  # the scan fills scan.topics when the table is damaged
        for tid, name, typ, q in scan.topics:
            enc, text = scan.definitions.get(typ, ('', ''))
            yield 'connection', (fi, tid), self._connection(name, typ, q, enc, text, '')
        batch = [first] if first is not None else []
        for row in rows:
            batch.append(row)
            if len(batch) >= BATCH:
                yield 'block', fi, _rows_block(batch)
                batch = []
        if batch:
            yield 'block', fi, _rows_block(batch)
        self.problems.append(f'{file.name}: {scan.error or "damaged database"} '
                             '(rows recovered page by page)')


def _rows_block(rows: Sequence[tuple]) -> _Block:
    buf, starts, lens = join([r[2] for r in rows])
    return _Block(np.fromiter((r[0] for r in rows), dtype=np.int64, count=len(rows)),
                  np.fromiter((r[1] for r in rows), dtype=np.int64, count=len(rows)),
                  buf, starts, lens)


@contextmanager
def _plain(file: Path):
    """Yield the storage file itself, or a temporary uncompressed copy of a ``.zstd`` one."""
    if file.suffix != '.zstd':
        yield file
        return
    with tempfile.TemporaryDirectory(prefix='vibtx_bag_') as tmp:
        out = Path(tmp) / file.stem
        with file.open('rb') as src, out.open('wb') as dst:
            zstandard.ZstdDecompressor().copy_stream(src, dst)
        yield out
