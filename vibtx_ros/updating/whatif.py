# SPDX-License-Identifier: Apache-2.0
"""
What if: replay a drive's measured inputs through other machine configurations.

:func:`replay` takes the gridded inputs of one bag (:func:`vibtx_ros.analysis.read_aligned`,
read with the bag's own config) and predicts the seat acceleration of each
configuration with the seat predictor engine (:func:`vibtx_ros.analysis.default_predictor`:
what ``seat_predictor`` would publish), then its ISO 2631-1 exposure (a_w,
A(8), VDV, VDV(8), MTVV; Wk, k = 1) and seat PSD over the same rows for every
configuration and for the measured seat.

A configuration's input channels are matched to the bag's by topic and field.
A ground input the bag does not hold cannot be driven: the configuration is
refused (:class:`~vibtx_ros.errors.ConfigError`, one line naming the input).
A force input the bag does not hold (a hitch where the bag's machine has none)
is replayed as zero, and said so. Rows within the settle time of the slowest
configuration after the start or an input gap are not compared.

The status is the analysis' (:mod:`vibtx_ros.analysis.drops`): ``partial`` when the stretches
where a signal was dead or frozen (left out) or the data dropped from an input or the seat
reach :data:`~vibtx_ros.analysis.drops.PARTIAL_SHARE` of a topic's drive, the reason naming
them and what was replayed; ``vibtx whatif`` then exits
:data:`~vibtx_ros.analysis.drops.EXIT_PARTIAL` (:func:`~vibtx_ros.analysis.drops.exit_code`).

Units: m/s^2, m/s^1.75, (m/s^2)^2/Hz, Hz.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from vibtx_ros.analysis import (default_predictor, every_output, exposure_over, row_runs,
                                settled_rows)
from vibtx_ros.analysis.drops import PARTIAL_SHARE, DroppedData, dropped_data
from vibtx_ros.analysis.liveness import LEFT_OUT, signal_state
from vibtx_ros.analysis.seat_axes import predicted_axes
from vibtx_ros.dynamics.parameters import resolve
from vibtx_ros.errors import ConfigError, SignalError
from vibtx_ros.files.jsonio import jsonable
from vibtx_ros.sensors.layout import sensor_layout
from vibtx_ros.signal import estimation as est
from vibtx_ros.signal.iso2631 import EXPOSURE_S
from vibtx_ros.updating.fit_spectra import SETTINGS as FIT_SETTINGS, input_settle_time

__all__ = ['Configuration', 'ReplayResult', 'channel_map', 'parse_setting', 'replay']

#: Tail energy of the impulse responses at the first row compared (1 % in amplitude).
SETTLE_ENERGY = 1e-4
#: Exposure values reported per configuration.
KEYS = ('a_w', 'a8', 'vdv', 'vdv8', 'mtvv')


@dataclass
class Configuration:
    """
    One machine configuration to replay.

    Parameters
    ----------
    label : str
        How it is named in the output (``'rear_mounted'``, ``'tractor.c1 x1.30'``).
    model : Model
        Its model.
    source : str
        Config file, and the changes applied.
    """

    label: str
    model: object
    source: str = ''


@dataclass
class ReplayResult:
    """
    Exposure and seat PSD of every configuration over the same rows.

    Parameters
    ----------
    bag : str
        Bag replayed.
    compared_s : float
        Duration of the rows compared, s.
    measured : dict
        The measured seat's exposure values (NaN and ``no_measurement``, why: a dead or
        constant seat).
    rows : list of dict
        Per configuration: ``label, source, notes``, ``axes`` (its predicted axes: the
        deciding axis, A(8), VDV(8), a_v, a_w per axis and SEAT %:
        :meth:`~vibtx_ros.analysis.seat_axes.SeatAxes.predicted_summary`) and the
        exposure values of the seat's vertical.
    f_hz : numpy.ndarray
        PSD frequencies, Hz.
    psd : dict
        ``'measured'`` and each label -> seat PSD, (m/s^2)^2/Hz.
    warnings : list of str
        What the reader must know.
    status : str
        ``'ok'``, or ``'partial'``: dead stretches left out or data dropped, at least
        :data:`~vibtx_ros.analysis.drops.PARTIAL_SHARE` of a topic's drive (the analysis'
        rule: :func:`~vibtx_ros.analysis.drops.exit_code` gives the exit code).
    reason : str or None
        Why it is partial: what was left out or dropped, and what was replayed (its span,
        seconds and share of the record); None when ``ok``.
    dropped : DroppedData
        What was lost from each input and the seat (``report.json``'s ``dropped``).
    """

    bag: str
    compared_s: float
    measured: dict
    rows: list[dict]
    f_hz: np.ndarray
    psd: dict
    warnings: list[str] = field(default_factory=list)
    status: str = 'ok'
    reason: str | None = None
    dropped: DroppedData = field(default_factory=DroppedData)

    def to_dict(self) -> dict:
        """Return the JSON form (``vibtx whatif --json``)."""
        return jsonable({'status': self.status, 'reason': self.reason, 'bag': self.bag,
                         'compared_s': self.compared_s, 'measured': self.measured,
                         'configurations': self.rows, 'psd': {'f_hz': self.f_hz, **self.psd},
                         'warnings': list(self.warnings), 'dropped': self.dropped.to_dict()})


def parse_setting(config: dict, text: str) -> dict[str, float]:
    """
    Parse ``NAME=VALUE[,NAME=VALUE...]`` into parameter values.

    ``VALUE`` is an absolute SI value (``1068``), a factor (``x1.3`` or ``*1.3``)
    or a relative change (``+30%``, ``-20%``) of the config value.

    Parameters
    ----------
    config : dict
        The validated config the names refer to.
    text : str
        The setting.

    Returns
    -------
    dict of str to float
        Canonical name -> value.

    Raises
    ------
    ConfigError
        A malformed item, an unknown name (with suggestions), a non-positive result.
    """
    out = {}
    for item in filter(None, (x.strip() for x in text.split(','))):
        name, sep, val = item.partition('=')
        val = val.strip()
        if not sep or not name.strip() or not val:
            raise ConfigError(f'--set {item!r}: expected NAME=VALUE (1068, x1.3 or +30%)')
        p = resolve(config, name.strip())
        try:
            if val[0] in 'x*':
                v = p.value * float(val[1:])
            elif val.endswith('%'):
                v = p.value * (1.0 + float(val[:-1]) / 100.0)
            else:
                v = float(val)
        except ValueError:
            raise ConfigError(f'--set {item!r}: {val!r} is not a number, xFACTOR or +N%'
                              ) from None
        if not math.isfinite(v):
            raise ConfigError(f'--set {item!r}: value {v!r} is not finite')
        out[p.name] = v
    if not out:
        raise ConfigError(f'--set {text!r}: no NAME=VALUE given')
    return out


def channel_map(base, other, name: str = 'configuration') -> tuple[list[int | None], list[str]]:
    """
    Map another model's input channels onto the bag's (the base model's) columns.

    Parameters
    ----------
    base : Model
        The bag's own model (the columns of the record).
    other : Model
        The configuration to drive.
    name : str
        Its name, for messages.

    Returns
    -------
    columns : list of int or None
        Per channel of ``other``: the record column, or None (a force input the bag
        does not have: replayed as zero).
    notes : list of str
        What is replayed as zero.

    Raises
    ------
    ConfigError
        A ground input of ``other`` that the bag does not hold.
    """
    # a column is one topic read one way (field and mounting)
    mine, theirs = sensor_layout(base), sensor_layout(other)
    where = {(inp.topic.lstrip('/'), mount): k for k, (inp, mount) in enumerate(
        (inp, mount) for inp in base.inputs for mount in mine.mounts(inp))}
    cols, notes, missing = [], [], []
    for inp in other.inputs:
        for ch, mount in zip(inp.channels, theirs.mounts(inp), strict=True):
            k = where.get((inp.topic.lstrip('/'), mount))
            if k is None and ch.motion:
                missing.append(f'{ch.name!r} ({inp.topic}, {ch.field})')
            cols.append(k)
            if k is None and not ch.motion:
                notes.append(f'{ch.name} not in the bag: replayed as zero')
    used = {k for k in cols if k is not None}
    for k, ch in enumerate(base.channels):
        if k not in used:
            notes.append(f'{ch.name} of the bag is not an input of {name}: not replayed')
    if missing:
        have = sorted({inp.topic for inp in base.inputs})
        raise ConfigError(f'{name}: the bag cannot drive ground input(s) {", ".join(missing)};'
                          f' it holds {have}')
    return cols, notes


def _frf_on_columns(model, f: np.ndarray, cols: list, q: int) -> np.ndarray:
    """Return a configuration's FRFs on the record's columns (0 where it has none)."""
    H = model.frf_to_output(f)
    out = np.zeros((len(f), q), dtype=complex)
    for j, k in enumerate(cols):
        if k is not None:
            out[:, k] = H[:, j]
    return out


def _averages(n: int, fs: float, nperseg: int, ok: np.ndarray) -> int:
    try:
        return est.welch_plan(n, fs, nperseg=nperseg, valid=ok).n_avg
    except SignalError:
        return 0


def _alive(x: np.ndarray) -> bool:
    """Return whether a measured signal is neither dead nor constant (it may be clipped)."""
    return (signal_state(x) or ('',))[0] not in ('dead', 'constant')


def _measured(y: np.ndarray, ok: np.ndarray, runs: list, fs: float, exposure_s: float) -> dict:
    """Return the measured seat's exposure values; a dead or constant seat's none, and why."""
    state = signal_state(y[ok])
    if state is not None and state[0] in ('dead', 'constant'):   # not an a_w of 0
        return dict.fromkeys(KEYS, math.nan) | {
            'no_measurement': f'the measured seat is {state[0]}: {state[1]}'}
    ex = exposure_over(y, runs, fs, exposure_s)
    return {k: float(getattr(ex, k)) for k in KEYS}


def _partial_why(d: DroppedData, stuck: Sequence, ok: np.ndarray, fs: float) -> str:
    """Say why the replay is partial: what was left out or dropped, and what was replayed."""
    spans = ', '.join(f'{a / fs:.1f}-{b / fs:.1f} s' for a, b in row_runs(ok)) or 'nothing'
    left = ('; '.join(s.words() for s in stuck) if stuck else
            f'{100 * d.share:.0f} % of the drive ({d.seconds:.1f} s) was dropped from a topic')
    n = ok.size / fs
    return (f'{left}: replayed {spans} ({ok.sum() / fs:.1f} s, {100 * ok.sum() / ok.size:.0f} '
            f'% of the {n:.1f} s record; at least {100 * PARTIAL_SHARE:g} % of the drive left '
            'out or dropped: partial); see the warnings')


def replay(record, base, configurations: Sequence[Configuration], *,
           settle_s: float | None = None,
           segment_s: float = FIT_SETTINGS['segment_s'].default,
           exposure_s: float = EXPOSURE_S.default) -> ReplayResult:
    """
    Predict the seat of each configuration for the measured inputs of one bag.

    Parameters
    ----------
    record : Aligned
        The bag read with ``base`` (:func:`vibtx_ros.analysis.read_aligned`): its
        ``inputs``, the seat ``y``, ``valid``, ``inputs_valid``, ``fs``, ``source``.
    base : Model
        The bag's own model (its channels are the record's columns).
    configurations : sequence of Configuration
        What to replay (typically the bag's own config first).
    settle_s : float, optional
        Rows after the start or an input gap not compared, s; default the longest
        :func:`~vibtx_ros.updating.fit_spectra.settle_time` of the configurations
        (:data:`SETTLE_ENERGY`).
    segment_s : float
        Welch segment of the PSDs, s (halved for short records, down to 1 s); default
        the fit's ``segment_s`` (:data:`vibtx_ros.updating.fit_spectra.SETTINGS`).
    exposure_s : float
        Daily exposure for A(8) and VDV(8), s; default the ``exposure_s`` setting (8 h).

    Returns
    -------
    ReplayResult
        Exposure values and seat PSDs, and the status (``partial``: why).

    Raises
    ------
    ConfigError
        A configuration the bag cannot drive.
    SignalError
        Too little settled data, or no input channel carries signal.
    """
    fs, n_in = record.fs, record.inputs.shape[1]
    maps = [channel_map(base, c.model, c.label) for c in configurations]
    if settle_s is None:
        ok_in = record.valid & record.inputs_valid
        settle_s = max(input_settle_time(
            lambda f, c=c, cols=cols: _frf_on_columns(c.model, f, cols, n_in),
            record.inputs, fs, valid=ok_in, band_hz=(0.3, 40.0), energy=SETTLE_ENERGY)
            for c, (cols, _) in zip(configurations, maps, strict=True))
    ok = record.valid & settled_rows(~record.inputs_valid, int(math.ceil(settle_s * fs)))
    runs = [r for r in row_runs(ok) if r[1] - r[0] >= int(fs)]
    # the stretches where a signal was dead or frozen, left out (read_aligned)
    stuck = [w for w in getattr(record, 'warnings', ()) if w.endswith(LEFT_OUT)]
    if not runs:
        said = '; '.join(w.removesuffix(f': {LEFT_OUT}') for w in stuck)
        raise SignalError(f'{record.source}: no valid stretch of 1 s or more after the '
                          f'{settle_s:.1f} s the predictions need to settle'
                          + (f'; left out: {said}' if said else ''))
    if not any(_alive(record.inputs[ok, j]) for j in range(n_in)):
        raise SignalError(f'{record.source}: no input channel carries signal (every one is '
                          'dead or constant over the rows replayed): nothing to replay')
    rows, preds, warnings = [], [], list(stuck)
    for c, (cols, notes) in zip(configurations, maps, strict=True):
        X = np.column_stack([record.inputs[:, k] if k is not None else np.zeros(record.t.size)
                             for k in cols])
        outs = every_output(c.model, record.t, X, fs)   # the seat's: default_predictor's
        y = (outs[c.model.output.name] if outs else
             np.asarray(default_predictor(c.model, record.t, X, fs), dtype=float))
        preds.append(y)
        ex = exposure_over(y, runs, fs, exposure_s)
        axes = predicted_axes(c.model, outs or {c.model.output.name: y}, ok, fs, exposure_s)
        rows.append({'label': c.label, 'source': c.source, 'notes': notes,
                     'axes': axes.predicted_summary(),
                     **{k: float(getattr(ex, k)) for k in KEYS}})
    measured = _measured(record.y, ok, runs, fs, exposure_s)
    # the analysis' rule and words: what was left out or dropped, partial from 10 %
    stretches = tuple(getattr(record, 'stretches', ()))
    d = dropped_data(getattr(record, 'topics', {}), stretches)
    warnings += list(d.lines)
    status, why = ('partial', _partial_why(d, stretches, ok, fs)) if d.partial else ('ok', None)
    n_ok = int(ok.sum())
    nper = int(round(segment_s * fs))
    while nper > fs and _averages(record.t.size, fs, nper, ok) < 4:
        nper //= 2
    S = np.column_stack([np.where(ok, record.y, 0.0)] + [np.where(ok, y, 0.0) for y in preds])
    f, G, _ = est.cross_spectral_matrix(S, fs, nperseg=nper, valid=ok)
    keep = (f > 0) & (f <= 40.0)
    psd = {'measured': G[keep, 0, 0].real if 'no_measurement' not in measured
           else np.full(int(keep.sum()), np.nan)}   # a dead seat's: rounding, not a PSD
    for k, r in enumerate(rows):
        psd[r['label']] = G[keep, k + 1, k + 1].real
    return ReplayResult(record.source, n_ok / fs, measured, rows, f[keep], psd, warnings,
                        status, why, d)
