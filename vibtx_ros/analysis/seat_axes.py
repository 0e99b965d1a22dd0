# SPDX-License-Identifier: Apache-2.0
r"""
The seat's three axes and the floor under it: ISO 2631-1 per axis, the Directive, SEAT %.

**Where each axis is read**: :func:`vibtx_ros.sensors.axes.axis_sources` (seat z the
first output, x the fore-aft output, y beside z measured only, the floor the output
``floor``). Each axis is read through the mounting layer
(:class:`~vibtx_ros.signal.mounting.Mount`): ``gravity: orientation`` removes g along the
orientation's vertical from each component it reads, and otherwise the DC blocker and the
per-run mean remove it (a level seat carries it on z only).

**What is computed** (:func:`seat_axes`), over the compared rows where every measured seat
axis is valid, in runs of 1 s or more (each run's mean removed, the runs combined as one
exposure as :func:`~vibtx_ros.analysis.exposure.exposure_over` does): per axis a_w, MTVV,
VDV, crest factor with ``Wd`` (x, y) or ``Wk`` (z) and the health factors k 1.4, 1.4, 1.0;
then :func:`vibtx_ros.signal.whole_body.exposure_of_axes` gives A(8) and VDV(8) from the
highest axis, the vector sum a_v and the level with its deciding axis, for the measured
axes and for the predicted ones (z, x). SEAT % (ISO 10326-1: vertical, ``Wk``, seat a_w over
floor a_w, and the VDV form) for the measured records and for the model's predicted seat
and floor (:func:`vibtx_ros.signal.whole_body.effectiveness_of`). An axis whose topic or
field is missing, dead or constant is "no measurement" with the reason, an output whose
prediction is 0 or constant over the compared rows "not predicted"; the others go on.

Accelerations are in m/s^2, VDV in m/s^1.75, times in s, rates in Hz.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace

import numpy as np

from vibtx_ros.analysis.liveness import dead_stretches, signal_state, stretch_warnings
from vibtx_ros.sensors.axes import SEAT_BASE, AxisSource, axis_sources
from vibtx_ros.analysis.rows import row_runs
from vibtx_ros.errors import SignalError
from vibtx_ros.signal import gridding
from vibtx_ros.signal.highpass import highpass
from vibtx_ros.signal.iso2631 import Exposure, exposure_level, exposure_metrics
from vibtx_ros.signal.whole_body import (AXES, AxisExposure, SeatEffectiveness,
                                         ThreeAxisExposure, effectiveness_of, exposure_of_axes)

__all__ = ['SEAT_BASE', 'AxisRow', 'AxisSource', 'SeatAxes', 'SeatPercent', 'axis_sources',
           'combined_exposure', 'predicted_axes', 'seat_axes']

#: Axes compared predicted vs measured: the values of each.
_ERROR_KEYS = ('a_w', 'vdv', 'a8', 'vdv8')


def _set(obj, nested: tuple[str, ...] = ()) -> dict:
    """Return the fields of ``obj`` that are set (not ``None``), in order; ``nested`` as dicts."""
    d = {f.name: v for f in fields(obj) if (v := getattr(obj, f.name)) is not None}
    for name in nested:
        if name in d:
            d[name] = d[name].to_dict()
    return d


@dataclass(frozen=True)
class AxisRow:
    """
    One seat axis: its measured and predicted ISO 2631-1 values, compared.

    Attributes
    ----------
    axis, weighting : str
        ``'x'`` / ``'Wd'`` ... ``'z'`` / ``'Wk'``.
    k : float
        Health factor.
    source : str
        The measured topic and value (``''``: none).
    output : str
        The model output predicting it (``''``: measured only).
    measured, predicted : AxisExposure or None
        The values (``None``: no measurement, not predicted, or not reached).
    no_measurement, not_predicted : str or None
        Why a value is missing.
    error_db : dict of str to float or None
        Predicted over measured, ``20 log10``, dB, of ``a_w, vdv, a8, vdv8``.
    """

    axis: str
    weighting: str
    k: float
    source: str = ''
    output: str = ''
    measured: AxisExposure | None = None
    predicted: AxisExposure | None = None
    no_measurement: str | None = None
    not_predicted: str | None = None
    error_db: dict[str, float] | None = None

    def to_dict(self) -> dict:
        """Return the values set as a JSON-ready dict (``report.json`` ``axes.axes.<axis>``)."""
        return _set(self, nested=('measured', 'predicted'))


@dataclass(frozen=True)
class SeatPercent:
    """
    SEAT % of the seat (ISO 10326-1, vertical, ``Wk``), measured and predicted.

    Attributes
    ----------
    measured, predicted : SeatEffectiveness or None
        ``seat_pct`` (r.m.s., the headline), ``seat_vdv_pct`` and the values they come
        from (``None``: no measurement / not predicted).
    no_measurement, not_predicted : str or None
        Why one is missing.
    floor : str
        Where the floor is read (topic and value).
    """

    measured: SeatEffectiveness | None = None
    predicted: SeatEffectiveness | None = None
    no_measurement: str | None = None
    not_predicted: str | None = None
    floor: str = ''

    def to_dict(self) -> dict:
        """Return the values set as a JSON-ready dict (``report.json`` ``axes.seat_pct``)."""
        return _set(self, nested=('measured', 'predicted'))


def _headline(e: ThreeAxisExposure) -> dict:
    return {'deciding_axis': e.deciding_axis, 'deciding_metric': e.deciding_metric,
            'level': e.level, 'a8': e.a8, 'a8_axis': e.a8_axis, 'vdv8': e.vdv8,
            'vdv8_axis': e.vdv8_axis, 'a_v': e.a_v, 'silent': list(e.silent)}


@dataclass(frozen=True)
class SeatAxes:
    """
    The seat's axes and SEAT % of one record (:attr:`AnalysisResult.axes`).

    Attributes
    ----------
    axes : tuple of AxisRow
        x, y, z.
    measured, predicted : ThreeAxisExposure or None
        The Directive's exposure over the measured and over the predicted axes (the
        deciding axis, A(8), VDV(8), a_v, level); ``None``: no axis measured / predicted.
    no_measurement : str or None
        Why there is no measured exposure.
    seat_pct : SeatPercent or None
        SEAT %.
    exposure_s : float
        Daily exposure duration, s.
    duration_s : float
        Time the measured values are over, s.
    runs : int
        Runs combined.
    warnings : tuple of str
        A clipped axis.
    """

    axes: tuple[AxisRow, ...]
    measured: ThreeAxisExposure | None = None
    predicted: ThreeAxisExposure | None = None
    no_measurement: str | None = None
    seat_pct: SeatPercent | None = None
    exposure_s: float = 8 * 3600.0
    duration_s: float = 0.0
    runs: int = 0
    warnings: tuple[str, ...] = field(default=())

    def axis(self, name: str) -> AxisRow:
        """Return the row of axis ``name`` (KeyError: not an axis)."""
        for r in self.axes:
            if r.axis == name:
                return r
        raise KeyError(name)

    def predicted_summary(self) -> dict:
        """
        Return the predicted axes in brief (``vibtx whatif --json`` ``configurations[].axes``).

        The deciding axis, A(8), VDV(8) with their axes, a_v and level; ``a_w`` per predicted
        axis, why the others are not (``not_predicted``); SEAT % and its VDV form (``None``:
        no floor output).
        """
        d = _headline(self.predicted) if self.predicted is not None else {
            'deciding_axis': None}
        d['a_w'] = {r.axis: r.predicted.a_w for r in self.axes if r.predicted is not None}
        d['not_predicted'] = {r.axis: r.not_predicted for r in self.axes
                              if r.predicted is None}
        p = self.seat_pct.predicted if self.seat_pct is not None else None
        d['seat_pct'] = p.seat_pct if p is not None else None
        d['seat_vdv_pct'] = p.seat_vdv_pct if p is not None else None
        return d

    def to_dict(self) -> dict:
        """Return ``report.json``'s ``axes``: the deciding axis first, the table, SEAT %."""
        d = _headline(self.measured) if self.measured is not None else {
            'deciding_axis': None, 'level': 'no measurement'}
        if self.no_measurement:
            d['no_measurement'] = self.no_measurement
        d.update(exposure_s=self.exposure_s, duration_s=self.duration_s, runs=self.runs,
                 axes={r.axis: r.to_dict() for r in self.axes},
                 predicted=_headline(self.predicted) if self.predicted is not None else {},
                 seat_pct=self.seat_pct.to_dict() if self.seat_pct is not None else {})
        return d


