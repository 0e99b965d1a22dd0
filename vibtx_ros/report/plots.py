# SPDX-License-Identifier: Apache-2.0
"""
The report's PNGs (matplotlib, Agg canvas, no pyplot state).

Every mark has a legend entry; legends sit outside the axes (they never cover a
curve); numbers go through :func:`vibtx_ros.report.text.fmt`; titles name the signals
(topic and field), subtitles the bag. Magnitude axes are scaled to the model and the
coherent part of the estimate: the estimate where the coherence is too low to mean
anything is drawn faintly inside those limits and not beyond them.
"""

from __future__ import annotations

import contextlib
import io
import math
from pathlib import Path

import numpy as np

from vibtx_ros.analysis.exposure import TimeComparison
from vibtx_ros.dynamics.input_quantities import INPUT_QUANTITIES
from vibtx_ros.files.outputs import png_metadata
from vibtx_ros.report.text import exposure_verdict, fmt, signal_name
from vibtx_ros.signal.iso2631 import EAV_A8, EAV_VDV8, ELV_A8, ELV_VDV8

__all__ = ['COLORS', 'error_band', 'frf_plot_data', 'plot_causes', 'plot_exposure', 'plot_frf',
           'plot_psd', 'plot_time', 'seat_name', 'write_whatif_plot']

COLORS = {'measured': '#1f4e9c', 'model': '#d1495b', 'predicted': '#edae49',
          'band': '#1f4e9c', 'flag': '#d1495b', 'untrusted': '#999999'}
LEGEND = {'fontsize': 7, 'loc': 'upper left', 'bbox_to_anchor': (1.01, 1.0),
          'borderaxespad': 0.0, 'frameon': False}
#: axes titles at the top of the axes, where matplotlib's automatic placement puts them
#: when nothing is drawn above the axes (no top ticks, no offset text: none here), without
#: measuring every axis at each drawing to find that out
TITLE_Y = 1.0


def error_band(mag: np.ndarray, eps: np.ndarray, z: float) -> tuple[np.ndarray, np.ndarray]:
    """
    Random-error band of ``|H|``: ``|H| / (1 + z eps)`` to ``|H| (1 + z eps)``.

    Log-symmetric, so it stays positive; to first order in ``eps`` it is the
    Bendat & Piersol interval ``|H| (1 +- z eps)``.

    Parameters
    ----------
    mag : numpy.ndarray
        ``|H|``.
    eps : numpy.ndarray
        Normalized random error of ``|H|``, 1 sigma (NaN: unbounded).
    z : float
        Normal quantile of the confidence.

    Returns
    -------
    lower, upper : numpy.ndarray
        The band.
    """
    g = 1 + z * np.nan_to_num(eps, nan=np.inf, posinf=np.inf)
    return mag / g, mag * g


def seat_name(res) -> str:
    """Name the measured seat signal (topic and field), for titles."""
    s = res.seat
    return f'{s.topic} {s.message_field}'.strip() if s is not None else 'seat'


def _figure(w: float, h: float):
    from matplotlib.backends.backend_agg import (  # noqa: PLC0415 -- start-up: matplotlib
        FigureCanvasAgg)
    from matplotlib.figure import Figure  # noqa: PLC0415 -- start-up: matplotlib

    fig = Figure(figsize=(w, h), dpi=100)
    FigureCanvasAgg(fig)
    fig.subplots_adjust(left=0.1, right=0.74, top=0.92, bottom=0.08, hspace=0.14)
    return fig


#: inches drawn around a figure: the legends outside the axes and the titles fit in it
_MARGIN_IN = 1.5
#: zlib level of the PNGs: the same pixels; level 1 writes an FRF plot in a quarter of
#: the time of the default 6 (0.19 s vs 0.72 s measured) for a file 8 % larger
PNG_ZLIB = {'compress_level': 1}


@contextlib.contextmanager
def _ticks_once(fig):
    """
    Compute each axis' ticks once while ``fig`` is drawn (or measured), not at every ask.

    matplotlib's ``Axis._update_ticks`` (locate, format and place every tick: the
    costliest part of drawing these figures) runs again each time a drawing asks for the
    ticks: for the axis itself, its label and its offset text, eight times an axis in a
    draw and a tight box; ``Axis._get_ticklabel_bboxes`` measures their labels as often.
    Nothing they depend on (limits, scale, locators, formatters, the renderer) changes
    inside one drawing, so the first answer is the answer: the same Tick objects, the
    same boxes, the PNG byte for byte the same (measured: 384 calls of ``_update_ticks``
    -> 96 for a report's 8 PNGs, 15 % of their drawing time). Each drawing (the
    ``savefig``, then the tight box in other figure coordinates) has its own answers. A
    matplotlib without these methods: drawn as it draws.
    """
    memo = []
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            for name in _TICK_METHODS:
                fn = getattr(axis, name, None)
                if fn is not None:
                    setattr(axis, name, _once(fn))
                    memo.append((axis, name))
    try:
        yield
    finally:
        for axis, name in memo:
            axis.__dict__.pop(name, None)


