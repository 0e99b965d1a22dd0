# SPDX-License-Identifier: Apache-2.0
"""
Messages in one padded byte buffer, and zero-copy views of the numbers in it.

A decoder reads many messages (CDR payloads, MCAP records) out of one uint8 numpy buffer
with :data:`PAD` zero bytes after the last one, so that a fixed-width read at any
message's start stays inside the buffer: :func:`join` builds one from raw messages,
:func:`sliding` views it as one value starting at every byte, :func:`gather` copies a
fixed number of bytes at each offset.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ['PAD', 'gather', 'join', 'sliding']

PAD = 32  # zero bytes a decode buffer needs after its last message


def gather(buf: np.ndarray, offsets: np.ndarray, width: int) -> np.ndarray:
    """Bytes ``buf[o:o + width]`` for each offset, as an ``(n, width)`` array."""
    return buf[offsets[:, None] + np.arange(width)]


def sliding(buf: np.ndarray, dtype) -> np.ndarray:
    """
    View ``buf`` as one ``dtype`` value starting at every byte (zero-copy, overlapping).

    Element ``i`` is the value in ``buf[i:i + itemsize]``, so ``sliding(buf, '<u8')[offsets]``
    reads one unaligned integer per offset (no ``(n, 8)`` byte gather), and a slice
    ``[a::step]`` is a strided view of the same field in records ``step`` bytes apart.

    Parameters
    ----------
    buf : numpy.ndarray
        Contiguous uint8 bytes.
    dtype : numpy.dtype or str
        The value type, with its byte order (``'<f8'``, ``'>u4'``).

    Returns
    -------
    numpy.ndarray
        ``(len(buf) - itemsize + 1,)`` read-only view.
    """
    if _VIEWS[0] is not buf:  # the views of the newest buffer are kept (chunks are decoded
        _VIEWS[:] = [buf, {}]  # a channel at a time: the same buffer several times)
    views = _VIEWS[1]
    view = views.get(dtype)
    if view is None:
        dt = np.dtype(dtype)
        base = buf if buf.flags.c_contiguous else np.ascontiguousarray(buf)
        view = views[dtype] = np.ndarray((max(base.size - dt.itemsize + 1, 0),), dtype=dt,
                                      buffer=base, offset=0, strides=(1,))
    return view


_VIEWS: list = [None, {}]  # sliding(): the newest buffer and its views by dtype


def join(raws: Sequence[bytes]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Concatenate messages into one padded buffer; return ``(buf, starts, lens)``."""
    lens = np.fromiter(map(len, raws), dtype=np.int64, count=len(raws))
    starts = np.zeros(len(raws), dtype=np.int64)
    np.cumsum(lens[:-1], out=starts[1:])
    buf = np.frombuffer(b''.join([*raws, bytes(PAD)]), dtype=np.uint8)
    return buf, starts, lens