def combined_exposure(a: np.ndarray, runs: list[tuple[int, int]], fs: float, kind: str,
                      k: float, exposure_s: float) -> Exposure:
    """
    ISO 2631-1 values of one axis over runs of rows, combined as one exposure.

    Each run is evaluated on its own (mean removed,
    :func:`~vibtx_ros.signal.iso2631.exposure_metrics`); several combine as
    :func:`~vibtx_ros.analysis.exposure.exposure_over` combines the vertical (the same
    arithmetic: its values for z, k = 1, to the bit): energy-weighted a_w, fourth-power
    sum of VDV, the largest MTVV and peak.

    Parameters
    ----------
    a : numpy.ndarray
        ``(n,)`` acceleration, m/s^2.
    runs : list of (int, int)
        ``[start, stop)`` rows (at least one).
    fs : float
        Sample rate, Hz.
    kind : str
        ``'Wk'`` or ``'Wd'``.
    k : float
        Health factor.
    exposure_s : float
        Daily exposure duration, s.

    Returns
    -------
    Exposure
        The values.
    """
    parts = [(i1 - i0, exposure_metrics(a[i0:i1] - np.mean(a[i0:i1]), fs, kind=kind, k=k,
                                        exposure_s=exposure_s)) for i0, i1 in runs]
    if len(parts) == 1:
        return parts[0][1]
    n_tot = sum(n for n, _ in parts)
    a_w = math.sqrt(sum(n * float(m.a_w) ** 2 for n, m in parts) / n_tot)
    vdv = sum(float(m.vdv) ** 4 for _, m in parts) ** 0.25
    t_meas = n_tot / fs
    a8 = k * a_w * math.sqrt(exposure_s / 28800.0)
    vdv8 = k * vdv * (exposure_s / t_meas) ** 0.25
    mtvv = max(float(m.mtvv) for _, m in parts)
    def per_a_w(x: float, a: float = a_w) -> float:   # runs of zeros: no ratio to a_w
        return x / a if a > 0 else math.nan

    return Exposure(a_w_running=float(parts[-1][1].a_w_running), a_w=a_w, mtvv=mtvv,
                    peak=max(float(m.peak) for _, m in parts),
                    crest_factor=per_a_w(max(float(m.crest_factor) * float(m.a_w)
                                             for _, m in parts)),
                    mtvv_ratio=per_a_w(mtvv), vdv=vdv,
                    vdv_ratio=per_a_w(vdv, a_w * t_meas ** 0.25),
                    a8=a8, vdv8=vdv8, duration_s=t_meas, excluded_s=0.0, n_samples=n_tot,
                    level=exposure_level(a8, vdv8))


