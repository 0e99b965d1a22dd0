# SPDX-License-Identifier: Apache-2.0
"""
MCAP chunks decompressed (none, lz4, zstd) and their CRC-32 checked.

:data:`DECOMPRESSORS` maps a chunk's compression to ``decompress(payload,
uncompressed_size, partial)``; :class:`_Zstd` reuses one context and decompresses a
whole chunk straight into a padded buffer (:data:`~vibtx_ros.bagio.buffers.PAD`);
:func:`chunk_crc32` is the CRC of a chunk's uncompressed records.
"""

from __future__ import annotations

import functools
import zlib

import lz4.frame
import numpy as np
import zstandard

from vibtx_ros.bagio.buffers import PAD

__all__ = ['DECOMPRESSORS', 'chunk_crc32']


def _lz4(payload: bytes, size: int, partial: bool) -> bytes:
    if partial:
        return lz4.frame.LZ4FrameDecompressor().decompress(payload)
    return lz4.frame.decompress(payload)


class _Zstd:
    """zstd chunks through one reused decompression context (``zstandard`` allows it)."""

    def __init__(self):
        self._dctx = zstandard.ZstdDecompressor()

    def __call__(self, payload: bytes, size: int, partial: bool) -> bytes:
        if partial:
            return self._dctx.decompressobj().decompress(payload)
        return self._dctx.decompress(payload, max_output_size=size)

    def _exactly(self, payload: bytes, view: memoryview) -> bool:
        """Decompress ``payload`` into ``view``; True when it fills ``view`` and no more."""
        size, got = len(view), 0
        with self._dctx.stream_reader(payload) as reader:
            while got < size:
                k = reader.readinto(view[got:])
                if not k:
                    break
                got += k
            return got == size and not reader.read(1)

    def fill(self, payload: bytes, out: np.ndarray) -> bool:
        """Decompress a whole chunk into ``out``; False when its size is not ``out.size``."""
        return self._exactly(payload, memoryview(out))

    def into(self, payload: bytes, size: int) -> np.ndarray:
        """Decompress a whole chunk into ``size`` bytes and :data:`PAD` zeros after them."""
        out = np.empty(size + PAD, dtype=np.uint8)
        out[size:] = 0
        if self._exactly(payload, memoryview(out)[:size]):
            return out
        return _padded(self(payload, size, False))  # the size is wrong: say by how much


def _padded(inner) -> np.ndarray:
    """Copy bytes into a uint8 buffer with :data:`PAD` zero bytes after them."""
    out = np.empty(len(inner) + PAD, dtype=np.uint8)
    out[:len(inner)] = np.frombuffer(inner, dtype=np.uint8)
    out[len(inner):] = 0
    return out


def _zstd(payload: bytes, size: int, partial: bool) -> bytes:
    return _Zstd()(payload, size, partial)


DECOMPRESSORS = {
    '': lambda payload, size, partial: payload,
    'lz4': _lz4,
    'zstd': _zstd,
}
"""Chunk compression -> ``decompress(payload, uncompressed_size, partial)``."""


@functools.cache
def chunk_crc32():
    """
    Return the CRC-32 function of MCAP's chunk CRCs (zlib's polynomial and convention).

    ISA-L's (``isal.isal_zlib.crc32``, carry-less multiply) when the ``isal`` package is
    installed, else :func:`zlib.crc32`: the same values, at 7.8 vs 2.5 GB/s measured here
    (the CRC of a 10-minute bench bag's 342 MB of chunks 0.044 vs 0.14 s, about the time
    zstd takes to decompress them). Imported at the first walk that checks CRCs.
    """
    try:
        from isal.isal_zlib import crc32  # noqa: PLC0415 -- optional: isal
    except ImportError:
        return zlib.crc32
    return crc32