#: the Axis methods :func:`_ticks_once` answers once per drawing: the ticks, and the boxes
#: of their labels (asked for the same ticks and renderer by the axis label and offset text)
_TICK_METHODS = ('_update_ticks', '_get_ticklabel_bboxes')


def _once(fn):
    """Return ``fn`` answering its first call's result for the same arguments ever after."""
    got = {}

    def once(*args, **kw):
        if kw:
            return fn(*args, **kw)
        key = tuple(id(a) for a in args)
        if key not in got:
            got[key] = (args, fn(*args))   # the arguments kept: their ids stay theirs
        return got[key][1]
    return once


def _save(fig, path: Path) -> None:
    """
    Write ``fig`` cropped to its tight bounding box (the legends outside the axes too).

    The figure is drawn once, with a margin around it, and the PNG cut out of that
    picture: the box of ``bbox_inches='tight', pad_inches=0.15``, its corner on a
    whole pixel (the picture is the one ``savefig`` draws for that box). The box is
    measured with the renderer that drew, so text laid out for the drawing is not
    laid out again; a figure drawn again on the same canvas (:func:`plot_frf`
    ``reuse``) keeps that renderer and its text. Content beyond the margin: the
    box is given to ``savefig`` instead.
    """
    from matplotlib.image import imsave  # noqa: PLC0415 -- start-up: matplotlib
    from matplotlib.transforms import Bbox  # noqa: PLC0415 -- start-up: matplotlib

    dpi = fig.dpi
    w, h = fig.get_size_inches()
    m = _MARGIN_IN
    raw = io.BytesIO()
    with _ticks_once(fig):
        fig.savefig(raw, format='rgba', bbox_inches=Bbox.from_extents(-m, -m, w + m, h + m))
    canvas_w, canvas_h = fig.canvas.renderer.get_canvas_width_height()
    with _ticks_once(fig):
        box = fig.get_tightbbox(fig.canvas.renderer).padded(0.15)
    x0, y0 = math.floor(box.x0 * dpi), math.floor(box.y0 * dpi)
    nx, ny = int(box.width * dpi), int(box.height * dpi)
    left, top = x0 + round(m * dpi), canvas_h - (y0 + round(m * dpi)) - ny
    if left < 0 or top < 0 or left + nx > canvas_w or top + ny > canvas_h:
        fig.savefig(path, bbox_inches=box, format='png', metadata=png_metadata(),
                    pil_kwargs=dict(PNG_ZLIB))
        return
    img = np.frombuffer(raw.getbuffer(), np.uint8).reshape(int(canvas_h), int(canvas_w), 4)
    imsave(path, img[top:top + ny, left:left + nx], format='png', origin='upper', dpi=dpi,
           metadata=png_metadata(), pil_kwargs=dict(PNG_ZLIB))


def _shade_bands(ax, bands: list[dict], *, label: bool = True) -> None:
    """Red background on flagged bands, grey hatching on MIMO-untrusted ones."""
    done = set()
    for b in bands:
        if b.get('flagged'):
            ax.axvspan(b['lo'], b['hi'], color=COLORS['flag'], alpha=0.12, lw=0,
                       label='flagged band' if label and 'f' not in done else None)
            done.add('f')
        elif b.get('trusted') is False and b.get('basis') != 'none':
            ax.axvspan(b['lo'], b['hi'], facecolor='none', edgecolor=COLORS['untrusted'],
                       hatch='//', lw=0, alpha=0.5,
                       label='MIMO untrusted (SISO compared)' if label and 'u' not in done
                       else None)
            done.add('u')


def _x_range(res) -> tuple[float, float]:
    p = res.params
    return p.band_lo_hz / 1.5, min(res.f[-1], p.f_keep_hz)


def _band_range(res) -> tuple[float, float]:
    """Return the band of interest, Hz: ``band_lo_hz`` to ``band_hi_hz`` of the analysis."""
    p = res.params
    return p.band_lo_hz, min(res.f[-1], p.band_hi_hz)