@dataclass(frozen=True)
class AxisData:
    """
    One axis on the analysis grid (:func:`seat_axes`' input).

    Attributes
    ----------
    source : AxisSource
        Where it is read.
    values : numpy.ndarray or None
        ``(n,)`` measured values on the grid, after the DC blocker (``None``: no
        measurement).
    raw : numpy.ndarray or None
        ``(n,)`` the same before the DC blocker (the liveness check).
    valid : numpy.ndarray or None
        ``(n,)`` rows where it is valid.
    predicted : numpy.ndarray or None
        ``(n,)`` the model's prediction of it (``None``: not predicted).
    no_measurement : str
        Why there is no measurement (``''``: there is).
    not_predicted : str
        Why it is not predicted.
    stuck : tuple of str
        Its stretches dead or frozen part-way, left out of ``valid``
        (:func:`~vibtx_ros.analysis.liveness.stretch_warnings`).
    """

    source: AxisSource
    values: np.ndarray | None
    raw: np.ndarray | None
    valid: np.ndarray | None
    predicted: np.ndarray | None
    no_measurement: str = ''
    not_predicted: str = ''
    stuck: tuple[str, ...] = ()


def _error_db(m: AxisExposure, p: AxisExposure) -> dict[str, float]:
    out = {}
    for key in _ERROR_KEYS:
        a, b = getattr(m, key), getattr(p, key)
        out[key] = float(20 * np.log10(b / a)) if a > 0 and b > 0 else math.nan
    return out


