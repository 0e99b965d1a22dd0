"""
Report folders of the measured-versus-predicted analysis: JSON, CSV and plots.

:func:`write_report` writes one bag's :class:`~vibtx_ros.analysis.AnalysisResult`:

* ``report.json`` - every number: per-topic message counts (read, used, dropped by
  reason, gaps), grid and durations, parameters, per-channel 1/3-octave band table
  (magnitude error dB, phase error deg, FRAC, coherence, random-error bound, flags),
  peaks and half-power damping, MIMO conditioning, seat PSD levels, time-domain
  errors and the ISO 2631-1 exposure table;
* ``frf_<channel>.csv`` - estimated (H, H1, H2, bounds), predicted-signal and model FRFs
  with coherences, one row per frequency (Hz);
* ``seat_psd.csv`` - measured and predicted seat PSD, (m/s^2)^2/Hz;
* PNGs (matplotlib, Agg canvas, no pyplot state): ``frf_<channel>.png`` (magnitude with
  the random-error band, phase, coherence, band errors), ``seat_psd.png``,
  ``timeseries.png``, ``exposure.png``.

:func:`write_fleet` writes ``fleet.json`` and ``fleet.csv``: one row per bag.
"""

from __future__ import annotations

import csv
import json
import math
import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from vibtx_ros import interrupt
from vibtx_ros.analysis import AnalysisResult, ChannelResult
from vibtx_ros.jsonio import jsonable, write_json

__all__ = ['FLEET_COLUMNS', 'add_likely_causes', 'channel_slug', 'fleet_rows', 'write_fleet',
           'write_likely_causes', 'write_report', 'write_whatif_plot']

FLEET_COLUMNS = (
    'bag', 'status', 'duration_s', 'compared_s', 'messages_read', 'messages_dropped',
    'prediction', 'rms_measured', 'rms_predicted', 'rms_error', 'rel_rms_error',
    'correlation', 'a_w_measured', 'a_w_predicted', 'a_w_error_db', 'vdv_measured',
    'vdv_predicted', 'a8_measured', 'a8_predicted', 'n_flagged', 'flagged',
    'worst_band_error_db', 'worst_band', 'mimo_trusted', 'n_warnings', 'error',
)
COLORS = {'measured': '#1f4e9c', 'model': '#d1495b', 'predicted': '#edae49',
          'band': '#1f4e9c', 'flag': '#d1495b', 'untrusted': '#999999'}


def channel_slug(name: str, keep: str = '-', *, squeeze: bool = True) -> str:
    """
    File or topic name of a channel (``'hitch:wrench.force.z'`` -> ``'hitch_wrench_force_z'``).

    Characters other than ASCII letters, digits, ``_`` and those in ``keep``
    become ``_`` (a run of them one ``_`` with ``squeeze``); leading and
    trailing ``_`` are dropped.

    Parameters
    ----------
    name : str
        Channel name.
    keep : str
        Further characters kept as they are: ``'-'`` for file names; ``''`` for a
        ROS name token (letters, digits and ``_`` only).
    squeeze : bool
        Replace a run of other characters by a single ``_``, else each one.

    Returns
    -------
    str
        The slug.
    """
    run = '+' if squeeze else ''
    return re.sub(f'[^A-Za-z0-9_{re.escape(keep)}]{run}', '_', name).strip('_')


def _z(confidence: float) -> float:
    from scipy.stats import norm  # noqa: PLC0415

    return float(norm.ppf(0.5 + confidence / 2))


# --------------------------------------------------------------------------- CSV


def _bounds(mag: np.ndarray, eps: np.ndarray, z: float) -> tuple[np.ndarray, np.ndarray]:
    """
    Random-error band of ``|H|``: ``|H| / (1 + z eps)`` to ``|H| (1 + z eps)``.

    Log-symmetric, so it stays positive; to first order in ``eps`` it is the
    Bendat & Piersol interval ``|H| (1 +- z eps)``.
    """
    g = 1 + z * np.nan_to_num(eps, nan=np.inf, posinf=np.inf)
    return mag / g, mag * g