def _freq_axis(ax, res, x_range: tuple[float, float] | None = None) -> None:
    from matplotlib.ticker import (  # noqa: PLC0415 -- start-up: matplotlib
        FixedLocator, NullFormatter)

    lo, hi = x_range or _x_range(res)
    ax.set_xscale('log')
    ax.set_xlim(lo, hi)
    ticks = [t for t in (0.2, 0.5, 1, 2, 5, 10, 20, 50, 100, 200) if lo <= t <= hi]
    ax.xaxis.set_major_locator(FixedLocator(ticks))
    ax.xaxis.set_major_formatter(lambda x, _pos: f'{x:g}')
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.grid(True, which='both', alpha=0.3)


def _error_bars(ax, bands: list[dict], p, key: str, bound_key: str | None = None) -> None:
    """
    Band errors as bars, with a legend for every kind of mark.

    Blue: judged (coherence above the threshold) and not flagged; red: flagged; grey:
    MIMO untrusted (the SISO estimates are compared); pale: coherence too low to
    judge; dotted hatching: a model mode narrower than the resolution lies in the band
    (the seat level is not flagged there). The axis is limited to the errors that can
    be judged (at least twice the flag threshold); bars beyond it are clipped and
    marked with a triangle.
    """
    from matplotlib.lines import Line2D  # noqa: PLC0415 -- start-up: matplotlib
    from matplotlib.patches import Patch  # noqa: PLC0415 -- start-up: matplotlib

    fc = np.array([b['fc'] for b in bands])
    err = np.array([np.nan if b.get(key) is None else b[key] for b in bands], dtype=float)
    coh = np.array([np.nan if b.get('coherence') is None else b['coherence'] for b in bands],
                   dtype=float)
    judged = np.isfinite(err) & (coh > p.coherence_min)
    lim = max(2 * p.error_db, 1.25 * float(np.max(np.abs(err[judged]))) if judged.any()
              else 0.0)
    shown = np.clip(np.nan_to_num(err), -lim, lim)
    kinds = ['flag' if b.get('flagged') else
             ('untrusted' if b.get('trusted') is False else 'measured') for b in bands]
    widths = np.array([b['hi'] - b['lo'] for b in bands]) * 0.8
    limited = np.array([bool(b.get('resolution_limited')) and key == 'level_error_db'
                        for b in bands])
    for x, y, w, k, j, h in zip(fc, shown, widths, kinds, judged, limited, strict=True):
        ax.bar(x, y, width=w, color=COLORS[k], alpha=0.85 if j else 0.25,
               hatch='...' if h else None, edgecolor='white' if h else None, lw=0)
    handles = []
    names = {'measured': 'not flagged', 'flag': 'flagged',
             'untrusted': 'MIMO untrusted (SISO compared)'}
    for k in ('measured', 'flag', 'untrusted'):
        if any(kk == k and j for kk, j in zip(kinds, judged, strict=True)):
            handles.append(Patch(color=COLORS[k], alpha=0.85, label=names[k]))
    pale = [k for k, j, e in zip(kinds, judged, err, strict=True) if not j and np.isfinite(e)]
    if pale:
        handles.append(Patch(color=COLORS[max(set(pale), key=pale.count)], alpha=0.25,
                             label=f'pale: coherence ≤ {p.coherence_min:g}, not judged'))
    if (limited & np.isfinite(err)).any():
        handles.append(Patch(facecolor=COLORS['measured'], alpha=0.85, hatch='...',
                             edgecolor='white', label='a mode narrower than the resolution:'
                             ' not flagged'))
    if bound_key:
        bound = np.array([np.nan if b.get(bound_key) is None else b[bound_key]
                          for b in bands], dtype=float)
        ok = judged & np.isfinite(bound)
        if ok.any():
            ax.errorbar(fc[ok], shown[ok], yerr=bound[ok], fmt='none', ecolor='k', lw=0.7,
                        capsize=2)
            handles.append(Line2D([], [], color='k', lw=0.7, marker='|', ms=6,
                                  label='random-error bound, 95 %'))
    out = np.abs(np.nan_to_num(err)) > lim
    if out.any():
        ax.plot(fc[out], np.sign(err[out]) * lim * 0.93, marker='^', ls='none', ms=4,
                color='k', alpha=0.5)
        handles.append(Line2D([], [], marker='^', ls='none', ms=4, color='k', alpha=0.5,
                              label=f'beyond the axis (|error| > {fmt(lim)} dB)'))
    if not np.isfinite(err).any():
        handles.append(Patch(facecolor='none', edgecolor='none',
                             label='no band has a value'))
    for sgn in (-1, 1):
        ax.axhline(sgn * p.error_db, color=COLORS['flag'], lw=0.8, ls=':')
    handles.append(Line2D([], [], color=COLORS['flag'], lw=0.8, ls=':',
                          label=f'flag threshold ±{p.error_db:g} dB'))
    ax.axhline(0, color='k', lw=0.6)
    ax.set_ylim(-lim, lim)
    ax.legend(handles=handles, **LEGEND)


