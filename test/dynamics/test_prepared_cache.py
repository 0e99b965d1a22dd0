# SPDX-License-Identifier: Apache-2.0
"""
The prepared-substructure cache gives what a fresh build gives, and trusts only its own files.

Truth: the same config built with the cache off (``VIBTX_CACHE_DIR=off``) in a separate
process, compared matrix for matrix (bit for bit), and the coupled model's modes.
"""

import os
import pickle
import subprocess
import sys

import numpy as np
import pytest

from vibtx_ros.dynamics import prepared_cache

BUILD = """
import pickle, sys
from vibtx_ros.dynamics.config import load_model, load_substructures
subs = load_substructures('rear_mounted')
m = load_model('rear_mounted')
out = {n: (s.dofs, s.M.toarray() if hasattr(s.M, 'toarray') else s.M,
           s.C.toarray() if hasattr(s.C, 'toarray') else s.C,
           s.K.toarray() if hasattr(s.K, 'toarray') else s.K) for n, s in subs.items()}
sys.stdout.buffer.write(pickle.dumps(out))
"""


def _build(cache: str, blas_threads: int = 1) -> dict:
    env = {**os.environ, 'VIBTX_CACHE_DIR': cache, 'OPENBLAS_NUM_THREADS': str(blas_threads)}
    p = subprocess.run([sys.executable, '-c', BUILD], env=env, capture_output=True,
                       check=True, timeout=300)
    return pickle.loads(p.stdout)


def _entries(folder):
    return sorted(folder.glob('*.vibtx-prepared.pickle'))


def test_a_cached_build_equals_a_fresh_one_bit_for_bit(tmp_path):
    fresh = _build('off')
    # builds and writes, in a process of two BLAS threads (a notebook's default): the entry
    # is built with one all the same, so later one-thread processes read the bits they build
    first = _build(str(tmp_path), blas_threads=2)
    assert len(_entries(tmp_path)) == 1      # the rear linkage (the tractor: memory only)
    again = _build(str(tmp_path))            # reads
    for got in (first, again):
        assert got.keys() == fresh.keys()
        for name, (dofs, *mats) in fresh.items():
            assert got[name][0] == dofs
            for a, b in zip(got[name][1:], mats, strict=True):
                np.testing.assert_array_equal(a, b)


def test_foreign_corrupt_or_open_entries_are_rebuilt_not_read(tmp_path, monkeypatch):
    monkeypatch.setenv('VIBTX_CACHE_DIR', str(tmp_path))
    monkeypatch.setattr(prepared_cache, '_memory', type(prepared_cache._memory)())
    calls = []

    def build():
        calls.append(1)
        return {'value': len(calls)}

    parts = ['test entry', {'k': 1.5}]
    assert prepared_cache.cached(parts, build) == {'value': 1}
    [entry] = _entries(tmp_path)
    prepared_cache._memory.clear()
    assert prepared_cache.cached(parts, build) == {'value': 1} and len(calls) == 1  # disk
    # a truncated file: rebuilt and rewritten
    entry.write_bytes(entry.read_bytes()[:5])
    prepared_cache._memory.clear()
    assert prepared_cache.cached(parts, build) == {'value': 2}
    # a file others may write (a pickle runs code when read): never read
    entry.write_bytes(pickle.dumps({'value': 'planted'}))
    os.chmod(entry, 0o666)
    prepared_cache._memory.clear()
    assert prepared_cache.cached(parts, build) == {'value': 3}
    # a folder others may write: neither read nor written
    os.chmod(entry, 0o600)
    entry.write_bytes(pickle.dumps({'value': 'planted'}))
    os.chmod(tmp_path, 0o777)
    prepared_cache._memory.clear()
    try:
        assert prepared_cache.cached(parts, build) == {'value': 4}
    finally:
        os.chmod(tmp_path, 0o700)
    # every caller gets its own copy
    got = prepared_cache.cached(parts, build)
    got['value'] = 'changed'
    assert prepared_cache.cached(parts, build) == {'value': 4}


def test_off_writes_nothing_and_the_count_is_bounded(tmp_path, monkeypatch):
    monkeypatch.setenv('VIBTX_CACHE_DIR', 'off')
    assert prepared_cache.cache_dir() is None
    monkeypatch.setenv('VIBTX_CACHE_DIR', str(tmp_path))
    monkeypatch.setattr(prepared_cache, 'DISK_ENTRIES', 3)
    (tmp_path / 'mine.txt').write_text("not the cache's")
    for i in range(6):
        prepared_cache.cached(['bounded', i], lambda i=i: i)
    assert len(_entries(tmp_path)) == 3
    assert (tmp_path / 'mine.txt').read_text() == "not the cache's"   # only its own files


@pytest.mark.parametrize('parts', [[object()], [{'a': {1, 2}}]])
def test_parts_that_are_not_plain_data_are_not_cached(parts):
    calls = []
    for _ in range(2):
        prepared_cache.cached(parts, lambda: calls.append(1))
    assert len(calls) == 2