def _alive(d: AxisData, ok: np.ndarray, warnings: list[str]) -> str:
    """Why the measured axis is no measurement over the compared rows ('' : alive)."""
    if d.values is None:
        return d.no_measurement
    rows = ok & d.valid
    if not rows.any():
        return f'{d.source.label}: no valid value over the compared rows'
    ref = None
    if d.predicted is not None:
        p = d.predicted[rows]
        ref = float(np.sqrt(np.mean((p - np.mean(p)) ** 2)))
    state = signal_state(d.raw[rows], reference_rms=ref)
    if state is None:
        return ''
    if state[0] == 'clipped':
        warnings.append(f'{d.source.label} is clipped: {state[1]}; its exposure is distorted')
        return ''
    return f'{d.source.label} is {state[0]}: {state[1]}'


def _predicted_alive(d: AxisData, ok: np.ndarray) -> AxisData:
    """
    Return ``d`` without its prediction where that is 0 or constant over the compared rows.

    A prediction of nothing (a recorded topic of zeros, inputs without signal) has no
    level: read as one it would give errors of -300 dB and a SEAT % of 0.
    """
    if d.predicted is None or not ok.any():
        return d
    state = signal_state(d.predicted[ok], sensor=False)
    if state is None or state[0] not in ('dead', 'constant'):
        return d
    name = d.source.output.name if d.source.output is not None else d.source.key
    return replace(d, predicted=None,
                   not_predicted=f'the prediction of output {name!r} is {state[0]}: {state[1]}')


def _runs(rows: np.ndarray, fs: float) -> list[tuple[int, int]]:
    return [r for r in row_runs(rows) if r[1] - r[0] >= int(fs)]


def _three(per: list[AxisExposure], exposure_s: float) -> tuple[ThreeAxisExposure | None, str]:
    if not per:
        return None, 'no seat axis is measured'
    try:
        return exposure_of_axes(per, exposure_s), ''
    except SignalError as exc:
        return None, str(exc)


def _seat_pct(seat_z: AxisData, floor: AxisData, rows: np.ndarray, fs: float,
              exposure_s: float, floor_dead: str) -> SeatPercent:
    """SEAT % measured (over the rows the floor is valid too) and predicted."""
    if not floor.source.topic and floor.source.no_source:
        return SeatPercent(no_measurement=floor.source.no_source,
                           not_predicted=floor.source.not_predicted)
    kw = {'floor': floor.source.label}

    def pct(a, b, runs):
        return effectiveness_of(combined_exposure(a, runs, fs, 'Wk', 1.0, exposure_s),
                                combined_exposure(b, runs, fs, 'Wk', 1.0, exposure_s))

    runs = _runs(rows, fs)
    if floor.predicted is None or seat_z.predicted is None or not runs:
        kw['not_predicted'] = (floor.not_predicted or seat_z.not_predicted
                               or 'no compared run of 1 s or more')
    else:
        try:
            kw['predicted'] = pct(seat_z.predicted, floor.predicted, runs)
        except SignalError as exc:
            kw['not_predicted'] = str(exc)
    why = floor_dead or seat_z.no_measurement
    if not why:
        m_runs = _runs(rows & floor.valid, fs)
        if not m_runs:
            why = f'{floor.source.label}: no valid run of 1 s or more beside the seat'
        else:
            try:
                kw['measured'] = pct(seat_z.values, floor.values, m_runs)
            except SignalError as exc:
                why = f'{floor.source.label}: {exc}'
    if why:
        kw['no_measurement'] = why
    return SeatPercent(**kw)