def _magnitude_limits(res, curves: list[np.ndarray],
                      x_range: tuple[float, float] | None = None) -> tuple[float, float] | None:
    """Log-axis limits holding ``curves`` (model, coherent data) over the plotted range."""
    lo, hi = x_range or _x_range(res)
    inx = (res.f >= lo) & (res.f <= hi)
    vals = np.concatenate([np.abs(c)[inx] for c in curves])
    vals = vals[np.isfinite(vals) & (vals > 0)]
    if not vals.size:
        return None
    return float(vals.min()) / 3, float(vals.max()) * 3


def _on_curve(f: np.ndarray, y: np.ndarray, x: float) -> float:
    """Height of a drawn curve at ``x``: linear between its lines on log-log axes."""
    ok = np.isfinite(y) & (y > 0)
    i = int(np.searchsorted(f, x))
    if i < 1 or i >= f.size or not (ok[i - 1] and ok[i]):
        return math.nan
    t = (math.log(x) - math.log(f[i - 1])) / (math.log(f[i]) - math.log(f[i - 1]))
    return float(math.exp((1 - t) * math.log(y[i - 1]) + t * math.log(y[i])))


def frf_plot_data(res, ch, z: float) -> dict:
    """
    Say what the magnitude panel of a channel's FRF plot draws: curves, markers, limits.

    The curve the comparison judges is drawn boldly: the MIMO H1 where it is trusted in
    most bands, else the SISO H1 (``peak.comparison.basis``); an estimate that is
    not judged (the MIMO H1 where it is untrusted) is drawn thin and dashed, and says
    so. The model FRF is drawn dashed; where the SISO estimate is judged, the model as
    that estimator sees it (:attr:`ChannelResult.H_model_siso`) beside it, dotted. Each
    peak marker names the curve it sits on. The axes hold the band of interest
    (``band_lo_hz`` to ``band_hi_hz``) only: above it the road has no content.

    Parameters
    ----------
    res : AnalysisResult
        The analysis.
    ch : ChannelResult
        The channel (one with an estimate).
    z : float
        Normal quantile of the confidence of the random-error band.

    Returns
    -------
    dict
        ``curves``: list of ``{key, label, y, style, judged}`` (``y`` = ``|H|`` on
        ``res.f``, NaN where not drawn); ``band``: ``(lower, upper)`` of the judged
        estimate's random error where coherent, or None; ``markers``: list of ``{key,
        curve, f_hz, magnitude, y, label}`` (``y``: the drawn curve's height at ``f_hz``,
        where the marker is drawn; ``magnitude``: the peak's, from the parabola through
        the lines around it); ``xlim``, ``ylim``.
    """
    p = res.params
    matched = (ch.peak is None or ch.peak.matched or ch.estimator != 'mimo_h1')
    mimo = ch.estimator == 'mimo_h1'
    if matched:
        H, coh, rel, Hp = ch.H, ch.coherence_used, ch.rel_error, ch.H_pred
        name = ch.estimator.replace('_', ' ').upper()
    else:
        H, coh, Hp = ch.H1, ch.coherence, ch.H1_pred
        rel = ch.rel_error_siso if ch.rel_error_siso is not None else ch.rel_error
        name = 'SISO H1'
    if Hp is None:
        Hp = ch.H_pred
    xlim = _band_range(res)
    mag = np.abs(H)
    good = coh > p.coherence_min
    ylim = _magnitude_limits(res, [ch.H_model, np.where(good, mag, np.nan)], xlim)
    faint = mag if ylim is None else np.where((mag >= ylim[0]) & (mag <= ylim[1]), mag, np.nan)
    n_bands = sum(1 for b in ch.bands if b.basis != 'none')
    n_untrusted = sum(1 for b in ch.bands if b.trusted is False and b.basis != 'none')
    curves = [
        {'key': 'measured', 'y': np.where(good, mag, np.nan), 'judged': True,
         'label': f'measured {name} (judged), coherence > {p.coherence_min:g}',
         'style': {'color': COLORS['measured'], 'lw': 2.0}},
        {'key': 'measured_low', 'y': np.where(good, np.nan, faint), 'judged': False,
         'label': f'measured {name}, coherence ≤ {p.coherence_min:g} (within the axes)',
         'style': {'color': COLORS['measured'], 'lw': 0.8, 'alpha': 0.35}},
    ]
    if mimo and not matched:
        um = np.abs(ch.H)
        if ylim is not None:
            um = np.where((um >= ylim[0]) & (um <= ylim[1]), um, np.nan)
        curves.append({'key': 'untrusted', 'y': um, 'judged': False,
                       'label': f'measured MIMO H1: untrusted in {n_untrusted} of {n_bands} '
                                'bands, not judged',
                       'style': {'color': COLORS['untrusted'], 'lw': 0.8, 'ls': '--'}})
    curves.append({'key': 'model', 'y': np.abs(ch.H_model), 'judged': False,
                   'label': 'model FRF', 'style': {'color': COLORS['model'], 'lw': 1.6,
                                                   'ls': '--'}})
    if not matched and ch.H_model_siso is not None:
        curves.append({'key': 'model_siso', 'y': np.abs(ch.H_model_siso), 'judged': False,
                       'label': 'model as SISO H1 sees it (correlated inputs)',
                       'style': {'color': COLORS['model'], 'lw': 1.0, 'ls': ':'}})
    curves.append({'key': 'predicted', 'y': np.where(good, np.abs(Hp), np.nan),
                   'judged': False, 'label': f'{name} of the predicted seat',
                   'style': {'color': COLORS['predicted'], 'lw': 1.0}})
    on = {'measured': 'measured', 'model': 'model', 'model_siso': 'model_siso',
          'predicted': 'predicted'}
    words = {'measured': f'measured {name} peak', 'model': 'model FRF peak',
             'model_siso': 'model (as SISO H1) peak', 'predicted': 'predicted peak'}
    style = {'measured': 'o', 'model': 's', 'model_siso': 'D', 'predicted': 'v'}
    drawn = {c['key']: c['y'] for c in curves}
    markers = []
    for key in ('measured', 'model', 'model_siso', 'predicted'):
        pk = getattr(ch.peak, key) if ch.peak is not None else None
        y = drawn.get(on[key])
        if y is not None and pk is not None and math.isfinite(pk.f_hz):
            at = _on_curve(res.f, y, pk.f_hz)
            if not math.isfinite(at):
                continue
            markers.append({'key': key, 'curve': on[key], 'f_hz': pk.f_hz, 'y': at,
                            'magnitude': pk.magnitude, 'marker': style[key],
                            'label': f'{words[key]} {fmt(pk.f_hz)} Hz, '
                                     f'zeta {fmt(pk.zeta)}'})
    band = None
    if good.any():
        lo, hi = error_band(mag, rel, z)
        band = (np.where(good, lo, np.nan), np.where(good, hi, np.nan))
    return {'curves': curves, 'markers': markers, 'band': band, 'xlim': xlim, 'ylim': ylim,
            'name': name, 'H': H, 'good': good}


