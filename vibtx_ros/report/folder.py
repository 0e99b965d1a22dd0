# SPDX-License-Identifier: Apache-2.0
"""
Report folders of the measured-versus-predicted analysis: JSON, CSV, plots and a page.

:func:`write_report` writes one bag's :class:`~vibtx_ros.analysis.AnalysisResult`:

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
* ``index.html`` (:mod:`vibtx_ros.report.html`): the page a reader opens first.

``report.json`` opens its findings with ``verdict`` (:func:`vibtx_ros.report.verdict.verdict`:
one sentence a service engineer can act on), says whether the analysis completed in words
(``analysis``), counts the flagged bands of the seat level and of each channel
(``flag_count``), says next to each ``null`` why it is missing (``notes``, per channel:
:func:`vibtx_ros.report.text.channel_notes`) and where the exposure stands
(``exposure_verdict``).

:func:`write_fleet` writes ``fleet.json`` and ``fleet.csv``: one row per bag.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from vibtx_ros import interrupt
from vibtx_ros.analysis import AnalysisResult, ChannelResult
from vibtx_ros.jsonio import jsonable, write_json
from vibtx_ros.errors import printable
from vibtx_ros.report import plots as _plots
from vibtx_ros.report.html import write_index
from vibtx_ros.report.text import (channel_notes, exposure_verdict, not_excited, null_reasons,
                                   source_name)
from vibtx_ros.report.verdict import analysis_words, flag_count, verdict
from vibtx_ros.slug import channel_slug

__all__ = ['FLEET_COLUMNS', 'add_labels', 'add_likely_causes', 'fleet_rows', 'write_fleet',
           'write_likely_causes', 'write_report']

FLEET_COLUMNS = (
    'bag', 'status', 'duration_s', 'compared_s', 'messages_read', 'messages_dropped',
    'prediction', 'rms_measured', 'rms_predicted', 'rms_error', 'rel_rms_error',
    'correlation', 'a_w_measured', 'a_w_predicted', 'a_w_error_db', 'vdv_measured',
    'vdv_predicted', 'a8_measured', 'a8_predicted', 'n_flagged', 'flagged',
    'worst_band_error_db', 'worst_band', 'mimo_trusted', 'n_warnings', 'error',
)


def _z(confidence: float) -> float:
    from scipy.stats import norm  # noqa: PLC0415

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
    cols = {'f_hz': res.f, 'psd_measured': s['psd_measured'],
            'psd_predicted': s['psd_predicted'], 'coherence_pm': s['coherence_pm'],
            'H_pm_re': s['H_pm'].real, 'H_pm_im': s['H_pm'].imag}
    with path.open('w', newline='') as fh:
        fh.write('# seat acceleration PSD, (m/s^2)^2/Hz; H_pm: predicted -> measured\n')
        w = csv.writer(fh)
        w.writerow(cols)
        for row in zip(*cols.values(), strict=True):
            w.writerow([f'{v:.9g}' for v in row])


# --------------------------------------------------------------------------- entry points


def write_report(result: AnalysisResult, directory: str | Path, *, plots: bool = True,
                 source_bag: str | Path | None = None) -> Path:
    """
    Write one bag's report folder.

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

    Returns
    -------
    pathlib.Path
        The folder.
    """
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    files = ['report.json']
    z = _z(result.params.confidence)
    have_spectra = result.f.size > 0 and bool(result.channels)
    dead = not_excited(result)
    if have_spectra:
        for ch in result.channels:
            if ch.name in dead:
                continue  # no estimate: no CSV of NaN (report.json says why)
            name = f'frf_{channel_slug(ch.name)}.csv'
            interrupt.check()
            _write_frf_csv(out / name, result.f, ch, z)
            files.append(name)
        _write_psd_csv(out / 'seat_psd.csv', result)
        files.append('seat_psd.csv')
    source_bag = None if source_bag is None else printable(source_bag)  # shown, not opened
    source = source_name(result, source_bag)
    if plots and have_spectra:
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
        if result.excerpt.get('t') is not None and len(result.excerpt['t']):
            interrupt.check()
            _plots.plot_time(out / 'timeseries.png', result, source)
            files.append('timeseries.png')
        if result.exposure:
            interrupt.check()
            _plots.plot_exposure(out / 'exposure.png', result, source)
            files.append('exposure.png')
    doc = result.to_dict()
    doc['source_bag'] = None if source_bag is None else str(source_bag)
    doc['not_excited'] = dead
    doc['notes'] = {ch.name: channel_notes(result, ch) for ch in result.channels}
    doc['exposure_verdict'] = {w: exposure_verdict(result.exposure.get(w, {}))
                               for w in ('measured', 'predicted')} if result.exposure else {}
    doc['files'] = files + ['index.html']
    doc['analysis'] = analysis_words(result.status)
    doc['flag_count'] = flag_count(doc)
    doc['verdict'] = verdict(doc)
    doc['null_reasons'] = null_reasons(jsonable(doc))
    write_json(out / 'report.json', doc)
    write_index(out)
    return out


def add_likely_causes(result: AnalysisResult, bag: str | Path, config, directory: str | Path,
                      *, plots: bool = True):
    """
    Estimate the likely causes of a report's flagged bands and add them to its folder.

    Parameters
    ----------
    result : AnalysisResult
        The analysis of ``bag`` written to ``directory``.
    bag : str or pathlib.Path
        The bag.
    config : dict, str or pathlib.Path
        Its model config.
    directory : str or pathlib.Path
        The report folder.
    plots : bool
        Also write the PNG.

    Returns
    -------
    UpdateResult or None
        The estimates (:func:`vibtx_ros.updating.identify.likely_causes`); None when
        nothing was flagged or the bag cannot inform them (the reason then goes to
        ``report.json`` under ``likely_causes``).
    """
    from vibtx_ros.errors import VibtxError  # noqa: PLC0415
    from vibtx_ros.updating.identify import likely_causes  # noqa: PLC0415

    try:
        causes = likely_causes(result, bag, config)
    except VibtxError as exc:
        rep = Path(directory) / 'report.json'
        doc = json.loads(rep.read_text())
        doc['likely_causes'] = {'error': f'{type(exc).__name__}: {exc}'}
        doc['verdict'] = verdict(doc)
        doc['null_reasons'] = null_reasons(doc)
        write_json(rep, doc)
        if 'index.html' in doc.get('files', []):
            write_index(directory)
        return None
    if causes is not None:
        write_likely_causes(causes, directory, plots=plots, config=config)
    return causes


def write_likely_causes(causes, directory: str | Path, *, plots: bool = True,
                        config=None) -> Path:
    """
    Add the "likely causes" section to a report folder.

    Writes ``likely_causes.json`` (:meth:`~vibtx_ros.updating.identify.UpdateResult.to_dict`),
    ``likely_causes.png`` (where each candidate parameter acts on the seat, with the
    flagged bands, and the estimates with their 95 % intervals), adds the table to
    ``report.json`` under ``likely_causes`` and to ``index.html``.

    Parameters
    ----------
    causes : UpdateResult
        :func:`vibtx_ros.updating.identify.identify` on the report's bag.
    directory : str or pathlib.Path
        The report folder (holding ``report.json``).
    plots : bool
        Also write the PNG.
    config : dict, str or pathlib.Path, optional
        The model config: each parameter's ``label`` (its ``labels:`` words,
        :func:`vibtx_ros.dynamics.parameters.label`) goes beside its name.

    Returns
    -------
    pathlib.Path
        The folder.
    """
    out = Path(directory)
    d = causes.to_dict()
    add_labels(d, config)
    write_json(out / 'likely_causes.json', d)
    rep = out / 'report.json'
    doc = json.loads(rep.read_text()) if rep.exists() else {'files': []}
    doc['likely_causes'] = {k: d[k] for k in ('status', 'verdict', 'adequacy', 'alternatives',
                                              'bands', 'parameters', 'changed', 'explanation',
                                              'explanation_values', 'bands_hz',
                                              'residual_db_before', 'residual_db_after',
                                              'flagged_bands_hz_before',
                                              'flagged_bands_hz_after', 'warnings')
                            if k in d}
    doc['verdict'] = verdict(doc)
    doc['null_reasons'] = null_reasons(jsonable(doc))
    files = doc.setdefault('files', [])
    files.append('likely_causes.json')
    if plots and causes.sensitivity.get('dlnP'):
        _plots.plot_causes(out / 'likely_causes.png', causes)
        files.append('likely_causes.png')
    write_json(rep, doc)
    if 'index.html' in files:
        write_index(out)
    return out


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
    from vibtx_ros.dynamics.config import load_config  # noqa: PLC0415
    from vibtx_ros.dynamics.parameters import label  # noqa: PLC0415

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
        t, ex = r.time, r.exposure
        flagged = r.flagged
        worst = None
        for ch in r.channels:
            for b in ch.bands:
                if b.get('coherence', 0) > r.params.coherence_min and math.isfinite(
                        b.get('mag_error_db', math.nan)):
                    if worst is None or abs(b['mag_error_db']) > abs(worst[0]):
                        worst = (b['mag_error_db'], f'{ch.name}@{b["fc"]:.3g}Hz')
        meas = ex.get('measured', {})
        pred = ex.get('predicted', {})
        rows.append(jsonable({
            'bag': r.bag, 'status': r.status, 'duration_s': r.grid.get('duration_s'),
            'compared_s': r.grid.get('compared_s'),
            'messages_read': sum(c.get('read', 0) for c in r.topics.values()),
            'messages_dropped': sum(c.get('dropped_total', 0) for c in r.topics.values()),
            'prediction': r.prediction.get('source', ''),
            'rms_measured': t.get('rms_measured'), 'rms_predicted': t.get('rms_predicted'),
            'rms_error': t.get('rms_error'), 'rel_rms_error': t.get('rel_rms_error'),
            'correlation': t.get('correlation'),
            'a_w_measured': meas.get('a_w'), 'a_w_predicted': pred.get('a_w'),
            'a_w_error_db': ex.get('error_db', {}).get('a_w'),
            'vdv_measured': meas.get('vdv'), 'vdv_predicted': pred.get('vdv'),
            'a8_measured': meas.get('a8'), 'a8_predicted': pred.get('a8'),
            'n_flagged': len(flagged),
            'flagged': ' '.join(f'{b["channel"]}@{b["fc"]:.3g}Hz' for b in flagged),
            'worst_band_error_db': worst[0] if worst else None,
            'worst_band': worst[1] if worst else '',
            'mimo_trusted': None if r.mimo is None else r.mimo['trusted'],
            'n_warnings': len(r.warnings), 'error': r.error,
        }))
    return rows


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
    rows = fleet_rows(results)
    summary = {'n_bags': len(rows),
               'status': {s: sum(r['status'] == s for r in rows)
                          for s in ('ok', 'partial', 'error')},
               'n_flagged_bags': sum(1 for r in rows if r['n_flagged']),
               'bags': rows}
    write_json(out / 'fleet.json', summary)
    with (out / 'fleet.csv').open('w', newline='') as fh:
        w = csv.DictWriter(fh, fieldnames=FLEET_COLUMNS)
        w.writeheader()
        for r in rows:
            w.writerow({k: '' if r[k] is None else (f'{r[k]:.6g}' if isinstance(r[k], float)
                                                    else r[k]) for k in FLEET_COLUMNS})
    return out
