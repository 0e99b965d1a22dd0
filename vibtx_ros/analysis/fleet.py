# SPDX-License-Identifier: Apache-2.0
"""
Many bags: find them, and analyse them one task per bag on local processes or a dask cluster.

A task analyses one bag and, when asked, hands its result to a ``write(result, folder)``
callable where it runs (the caller's report writer, e.g.
``functools.partial(vibtx_ros.report.write_report, plots=False)``: the analysis never
imports the report). A bag that fails becomes an ``'error'`` (or ``'partial'``) result
instead of stopping the others.
"""

from __future__ import annotations

import os
import signal
from collections.abc import Callable, Sequence
from pathlib import Path

from vibtx_ros.analysis.params import AnalysisParams
from vibtx_ros.analysis.pipeline import analyze_bag
from vibtx_ros.analysis.prediction import Predictor
from vibtx_ros.analysis.result import AnalysisResult, PartialAnalysisError
from vibtx_ros.dynamics.model import Model
from vibtx_ros import blas
from vibtx_ros.errors import BagError, VibtxError

__all__ = ['Writer', 'analyze_bags', 'find_bags']

Writer = Callable[[AnalysisResult, Path], object]
"""``write(result, folder)``: write one bag's report folder (picklable for workers)."""


def _safe(path, model, params, predict, report_dir=None, write: Writer | None = None,
          notes=None) -> AnalysisResult:
    """Analyse one bag (and write its report); failures become error/partial results."""
    try:
        res = analyze_bag(path, model, params=params, predict=predict, notes=notes)
    except PartialAnalysisError as exc:
        res = exc.result
    except VibtxError as exc:
        res = AnalysisResult(bag=str(path), model=model.name, status='error',
                             error=f'{type(exc).__name__}: {exc}', params=params)
    if report_dir is not None and write is not None:
        write(res, report_dir)
    return res


def find_bags(paths: Sequence[str | Path]) -> list[Path]:
    """
    Expand bag arguments: bags as given, folders of bags to the bags inside.

    A bag is a directory holding ``metadata.yaml`` or ``.mcap``/``.db3`` files, or
    one such file. Other directories are searched recursively.

    Parameters
    ----------
    paths : sequence of str or pathlib.Path
        Bags or folders of bags.

    Returns
    -------
    list of pathlib.Path
        Bags, in argument order, each folder's bags sorted by name.

    Raises
    ------
    BagError
        If a path does not exist or a folder holds no bag.
    """
    def is_bag(p: Path) -> bool:
        if p.is_file():
            return p.suffix in ('.mcap', '.db3')
        return (p / 'metadata.yaml').is_file() or any(
            c.suffix in ('.mcap', '.db3') for c in p.iterdir() if c.is_file())

    out: list[Path] = []
    for arg in paths:
        p = Path(arg)
        if not p.exists():
            raise BagError(f'bag {str(p)!r} does not exist')
        if is_bag(p):
            out.append(p)
            continue
        found = []
        for root, dirs, _files in os.walk(p):
            dirs.sort()
            r = Path(root)
            if r != p and is_bag(r):
                found.append(r)
                dirs[:] = []
        if not found:
            raise BagError(f'{p} is neither a bag nor a folder holding bags')
        out += found
    return out


def _preload(write: Writer | None) -> list[str]:
    """Modules a worker needs: the analysis, the predictor engine and the writer's."""
    mods = ['vibtx_ros.analysis', 'vibtx_ros.engine.predictor']
    mod = getattr(getattr(write, 'func', write), '__module__', None)
    return mods + ([mod] if mod and mod not in mods else [])