def _clear(axes) -> None:
    """Empty reused axes: no artist, legend or data limits left, autoscaling on."""
    for ax in axes:
        for a in [*ax.lines, *ax.collections, *ax.patches, *ax.texts]:
            a.remove()
        ax.containers.clear()
        if ax.get_legend() is not None:
            ax.get_legend().remove()
        ax.relim()
        ax.set_autoscale_on(True)


def _frf_axes(reuse: dict | None):
    """Return the FRF figure and its four axes: new, or those of the last call, emptied."""
    if reuse is not None and 'frf' in reuse:
        fig, axes = reuse['frf']
        _clear(axes)
        return fig, axes
    fig = _figure(10.5, 9.0)
    axes = fig.subplots(4, 1, sharex=True,
                        gridspec_kw={'height_ratios': [3, 1.6, 1.2, 1.4]})
    if reuse is not None:
        reuse['frf'] = (fig, axes)
    return fig, axes


def plot_frf(path: Path, res, ch, z: float, source: str, *, reuse: dict | None = None) -> None:
    """
    Plot one channel: magnitude, phase, coherence, band errors.

    Parameters
    ----------
    path : pathlib.Path
        PNG file.
    res : AnalysisResult
        The analysis.
    ch : ChannelResult
        The channel (one with an estimate).
    z : float
        Normal quantile of the confidence of the random-error band.
    source : str
        The bag, for the subtitle (:func:`vibtx_ros.report.text.source_name`).
    reuse : dict, optional
        Keeps the figure for the next channel's plot (same layout: its axes and ticks
        are reused, emptied, instead of built again); one dict per report.
    """
    f = res.f
    p = res.params
    fig, (axm, axp, axc, axe) = _frf_axes(reuse)
    kind = INPUT_QUANTITIES.get(ch.quantity)
    what = kind.frf_kind if kind is not None else 'transmissibility'
    unit = '-' if ch.unit == '1' else ch.unit
    data = frf_plot_data(res, ch, z)
    good = data['good']
    if data['band'] is not None:
        axm.fill_between(f, *data['band'], color=COLORS['band'], alpha=0.2, lw=0,
                         label=f'random error, {100 * p.confidence:.0f} %')
    for c in data['curves']:
        if np.isfinite(c['y']).any() or c['key'] in ('model', 'measured'):
            axm.plot(f, c['y'], label=c['label'], **c['style'])
    if data['ylim'] is not None:
        axm.set_ylim(*data['ylim'])
    colors = {'measured': COLORS['measured'], 'model': COLORS['model'],
              'model_siso': COLORS['model'], 'predicted': COLORS['predicted']}
    for m in data['markers']:
        axm.plot(m['f_hz'], m['y'], m['marker'], mfc='none', ms=8,
                 color=colors[m['key']], label=m['label'])
    rows = [b.to_dict() for b in ch.bands]   # the band helpers take rows as the seat's
    _shade_bands(axm, rows)
    axm.set_yscale('log')
    axm.set_ylabel(f'|{"T" if ch.unit == "1" else "A"}| ({unit})')
    axm.set_title(f'{signal_name(ch)} -> {seat_name(res)}: {what}\n{source}, model '
                  f'{res.model}, {res.spectral.n_avg} averages, '
                  f'df = {fmt(res.spectral.df)} Hz', fontsize=10, y=TITLE_Y)
    axm.legend(**LEGEND)
    ph = np.degrees(np.angle(data['H']))
    axp.plot(f, np.where(good, np.nan, ph), color=COLORS['measured'], lw=0.6, alpha=0.35,
             label=f'measured, coherence ≤ {p.coherence_min:g}')
    if good.any():
        axp.plot(f, np.where(good, ph, np.nan), color=COLORS['measured'], lw=1.2,
                 label='measured')
    axp.plot(f, np.degrees(np.angle(ch.H_model)), color=COLORS['model'], lw=1.2, ls='--',
             label='model')
    _shade_bands(axp, rows, label=False)
    axp.set_ylim(-185, 185)
    axp.set_yticks([-180, -90, 0, 90, 180])
    axp.set_ylabel('phase (deg)')
    axp.legend(**LEGEND)
    axc.plot(f, ch.coherence, color=COLORS['measured'], lw=1.0, label='ordinary')
    if ch.estimator == 'mimo_h1':
        axc.plot(f, ch.coherence_used, color=COLORS['predicted'], lw=1.0, label='partial')
        if res.mimo is not None:
            axc.plot(f, res.mimo.multiple_coherence, color='k', lw=0.8, alpha=0.6,
                     label='multiple (all inputs)')
    axc.axhline(p.coherence_min, color=COLORS['flag'], lw=0.8, ls=':',
                label=f'threshold {p.coherence_min:g}')
    axc.set_ylim(0, 1.05)
    axc.set_ylabel('coherence (-)')
    axc.legend(**LEGEND)
    _error_bars(axe, rows, p, 'mag_error_db', bound_key='bound_db')
    axe.set_ylabel('measured / predicted\nband error (dB)')
    axe.set_xlabel('frequency (Hz)')
    for ax in (axm, axp, axc, axe):
        _freq_axis(ax, res, data['xlim'])
    _save(fig, path)


