# SPDX-License-Identifier: Apache-2.0
"""
Analyse one bag into a report folder: the analysis, its likely causes, the folder once.

:func:`analyze_one_bag` compares the measured seat of a bag with the model
(:func:`vibtx_ros.analysis.analyze_bag`) and, when the analysis completed and flagged
a band, estimates the likely causes (:func:`vibtx_ros.updating.identify.likely_causes`)
with the model it was given; nothing is written. :func:`write_bag_folder` then writes
the report folder once from that finished :class:`AnalysisRun`
(:func:`vibtx_ros.report.write_report_folder`: ``report.json`` with the likely causes or why
they could not be estimated, ``likely_causes.json``, the CSVs, the PNGs,
``index.html``). :func:`analyze_to_folder` is the two in one.

``vibtx analyze`` (one bag) and the main job call :func:`analyze_to_folder`; the
transmissibility_analyzer's bag mode calls the two steps, because it publishes the
analysis even when its folder cannot be written.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

from vibtx_ros.analysis import AnalysisParams, AnalysisResult, PartialAnalysisError, analyze_bag
from vibtx_ros.errors import VibtxError, printable
from vibtx_ros.report import write_report_folder
from vibtx_ros.updating.identify import UpdateResult, likely_causes

__all__ = ['AnalysisRun', 'analyze_one_bag', 'analyze_to_folder', 'failed_analysis',
           'write_bag_folder']


@dataclass(frozen=True)
class AnalysisRun:
    """
    One bag analysed: the result, its likely causes and, once written, its ``report.json``.

    Parameters
    ----------
    result : AnalysisResult
        The analysis (``status`` ok, partial or error).
    causes : UpdateResult or None
        The likely causes; None when none were asked, nothing was flagged, the analysis
        did not complete or they could not be estimated (:attr:`causes_error`).
    causes_error : str or None
        Why the likely causes could not be estimated (``'BagError: ...'``).
    problem : str or None
        Why the analysis is partial (the bag read only in part) or failed, as the
        error said it; None when it completed.
    report : dict or None
        ``report.json`` as written (:func:`write_bag_folder`); None before.
    """

    result: AnalysisResult
    causes: UpdateResult | None = None
    causes_error: str | None = None
    problem: str | None = None
    report: dict | None = field(default=None, repr=False)


def analyze_one_bag(bag, model, params: AnalysisParams, *, causes: bool = True,
                    shown: str | Path | None = None, keep_partial: bool = True,
                    notes: Sequence[str] | None = None) -> AnalysisRun:
    """
    Analyse one bag and estimate its likely causes; write nothing.

    Parameters
    ----------
    bag : str or pathlib.Path
        The bag.
    model : Model
        The loaded model (its ``config`` is the one the causes are fitted with).
    params : AnalysisParams
        Analysis settings.
    causes : bool
        Estimate the likely causes of flagged bands.
    shown : str or pathlib.Path, optional
        The bag's name in the result and the causes, when ``bag`` is read where it will
        not be found afterwards (the main job's predicted bag, in its work folder).
    keep_partial : bool
        A bag read only in part gives its partial result (:attr:`AnalysisRun.problem`
        says why); False: :class:`~vibtx_ros.analysis.PartialAnalysisError` is raised.
    notes : sequence of str, optional
        What the caller's check of the bag against the config said of it
        (:func:`~vibtx_ros.analysis.analyze_bag`); None: the analysis checks.

    Returns
    -------
    AnalysisRun
        Without ``report``.

    Raises
    ------
    VibtxError
        The bag cannot be analysed (and, without ``keep_partial``, is read only in part).
    """
    problem = None
    try:
        result = analyze_bag(bag, model, params=params, notes=notes)
    except PartialAnalysisError as exc:
        if not keep_partial:
            raise
        result, problem = exc.result, str(exc)
    if shown is not None:
        result = replace(result, bag=str(shown))
    if not causes:
        return AnalysisRun(result, problem=problem)
    try:
        found = likely_causes(result, bag, model,
                              name=None if shown is None else printable(shown))
    except VibtxError as exc:
        return AnalysisRun(result, causes_error=f'{type(exc).__name__}: {exc}',
                           problem=problem)
    return AnalysisRun(result, causes=found, problem=problem)


def failed_analysis(bag, model, params: AnalysisParams, error: Exception) -> AnalysisRun:
    """
    Return the run of a bag that could not be analysed at all (``status: error``).

    Parameters
    ----------
    bag : str or pathlib.Path
        The bag.
    model : Model
        The model.
    params : AnalysisParams
        The settings it was to be analysed with.
    error : Exception
        Why it failed.

    Returns
    -------
    AnalysisRun
        Its result holds the error; no causes.
    """
    result = AnalysisResult(bag=str(Path(bag)), model=model.name, status='error',
                            error=str(error), params=params)
    return AnalysisRun(result, problem=str(error))


def write_bag_folder(run: AnalysisRun, directory, *, config: dict | None = None,
                     plots: bool = True, source_bag: str | Path | None = None,
                     index: bool = True) -> AnalysisRun:
    """
    Write the report folder of an analysed bag, once.

    Parameters
    ----------
    run : AnalysisRun
        :func:`analyze_one_bag`'s (or :func:`failed_analysis`'s) run.
    directory : str or pathlib.Path
        The folder (the work path of the caller's
        :class:`~vibtx_ros.files.outputs.SafeOutput`).
    config : dict, optional
        The model's validated config (each parameter's words beside its name).
    plots : bool
        Also write the PNGs.
    source_bag : str or pathlib.Path, optional
        The bag the user gave, when the one analysed is its copy with the predictions.
    index : bool
        Also write ``index.html`` (False: the caller writes it after its own files).

    Returns
    -------
    AnalysisRun
        ``run`` with ``report``, the ``report.json`` written.

    Raises
    ------
    OSError
        The folder cannot be written.
    """
    doc = write_report_folder(run.result, directory, plots=plots, source_bag=source_bag,
                              causes=run.causes, causes_error=run.causes_error, config=config,
                              index=index)
    return replace(run, report=doc)


def analyze_to_folder(bag, model, directory, params: AnalysisParams, *, causes: bool = True,
                      plots: bool = True, shown: str | Path | None = None,
                      source_bag: str | Path | None = None, keep_partial: bool = True,
                      index: bool = True, notes: Sequence[str] | None = None) -> AnalysisRun:
    """
    Analyse one bag into a report folder: :func:`analyze_one_bag`, :func:`write_bag_folder`.

    Parameters
    ----------
    bag : str or pathlib.Path
        The bag.
    model : Model
        The loaded model.
    directory : str or pathlib.Path
        The report folder (a :class:`~vibtx_ros.files.outputs.SafeOutput` work path).
    params : AnalysisParams
        Analysis settings.
    causes, shown, keep_partial, notes
        As :func:`analyze_one_bag`.
    plots, source_bag, index
        As :func:`write_bag_folder`.

    Returns
    -------
    AnalysisRun
        The analysis, its causes and the ``report.json`` written.
    """
    run = analyze_one_bag(bag, model, params, causes=causes, shown=shown,
                          keep_partial=keep_partial, notes=notes)
    return write_bag_folder(run, directory, config=model.config, plots=plots,
                            source_bag=source_bag, index=index)