def seat_axes(data: dict[str, AxisData], ok: np.ndarray, fs: float,
              exposure_s: float) -> SeatAxes:
    """
    Return the per-axis exposure, the Directive's verdict over the axes, and SEAT %.

    Parameters
    ----------
    data : dict of str to AxisData
        ``seat.x``, ``seat.y``, ``seat.z``, ``floor.z`` on the analysis grid.
    ok : numpy.ndarray of bool
        ``(n,)`` the compared rows.
    fs : float
        Grid rate, Hz.
    exposure_s : float
        Daily exposure duration, s.

    Returns
    -------
    SeatAxes
        The values; an axis without measurement has its reason.
    """
    warnings: list[str] = [w for d in data.values() for w in d.stuck]
    data = {key: _predicted_alive(d, ok) for key, d in data.items()}
    # the seat's vertical was judged by the analysis itself (its liveness, its warnings)
    dead = {key: d.no_measurement if key == 'seat.z' else _alive(d, ok, warnings)
            for key, d in data.items()}
    live = [f'seat.{ax}' for ax in AXES if not dead[f'seat.{ax}']]
    rows = ok.copy()
    for key in live:
        rows &= data[key].valid
    runs = _runs(rows, fs)
    out_rows, meas, pred = [], [], []
    for ax in AXES:
        d = data[f'seat.{ax}']
        kind, k = AXES[ax]
        kw = {'source': d.source.label if d.source.mount is not None else '',
              'output': d.source.output.name if d.source.output is not None else ''}
        m = p = None
        if dead[d.source.key]:
            kw['no_measurement'] = dead[d.source.key]
        elif not runs:
            kw['no_measurement'] = 'no valid run of 1 s or more on every measured seat axis'
        else:
            m = AxisExposure(ax, kind, k, combined_exposure(d.values, runs, fs, kind, k,
                                                            exposure_s))
            meas.append(m)
        if d.predicted is None:
            kw['not_predicted'] = d.not_predicted
        elif runs:
            p = AxisExposure(ax, kind, k, combined_exposure(d.predicted, runs, fs, kind, k,
                                                            exposure_s))
            pred.append(p)
        if m is not None and p is not None:
            kw['error_db'] = _error_db(m, p)
        out_rows.append(AxisRow(ax, kind, k, measured=m, predicted=p, **kw))
    measured, why = _three(meas, exposure_s)
    predicted, _ = _three(pred, exposure_s)
    pct = _seat_pct(data['seat.z'], data['floor.z'], rows, fs, exposure_s, dead['floor.z'])
    return SeatAxes(tuple(out_rows), measured, predicted, why or None, pct, float(exposure_s),
                    sum(b - a for a, b in runs) / fs, len(runs), tuple(warnings))


def dc_blocked_axis(x: np.ndarray, valid: np.ndarray, fs: float, window_s: float) -> np.ndarray:
    """Return ``x`` with the predictor's DC blocker over each valid run (as the seat has it)."""
    y = np.where(valid, x, np.nan)
    for a, b in row_runs(valid):
        y[a:b] = highpass(x[a:b], fs, window_s, start='mean')
    return y


def on_grid(grid, stream, max_gap_s: float) -> tuple[np.ndarray, np.ndarray]:
    """
    Place one cleaned stream on an existing grid's rows (its lattice ``n / fs``).

    Parameters
    ----------
    grid : Grid
        The analysis grid (:func:`~vibtx_ros.analysis.grid.make_grid`).
    stream : Stream
        One column, cleaned (:func:`~vibtx_ros.signal.cleaning.clean_samples`).
    max_gap_s : float
        Longest gap bridged, s.

    Returns
    -------
    values, valid : numpy.ndarray
        ``(n,)`` values (NaN where invalid) and validity on the grid's rows.
    """
    values = np.full(grid.n, np.nan)
    valid = np.zeros(grid.n, dtype=bool)
    try:
        al = gridding.grid([stream], grid.fs, max_gap_s=max_gap_s)
    except SignalError:
        return values, valid
    i0 = int(round(al.t[0] * grid.fs)) - int(round(grid.t[0] * grid.fs))
    a, b = max(i0, 0), min(i0 + al.n, grid.n)
    if a < b:
        values[a:b] = al.X[a - i0:b - i0, 0]
        valid[a:b] = al.valid[a - i0:b - i0]
    return values, valid