def plot_psd(path: Path, res, source: str) -> None:
    """
    Plot the measured and predicted seat PSD and their 1/3-octave level error.

    Parameters
    ----------
    path : pathlib.Path
        PNG file.
    res : AnalysisResult
        The analysis.
    source : str
        The bag, for the subtitle.
    """
    s = res.seat
    p = res.params
    f = res.f
    fig = _figure(10.5, 6.5)
    ax, axe = fig.subplots(2, 1, sharex=True, gridspec_kw={'height_ratios': [3, 1.4]})
    rows = [b.to_dict() for b in s.bands]   # the band helpers take report.json's rows
    ax.loglog(f, s.psd_measured, color=COLORS['measured'], lw=1.4, label='measured')
    ax.loglog(f, s.psd_predicted, color=COLORS['model'], lw=1.4, ls='--',
              label=f'predicted ({res.prediction.source if res.prediction else "?"})')
    lim = _magnitude_limits(res, [s.psd_measured, s.psd_predicted])
    if lim is not None:
        # seven decades: a predicted PSD that falls to nothing where the inputs end
        # leaves the axis at the bottom instead of flattening everything else
        ax.set_ylim(max(lim[0], lim[1] * 1e-7), lim[1])
    _shade_bands(ax, rows)
    ax.set_ylabel('PSD ((m/s²)²/Hz)')
    t = res.time or TimeComparison()
    ax.set_title(f'{seat_name(res)}: measured vs predicted PSD\n{source}: r.m.s. measured '
                 f'{fmt(t.rms_measured)} m/s², predicted '
                 f'{fmt(t.rms_predicted)} m/s², correlation '
                 f'{fmt(t.correlation, "unit")}', fontsize=10, y=TITLE_Y)
    ax.legend(**LEGEND)
    _error_bars(axe, rows, p, 'level_error_db')
    axe.set_ylabel('measured / predicted\n1/3-octave level (dB)')
    axe.set_xlabel('frequency (Hz)')
    for a in (ax, axe):
        _freq_axis(a, res)
    _save(fig, path)


