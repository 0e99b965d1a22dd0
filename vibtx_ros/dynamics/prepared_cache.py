# SPDX-License-Identifier: Apache-2.0
"""
Prepared substructures kept for reuse: in this process, and on disk between processes.

Building a finite-element linkage, its modal damping and its Craig-Bampton reduction
takes seconds (``rear_mounted``: 2.5 s on one idle core), and every process that loads
a config pays it: each node start, each ``vibtx`` command, the analyzer per start. The
result is a pure function of the substructure's config, the shared context (materials,
hitch categories, geometry), the reduction, the DoFs referenced elsewhere and the code
that builds it, so it is kept under a key made of all of them:

* in this process: up to :data:`MEMORY_ENTRIES` entries, least recently used dropped;
* on disk, in ``$VIBTX_CACHE_DIR`` (else ``$XDG_CACHE_HOME/vibtx_ros/prepared`` or
  ``~/.cache/vibtx_ros/prepared``): one file per key, written aside and renamed into
  place, at most :data:`DISK_ENTRIES` files (the oldest removed; only files of this
  cache's own name pattern are ever removed). ``VIBTX_CACHE_DIR=off`` disables it.

The key holds a digest of the source of :mod:`vibtx_ros.dynamics` and the numpy/scipy
versions, so an edited or upgraded install never reads an entry of another. A file is
read only when it and its folder belong to this user and nobody else may write them
(the entries are pickles); anything unreadable is ignored and rebuilt. Every caller
gets its own deep copy.
"""

from __future__ import annotations

import copy
import hashlib
import json
import os
import pickle
import stat
from collections import OrderedDict
from collections.abc import Callable
from pathlib import Path

import numpy as np
import scipy

MEMORY_ENTRIES = 16
"""Prepared substructures kept in one process (a few MB each at most)."""
DISK_ENTRIES = 64
"""Files kept in the disk cache (about 0.1-2 MB each)."""
_SUFFIX = '.vibtx-prepared.pickle'

_memory: OrderedDict[str, object] = OrderedDict()
_code_digest: str | None = None


def cache_dir() -> Path | None:
    """Return the disk cache folder, or None when ``VIBTX_CACHE_DIR=off``."""
    env = os.environ.get('VIBTX_CACHE_DIR')
    if env is not None:
        return None if env.strip().lower() in ('off', '0', 'no', '') else Path(env)
    base = os.environ.get('XDG_CACHE_HOME') or str(Path.home() / '.cache')
    return Path(base) / 'vibtx_ros' / 'prepared'


def _code() -> str:
    """Digest of the code that builds substructures, and of the numerics under it."""
    global _code_digest  # noqa: PLW0603 - computed once per process
    if _code_digest is None:
        h = hashlib.sha256(f'{np.__version__} {scipy.__version__}'.encode())
        root = Path(__file__).resolve().parent
        for f in sorted(root.rglob('*.py')):
            h.update(f.relative_to(root).as_posix().encode())
            h.update(f.read_bytes())
        _code_digest = h.hexdigest()
    return _code_digest


def _plain(v):
    """Return the plain-data form of numpy values and paths (else: not plain data)."""
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, (np.floating, np.integer, np.bool_)):
        return v.item()
    if isinstance(v, Path):
        return str(v)
    raise TypeError(type(v).__name__)


def key_of(parts) -> str | None:
    """
    Return the cache key of ``parts`` (plain data), or None when they are not plain data.

    Parameters
    ----------
    parts : object
        JSON-serializable description of what is built (config sections, options).
    """
    try:
        text = json.dumps(parts, sort_keys=True, allow_nan=True, default=_plain)
    except (TypeError, ValueError):
        return None
    return hashlib.sha256(f'{_code()}\n{text}'.encode()).hexdigest()


def _private(path: Path, st: os.stat_result) -> bool:
    return st.st_uid == os.getuid() and not st.st_mode & (stat.S_IWGRP | stat.S_IWOTH)


def _read(folder: Path, key: str):
    path = folder / f'{key}{_SUFFIX}'
    try:
        if not _private(folder, folder.stat()):
            return None
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW)
    except OSError:
        return None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode) or not _private(path, st):
            return None
        with os.fdopen(fd, 'rb') as fh:
            fd = None
            return pickle.load(fh)
    except Exception:   # a truncated or foreign file: rebuild (it is a cache)  # noqa: BLE001
        return None
    finally:
        if fd is not None:
            os.close(fd)


def _write(folder: Path, key: str, value) -> None:
    tmp = None
    try:
        folder.mkdir(mode=0o700, parents=True, exist_ok=True)
        if not _private(folder, folder.stat()):
            return
        name = folder / f'.{key}.{os.getpid()}.tmp'
        fd = os.open(name, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o600)
        tmp = name  # ours from here on: only a file this call created is removed below
        with os.fdopen(fd, 'wb') as fh:
            pickle.dump(value, fh, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(tmp, folder / f'{key}{_SUFFIX}')
    except OSError:   # read-only home, full disk: no cache, same results
        if tmp is not None:
            tmp.unlink(missing_ok=True)
        return
    _trim(folder)


def _trim(folder: Path) -> None:
    try:
        files = sorted((p.stat().st_mtime, p) for p in folder.glob(f'*{_SUFFIX}'))
    except OSError:
        return
    for _, p in files[:max(0, len(files) - DISK_ENTRIES)]:
        try:
            p.unlink()
        except OSError:
            pass


def _one_blas_thread(build: Callable[[], object]):
    """
    Return ``build()`` run with one BLAS thread.

    A multi-threaded BLAS sums in another order: the Craig-Bampton reduction of
    ``rear_mounted``'s linkage built with two OpenBLAS threads differs from the one-thread
    build in its last bits. An entry on disk is read by every later process, so it is built
    the one way, whatever the threads of the process that happens to build it first (the
    product's own default is one: :mod:`vibtx_ros.blas`).
    """
    try:
        from threadpoolctl import threadpool_limits  # noqa: PLC0415 -- optional: threadpoolctl
    except ImportError:  # pragma: no cover - an install without the dependency
        return build()
    with threadpool_limits(limits=1, user_api='blas'):
        return build()


def cached(parts, build: Callable[[], object], *, disk: bool = True):
    """
    Return ``build()``, or a copy of what an earlier ``build`` under ``parts`` gave.

    Parameters
    ----------
    parts : object
        Plain-data description of what ``build`` builds (it is the key); not plain
        data: no caching.
    build : callable
        Builds the value (raises as it likes: nothing is cached then).
    disk : bool
        Also keep it on disk (for what takes long to build); else in this process only.

    Returns
    -------
    object
        A deep copy of the cached value (the caller may change it freely).
    """
    key = key_of(parts)
    if key is None:
        return build()
    if key in _memory:
        _memory.move_to_end(key)
        return copy.deepcopy(_memory[key])
    folder = cache_dir() if disk else None
    value = _read(folder, key) if folder is not None else None
    if value is None:
        value = build() if folder is None else _one_blas_thread(build)
        if folder is not None:
            _write(folder, key, value)
    _memory[key] = value
    while len(_memory) > MEMORY_ENTRIES:
        _memory.popitem(last=False)
    return copy.deepcopy(value)


__all__ = ['DISK_ENTRIES', 'MEMORY_ENTRIES', 'cache_dir', 'cached', 'key_of']
