# SPDX-License-Identifier: Apache-2.0
"""
Recovery of damaged recordings: the rows of a truncated or corrupt SQLite bag.

A recording that was killed or whose file was cut keeps every complete row
before the break, but SQL may not reach them: interior b-tree pages can lie
past the cut. :class:`SqlitePages` reads every table-leaf page itself (SQLite
file format, https://sqlite.org/fileformat2.html); :func:`scan_sqlite` takes
the topic and definition tables by SQL when they still open, else from those
pages, and yields the ``messages`` rows. Damaged MCAP files need nothing of
their own: :class:`vibtx_ros.bagio.mcap.Walker` reads them up to the break
and skips corrupt chunks, for every compression it reads.
"""

from __future__ import annotations

import mmap
import sqlite3
import struct
from collections.abc import Iterator
from pathlib import Path

__all__ = ['SqlitePages', 'SqliteScan', 'scan_sqlite']


class SqliteScan:
    """
    What a damaged SQLite bag still holds.

    Attributes
    ----------
    topics : list of tuple
        ``(id, name, type, offered_qos_profiles)`` rows of the topics table.
    definitions : dict of str to tuple
        ``type -> (encoding, text)`` from ``message_definitions``.
    error : str
        Where the file broke (``''`` if the pages are intact).
    """

    def __init__(self, file: Path):
        self.file = file
        self.topics: list[tuple] = []
        self.definitions: dict[str, tuple[str, str]] = {}
        self.error = ''

    def rows(self) -> Iterator[tuple[int, int, bytes]]:
        """Yield ``(topic_id, timestamp ns, data)`` of every intact ``messages`` row."""
        size = self.file.stat().st_size
        if size < 512:
            self.error = f'sqlite3 file of {size} bytes has no pages'
            return
        with self.file.open('rb') as fh, \
                mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as data:
            pages = SqlitePages(data)
            if not self.topics:  # the topics table itself is damaged: find its rows
                self.topics = [(rowid, rec[1], rec[2], rec[4] if len(rec) > 4 else '')
                               for rowid, rec in pages.records()
                               if len(rec) in (5, 6) and rec[0] is None
                               and all(isinstance(v, str) for v in rec[1:4])
                               and rec[3] == 'cdr']
            for _, rec in pages.records():
                # messages(id INTEGER PRIMARY KEY, topic_id, timestamp, data BLOB)
                if (len(rec) == 4 and rec[0] is None and type(rec[1]) is int
                        and type(rec[2]) is int and type(rec[3]) is bytes):
                    yield rec[1], rec[2], rec[3]
            self.error = pages.error


def scan_sqlite(file: Path) -> SqliteScan:
    """
    Open a damaged SQLite bag for :meth:`SqliteScan.rows`.

    Parameters
    ----------
    file : pathlib.Path
        The ``.db3`` file.

    Returns
    -------
    SqliteScan
        Its topics and definitions (by SQL where the schema still opens).
    """
    scan = SqliteScan(file)
    try:
        con = sqlite3.connect(f'file:{file}?mode=ro', uri=True)
        try:
            con.execute('PRAGMA writable_schema=ON')  # tolerate a damaged schema
            scan.topics = con.execute('SELECT id, name, type, offered_qos_profiles '
                                      'FROM topics').fetchall()
            try:
                defs = con.execute('SELECT topic_type, encoding, encoded_message_definition'
                                   ' FROM message_definitions').fetchall()
            except sqlite3.DatabaseError:
                defs = []  # rosbag2 v8 and older store no definitions
            scan.definitions = {t: (enc, text) for t, enc, text in defs}
        finally:
            con.close()
    except sqlite3.DatabaseError:
        pass
    return scan