def _write_frf_csv(path: Path, f: np.ndarray, ch: ChannelResult, z: float) -> None:
    mag = np.abs(ch.H)
    lo, hi = _bounds(mag, ch.rel_error, z)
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


# --------------------------------------------------------------------------- plots


def _figure(w: float, h: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: PLC0415
    from matplotlib.figure import Figure  # noqa: PLC0415

    fig = Figure(figsize=(w, h), dpi=100)
    FigureCanvasAgg(fig)
    fig.subplots_adjust(left=0.11, right=0.97, top=0.92, bottom=0.08, hspace=0.12)
    return fig


def _shade_bands(ax, bands: list[dict], *, label: bool = True) -> None:
    """Red background on flagged bands, grey hatching on untrusted ones."""
    done = set()
    for b in bands:
        if b.get('flagged'):
            ax.axvspan(b['lo'], b['hi'], color=COLORS['flag'], alpha=0.12, lw=0,
                       label='flagged band' if label and 'f' not in done else None)
            done.add('f')
        elif b.get('trusted') is False:
            ax.axvspan(b['lo'], b['hi'], facecolor='none', edgecolor=COLORS['untrusted'],
                       hatch='//', lw=0, alpha=0.5,
                       label='MIMO untrusted' if label and 'u' not in done else None)
            done.add('u')


def _freq_axis(ax, res: AnalysisResult) -> None:
    from matplotlib.ticker import FixedLocator, NullFormatter  # noqa: PLC0415

    p = res.params
    lo, hi = p.band_lo_hz / 1.5, min(res.f[-1], p.f_keep_hz)
    ax.set_xscale('log')
    ax.set_xlim(lo, hi)
    ticks = [t for t in (0.2, 0.5, 1, 2, 5, 10, 20, 50, 100, 200) if lo <= t <= hi]
    ax.xaxis.set_major_locator(FixedLocator(ticks))
    ax.xaxis.set_major_formatter(lambda x, _pos: f'{x:g}')
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.grid(True, which='both', alpha=0.3)


def _error_bars(ax, bands: list[dict], p, key: str, bound_key: str | None = None) -> None:
    """
    Band errors as bars: red when flagged, pale when the coherence is too low to judge.

    The axis is limited to the errors that can be judged (at least twice the flag
    threshold); bars beyond it are clipped and marked with a triangle.
    """
    fc = np.array([b['fc'] for b in bands])
    err = np.array([np.nan if b.get(key) is None else b[key] for b in bands], dtype=float)
    coh = np.array([np.nan if b.get('coherence') is None else b['coherence'] for b in bands],
                   dtype=float)
    judged = np.isfinite(err) & (coh > p.coherence_min)
    lim = max(2 * p.error_db, 1.25 * float(np.max(np.abs(err[judged]))) if judged.any()
              else 0.0)
    shown = np.clip(np.nan_to_num(err), -lim, lim)
    colors = [COLORS['flag'] if b.get('flagged') else
              (COLORS['untrusted'] if b.get('trusted') is False else COLORS['measured'])
              for b in bands]
    alpha = np.where(judged, 0.85, 0.25)
    widths = np.array([b['hi'] - b['lo'] for b in bands]) * 0.8
    for x, y, w, c, a in zip(fc, shown, widths, colors, alpha, strict=True):
        ax.bar(x, y, width=w, color=c, alpha=a)
    if bound_key:
        bound = np.array([np.nan if b.get(bound_key) is None else b[bound_key]
                          for b in bands], dtype=float)
        ok = judged & np.isfinite(bound)
        ax.errorbar(fc[ok], shown[ok], yerr=bound[ok], fmt='none', ecolor='k', lw=0.7,
                    capsize=2)
    out = np.abs(np.nan_to_num(err)) > lim
    if out.any():
        ax.plot(fc[out], np.sign(err[out]) * lim * 0.93, marker='^', ls='none', ms=4,
                color='k', alpha=0.5)
    for sgn in (-1, 1):
        ax.axhline(sgn * p.error_db, color=COLORS['flag'], lw=0.8, ls=':')
    ax.axhline(0, color='k', lw=0.6)
    ax.set_ylim(-lim, lim)


def _plot_frf(path: Path, res: AnalysisResult, ch: ChannelResult, z: float) -> None:
    f = res.f
    p = res.params
    fig = _figure(8.5, 9.0)
    axm, axp, axc, axe = fig.subplots(4, 1, sharex=True,
                                      gridspec_kw={'height_ratios': [3, 1.6, 1.2, 1.4]})
    what = 'inertance' if ch.quantity == 'force' else 'transmissibility'
    unit = '-' if ch.unit == '1' else ch.unit
    mag = np.abs(ch.H)
    lo, hi = _bounds(mag, ch.rel_error, z)
    good = ch.coherence_used > p.coherence_min
    axm.fill_between(f, np.where(good, lo, np.nan), np.where(good, hi, np.nan),
                     color=COLORS['band'], alpha=0.2, lw=0,
                     label=f'random error, {100 * p.confidence:.0f} %')
    axm.plot(f, np.where(good, mag, np.nan), color=COLORS['measured'], lw=1.6,
             label=f'measured {ch.estimator.replace("_", " ").upper()}')
    axm.plot(f, mag, color=COLORS['measured'], lw=0.8, alpha=0.35,
             label=f'measured, coherence < {p.coherence_min:g}')
    axm.plot(f, np.abs(ch.H_model), color=COLORS['model'], lw=1.6, ls='--', label='model')
    axm.plot(f, np.where(good, np.abs(ch.H_pred), np.nan), color=COLORS['predicted'], lw=1.0,
             label='same estimate, predicted seat')
    # Scale to the model and the coherent part of the estimate (not to the noise).
    shown = np.concatenate([np.abs(ch.H_model), mag[good]])
    shown = shown[np.isfinite(shown) & (shown > 0)]
    if shown.size:
        axm.set_ylim(shown.min() / 3, shown.max() * 3)
    for key, style in (('measured', 'o'), ('model', 's')):
        pk = ch.peak.get(key, {})
        if pk and math.isfinite(pk.get('f_hz', math.nan)):
            axm.plot(pk['f_hz'], pk['magnitude'], style, mfc='none', ms=8,
                     color=COLORS[key], label=f'{key} peak {pk["f_hz"]:.2f} Hz, '
                     f'zeta {pk["zeta"]:.3f}')
    _shade_bands(axm, ch.bands)
    axm.set_yscale('log')
    axm.set_ylabel(f'|{"T" if ch.unit == "1" else "A"}| ({unit})')
    axm.set_title(f'{ch.name} -> seat acceleration: {what}\n{Path(res.bag).name}, model '
                  f'{res.model}, {res.spectral["n_avg"]} averages, '
                  f'df = {res.spectral["df"]:.3g} Hz', fontsize=10)
    axm.legend(fontsize=7, loc='best', ncols=2)
    ph = np.degrees(np.angle(ch.H))
    axp.plot(f, ph, color=COLORS['measured'], lw=0.6, alpha=0.35)
    axp.plot(f, np.where(good, ph, np.nan), color=COLORS['measured'], lw=1.2,
             label='measured')
    axp.plot(f, np.degrees(np.angle(ch.H_model)), color=COLORS['model'], lw=1.2, ls='--',
             label='model')
    _shade_bands(axp, ch.bands, label=False)
    axp.set_ylim(-185, 185)
    axp.set_yticks([-180, -90, 0, 90, 180])
    axp.set_ylabel('phase (deg)')
    axc.plot(f, ch.coherence, color=COLORS['measured'], lw=1.0, label='ordinary')
    if ch.estimator == 'mimo_h1':
        axc.plot(f, ch.coherence_used, color=COLORS['predicted'], lw=1.0, label='partial')
        if res.mimo is not None:
            axc.plot(f, res.mimo['multiple_coherence'], color='k', lw=0.8, alpha=0.6,
                     label='multiple')
    axc.axhline(p.coherence_min, color=COLORS['flag'], lw=0.8, ls=':',
                label=f'{p.coherence_min:g}')
    axc.set_ylim(0, 1.05)
    axc.set_ylabel('coherence (-)')
    axc.legend(fontsize=7, loc='lower left', ncols=4)
    _error_bars(axe, ch.bands, p, 'mag_error_db', bound_key='bound_db')
    axe.set_ylabel('measured / predicted\nband error (dB)')
    axe.set_xlabel('frequency (Hz)')
    for ax in (axm, axp, axc, axe):
        _freq_axis(ax, res)
    fig.savefig(path)


def _plot_psd(path: Path, res: AnalysisResult) -> None:
    s = res.seat
    p = res.params
    f = res.f
    fig = _figure(8.5, 6.5)
    ax, axe = fig.subplots(2, 1, sharex=True, gridspec_kw={'height_ratios': [3, 1.4]})
    ax.loglog(f, s['psd_measured'], color=COLORS['measured'], lw=1.4, label='measured')
    ax.loglog(f, s['psd_predicted'], color=COLORS['model'], lw=1.4, ls='--',
              label=f'predicted ({res.prediction.get("source", "?")})')
    _shade_bands(ax, s['bands'])
    ax.set_ylabel('seat acceleration PSD ((m/s²)²/Hz)')
    t = res.time
    ax.set_title(f'seat acceleration, {Path(res.bag).name}: r.m.s. measured '
                 f'{t.get("rms_measured", math.nan):.3g} m/s², predicted '
                 f'{t.get("rms_predicted", math.nan):.3g} m/s², correlation '
                 f'{t.get("correlation", math.nan):.3f}', fontsize=10)
    ax.legend(fontsize=8)
    _error_bars(axe, s['bands'], p, 'level_error_db')
    axe.set_ylabel('measured / predicted\n1/3-octave level (dB)')
    axe.set_xlabel('frequency (Hz)')
    for a in (ax, axe):
        _freq_axis(a, res)
    fig.savefig(path)


def write_whatif_plot(res, path: str | Path) -> Path:
    """
    Plot a what-if replay: seat PSD per configuration and their exposures.

    Parameters
    ----------
    res : ReplayResult
        :func:`vibtx_ros.updating.whatif.replay`'s result.
    path : str or pathlib.Path
        PNG file.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    path = Path(path)
    fig = _figure(8.5, 7.0)
    fig.subplots_adjust(right=0.88, bottom=0.12)
    ax, axb = fig.subplots(2, 1, gridspec_kw={'height_ratios': [3, 1.6], 'hspace': 0.35})
    ax.loglog(res.f_hz, res.psd['measured'], color='k', lw=1.6, label='measured')
    for r in res.rows:
        ax.loglog(res.f_hz, res.psd[r['label']], lw=1.2, ls='--', label=r['label'])
    ax.set_xlabel('frequency (Hz)')
    ax.set_ylabel('seat acceleration PSD ((m/s²)²/Hz)')
    ax.set_title(f'what if: {Path(res.bag).name}, {res.compared_s:.0f} s replayed',
                 fontsize=10)
    ax.legend(fontsize=8)
    labels = ['measured'] + [r['label'] for r in res.rows]
    a8 = [res.measured['a8']] + [r['a8'] for r in res.rows]
    vdv8 = [res.measured['vdv8']] + [r['vdv8'] for r in res.rows]
    x = np.arange(len(labels))
    axb.bar(x - 0.2, a8, 0.4, color=COLORS['measured'], label='A(8) (m/s²)')
    ax2 = axb.twinx()
    ax2.bar(x + 0.2, vdv8, 0.4, color=COLORS['predicted'], label='VDV(8) (m/s^1.75)')
    axb.axhline(0.5, color=COLORS['measured'], lw=0.8, ls=':')
    ax2.axhline(9.1, color=COLORS['predicted'], lw=0.8, ls=':')
    axb.set_xticks(x, labels, fontsize=8, rotation=10)
    axb.set_ylabel('A(8) (m/s²)')
    ax2.set_ylabel('VDV(8) (m/s^1.75)')
    axb.set_title('daily exposure (dotted: 2002/44/EC action values)', fontsize=9)
    fig.savefig(path)
    return path


def _plot_time(path: Path, res: AnalysisResult) -> None:
    ex = res.excerpt
    fig = _figure(9.0, 5.0)
    ax, axe = fig.subplots(2, 1, sharex=True, gridspec_kw={'height_ratios': [3, 1.3]})
    t = ex['t']
    m = ex['measured'] - np.mean(ex['measured'])
    pr = ex['predicted'] - np.mean(ex['predicted'])
    ax.plot(t, m, color=COLORS['measured'], lw=0.9, label='measured')
    ax.plot(t, pr, color=COLORS['model'], lw=0.9, alpha=0.85, label='predicted')
    ax.set_ylabel('seat acceleration (m/s²)\n(mean removed)')
    ax.set_title(f'seat acceleration excerpt, {Path(res.bag).name} (t from the grid start)',
                 fontsize=10)
    ax.legend(fontsize=8, loc='upper right')
    ax.grid(True, alpha=0.3)
    axe.plot(t, pr - m, color='k', lw=0.7)
    axe.set_ylabel('predicted -\nmeasured (m/s²)')
    axe.set_xlabel('time (s)')
    axe.grid(True, alpha=0.3)
    fig.savefig(path)


EXPOSURE_ROWS = (('a_w', 'a_w (weighted r.m.s.)', 'm/s²'), ('mtvv', 'MTVV (1 s)', 'm/s²'),
                 ('vdv', 'VDV', 'm/s¹·⁷⁵'), ('crest_factor', 'crest factor', '-'),
                 ('a8', 'A(8)', 'm/s²'), ('vdv8', 'VDV(8)', 'm/s¹·⁷⁵'))


def _plot_exposure(path: Path, res: AnalysisResult) -> None:
    ex = res.exposure
    fig = _figure(7.5, 2.9)
    ax = fig.subplots()
    ax.axis('off')
    rows = []
    for key, label, unit in EXPOSURE_ROWS:
        m = ex['measured'].get(key, math.nan)
        pr = ex['predicted'].get(key, math.nan)
        e = ex.get('error_db', {}).get(key)
        rows.append([label, unit, f'{m:.4g}', f'{pr:.4g}',
                     '' if e is None or not math.isfinite(e) else f'{e:+.2f}'])
    tab = ax.table(cellText=rows, colLabels=['ISO 2631-1 (Wk, k = 1)', 'unit', 'measured',
                                             'predicted', 'pred/meas (dB)'],
                   colWidths=[0.32, 0.12, 0.17, 0.17, 0.2], loc='center', cellLoc='center')
    tab.auto_set_font_size(False)
    tab.set_fontsize(9)
    tab.scale(1.0, 1.4)
    for (r, _c), cell in tab.get_celld().items():
        if r == 0:
            cell.set_facecolor('#dde5f2')
    ax.set_title(f'exposure, {Path(res.bag).name}: {ex["measured"].get("duration_s", 0):.1f} s '
                 f'compared, daily exposure {res.params.exposure_s / 3600:g} h; level '
                 f'measured: {ex["measured"].get("level") or "-"}, predicted: '
                 f'{ex["predicted"].get("level") or "-"}', fontsize=9)
    fig.savefig(path)


# --------------------------------------------------------------------------- entry points


def write_report(result: AnalysisResult, directory: str | Path, *, plots: bool = True) -> Path:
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
    if have_spectra:
        for ch in result.channels:
            name = f'frf_{channel_slug(ch.name)}.csv'
            interrupt.check()
            _write_frf_csv(out / name, result.f, ch, z)
            files.append(name)
        _write_psd_csv(out / 'seat_psd.csv', result)
        files.append('seat_psd.csv')
    if plots and have_spectra:
        for ch in result.channels:
            name = f'frf_{channel_slug(ch.name)}.png'
            interrupt.check()
            _plot_frf(out / name, result, ch, z)
            files.append(name)
        interrupt.check()
        _plot_psd(out / 'seat_psd.png', result)
        files.append('seat_psd.png')
        if result.excerpt.get('t') is not None and len(result.excerpt['t']):
            interrupt.check()
            _plot_time(out / 'timeseries.png', result)
            files.append('timeseries.png')
        if result.exposure:
            interrupt.check()
            _plot_exposure(out / 'exposure.png', result)
            files.append('exposure.png')
    doc = result.to_dict()
    doc['files'] = files
    write_json(out / 'report.json', doc)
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
        write_json(rep, doc)
        return None
    if causes is not None:
        write_likely_causes(causes, directory, plots=plots)
    return causes


def write_likely_causes(causes, directory: str | Path, *, plots: bool = True) -> Path:
    """
    Add the "likely causes" section to a report folder.

    Writes ``likely_causes.json`` (:meth:`~vibtx_ros.updating.identify.UpdateResult.to_dict`),
    ``likely_causes.png`` (where each candidate parameter acts on the seat, with the
    flagged bands, and the estimates with their 95 % intervals) and adds the table to
    ``report.json`` under ``likely_causes``.

    Parameters
    ----------
    causes : UpdateResult
        :func:`vibtx_ros.updating.identify.identify` on the report's bag.
    directory : str or pathlib.Path
        The report folder (holding ``report.json``).
    plots : bool
        Also write the PNG.

    Returns
    -------
    pathlib.Path
        The folder.
    """
    out = Path(directory)
    d = causes.to_dict()
    write_json(out / 'likely_causes.json', d)
    rep = out / 'report.json'
    doc = json.loads(rep.read_text()) if rep.exists() else {'files': []}
    doc['likely_causes'] = {k: d[k] for k in ('parameters', 'changed', 'explanation',
                                              'explanation_values', 'bands_hz',
                                              'residual_db_before', 'residual_db_after',
                                              'flagged_bands_hz_before',
                                              'flagged_bands_hz_after', 'warnings')}
    files = doc.setdefault('files', [])
    files.append('likely_causes.json')
    if plots and causes.sensitivity.get('dlnP'):
        _plot_causes(out / 'likely_causes.png', causes)
        files.append('likely_causes.png')
    write_json(rep, doc)
    return out


def _plot_causes(path: Path, causes) -> None:
    fig = _figure(10.0, 7.5)
    fig.subplots_adjust(left=0.3, right=0.72, hspace=0.35)
    ax, axe = fig.subplots(2, 1, gridspec_kw={'height_ratios': [3, 2]})
    f = causes.sensitivity['f_hz']
    for name, v in causes.sensitivity['dlnP'].items():
        lw, ls = (2.0, '-') if name in causes.explanation else (1.0, '--')
        ax.semilogx(f, v, lw=lw, ls=ls, label=name)
    for b in causes.bands:
        if b['flagged_before']:
            ax.axvspan(b['lo'], b['hi'], color=COLORS['flag'], alpha=0.12, lw=0)
    ax.axhline(0, color='k', lw=0.6)
    ax.set_xlabel('frequency (Hz)')
    ax.set_ylabel('d ln(seat PSD) / d ln(parameter)')
    ax.set_title('likely causes: where each parameter acts (shaded: flagged bands)',
                 fontsize=10)
    ax.legend(fontsize=7, loc='center left', bbox_to_anchor=(1.01, 0.5))
    est = [p for p in causes.parameters if p.identifiable]
    y = np.arange(len(est))
    lo = [p.ratio - p.ci95[0] / p.model for p in est]
    hi = [p.ci95[1] / p.model - p.ratio for p in est]
    axe.errorbar([p.ratio for p in est], y, xerr=[lo, hi], fmt='o', capsize=3,
                 color=COLORS['measured'])
    for k, p in enumerate(est):
        if p.changed:
            axe.plot(p.ratio, k, 'o', color=COLORS['flag'], ms=9)
    axe.axvline(1.0, color='k', lw=0.8)
    axe.set_yticks(y, [p.name for p in est], fontsize=8)
    axe.set_xlabel('estimate / model value (95 % interval; red: changed)')
    fig.savefig(path)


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
