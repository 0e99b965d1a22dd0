# SPDX-License-Identifier: Apache-2.0
"""
Report folders of the measured-versus-predicted analysis: JSON, CSV, plots and a page.

:func:`write_report_folder` (:func:`write_report`: the same, returning the folder) writes one
bag's :class:`~vibtx_ros.analysis.AnalysisResult`:

* ``report.json`` - every number: per-topic message counts (read, used, dropped by
  reason, gaps), grid and durations, parameters, per-channel 1/3-octave band table
  (magnitude error dB, phase error deg, FRAC, coherence, random-error bound, flags),
  peaks and half-power damping, MIMO conditioning, seat PSD levels, time-domain
  errors and the ISO 2631-1 exposure table;
* ``frf_<channel>.csv`` - estimated (H, H1, H2, bounds), predicted-signal and model FRFs
  with coherences, one row per frequency (Hz);
* ``seat_psd.csv`` - measured and predicted seat PSD, (m/s^2)^2/Hz;
* PNGs (:mod:`vibtx_ros.report.plots`): ``frf_<channel>.png`` (magnitude with the
  random-error band, phase, coherence, band errors) for every channel the bag excites
  (the others are listed in ``report.json`` under ``not_excited``, not drawn empty),
  ``seat_psd.png``, ``timeseries.png``, ``exposure.png``;
* ``likely_causes.json`` and ``likely_causes.png`` when the analysis comes with its
  likely causes (:func:`vibtx_ros.updating.identify.likely_causes`), which ``report.json``
  also holds under ``likely_causes`` (or why they could not be estimated);
* ``index.html`` (:mod:`vibtx_ros.report.html`): the page a reader opens first.

The folder is written once, from the finished analysis and its causes: no file is
patched afterwards (``index.html`` is drawn from the ``report.json`` just written).

``report.json`` opens its findings with ``verdict`` (:func:`vibtx_ros.report.verdict.verdict`:
one sentence a service engineer can act on), says whether the analysis completed in words
(``analysis``), counts the flagged bands of the seat level and of each channel
(``flag_count``), says next to each ``null`` why it is missing (``notes``, per channel:
:func:`vibtx_ros.report.text.channel_notes`) and where the exposure stands
(``exposure_verdict``: the Directive's over the seat's axes, naming the deciding axis,
:mod:`vibtx_ros.report.exposure_words`; ``exposure_verdict_wk``: the vertical's alone).

:func:`write_fleet` writes ``fleet.json`` (:func:`fleet_summary`) and ``fleet.csv``: one row
per bag.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from vibtx_ros import interrupt
from vibtx_ros.analysis import (AnalysisResult, ChannelResult, ExposureComparison, SeatExposure,
                                TimeComparison)
from vibtx_ros.dynamics.parameters import label
from vibtx_ros.files.jsonio import jsonable, write_json
from vibtx_ros.errors import printable
from vibtx_ros.report import plots as _plots
from vibtx_ros.report.html import write_index
from vibtx_ros.report.text import (channel_notes, exposure_verdict, not_excited, null_reasons,
                                   source_name)
from vibtx_ros.report.exposure_words import exposure_verdicts
from vibtx_ros.report.verdict import analysis_words, flag_count, verdict
from vibtx_ros.files.slug import channel_slug

__all__ = ['CAUSES_KEYS', 'FLEET_COLUMNS', 'add_labels', 'fleet_rows', 'fleet_summary',
           'write_fleet', 'write_report', 'write_report_folder']

FLEET_COLUMNS = (
    'bag', 'status', 'duration_s', 'compared_s', 'messages_read', 'messages_dropped',
    'prediction', 'rms_measured', 'rms_predicted', 'rms_error', 'rel_rms_error',
    'correlation', 'a_w_measured', 'a_w_predicted', 'a_w_error_db', 'vdv_measured',
    'vdv_predicted', 'a8_measured', 'a8_predicted', 'n_flagged', 'flagged',
    'worst_band_error_db', 'worst_band', 'mimo_trusted', 'n_warnings', 'error',
)


def _z(confidence: float) -> float:
    from scipy.stats import norm  # noqa: PLC0415 -- start-up: scipy.stats

    return float(norm.ppf(0.5 + confidence / 2))


# --------------------------------------------------------------------------- CSV


def _write_frf_csv(path: Path, f: np.ndarray, ch: ChannelResult, z: float) -> None:
    mag = np.abs(ch.H)
    lo, hi = _plots.error_band(mag, ch.rel_error, z)
    cols = {
        'f_hz': f,
        'H_re': ch.H.real, 'H_im': ch.H.imag, 'H_mag': mag,
        'H_phase_deg': np.degrees(np.angle(ch.H)),
        'H_mag_lower': lo, 'H_mag_upper': hi, 'rel_error': ch.rel_error,
        'H1_re': ch.H1.real, 'H1_im': ch.H1.imag, 'H2_re': ch.H2.real, 'H2_im': ch.H2.imag,
        'coherence': ch.coherence, 'coherence_used': ch.coherence_used,
        'H_pred_re': ch.H_pred.real, 'H_pred_im': ch.H_pred.imag,
        'model_re': ch.H_model.real, 'model_im': ch.H_model.imag,
        'model_mag': np.abs(ch.H_model), 'model_phase_deg': np.degrees(np.angle(ch.H_model)),
    }
    with path.open('w', newline='') as fh:
        fh.write(f'# channel {ch.name} ({ch.quantity}) -> seat acceleration; FRF unit '
                 f'{ch.unit}; estimator {ch.estimator}; bounds |H| (1 + z eps)^(+-1), '
                 f'z={z:.3f}\n')
        w = csv.writer(fh)
        w.writerow(cols)
        for row in zip(*cols.values(), strict=True):
            w.writerow([f'{v:.9g}' for v in row])


def _write_psd_csv(path: Path, res: AnalysisResult) -> None:
    s = res.seat
    cols = {'f_hz': res.f, 'psd_measured': s.psd_measured,
            'psd_predicted': s.psd_predicted, 'coherence_pm': s.coherence_pm,
            'H_pm_re': s.H_pm.real, 'H_pm_im': s.H_pm.imag}
    with path.open('w', newline='') as fh:
        fh.write('# seat acceleration PSD, (m/s^2)^2/Hz; H_pm: predicted -> measured\n')
        w = csv.writer(fh)
        w.writerow(cols)
        for row in zip(*cols.values(), strict=True):
            w.writerow([f'{v:.9g}' for v in row])


# --------------------------------------------------------------------------- entry points


def write_report(result: AnalysisResult, directory: str | Path, *, plots: bool = True,
                 source_bag: str | Path | None = None, causes=None,
                 causes_error: str | None = None, config=None, index: bool = True) -> Path:
    """
    Write one bag's report folder, once, from a finished analysis; return the folder.

    :func:`write_report_folder`, returning the folder (parameters as there).
    """
    write_report_folder(result, directory, plots=plots, source_bag=source_bag, causes=causes,
                        causes_error=causes_error, config=config, index=index)
    return Path(directory)


def write_report_folder(result: AnalysisResult, directory: str | Path, *, plots: bool = True,
                        source_bag: str | Path | None = None, causes=None,
                        causes_error: str | None = None, config=None,
                        index: bool = True) -> dict:
    """
    Write one bag's report folder, once, from a finished analysis.

    Parameters
    ----------
    result : AnalysisResult
        Output of :func:`vibtx_ros.analysis.analyze_bag` (a partial or failed result
        gives ``report.json`` with its counts and error, and whatever else exists).
    directory : str or pathlib.Path
        Folder to create (or fill).
    plots : bool
        Also write the PNGs.
    source_bag : str or pathlib.Path, optional
        The bag the user gave, when the analysed one is a copy with the predictions
        added (``vibtx report``); titles and the page name it.
    causes : UpdateResult, optional
        The likely causes of the flagged bands
        (:func:`vibtx_ros.updating.identify.likely_causes`): ``likely_causes.json``,
        ``likely_causes.png`` and the section of ``report.json`` and the page.
    causes_error : str, optional
        Why the likely causes could not be estimated (``report.json`` says it under
        ``likely_causes``); ignored with ``causes``.
    config : dict, optional
        The validated model config (:attr:`Model.config
        <vibtx_ros.dynamics.model.Model>`): each parameter's words beside its name.
    index : bool
        Also write ``index.html`` (False: the caller writes it once its own files are
        in the folder, :func:`vibtx_ros.report.html.write_index`).

    Returns
    -------
    dict
        ``report.json`` as written (as JSON reads it back).
    """
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    files = ['report.json']
    z = _z(result.params.confidence)
    have_spectra = result.f.size > 0 and bool(result.channels)
    dead = not_excited(result)
    if have_spectra:
        files += _write_csvs(out, result, z, dead)
    source_bag = None if source_bag is None else printable(source_bag)  # shown, not opened
    if plots and have_spectra:
        files += _write_plots(out, result, z, dead, source_name(result, source_bag))
    doc = _report_doc(result, source_bag, dead, files)
    if causes is not None:
        doc = _with_causes(doc, causes, out, plots=plots, config=config)
    elif causes_error is not None:
        doc = jsonable(doc)
        doc['likely_causes'] = {'error': causes_error}
        doc['verdict'] = verdict(doc)
        doc['null_reasons'] = null_reasons(doc)
    doc = jsonable(doc)
    write_json(out / 'report.json', doc)
    if index:
        write_index(out)
    return doc


def _write_csvs(out: Path, result: AnalysisResult, z: float, dead: list[str]) -> list[str]:
    """Write the FRF CSV of every excited channel and the seat PSD CSV; their names."""
    files = []
    for ch in result.channels:
        if ch.name in dead:
            continue  # no estimate: no CSV of NaN (report.json says why)
        name = f'frf_{channel_slug(ch.name)}.csv'
        interrupt.check()
        _write_frf_csv(out / name, result.f, ch, z)
        files.append(name)
    _write_psd_csv(out / 'seat_psd.csv', result)
    return files + ['seat_psd.csv']


def _write_plots(out: Path, result: AnalysisResult, z: float, dead: list[str],
                 source: str) -> list[str]:
    """Write the PNGs of the analysis; their names."""
    files = []
    frf_figure = {}  # one figure for every channel's plot (same layout)
    for ch in result.channels:
        if ch.name in dead:
            continue
        name = f'frf_{channel_slug(ch.name)}.png'
        interrupt.check()
        _plots.plot_frf(out / name, result, ch, z, source, reuse=frf_figure)
        files.append(name)
    interrupt.check()
    _plots.plot_psd(out / 'seat_psd.png', result, source)
    files.append('seat_psd.png')
    if result.excerpt is not None and len(result.excerpt.t):
        interrupt.check()
        _plots.plot_time(out / 'timeseries.png', result, source)
        files.append('timeseries.png')
    if result.exposure:
        interrupt.check()
        _plots.plot_exposure(out / 'exposure.png', result, source)
        files.append('exposure.png')
    return files


def _report_doc(result: AnalysisResult, source_bag: str | None, dead: list[str],
                files: list[str]) -> dict:
    """Return ``report.json`` without the likely causes."""
    doc = result.to_dict()
    doc['source_bag'] = None if source_bag is None else str(source_bag)
    doc['not_excited'] = dead
    doc['notes'] = {ch.name: channel_notes(result, ch) for ch in result.channels}
    doc['exposure_verdict'] = exposure_verdicts(result)
    doc['exposure_verdict_wk'] = {w: exposure_verdict(result.exposure.of(w))
                                  for w in ('measured', 'predicted')} if result.exposure else {}
    doc['files'] = files + ['index.html']
    doc['analysis'] = analysis_words(result.status)
    doc['flag_count'] = flag_count(doc)
    doc['verdict'] = verdict(doc)
    doc['null_reasons'] = null_reasons(jsonable(doc))
    return doc


#: The keys of :meth:`UpdateResult.to_dict <vibtx_ros.updating.identify.UpdateResult.to_dict>`
#: that ``report.json`` holds under ``likely_causes`` (``likely_causes.json`` holds them all).
CAUSES_KEYS = ('status', 'verdict', 'adequacy', 'alternatives', 'bands', 'parameters',
               'changed', 'explanation', 'explanation_values', 'bands_hz',
               'residual_db_before', 'residual_db_after', 'flagged_bands_hz_before',
               'flagged_bands_hz_after', 'warnings')


def _with_causes(doc: dict, causes, out: Path, *, plots: bool, config) -> dict:
    """
    Write ``likely_causes.json`` (and its PNG); return ``report.json`` with the section.

    The document is the one written without causes as its JSON reads back, the section
    added, then the verdict and the reasons for the nulls said again (its first line
    names the causes).
    """
    d = causes.to_dict()
    add_labels(d, config)
    write_json(out / 'likely_causes.json', d)
    doc = jsonable(doc)
    doc['likely_causes'] = {k: d[k] for k in CAUSES_KEYS if k in d}
    doc['verdict'] = verdict(doc)
    doc['null_reasons'] = null_reasons(jsonable(doc))
    files = doc.setdefault('files', [])
    files.append('likely_causes.json')
    if plots and causes.sensitivity.get('dlnP'):
        _plots.plot_causes(out / 'likely_causes.png', causes)
        files.append('likely_causes.png')
    return doc


def add_labels(d: dict, config) -> dict:
    """
    Put each parameter's words (its config ``label``) beside its name in a causes dict.

    Parameters
    ----------
    d : dict
        :meth:`UpdateResult.to_dict <vibtx_ros.updating.identify.UpdateResult.to_dict>`.
    config : dict, str, pathlib.Path or None
        The model config (None: the names stay alone).

    Returns
    -------
    dict
        ``d``, its ``parameters`` each with ``label``.
    """
    if config is None:
        return d
    from vibtx_ros.dynamics.config import load_config  # noqa: PLC0415 -- start-up: dynamics.config

    cfg = config if isinstance(config, dict) else load_config(config)
    for p in d.get('parameters', []):
        p['label'] = label(cfg, p['name'])
    return d


def fleet_rows(results: Sequence[AnalysisResult]) -> list[dict]:
    """
    One summary row per bag (the columns of :data:`FLEET_COLUMNS`).

    Parameters
    ----------
    results : sequence of AnalysisResult
        Per-bag results.

    Returns
    -------
    list of dict
        JSON-ready rows.
    """
    rows = []
    for r in results:
        t, ex = r.time or TimeComparison(), r.exposure or ExposureComparison(SeatExposure())
        flagged = r.flagged
        worst = None
        for ch in r.channels:
            for b in ch.bands:
                if b.coherence > r.params.coherence_min and math.isfinite(b.mag_error_db):
                    if worst is None or abs(b.mag_error_db) > abs(worst[0]):
                        worst = (b.mag_error_db, f'{ch.name}@{b.fc:.3g}Hz')
        meas, pred = ex.measured, ex.predicted or SeatExposure()
        rows.append(jsonable({
            'bag': r.bag, 'status': r.status,
            'duration_s': r.grid.duration_s if r.grid else None,
            'compared_s': r.grid.compared_s if r.grid else None,
            'messages_read': sum(c.read for c in r.topics.values()),
            'messages_dropped': sum(c.dropped_total for c in r.topics.values()),
            'prediction': r.prediction.source if r.prediction else '',
            'rms_measured': t.rms_measured, 'rms_predicted': t.rms_predicted,
            'rms_error': t.rms_error, 'rel_rms_error': t.rel_rms_error,
            'correlation': t.correlation,
            'a_w_measured': meas.a_w, 'a_w_predicted': pred.a_w,
            'a_w_error_db': ex.error_db.a_w if ex.error_db is not None else None,
            'vdv_measured': meas.vdv, 'vdv_predicted': pred.vdv,
            'a8_measured': meas.a8, 'a8_predicted': pred.a8,
            'n_flagged': len(flagged),
            'flagged': ' '.join(f'{b.channel}@{b.band.fc:.3g}Hz' for b in flagged),
            'worst_band_error_db': worst[0] if worst else None,
            'worst_band': worst[1] if worst else '',
            'mimo_trusted': None if r.mimo is None else r.mimo.trusted,
            'n_warnings': len(r.warnings), 'error': r.error,
        }))
    return rows


def fleet_summary(results: Sequence[AnalysisResult]) -> dict:
    """
    Return ``fleet.json``: the bags counted by status and flags, one row per bag.

    Parameters
    ----------
    results : sequence of AnalysisResult
        Per-bag results.

    Returns
    -------
    dict
        ``n_bags``, ``status`` (counts), ``n_flagged_bags``, ``bags`` (:func:`fleet_rows`).
    """
    rows = fleet_rows(results)
    return {'n_bags': len(rows),
            'status': {s: sum(r['status'] == s for r in rows)
                       for s in ('ok', 'partial', 'error')},
            'n_flagged_bags': sum(1 for r in rows if r['n_flagged']),
            'bags': rows}


def write_fleet(results: Sequence[AnalysisResult], directory: str | Path) -> Path:
    """
    Write the fleet summary ``fleet.json`` and ``fleet.csv``.

    Parameters
    ----------
    results : sequence of AnalysisResult
        Per-bag results.
    directory : str or pathlib.Path
        Folder to create (or fill).

    Returns
    -------
    pathlib.Path
        The folder.
    """
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    summary = fleet_summary(results)
    write_json(out / 'fleet.json', summary)
    with (out / 'fleet.csv').open('w', newline='') as fh:
        w = csv.DictWriter(fh, fieldnames=FLEET_COLUMNS)
        w.writeheader()
        for r in summary['bags']:
            w.writerow({k: '' if r[k] is None else (f'{r[k]:.6g}' if isinstance(r[k], float)
                                                    else r[k]) for k in FLEET_COLUMNS})
    return out