def axis_data(sources: tuple[AxisSource, ...], streams: dict, grid, seat: tuple,
              predicted: dict[str, np.ndarray], params) -> dict[str, AxisData]:
    """
    Put every axis on the analysis grid, DC-blocked as the seat's vertical is.

    Parameters
    ----------
    sources : tuple of AxisSource
        :func:`axis_sources`.
    streams : dict
        ``key -> Stream`` read, or ``key -> str``: why not (:attr:`Inputs.axes`).
    grid : Grid
        The analysis grid.
    seat : tuple
        ``(values, raw, dead)``: the seat's vertical as the analysis has it (after and
        before the DC blocker) and why it is no measurement (``''``).
    predicted : dict of str to numpy.ndarray
        The model's predictions on the grid, by output name (the seat's first).
    params : AnalysisParams
        ``max_gap_s``, ``dc_window_s``.

    Returns
    -------
    dict of str to AxisData
        By :attr:`AxisSource.key`.
    """
    out = {}
    for src in sources:
        name = src.output.name if src.output is not None else ''
        pred = predicted.get(name)
        not_pred = src.not_predicted or ('' if pred is not None else
                                         f'output {name!r} has no prediction here (only the '
                                         'engine predicts every output: a custom predictor '
                                         'gives the seat vertical)')
        if src.key == 'seat.z':
            values, raw, dead = seat
            valid = np.isfinite(values)
            out[src.key] = AxisData(src, None if dead else values, raw, valid, pred, dead,
                                    not_pred)
            continue
        st = streams.get(src.key, src.no_source or 'not read')
        if isinstance(st, str):
            out[src.key] = AxisData(src, None, None, None, pred, st, not_pred)
            continue
        raw, valid = on_grid(grid, st, params.max_gap_s)
        valid &= grid.valid
        # dead or frozen part-way: the stretch is not valid (its DC blocker restarts after)
        stuck = dead_stretches(raw[:, None], valid[:, None], grid.fs,
                               [(st.topic, st.fields[0] if st.fields else src.label)])
        for s in stuck:
            valid[s.start:s.stop] = False
        values = dc_blocked_axis(raw, valid, grid.fs, params.dc_window_s)
        out[src.key] = AxisData(src, values, raw, valid, pred, '', not_pred,
                                tuple(stretch_warnings(stuck)))
    return out


def predicted_axes(model, predicted: dict[str, np.ndarray], ok: np.ndarray, fs: float,
                   exposure_s: float) -> SeatAxes:
    """
    Return the axes of a model's predictions alone (``vibtx whatif``: nothing measured).

    Parameters
    ----------
    model : Model
        Its outputs (:func:`~vibtx_ros.sensors.axes.axis_sources`).
    predicted : dict of str to numpy.ndarray
        ``(n,)`` per output name, the seat's first.
    ok : numpy.ndarray of bool
        ``(n,)`` the rows compared (runs of 1 s or more count).
    fs : float
        Rate, Hz.
    exposure_s : float
        Daily exposure duration, s.

    Returns
    -------
    SeatAxes
        ``predicted`` and SEAT % predicted; every measured value "no measurement".
    """
    data = {}
    for src in axis_sources(model):
        pred = predicted.get(src.output.name) if src.output is not None else None
        data[src.key] = AxisData(src, None, None, None, pred, 'predicted only',
                                 src.not_predicted or ('' if pred is not None else
                                                       'no prediction of this output'))
    return seat_axes(data, ok, fs, exposure_s)