def plot_time(path: Path, res, source: str) -> None:
    """
    Plot the excerpt of measured and predicted seat acceleration and their difference.

    Parameters
    ----------
    path : pathlib.Path
        PNG file.
    res : AnalysisResult
        The analysis (with an excerpt).
    source : str
        The bag, for the subtitle.
    """
    ex = res.excerpt
    fig = _figure(10.5, 5.0)
    ax, axe = fig.subplots(2, 1, sharex=True, gridspec_kw={'height_ratios': [3, 1.3]})
    t = ex.t
    m = ex.measured - np.mean(ex.measured)
    pr = ex.predicted - np.mean(ex.predicted)
    ax.plot(t, m, color=COLORS['measured'], lw=0.9, label='measured')
    ax.plot(t, pr, color=COLORS['model'], lw=0.9, alpha=0.85, label='predicted')
    ax.set_ylabel('acceleration (m/s²)\n(mean removed)')
    ax.set_title(f'{seat_name(res)}: measured vs predicted, the {fmt(t[-1] - t[0])} s with '
                 f'the most vibration\n{source} (t from the grid start)', fontsize=10,
                 y=TITLE_Y)
    ax.legend(**LEGEND)
    ax.grid(True, alpha=0.3)
    axe.plot(t, pr - m, color='k', lw=0.7, label='predicted - measured')
    axe.set_ylabel('difference (m/s²)')
    axe.set_xlabel('time (s)')
    axe.grid(True, alpha=0.3)
    axe.legend(**LEGEND)
    _save(fig, path)


def plot_exposure(path: Path, res, source: str) -> None:
    """
    Plot the daily exposure, A(8) and VDV(8) measured and predicted, against 2002/44/EC.

    Parameters
    ----------
    path : pathlib.Path
        PNG file.
    res : AnalysisResult
        The analysis (with an exposure).
    source : str
        The bag, for the title.
    """
    ex = res.exposure
    fig = _figure(9.0, 2.3)
    fig.subplots_adjust(left=0.1, right=0.98, top=0.72, bottom=0.22, wspace=0.35)
    axes = fig.subplots(1, 2)
    who = ('measured', 'predicted')
    for ax, key, name, unit, action, limit in (
            (axes[0], 'a8', 'A(8)', 'm/s²', EAV_A8, ELV_A8),
            (axes[1], 'vdv8', 'VDV(8)', 'm/s¹·⁷⁵', EAV_VDV8, ELV_VDV8)):
        vals = [_exposure_value(ex.of(w), key) for w in who]
        y = np.arange(len(who))
        ax.barh(y, np.nan_to_num(vals), color=[COLORS['measured'], COLORS['model']],
                height=0.6)
        for k, v in enumerate(vals):
            ax.text(np.nan_to_num(v), k, f' {fmt(v)}', va='center', fontsize=8)
        ax.axvline(action, color=COLORS['predicted'], lw=1.2, ls='--')
        ax.axvline(limit, color=COLORS['flag'], lw=1.2, ls='--')
        ax.text(action, -0.75, f'action {action:g}', fontsize=7, ha='center',
                color='#8a6100')
        ax.text(limit, -0.75, f'limit {limit:g}', fontsize=7, ha='center',
                color=COLORS['flag'])
        top = max([limit] + [v for v in vals if math.isfinite(v)]) * 1.22
        ax.set_xlim(0, top)
        ax.set_ylim(-1.0, 1.6)
        ax.set_yticks(y, who, fontsize=8)
        ax.invert_yaxis()   # measured on top
        ax.set_xlabel(f'{name} ({unit})', fontsize=8)
        ax.tick_params(axis='x', labelsize=7)
    words = {w: exposure_verdict(ex.of(w)) for w in who}
    fig.suptitle(f'daily exposure ({res.params.exposure_s / 3600:g} h, ISO 2631-1 Wk, '
                 f'Directive 2002/44/EC), {source}, {fmt(ex.measured.duration_s)} s '
                 f'compared\nmeasured {words["measured"]}; predicted {words["predicted"]}',
                 fontsize=8.5)
    _save(fig, path)


