# SPDX-License-Identifier: Apache-2.0
"""
Analyse many bags: one report folder per bag and the fleet summary, in one folder.

:func:`analyze_fleet` runs :func:`vibtx_ros.analysis.analyze_bags` (local processes or
a dask.distributed cluster), writes each bag's folder (named after the bag,
:func:`report_folders`) with :func:`vibtx_ros.report.write_report` and then
``fleet.json`` and ``fleet.csv`` (:func:`vibtx_ros.report.write_fleet`). Used by
``vibtx analyze`` with several bags or folders of bags.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path

from vibtx_ros.analysis import AnalysisParams, AnalysisResult, analyze_bags
from vibtx_ros.report import write_fleet, write_report
from vibtx_ros.report.folder import fleet_summary

__all__ = ['FleetRun', 'analyze_fleet', 'report_folders']


@dataclass(frozen=True)
class FleetRun:
    """
    The bags analysed and the fleet summary written.

    Parameters
    ----------
    results : tuple of AnalysisResult
        One per bag, in the order given.
    summary : dict
        ``fleet.json`` (:func:`vibtx_ros.report.folder.fleet_summary`).
    """

    results: tuple[AnalysisResult, ...]
    summary: dict


def report_folders(bags: list[Path], out: Path) -> list[Path]:
    """
    Return one report folder per bag under ``out``, named after it (made unique).

    Parameters
    ----------
    bags : list of pathlib.Path
        The bags.
    out : pathlib.Path
        The fleet's folder.

    Returns
    -------
    list of pathlib.Path
        ``out/<bag name>``, ``out/<bag name>-1`` for a second bag of that name, ...
    """
    seen: dict[str, int] = {}
    dirs = []
    for b in bags:
        name = b.stem if b.is_file() else b.name
        k = seen.get(name, 0)
        seen[name] = k + 1
        dirs.append(out / (name if k == 0 else f'{name}-{k}'))
    return dirs


def analyze_fleet(bags: list[Path], model, work: Path, params: AnalysisParams, *,
                  plots: bool = True, workers: int | None = None,
                  scheduler: str | None = None,
                  notes: Sequence[Sequence[str]] | None = None) -> FleetRun:
    """
    Analyse the bags into one folder each under ``work``, then write the fleet summary.

    Parameters
    ----------
    bags : list of pathlib.Path
        The bags (:func:`vibtx_ros.analysis.find_bags`).
    model : Model
        The loaded model.
    work : pathlib.Path
        The folder to write (the caller's :class:`~vibtx_ros.files.outputs.SafeOutput` path).
    params : AnalysisParams
        Analysis settings.
    plots : bool
        Also write the PNGs.
    workers : int, optional
        Local worker processes (default: all cores).
    scheduler : str, optional
        A dask.distributed scheduler address: one task per bag on its workers, the
        report folders written here.
    notes : sequence of sequence of str, optional
        One per bag: what the caller's check of it against the config said
        (:func:`vibtx_ros.analysis.analyze_bags`); by default each analysis checks.

    Returns
    -------
    FleetRun
        The results and ``fleet.json``.
    """
    dirs = report_folders(bags, work)
    if scheduler is None:
        results = analyze_bags(bags, model, params=params, workers=workers, report_dirs=dirs,
                               write=partial(write_report, plots=plots), notes=notes)
    else:
        results = analyze_bags(bags, model, params=params, scheduler=scheduler, notes=notes)
        for r, d in zip(results, dirs, strict=True):
            write_report(r, d, plots=plots)
    write_fleet(results, work)
    return FleetRun(tuple(results), fleet_summary(results))
