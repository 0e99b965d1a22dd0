# SPDX-License-Identifier: Apache-2.0
"""
Shared benchmark helpers: the optional SDynPy peer and BLAS thread limits.

SDynPy imports VTK/Qt through pyvista; :func:`import_sdynpy` sets
``QT_QPA_PLATFORM=offscreen`` (unless set) so that it imports headless, and
reports why it could not be imported instead of raising, so that the
benchmarks can emit ``peer not installed`` records.

:func:`blas_threads` limits the OpenBLAS libraries bundled with numpy and
scipy (``scipy_openblas``) to ``n`` threads for a block of code, through
their ``*_set_num_threads`` entry points (what ``threadpoolctl`` does; it is
not installed here). On a loaded 2-core machine, multi-threaded BLAS turns
each small (20 x 20) factorization into a thread hand-off costing
milliseconds, which swamps the arithmetic being compared.
"""

from __future__ import annotations

import contextlib
import ctypes
import importlib.util
import os
import time
from collections.abc import Iterator

__all__ = ['blas_thread_count', 'blas_threads', 'import_sdynpy', 'sdynpy_import_s',
           'sdynpy_installed']

_SDYNPY: list = []  # [module or None, reason, import seconds], filled once
_SETTERS = (('scipy_openblas_set_num_threads64_', 'scipy_openblas_get_num_threads64_'),
            ('scipy_openblas_set_num_threads', 'scipy_openblas_get_num_threads'),
            ('openblas_set_num_threads64_', 'openblas_get_num_threads64_'),
            ('openblas_set_num_threads', 'openblas_get_num_threads'))


def import_sdynpy():
    """
    Import SDynPy once (headless).

    Returns
    -------
    module or None
        ``sdynpy``, or None if it cannot be imported.
    str
        ``''`` or the reason (``'peer not installed'``, the import error).
    """
    if not _SDYNPY:
        os.environ.setdefault('QT_QPA_PLATFORM', 'offscreen')
        t = time.perf_counter()
        try:
            import sdynpy  # noqa: PLC0415 -- optional: sdynpy
            _SDYNPY.extend([sdynpy, '', time.perf_counter() - t])
        except ModuleNotFoundError:
            _SDYNPY.extend([None, 'peer not installed', 0.0])
        except Exception as exc:  # noqa: BLE001 - any import failure makes the peer unusable
            _SDYNPY.extend([None, f'peer not run: import sdynpy failed: {exc!r}'[:200], 0.0])
    return _SDYNPY[0], _SDYNPY[1]


def sdynpy_installed() -> str:
    """
    Whether SDynPy can be used, without importing it (a ~5 s import) if not done yet.

    Returns
    -------
    str
        ``''`` if SDynPy is installed (or was imported), else the reason, as
        :func:`import_sdynpy` gives it.
    """
    if _SDYNPY:
        return _SDYNPY[1]
    return '' if importlib.util.find_spec('sdynpy') is not None else 'peer not installed'


def sdynpy_import_s() -> float | None:
    """Seconds the SDynPy import took (None before :func:`import_sdynpy`)."""
    return _SDYNPY[2] if _SDYNPY else None


def _openblas_libs() -> list:
    try:
        with open('/proc/self/maps') as fh:
            paths = sorted({ln.split()[-1] for ln in fh if 'openblas' in ln and '.so' in ln})
    except OSError:
        return []
    libs = []
    for p in paths:
        try:
            lib = ctypes.CDLL(p)
        except OSError:
            continue
        for set_name, get_name in _SETTERS:
            if hasattr(lib, set_name) and hasattr(lib, get_name):
                libs.append((getattr(lib, set_name), getattr(lib, get_name)))
                break
    return libs


def blas_thread_count() -> int | None:
    """Threads of the first loaded OpenBLAS library now (None if none can be queried)."""
    libs = _openblas_libs()
    return int(libs[0][1]()) if libs else None


@contextlib.contextmanager
def blas_threads(n: int) -> Iterator[int | None]:
    """
    Limit the loaded OpenBLAS libraries to ``n`` threads inside the block.

    Parameters
    ----------
    n : int
        Threads.

    Yields
    ------
    int or None
        The previous thread count of the first library, or None when no
        OpenBLAS library could be controlled (then nothing is changed).
    """
    libs = _openblas_libs()
    old = [get() for _, get in libs]
    for set_, _ in libs:
        set_(int(n))
    try:
        yield old[0] if old else None
    finally:
        for (set_, _), k in zip(libs, old, strict=True):
            set_(int(k))