class SqlitePages:
    """
    Read the rows of every table-leaf page of an SQLite file, without its b-tree.

    Interior pages of a truncated database may lie past the cut, so SQL cannot
    reach leaves that are still intact; the pages themselves are enough (SQLite
    file format, https://sqlite.org/fileformat2.html). Freelist pages are skipped.
    """

    def __init__(self, data):
        self.data = data
        (ps,) = struct.unpack_from('>H', data, 16)
        self.page_size = 65536 if ps == 1 else ps
        self.usable = self.page_size - data[20]
        self.n_pages = len(data) // self.page_size
        self.error = '' if len(data) % self.page_size == 0 else \
            f'file ends inside page {self.n_pages + 1}'
        header_pages = struct.unpack_from('>I', data, 28)[0]
        if header_pages > self.n_pages:
            self.error = (f'file holds {self.n_pages} of its {header_pages} pages '
                          f'(truncated)')
        self.free = self._freelist()

    def _freelist(self) -> set[int]:
        free: set[int] = set()
        trunk = struct.unpack_from('>I', self.data, 32)[0]
        while 0 < trunk <= self.n_pages and trunk not in free:
            free.add(trunk)
            off = (trunk - 1) * self.page_size
            nxt, count = struct.unpack_from('>II', self.data, off)
            count = min(count, (self.usable - 8) // 4)
            free.update(struct.unpack_from(f'>{count}I', self.data, off + 8))
            trunk = nxt
        return free

    def records(self) -> Iterator[tuple[int, list]]:
        """Yield ``(rowid, column values)`` of every intact table-leaf cell."""
        data, ps = self.data, self.page_size
        for page in range(1, self.n_pages + 1):
            if page in self.free:
                continue
            off = (page - 1) * ps
            h = off + (100 if page == 1 else 0)
            if data[h] != 0x0D:  # table b-tree leaf
                continue
            (ncells,) = struct.unpack_from('>H', data, h + 3)
            for k in range(min(ncells, (ps - 8) // 2)):
                (cp,) = struct.unpack_from('>H', data, h + 8 + 2 * k)
                try:
                    rowid, payload = self._cell(off + cp, off + ps)
                    yield rowid, _sqlite_record(payload)
                except (IndexError, ValueError, struct.error, UnicodeDecodeError):
                    continue  # a damaged cell

    def _cell(self, pos: int, page_end: int) -> tuple[int, bytes]:
        data, u = self.data, self.usable
        size, pos = _varint(data, pos)
        rowid, pos = _varint(data, pos)
        x = u - 35
        if size <= x:
            local = size
        else:
            m = (u - 12) * 32 // 255 - 23
            k = m + (size - m) % (u - 4)
            local = k if k <= x else m
        if pos + local > page_end:
            raise ValueError('cell overflows its page')
        payload = bytearray(data[pos:pos + local])
        if local < size:
            (nxt,) = struct.unpack_from('>I', data, pos + local)
            while len(payload) < size:
                if not 0 < nxt <= self.n_pages:
                    raise ValueError('overflow page missing')
                o = (nxt - 1) * self.page_size
                (nxt,) = struct.unpack_from('>I', data, o)
                payload += data[o + 4:o + 4 + min(u - 4, size - len(payload))]
        return rowid, bytes(payload)


def _varint(data, pos: int) -> tuple[int, int]:
    value = 0
    for i in range(8):
        b = data[pos + i]
        value = (value << 7) | (b & 0x7F)
        if b < 0x80:
            return value, pos + i + 1
    return (value << 8) | data[pos + 8], pos + 9


_INT_SIZES = {1: 1, 2: 2, 3: 3, 4: 4, 5: 6, 6: 8}


def _sqlite_record(payload: bytes) -> list:
    hsize, pos = _varint(payload, 0)
    types = []
    while pos < hsize:
        t, pos = _varint(payload, pos)
        types.append(t)
    out: list = []
    pos = hsize
    for t in types:
        if t == 0:
            out.append(None)
        elif t in _INT_SIZES:
            n = _INT_SIZES[t]
            out.append(int.from_bytes(payload[pos:pos + n], 'big', signed=True))
            pos += n
        elif t == 7:
            out.append(struct.unpack_from('>d', payload, pos)[0])
            pos += 8
        elif t in (8, 9):
            out.append(t - 8)
        elif t >= 12:
            n = (t - 12) // 2
            if pos + n > len(payload):
                raise ValueError('record shorter than its header says')
            chunk = payload[pos:pos + n]
            out.append(chunk if t % 2 == 0 else chunk.decode())
            pos += n
        else:
            raise ValueError(f'reserved serial type {t}')
    return out
