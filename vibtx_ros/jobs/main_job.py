# SPDX-License-Identifier: Apache-2.0
"""
The main job (``vibtx report``): model + sample bag -> predictor -> analysis -> report folder.

:func:`find_bag` finds the bag (a path, a sample bag name, or none: the default sample
bag, simulated on the spot when it is not installed); :func:`run_main_job` replays it
through the predictor engine (:func:`~vibtx_ros.jobs.bag_prediction.predict_bag`) into
``predicted/`` of the work folder, analyses that copy into the work folder
(:func:`~vibtx_ros.jobs.bag_analysis.analyze_to_folder`) and writes ``summary.json``
(:meth:`MainJobRun.to_dict`) and ``index.html``. Every file names the folder the work
folder becomes (``out``): the names are given to the writers, never replaced in a
written file.
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from vibtx_ros import bagio
from vibtx_ros.analysis import AnalysisParams
from vibtx_ros.dynamics.config import model_from_config
from vibtx_ros.errors import BagError, ConfigError, printable
from vibtx_ros.jobs.bag_analysis import AnalysisRun, analyze_to_folder
from vibtx_ros.jobs.bag_prediction import PredictionRun, predict_bag
from vibtx_ros.files.jsonio import write_json
from vibtx_ros.report.exposure_words import exposure_verdicts
from vibtx_ros.report.html import write_index
from vibtx_ros.report.text import channel_notes, exposure_verdict, not_excited
from vibtx_ros.resources import bag_path, sample_bags

__all__ = ['DEMO_BAG', 'DEMO_DRIVE', 'MainJobRun', 'find_bag', 'run_main_job']

#: The default bag: the ``rear_mounted`` drive on a tractor with a worn seat damper and
#: a soft rear tyre (bags/README.md); its simulation when the bag is not installed.
DEMO_BAG = 'rear_mounted_worn'
DEMO_DRIVE = {'profile_class': 'C', 'speed': 2.0, 'duration': 120.0, 'fs': 250.0,
              'hitch_force_rms': 500.0, 'seed': 2, 'noise_rms': 0.02,
              'perturb': {'seat_damping': 0.6, 'rear_tyre_stiffness': 0.8}}


def find_bag(name: str | None) -> tuple[Path | None, str]:
    """
    Find the bag to replay: ``(path, origin)``; ``(None, why)`` when it must be simulated.

    An explicit ``--bag`` must exist (a path or a sample bag name); only without one
    is the default sample bag simulated when it is not installed.

    Parameters
    ----------
    name : str or None
        A bag path or a sample bag name; None: the default sample bag.

    Returns
    -------
    tuple
        The bag's absolute path (None: simulate it) and where it comes from (``'given'``,
        ``'sample'``, or why it is simulated).

    Raises
    ------
    BagError
        ``name`` is neither a path that exists nor a sample bag.
    """
    if name is not None and Path(name).exists():
        return Path(name).absolute(), 'given'
    try:
        found = bag_path(name or DEMO_BAG)
    except ConfigError:
        found = None
    if found is not None and found.exists():
        return found.absolute(), 'sample'
    if name is None:
        return None, 'simulated now: the sample bag is not installed'
    raise BagError(f'--bag {name[:120]!r}: no such bag (not a path that exists, nor a '
                   f'sample bag: {", ".join(sample_bags()) or "none installed"})')


def _simulate(config: dict, out: Path) -> Path:
    """Simulate the default drive (:data:`DEMO_DRIVE`) on the unreduced model into ``out``."""
    from vibtx_ros.sim.simulator import (  # noqa: PLC0415 -- start-up: scipy.signal
        simulate_scenario)

    sc = simulate_scenario(model_from_config(config, reduce=False), **DEMO_DRIVE)
    bagio.write_topics(out, sc.topics, storage='mcap')
    return out


@dataclass(frozen=True)
class MainJobRun:
    """
    What the main job did; :meth:`to_dict` is ``summary.json``.

    Parameters
    ----------
    model : str
        The model's name.
    bag : pathlib.Path
        The bag replayed (as given or found; a simulated one no longer exists).
    origin : str
        Where it comes from (:func:`find_bag`).
    prediction : PredictionRun
        The replay through the predictor.
    analysis : AnalysisRun
        The analysis of the predicted copy, its likely causes and its ``report.json``.
    out : pathlib.Path
        The report folder the work folder becomes.
    elapsed_s : float
        Wall time of the job up to ``summary.json``, s.
    """

    model: str
    bag: Path
    origin: str
    prediction: PredictionRun
    analysis: AnalysisRun
    out: Path
    elapsed_s: float

    def to_dict(self) -> dict:
        """Return ``summary.json``: the verdict, the seat, exposure, channels and causes."""
        doc, result, causes = self.analysis.report, self.analysis.result, self.analysis.causes
        return {
            'verdict': doc.get('verdict'), 'analysis': doc.get('analysis'),
            'model': self.model, 'bag': printable(self.bag), 'bag_origin': self.origin,
            'status': result.status, 'warnings': result.warnings,
            'seat_rms_error_rel': result.time.rel_rms_error if result.time else None,
            'seat_correlation': result.time.correlation if result.time else None,
            'compared_s': result.grid.compared_s if result.grid else None,
            'exposure': result.exposure.to_dict() if result.exposure else {},
            'exposure_verdict': exposure_verdicts(result) or {
                w: exposure_verdict(None) for w in ('measured', 'predicted')},
            'flag_count': doc.get('flag_count'),
            'channels': {ch.name: {'frac': ch.frac,
                                   'peak': ch.peak.to_dict() if ch.peak else {},
                                   'flagged_bands_hz': [b.fc for b in ch.flagged],
                                   'notes': channel_notes(result, ch)}
                         for ch in result.channels},
            'not_excited': not_excited(result),
            'dropped': result.dropped.to_dict() if result.dropped is not None else {},
            'likely_causes': causes.explanation if causes is not None else [],
            'likely_causes_status': causes.status if causes is not None else None,
            'index': printable(self.out / 'index.html'),
            'elapsed_s': self.elapsed_s,
        }


def run_main_job(model, bag: Path | None, origin: str, work: Path, out: Path, *,
                 config: str, params: AnalysisParams, plots: bool = True,
                 progress: Callable[[str], None] | None = None,
                 notes: Sequence[str] | None = None) -> MainJobRun:
    """
    Replay a bag through the predictor, analyse the copy and write the report folder.

    Parameters
    ----------
    model : Model
        The loaded model.
    bag : pathlib.Path or None
        The bag (:func:`find_bag`); None: the default drive is simulated first.
    origin : str
        Where the bag comes from (:func:`find_bag`).
    work : pathlib.Path
        The folder to write (the caller's :class:`~vibtx_ros.files.outputs.SafeOutput` path).
    out : pathlib.Path
        The folder ``work`` becomes: every file names it.
    config : str
        The model config as the user named it.
    params : AnalysisParams
        Analysis settings.
    plots : bool
        Also write the PNGs.
    progress : callable, optional
        Called with a line saying what the job is doing (the model, the bag, the
        predictions); by default nothing is said.
    notes : sequence of str, optional
        What the caller's check of ``bag`` against the config said of it
        (:func:`vibtx_ros.jobs.bag_analysis.analyze_one_bag`), recorded in the analysis'
        warnings; None: the analysis checks the copy it reads.

    Returns
    -------
    MainJobRun
        The prediction, the analysis (with its ``report.json``) and ``summary.json``'s
        values.
    """
    say = progress or (lambda line: None)
    t0 = time.perf_counter()
    say(f'model {model.name}: {len(model.dof_names()[0])} coupled DoFs, inputs '
        f'{[c.name for c in model.channels]}')
    with tempfile.TemporaryDirectory() as tmp:
        if bag is None:
            bag = _simulate(model.config, Path(tmp) / 'simulated')
        say(f'bag {printable(bag)} ({origin})')
        # the dynamic acceleration (recorded so in custom_data): what its analysis compares;
        # in bulk (to rounding), as nothing here compares it with the node's messages
        pred = predict_bag(bag, model, work / 'predicted', config=config,
                           include_gravity=False, exact=False)
    say(f'predictor: {pred.predictions} seat predictions -> {printable(out / "predicted")}')
    analysis = analyze_to_folder(work / 'predicted', model, work, params, plots=plots,
                                 shown=out / 'predicted', source_bag=bag, keep_partial=False,
                                 index=False, notes=notes)
    run = MainJobRun(model=model.name, bag=bag, origin=origin, prediction=pred,
                     analysis=analysis, out=out,
                     elapsed_s=round(time.perf_counter() - t0, 2))
    write_json(work / 'summary.json', run.to_dict())
    write_index(work)  # the page links summary.json, written after it
    return run