def analyze_bags(paths: Sequence[str | Path], model: Model, *,
                 params: AnalysisParams | None = None, predict: Predictor | None = None,
                 scheduler=None, workers: int | None = None,
                 report_dirs: Sequence[str | Path] | None = None,
                 write: Writer | None = None,
                 notes: Sequence[Sequence[str]] | None = None) -> list[AnalysisResult]:
    """
    Analyse many bags, one task per bag, on local processes or a dask cluster.

    Parameters
    ----------
    paths : sequence of str or pathlib.Path
        Bags (see :func:`find_bags` to expand folders).
    model : Model
        Model shared by every bag (pickled to the workers).
    params : AnalysisParams, optional
        Settings.
    predict : callable, optional
        Offline predictor (see :func:`~vibtx_ros.analysis.analyze_bag`); must be
        picklable.
    scheduler : str or distributed.Client, optional
        Address of a dask.distributed scheduler (``'tcp://host:8786'``) or a client;
        the bags must be readable at the same paths on the workers. Requires the
        optional ``dask[distributed]`` dependency.
    workers : int, optional
        Local worker processes (without ``scheduler``); ``os.cpu_count()`` by default,
        1 runs in this process.
    report_dirs : sequence of path-like, optional
        One folder per bag, for ``write``.
    write : callable, optional
        ``write(result, folder)``: each task writes its bag's report folder where it
        runs (with a scheduler, on the workers' file system), e.g.
        ``functools.partial(vibtx_ros.report.write_report, plots=False)``; must be
        picklable.
    notes : sequence of sequence of str, optional
        One per bag: what the caller's check of it against the model's config said
        (see :func:`~vibtx_ros.analysis.analyze_bag`); by default each task checks.

    Returns
    -------
    list of AnalysisResult
        In the order of ``paths``; a bag that failed has ``status='error'`` (or
        ``'partial'``) and its ``error`` message instead of raising.
    """
    params = params or AnalysisParams()
    paths = [Path(p) for p in paths]
    dirs = [None] * len(paths) if report_dirs is None else [Path(d) for d in report_dirs]
    if len(dirs) != len(paths):
        raise VibtxError(f'{len(dirs)} report folders for {len(paths)} bags')
    if report_dirs is not None and write is None:
        raise VibtxError('report_dirs given without write(result, folder)')
    notes = [None] * len(paths) if notes is None else [list(n) for n in notes]
    if len(notes) != len(paths):
        raise VibtxError(f'{len(notes)} lists of notes for {len(paths)} bags')
    tasks = [(p, model, params, predict, d, write, n)
             for p, d, n in zip(paths, dirs, notes, strict=True)]
    if scheduler is not None:
        return _analyze_dask(tasks, scheduler)
    n = min(len(paths), workers or os.cpu_count() or 1)
    if n <= 1:
        return [_safe(*task) for task in tasks]
    import multiprocessing  # noqa: PLC0415 -- start-up: multiprocessing
    from concurrent.futures import (  # noqa: PLC0415 -- start-up: concurrent.futures.process
        ProcessPoolExecutor)

    # forkserver with the analysis preloaded: workers start without re-importing numpy,
    # scipy and rosbags, and without forking this (maybe threaded) process.
    if 'forkserver' in multiprocessing.get_all_start_methods():
        ctx = multiprocessing.get_context('forkserver')
        ctx.set_forkserver_preload(_preload(write))
    else:  # pragma: no cover - Windows
        ctx = multiprocessing.get_context('spawn')
    pool = ProcessPoolExecutor(max_workers=n, mp_context=ctx, initializer=_worker_init)
    try:
        futures = [pool.submit(_safe, *task) for task in tasks]
        return [f.result() for f in futures]
    except BaseException:
        # Interrupted (Ctrl-C, SIGTERM) or failed: stop the workers now rather than
        # after every queued bag; their half-written folders are the caller's to discard.
        for proc in list(getattr(pool, '_processes', {}).values()):
            proc.terminate()
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    finally:
        pool.shutdown(wait=True)


def _worker_init() -> None:
    """Worker processes leave SIGINT to the parent and follow the product's BLAS policy."""
    blas.apply()
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _dask_task(*args) -> AnalysisResult:
    """Analyse one bag on a dask worker, the BLAS thread policy first (:mod:`~vibtx_ros.blas`)."""
    blas.apply()
    return _safe(*args)


def _analyze_dask(tasks, scheduler) -> list[AnalysisResult]:
    try:
        from dask.distributed import Client  # noqa: PLC0415 -- optional: dask
    except ImportError as exc:
        raise VibtxError('--scheduler needs the optional dependency dask[distributed]: '
                         'pip install "dask[distributed]"') from exc
    own = not isinstance(scheduler, Client)
    client = Client(scheduler) if own else scheduler
    try:
        [m] = client.scatter([tasks[0][1]], broadcast=True)
        futures = [client.submit(_dask_task, str(p), m, params, predict, d, write, notes,
                                 pure=False, key=f'vibtx-analyze-{i}-{p.name}')
                   for i, (p, _m, params, predict, d, write, notes) in enumerate(tasks)]
        return client.gather(futures)
    finally:
        if own:
            client.close()