def _exposure_value(e, key: str) -> float:
    """Value ``key`` of a SeatExposure, NaN where there is none."""
    v = getattr(e, key) if e is not None else None
    return math.nan if v is None else v


def plot_causes(path: Path, causes) -> None:
    """
    Plot where each candidate parameter acts on the seat PSD and the estimates.

    Parameters
    ----------
    path : pathlib.Path
        PNG file.
    causes : UpdateResult
        The likely causes (:func:`vibtx_ros.updating.identify.likely_causes`).
    """
    from matplotlib.patches import Patch  # noqa: PLC0415 -- start-up: matplotlib

    fig = _figure(10.0, 7.5)
    fig.subplots_adjust(left=0.3, right=0.72, hspace=0.35)
    ax, axe = fig.subplots(2, 1, gridspec_kw={'height_ratios': [3, 2]})
    f = causes.sensitivity['f_hz']
    for name, v in causes.sensitivity['dlnP'].items():
        lw, ls = (2.0, '-') if name in causes.explanation else (1.0, '--')
        ax.semilogx(f, v, lw=lw, ls=ls, label=name + (' (explanation)' if name in
                                                       causes.explanation else ''))
    flagged = [b for b in causes.bands if b['flagged_before']]
    for b in flagged:
        ax.axvspan(b['lo'], b['hi'], color=COLORS['flag'], alpha=0.12, lw=0)
    handles, _ = ax.get_legend_handles_labels()
    if flagged:
        handles.append(Patch(color=COLORS['flag'], alpha=0.12, label='flagged band'))
    ax.axhline(0, color='k', lw=0.6)
    ax.set_xlabel('frequency (Hz)')
    ax.set_ylabel('d ln(seat PSD) / d ln(parameter)')
    ax.set_title('likely causes: where each parameter acts on the seat', fontsize=10,
                 y=TITLE_Y)
    ax.legend(handles=handles, **LEGEND)
    est = [p for p in causes.parameters if p.identifiable]
    y = np.arange(len(est))
    lo = [p.ratio - p.ci95[0] / p.model for p in est]
    hi = [p.ci95[1] / p.model - p.ratio for p in est]
    axe.errorbar([p.ratio for p in est], y, xerr=[lo, hi], fmt='o', capsize=3,
                 color=COLORS['measured'], label='estimate / model, 95 % interval')
    changed = [k for k, p in enumerate(est) if p.changed]
    if changed:
        axe.plot([est[k].ratio for k in changed], changed, 'o', color=COLORS['flag'], ms=9,
                 label='changed')
    axe.axvline(1.0, color='k', lw=0.8, label='model value')
    axe.set_yticks(y, [p.name for p in est], fontsize=8)
    axe.set_xlabel('estimate / model value')
    axe.legend(**LEGEND)
    _save(fig, path)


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
    ax.set_title(f'what if: {Path(res.bag).name}, {fmt(res.compared_s)} s replayed',
                 fontsize=10)
    ax.legend(**LEGEND)
    labels = ['measured'] + [r['label'] for r in res.rows]
    a8 = [res.measured['a8']] + [r['a8'] for r in res.rows]
    vdv8 = [res.measured['vdv8']] + [r['vdv8'] for r in res.rows]
    x = np.arange(len(labels))
    axb.bar(x - 0.2, a8, 0.4, color=COLORS['measured'], label='A(8) (m/s²)')
    ax2 = axb.twinx()
    ax2.bar(x + 0.2, vdv8, 0.4, color=COLORS['predicted'], label='VDV(8) (m/s^1.75)')
    axb.axhline(EAV_A8, color=COLORS['measured'], lw=0.8, ls=':')
    ax2.axhline(EAV_VDV8, color=COLORS['predicted'], lw=0.8, ls=':')
    axb.set_xticks(x, labels, fontsize=8, rotation=10)
    axb.set_ylabel('A(8) (m/s²)')
    ax2.set_ylabel('VDV(8) (m/s^1.75)')
    axb.set_title('daily exposure (dotted: 2002/44/EC action values)', fontsize=9)
    _save(fig, path)
    return path
