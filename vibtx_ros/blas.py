# SPDX-License-Identifier: Apache-2.0
"""
The product's BLAS thread policy: one thread unless told otherwise, at every entry point.

The models are small (20-200 DoF): each factorization or product is microseconds of
arithmetic, and a multi-threaded BLAS turns it into a thread hand-off that costs
milliseconds on a loaded machine (measured: ``vibtx update`` 2.8-3.8 s with one thread vs
32-36 s with OpenBLAS's default under load; ``vibtx bench --only blas`` times it). So the
product, not a CI script, decides: :func:`apply` is called first by ``vibtx`` (the CLI),
by the node executables (:mod:`vibtx_ros.nodes.entry`) and in every worker process of
:func:`vibtx_ros.analysis.analyze_bags` (local processes and dask workers).

The decision, first match wins:

1. ``VIBTX_BLAS_THREADS=N`` (N >= 1): N threads; ``VIBTX_BLAS_THREADS=default`` leaves
   the BLAS libraries at their own defaults;
2. an explicit ``OPENBLAS_NUM_THREADS``, ``MKL_NUM_THREADS`` or ``OMP_NUM_THREADS``: the
   user's choice, left alone;
3. otherwise one thread.

The limit is set in the environment (for libraries loaded later and for child processes,
such as the predictor node ``vibtx report`` starts) and, through ``threadpoolctl``, in the
BLAS libraries already loaded.
"""

from __future__ import annotations

import os

__all__ = ['DEFAULT_THREADS', 'ENV', 'apply', 'decide']

ENV = 'VIBTX_BLAS_THREADS'
DEFAULT_THREADS = 1
_USER_VARS = ('OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS', 'OMP_NUM_THREADS')
_SET_VARS = ('OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS', 'OMP_NUM_THREADS')


def decide(environ=None) -> tuple[int | None, str]:
    """
    Decide the BLAS threads from the environment.

    Parameters
    ----------
    environ : mapping, optional
        The environment; ``os.environ`` by default.

    Returns
    -------
    int or None
        Threads to set, or None to leave the libraries alone.
    str
        Why, in words (``'VIBTX_BLAS_THREADS=2'``, ``'OPENBLAS_NUM_THREADS set'``, ...).
    """
    env = os.environ if environ is None else environ
    raw = env.get(ENV, '').strip()
    if raw:
        if raw.lower() in ('default', 'auto', 'library'):
            return None, f"{ENV}={raw}: the libraries' defaults"
        try:
            n = int(raw)
        except ValueError:
            n = 0
        if n < 1:
            return DEFAULT_THREADS, (f'{ENV}={raw!r} is not a thread count (>= 1) or '
                                     f"'default'; using {DEFAULT_THREADS}")
        return n, f'{ENV}={n}'
    for var in _USER_VARS:
        if env.get(var, '').strip():
            return None, f'{var}={env[var].strip()} set by the user'
    return DEFAULT_THREADS, f'the product default ({DEFAULT_THREADS}; override: {ENV})'


def apply(environ=None) -> int | None:
    """
    Apply the policy of the module docstring to this process and its children.

    Parameters
    ----------
    environ : mapping, optional
        The environment to read and update; ``os.environ`` by default.

    Returns
    -------
    int or None
        Threads set, or None when the libraries were left alone.
    """
    env = os.environ if environ is None else environ
    n, _why = decide(env)
    if n is None:
        return None
    for var in _SET_VARS:
        env[var] = str(n)
    try:
        from threadpoolctl import threadpool_limits  # noqa: PLC0415 -- optional: threadpoolctl
    except ImportError:  # pragma: no cover - an install without the dependency
        return n
    threadpool_limits(limits=n, user_api='blas')
    return n
