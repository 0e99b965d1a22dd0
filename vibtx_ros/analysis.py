r"""
Measured versus predicted seat vibration, from recorded bags.

``bag -> aligned channels -> spectral estimates -> measured vs predicted``:
:func:`analyze_bag` reads the input topics a :class:`~vibtx_ros.dynamics.model.Model`
declares (wheel ground accelerations, m/s^2; implement forces and moments, N and N m)
and the measured seat acceleration (``seat/accel``, ``linear_acceleration.z``, m/s^2),
places them on one uniform grid by ``header.stamp`` and compares what was measured with
what the model predicts:

* **frequency domain**: Welch cross-spectral matrix (Hann window, 50-67 % overlap,
  detrended segments, 16 s by default); per input channel the SISO estimates
  :math:`H_1 = G_{xy}/G_{xx}`, :math:`H_2 = G_{yy}/G_{yx}` and the ordinary coherence; with
  several inputs the MIMO :math:`H_1 = G_{yx} G_{xx}^{-1}` with multiple and partial
  coherences, :math:`\mathrm{cond}(G_{xx})` and input-input coherences, and a warning
  wherever the MIMO problem is ill-posed (front and rear wheels see the same ground
  profile, delayed by the wheelbase); Bendat & Piersol random-error bounds on :math:`|H|`;
  per 1/3-octave band (0.5-20 Hz) the magnitude error (dB), phase error (deg) and FRAC of
  the measured FRF against the model FRF (:meth:`Model.frf_to_output`), peak
  frequency and half-power damping of both; bands where the magnitude error exceeds a
  threshold while the coherence is high are *flagged*;
* **time domain**: the predicted seat acceleration (recorded ``seat/accel_predicted``
  when the bag has it, else computed offline with the predictor engine) against the
  measured one: r.m.s. error, correlation, and the ISO 2631-1 exposure values
  (:math:`a_w`, MTVV, VDV, A(8), VDV(8)) of both.

Bad samples are counted per topic and never used: undecodable messages, non-finite
stamps or values, duplicated stamps, backwards stamp jumps (every message until the
stamps pass the newest one seen again) and messages outside the common time span.
Gaps longer than ``max_gap_s`` are never bridged: grid rows inside them are invalid and
every Welch segment touching an invalid row is skipped.

Frequencies are in Hz, accelerations in m/s^2, forces in N, times in s.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from vibtx_ros import bagio
from vibtx_ros.bagio.series import StampedSeries
from vibtx_ros.budget import check_memory
from vibtx_ros.dynamics.model import Model
from vibtx_ros.errors import BagError, ConfigError, ModelError, SignalError, VibtxError
from vibtx_ros.jsonio import jsonable
from vibtx_ros.signal import estimation as est
from vibtx_ros.signal.alignment import MAX_VALUE, align
from vibtx_ros.signal.highpass import WINDOW_S, highpass
from vibtx_ros.signal.iso2631 import MIN_FS_HZ, exposure_level, exposure_metrics

__all__ = ['AlignedRecord', 'AnalysisParams', 'AnalysisResult', 'ChannelResult',
           'PartialAnalysisError', 'aligned_streams', 'analyze_bag', 'analyze_bags',
           'analyze_streams',
           'default_predictor', 'exposure_over', 'find_bags', 'read_aligned', 'row_runs',
           'settled_rows']

Predictor = Callable[[Model, np.ndarray, np.ndarray, float], np.ndarray]

EXPOSURE_KEYS = ('a_w', 'mtvv', 'vdv', 'crest_factor', 'a8', 'vdv8')


@dataclass(frozen=True)
class AnalysisParams:
    """
    Settings of the measured-versus-predicted analysis.

    Parameters
    ----------
    segment_s : float
        Welch segment length, s (frequency resolution ``1 / segment_s`` Hz).
    min_averages : int
        Fewest Welch averages accepted: a record too short for them at ``segment_s``
        gets the segment halved (with a warning) down to ``min_segment_s``.
    min_segment_s : float
        Shortest segment the halving may reach, s.
    overlap : float
        Segment overlap fraction, 0.5-0.67 for a Hann window.
    window : str
        Window name (``'hann'``).
    detrend : str
        Per-segment detrending, ``'linear'`` or ``'constant'``.
    dc_window_s : float
        The predictor's DC blocker (:mod:`vibtx_ros.signal.highpass`), applied
        to the inputs and the measured seat, s (0: off).
    fs : float or None
        Analysis grid rate, Hz; by default the nominal rate of the measured seat
        topic.
    max_gap_s : float
        Longest stamp gap bridged by interpolation, s; longer gaps invalidate the
        grid rows inside them.
    band_lo_hz, band_hi_hz : float
        Range of the 1/3-octave comparison, Hz.
    error_db : float
        A band is flagged when ``|magnitude error| > error_db`` dB ...
    coherence_min : float
        ... and its mean coherence exceeds ``coherence_min``.
    cond_max : float
        MIMO: condition number of the coherence-normalized ``Gxx`` above which a band
        is reported ill-conditioned.
    input_coherence_max : float
        MIMO: multiple coherence of an input with the other inputs above which its
        estimate is untrustworthy in a band (it inflates the variance of that FRF by
        ``1 / (1 - coherence)``); for two inputs, their ordinary coherence.
    confidence : float
        Two-sided confidence of the random-error bounds (normal approximation).
    prediction : str
        ``'auto'`` (the recorded prediction topic when present, else offline),
        ``'recorded'`` or ``'offline'``.
    settle_s : float or None
        Rows within this time after the start of the prediction or after an invalid
        row are not compared (the convolution starts from rest), s; by default the
        time the slowest model mode takes to decay to 1 % (1-30 s).
    exposure_s : float
        Daily exposure duration for A(8) and VDV(8), s.
    excerpt_s : float
        Length of the time-series excerpt kept for the report, s.
    f_keep_hz : float
        Highest frequency kept in the result arrays, Hz.
    """

    segment_s: float = 16.0
    min_averages: int = 8
    min_segment_s: float = 2.0
    overlap: float = 0.5
    window: str = 'hann'
    detrend: str = 'linear'
    dc_window_s: float = WINDOW_S
    fs: float | None = None
    max_gap_s: float = 0.05
    band_lo_hz: float = 0.5
    band_hi_hz: float = 20.0
    error_db: float = 1.5
    coherence_min: float = 0.9
    cond_max: float = 100.0
    input_coherence_max: float = 0.8
    confidence: float = 0.95
    prediction: str = 'auto'
    settle_s: float | None = None
    exposure_s: float = 8 * 3600.0
    excerpt_s: float = 10.0
    f_keep_hz: float = 40.0

    def __post_init__(self):
        checks = [
            ('segment_s', self.segment_s > 0), ('overlap', 0 <= self.overlap < 1),
            ('min_averages', self.min_averages >= 1),
            ('min_segment_s', 0 < self.min_segment_s),
            ('max_gap_s', self.max_gap_s >= 0),
            ('band_lo_hz', 0 < self.band_lo_hz < self.band_hi_hz),
            ('error_db', self.error_db > 0), ('coherence_min', 0 <= self.coherence_min < 1),
            ('cond_max', self.cond_max > 1), ('confidence', 0 < self.confidence < 1),
            ('input_coherence_max', 0 < self.input_coherence_max <= 1),
            ('settle_s', self.settle_s is None or self.settle_s >= 0),
            ('exposure_s', self.exposure_s > 0),
            ('excerpt_s', self.excerpt_s > 0), ('f_keep_hz', self.f_keep_hz > 0),
            ('prediction', self.prediction in ('auto', 'recorded', 'offline')),
            ('detrend', self.detrend in ('linear', 'constant')),
        ]
        if self.fs is not None:
            checks.append(('fs', self.fs > 0))
        for name, ok in checks:
            if not ok:
                raise SignalError(f'analysis parameter {name}={getattr(self, name)!r} is '
                                  'out of range')

    def as_dict(self) -> dict:
        """Return the parameters as a plain dict."""
        return asdict(self)


@dataclass
class ChannelResult:
    """
    Estimated and model FRF of one input channel to the seat acceleration.

    Parameters
    ----------
    name, input, quantity : str
        Channel name, its input and quantity (``'ground_acceleration'``, ``'force'``).
    unit : str
        FRF unit: ``'1'`` (transmissibility) or ``'(m/s^2)/N'`` (inertance).
    estimator : str
        What :attr:`H` is: ``'siso_h1'`` or ``'mimo_h1'``.
    H : numpy.ndarray
        The estimate compared with the model, complex ``(n_freq,)``.
    H1, H2 : numpy.ndarray
        SISO estimates, complex ``(n_freq,)``.
    coherence : numpy.ndarray
        Ordinary coherence input -> measured seat.
    coherence_used : numpy.ndarray
        Coherence that governs :attr:`H`: ordinary (SISO) or partial (MIMO).
    rel_error : numpy.ndarray
        Normalized random error of ``|H|`` (Bendat & Piersol), 1 sigma.
    H_model : numpy.ndarray
        Model FRF.
    H_pred : numpy.ndarray
        Same estimator applied to the predicted seat signal.
    bands : list of dict
        Per 1/3-octave band: ``fc, lo, hi, n_bins, coherence`` (mean), ``mag_error_db``
        (energy ratio), ``phase_error_deg`` and ``frac`` of the estimate from the
        measured seat against the same estimator on the predicted seat (``basis``
        ``'predicted'``; ``'predicted_siso'``: SISO H1 where the MIMO estimate is not
        trusted), ``bound_db`` (95 % random-error bound of a bin), ``vs_model`` (the
        estimate against the model FRF: ``mag_error_db, phase_error_deg, frac``),
        ``trusted``, ``resolution_limited`` (a model mode narrower than the resolution:
        ``vs_model`` is biased there) and ``flagged``: coherence above
        ``coherence_min`` and ``|mag_error_db|`` above both ``error_db`` and
        ``bound_db``.
    peak : dict
        ``'model'``: the highest peak of the model FRF in the comparison range;
        ``'measured'`` and ``'predicted'``: the highest peak of the estimate from the
        measured and from the predicted seat within half an octave of it (coherent bins
        only); each with ``f_hz``, ``zeta`` (half-power) and ``magnitude``.
        ``'comparison'``: measured against predicted (``height_error_db``,
        ``f_error_hz``, ``zeta_ratio``, ``basis``); ``'vs_model'``: measured against the
        model peak (``nan`` when the SISO fallback is the basis: a SISO estimate of
        correlated inputs is not the model FRF).
    frac : float
        FRAC of the measured against the predicted estimate over the comparison range
        (bins with coherence above ``coherence_min``).
    topic, message_field : str
        The input's topic and message field (for titles).
    """

    name: str
    input: str
    quantity: str
    unit: str
    estimator: str
    H: np.ndarray
    H1: np.ndarray
    H2: np.ndarray
    coherence: np.ndarray
    coherence_used: np.ndarray
    rel_error: np.ndarray
    H_model: np.ndarray
    H_pred: np.ndarray
    bands: list[dict] = field(default_factory=list)
    peak: dict = field(default_factory=dict)
    frac: float = math.nan
    topic: str = ''
    message_field: str = ''

    @property
    def flagged(self) -> list[dict]:
        """The flagged bands."""
        return [b for b in self.bands if b['flagged']]

    def summary(self) -> dict:
        """Return the JSON-ready numbers (no spectra)."""
        return {'name': self.name, 'input': self.input, 'quantity': self.quantity,
                'unit': self.unit, 'estimator': self.estimator, 'frac': self.frac,
                'topic': self.topic, 'message_field': self.message_field,
                'peak': self.peak, 'bands': self.bands,
                'flagged_bands_hz': [b['fc'] for b in self.flagged]}


@dataclass
class AnalysisResult:
    """
    Everything :func:`analyze_bag` found in one bag.

    Parameters
    ----------
    bag : str
        Bag path.
    model : str
        Model name.
    status : str
        ``'ok'``, ``'partial'`` (bag read in part) or ``'error'``.
    error : str
        What went wrong (``''`` when ``status == 'ok'``).
    params : AnalysisParams
        Settings used.
    topics : dict
        Per topic: ``msg_type, role, read, used, dropped {reason: n}, reordered, gaps,
        long_gaps, gap_s, longest_gap_s, t_start, t_end, duration_s, rate_hz``.
    grid : dict
        ``fs, t_start, t_end, duration_s, n_rows, n_valid, valid_s`` of the grid.
    prediction : dict
        ``source`` (``'recorded'``/``'offline'``), ``engine``, ``n_compared``.
    spectral : dict
        ``nperseg, noverlap, n_avg, df, window, detrend``.
    f : numpy.ndarray
        Frequencies, Hz ``(n_freq,)``.
    channels : list of ChannelResult
        One per model input channel.
    mimo : dict or None
        Several live inputs: spectra ``multiple_coherence, cond, cond_normalized,
        input_coherence`` (pairs) and ``input_coherence_rest`` (each input with all the
        others), ``channels`` (their names), ``bands`` (per 1/3-octave band: ``cond``,
        ``cond_normalized``, ``multiple_coherence``, pairwise ``input_coherence``, per
        channel ``input_coherence``/``rel_error``/``trusted``), ``trusted`` (all).
    seat : dict
        Measured vs predicted seat: PSDs ``psd_measured, psd_predicted`` ((m/s^2)^2/Hz),
        ``H_pm, coherence_pm`` (predicted -> measured), ``bands``, ``topic`` and
        ``message_field`` of the measured seat.
    time : dict
        ``rms_measured, rms_predicted, rms_error, rel_rms_error, correlation, n, s``.
    exposure : dict
        ``{'measured': {...}, 'predicted': {...}}`` ISO 2631-1 values (m/s^2, m/s^1.75).
    excerpt : dict
        ``t, measured, predicted`` arrays of a short stretch.
    warnings : list of str
        Conditions the reader must know about.
    """

    bag: str
    model: str
    status: str = 'ok'
    error: str = ''
    params: AnalysisParams = field(default_factory=AnalysisParams)
    topics: dict = field(default_factory=dict)
    grid: dict = field(default_factory=dict)
    prediction: dict = field(default_factory=dict)
    spectral: dict = field(default_factory=dict)
    f: np.ndarray = field(default_factory=lambda: np.zeros(0))
    channels: list[ChannelResult] = field(default_factory=list)
    mimo: dict | None = None
    seat: dict = field(default_factory=dict)
    time: dict = field(default_factory=dict)
    exposure: dict = field(default_factory=dict)
    excerpt: dict = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)

    @property
    def flagged(self) -> list[dict]:
        """Flagged bands of every channel, each with its ``channel`` name."""
        return [dict(b, channel=ch.name) for ch in self.channels for b in ch.flagged]

    def channel(self, name: str) -> ChannelResult:
        """
        Return the result of channel (or single-channel input) ``name``.

        Raises
        ------
        KeyError
            If there is no such channel.
        """
        for ch in self.channels:
            if name in (ch.name, ch.input):
                return ch
        raise KeyError(f'no channel {name!r}; channels: {[c.name for c in self.channels]}')

    def to_dict(self) -> dict:
        """
        Return every number of the result as JSON-ready data (no spectra).

        Returns
        -------
        dict
            ``report.json`` content.
        """
        mimo = None
        if self.mimo is not None:
            mimo = {'bands': self.mimo['bands'], 'trusted': self.mimo['trusted']}
        seat = {k: v for k, v in self.seat.items() if not isinstance(v, np.ndarray)}
        return jsonable({
            'bag': self.bag, 'model': self.model, 'status': self.status, 'error': self.error,
            'params': self.params.as_dict(), 'topics': self.topics, 'grid': self.grid,
            'prediction': self.prediction, 'spectral': self.spectral,
            'channels': [ch.summary() for ch in self.channels], 'mimo': mimo,
            'seat': seat, 'time': self.time, 'exposure': self.exposure,
            'flagged': self.flagged, 'warnings': self.warnings,
        })


class PartialAnalysisError(BagError):
    """
    A bag could be read only in part; :attr:`result` holds what was analysed.

    Parameters
    ----------
    message : str
        What failed, naming the file and how much was read.
    result : AnalysisResult
        ``status='partial'`` result: message counts and, when enough was read,
        the analysis of the part read.
    """

    def __init__(self, message: str, result: AnalysisResult):
        super().__init__(message)
        self.result = result

    def __reduce__(self):
        return (type(self), (str(self), self.result))


# --------------------------------------------------------------------------- prediction


def default_predictor(model: Model, t: np.ndarray, X: np.ndarray,
                      fs: float) -> np.ndarray:
    """
    Predict the seat acceleration offline with the seat predictor engine.

    Parameters
    ----------
    model : Model
        The model.
    t : numpy.ndarray
        Uniform grid stamps, s, ``(n,)``.
    X : numpy.ndarray
        Input channels on the grid, ``(n, n_channels)`` in ``model.channels`` order,
        finite.
    fs : float
        Grid rate, Hz.

    Returns
    -------
    numpy.ndarray
        ``(n,)`` predicted seat acceleration, m/s^2: what the seat_predictor node
        publishes for these rows (:func:`vibtx_ros.predictor.predict_series`).
    """
    from vibtx_ros.predictor import PredictorParams, predict_series  # noqa: PLC0415

    return predict_series(model, t, X, PredictorParams(sample_rate=float(fs)))


# --------------------------------------------------------------------------- reading


def _requests(model: Model, prediction: str):
    """Topic -> fields, topic -> type and topic -> role the model needs."""
    req: dict[str, list[str]] = {}
    types: dict[str, str] = {}
    roles: dict[str, str] = {}
    if not model.inputs:
        raise ConfigError(f'model {model.name!r} declares no inputs (inputs: []): there is '
                          'no transmissibility to measure; declare its input topics')
    for inp in model.inputs:
        if inp.topic in req:
            raise BagError(f'model {model.name!r}: topic {inp.topic!r} is declared by two '
                           'inputs')
        req[inp.topic] = [ch.field for ch in inp.channels]
        types[inp.topic] = inp.msg_type
        roles[inp.topic] = 'input'
    out = model.output
    req[out.measured_topic] = [out.field]
    types[out.measured_topic] = out.msg_type
    roles[out.measured_topic] = 'measured'
    if prediction != 'offline' and out.topic and out.topic not in req:
        req[out.topic] = [out.field]
        types[out.topic] = out.msg_type
        roles[out.topic] = 'recorded_prediction'
    return req, types, roles


def _backwards_runs(s: np.ndarray, max_gap_s: float) -> tuple[np.ndarray, int]:
    """
    Mark messages belonging to a backwards stamp jump.

    A jump starts where a stamp falls more than ``max_gap_s`` below the newest stamp
    seen; it lasts while the stamps are not newer than that newest stamp. Smaller
    steps back are reordering (sorted in by the aligner).

    Returns
    -------
    excluded : numpy.ndarray of bool
        Messages to drop.
    n_jumps : int
        Backwards jumps.
    """
    n = s.size
    excluded = np.zeros(n, bool)
    if n < 2:
        return excluded, 0
    prev_max = np.concatenate([[-np.inf], np.maximum.accumulate(s)[:-1]])
    not_newer = s <= prev_max
    if not not_newer.any():
        return excluded, 0
    edges = np.flatnonzero(np.diff(np.concatenate([[0], not_newer.astype(np.int8), [0]])))
    jumps = 0
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        if prev_max[a] - s[a] > max_gap_s:
            excluded[a:b] = True
            jumps += 1
    return excluded, jumps


def _gap_stats(s: np.ndarray, gap_factor: float = 1.5) -> dict:
    """Nominal interval, total and longest gap of sorted unique stamps, s."""
    d = np.diff(s)
    if d.size == 0:
        return {'nominal_interval_s': math.nan, 'gap_s': 0.0, 'longest_gap_s': 0.0}
    nom = float(np.median(d))
    over = d[d > gap_factor * nom]
    return {'nominal_interval_s': nom, 'gap_s': float(np.sum(over - nom)),
            'longest_gap_s': float(over.max()) if over.size else 0.0}


MAX_BACK_STEPS = 0.1
"""Largest fraction of a topic's stamps that may step backwards in recording order (jitter
and reordering); beyond it the stamps run in reverse and the topic is refused."""


def _other_types(data: bagio.BagData, req: Mapping, types: Mapping) -> list[str]:
    """Warnings naming messages of another type on a topic the model reads (not used)."""
    out = []
    for key in req:
        if key in data.missing:
            continue
        series = data[key]
        typ, n = data.available.get(series.topic, ('', 0))
        others = [x for x in typ.split(', ') if x and x != types[key]]
        if others:
            out.append(f'topic {key.lstrip("/")!r} also carries {n - series.n_read} messages '
                       f'of type {", ".join(others)}; only {types[key]} is read, those are '
                       'ignored')
    return out


def _clean(series: StampedSeries, role: str, max_gap_s: float) -> tuple[StampedSeries, dict]:
    """
    Drop non-finite messages and backwards jumps of one topic; count them.

    Returns the kept samples (finite, not part of a backwards jump, in log
    order; topic without its leading ``/``) and the topic's message accounting.
    """
    s, V = series.stamps, series.values
    topic = series.topic
    finite = np.isfinite(s) & (np.abs(V) <= MAX_VALUE).all(axis=1)  # NaN, inf, absurd
    idx = np.flatnonzero(finite)
    steps = np.diff(s[idx])
    n_back = int((steps < 0).sum())
    if steps.size >= 10 and n_back > MAX_BACK_STEPS * steps.size:
        # Sorting such stamps would reverse the signal in time: any comparison of it
        # with the model (or with the other topics) would be meaningless.
        raise BagError(f'topic {topic.lstrip("/")!r}: {n_back} of {steps.size} header stamps '
                       f'step backwards in recording order ({100 * n_back / steps.size:.0f} '
                       '%): the stamps run in reverse or its clock is broken; it cannot be '
                       'aligned')
    back, jumps = _backwards_runs(s[idx], max_gap_s)
    keep = idx[~back]
    counts = {
        'msg_type': series.msg_type, 'role': role, 'read': series.n_read,
        'dropped': {'undecodable': series.n_bad, 'nonfinite': int((~finite).sum()),
                    'backwards': int(back.sum())},
        'backwards_jumps': int(jumps),
    }
    kept = StampedSeries(series.topic.lstrip('/'), series.msg_type, series.fields, s[keep],
                         V[keep], series.receive_times[keep], series.frame_id)
    return kept, counts


def _span(stream: StampedSeries) -> tuple[float, float]:
    return float(stream.stamps.min()), float(stream.stamps.max())


def _fmt_span(a: float, b: float) -> str:
    return f'{a:.3f}..{b:.3f} s'


def _read(path: Path, model: Model, params: AnalysisParams):
    """
    Read and clean the topics the model needs.

    Returns
    -------
    streams : dict of str to StampedSeries
        Per topic read, the cleaned samples (the recorded prediction only when usable).
    counts : dict of str to dict
        Per topic read, its message accounting.
    partial : bagio.PartialBagError or None
        The read failure of a truncated or corrupt bag.
    missing : list of str
        Required topics not found (only when ``partial``; otherwise raised).
    warnings : list of str
        Things the report must say.
    """
    req, types, roles = _requests(model, params.prediction)
    partial = None
    try:
        data = bagio.read_fields(path, req, types=types)
    except bagio.PartialBagError as exc:
        data, partial = exc.partial, exc
    missing = [t for t in req if t in data.missing and roles[t] != 'recorded_prediction']
    if params.prediction == 'recorded' and model.output.topic in data.missing:
        missing.append(model.output.topic)
    if missing and partial is None:
        what = ', '.join(f'{t!r} ({roles[t]}, {types[t]})' for t in missing)
        raise BagError(f'{path}: missing topic(s) {what} that model {model.name!r} needs; '
                       f'the bag has {data.describe()}')
    warnings = _other_types(data, req, types)
    streams, counts = {}, {}
    for topic in req:
        if topic in data.missing:
            continue
        st, c = _clean(data[topic], roles[topic], params.max_gap_s)
        if len(st) < 2 and roles[topic] == 'recorded_prediction':
            if params.prediction == 'auto':
                warnings.append(f'recorded prediction {topic!r} has {len(st)} usable '
                                'messages; predicting offline instead')
                continue
        streams[topic], counts[topic] = st, c
    if partial is None:
        for topic, st in streams.items():
            if len(st) < 2:
                c = counts[topic]
                raise BagError(f'{path}: topic {topic!r} ({roles[topic]}, {types[topic]}) has '
                               f'{len(st)} usable messages (read {c["read"]}, dropped '
                               f'{c["dropped"]}); the bag has {data.describe()}')
    return streams, counts, partial, missing, warnings


# --------------------------------------------------------------------------- grid


def _nominal_rate(st: StampedSeries) -> float:
    """Nominal sample rate of a topic, Hz, rounded to 1 Hz when within 0.1 %."""
    d = np.diff(np.unique(st.stamps))
    fs = 1.0 / float(np.median(d))
    return float(round(fs)) if abs(fs - round(fs)) <= 1e-3 * fs else fs


def settled_rows(bad: np.ndarray, n_settle: int) -> np.ndarray:
    """
    Mark the rows preceded by at least ``n_settle`` good rows (and good themselves).

    Parameters
    ----------
    bad : numpy.ndarray of bool
        ``(n,)`` rows where a convolution input is invalid (or the record starts).
    n_settle : int
        Rows a (re)started convolution needs before its output is compared.

    Returns
    -------
    numpy.ndarray of bool
        ``(n,)`` settled good rows.
    """
    n = bad.size
    idx = np.arange(n)
    last_bad = np.maximum.accumulate(np.where(bad, idx, -1))
    last_bad = np.where(last_bad < 0, -1, last_bad)
    since = idx - last_bad                 # rows since the last bad row (or since -1)
    ok = since > n_settle
    ok[bad] = False
    return ok


def row_runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """
    Start/stop index pairs of the runs of True in ``mask``.

    Parameters
    ----------
    mask : numpy.ndarray of bool
        ``(n,)`` rows.

    Returns
    -------
    list of (int, int)
        ``[start, stop)`` of every run, in order.
    """
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist(), strict=True))


def _settle_rows(model: Model, params: AnalysisParams, fs: float) -> int:
    """Rows after a (re)start of the convolution that are not compared."""
    if params.settle_s is not None:
        return int(round(params.settle_s * fs))
    from vibtx_ros.predictor import model_settling_s  # noqa: PLC0415

    return int(round(model_settling_s(model, fs) * fs))


def _topic_counts(streams: dict, counts: dict, cols: dict, al, fs: float) -> dict:
    """Return the per-topic accounting, ``read = used + sum(dropped)``."""
    out = {}
    t0, t1 = (float(al.t[0]), float(al.t[-1])) if al is not None else (math.nan, math.nan)
    for topic, st in streams.items():
        c = dict(counts[topic])
        dropped = dict(c['dropped'])
        s = np.unique(st.stamps)
        gaps = _gap_stats(s)
        c.update({'fields': list(st.fields), 't_start': float(s[0]) if s.size else math.nan,
                  't_end': float(s[-1]) if s.size else math.nan})
        c['duration_s'] = c['t_end'] - c['t_start'] if s.size else 0.0
        nom = gaps['nominal_interval_s']
        c['rate_hz'] = 1.0 / nom if nom and math.isfinite(nom) else math.nan
        c['gap_s'], c['longest_gap_s'] = gaps['gap_s'], gaps['longest_gap_s']
        if topic in cols and al is not None:
            cs = al.stats.channels[cols[topic][0]]
            dropped['duplicates'] = int(cs.duplicates)
            c['reordered'] = int(cs.reordered)
            c['gaps'] = int(cs.gaps)
            c['long_gaps'] = int(cs.long_gaps)
            # Used: the samples the interpolation of the grid rows t0..t1 rests on,
            # from the last one at or before t0 to the first one at or after t1.
            tol = 1e-3 / fs
            i0 = max(0, int(np.searchsorted(s, t0 + tol, side='right')) - 1)
            i1 = min(s.size - 1, int(np.searchsorted(s, t1 - tol, side='left')))
            c['used'] = max(0, i1 - i0 + 1)
            dropped['outside_overlap'] = int(s.size - c['used'])
        else:
            c['used'] = 0
            dropped['not_analysed'] = int(s.size)
            dropped['duplicates'] = int(st.stamps.size - s.size)
        c['dropped'] = dropped
        c['dropped_total'] = int(sum(dropped.values()))
        out[topic] = c
    return out


def _check_overlap(bag: str, inputs: list, seat, rec):
    """Raise when the inputs and the seat never overlap in time; return the span."""
    spans = [(st.topic, *_span(st)) for st in inputs]
    a, b = max(s[1] for s in spans), min(s[2] for s in spans)
    if a >= b:
        raise BagError(f'{bag}: the input topics do not overlap in time (' + ', '.join(
            f'{t!r} {_fmt_span(x, y)}' for t, x, y in spans) + ')')
    sa, sb = _span(seat)
    if max(a, sa) >= min(b, sb):
        raise BagError(f'{bag}: no time overlap between the inputs ({_fmt_span(a, b)}, '
                       f'{[s[0] for s in spans]}) and the measured seat {seat.topic!r} '
                       f'({_fmt_span(sa, sb)}): nothing to compare')
    if rec is not None:
        ra, rb = _span(rec)
        if max(a, sa, ra) >= min(b, sb, rb):
            return max(a, sa), min(b, sb), (f'recorded prediction {rec.topic!r} '
                                             f'({_fmt_span(ra, rb)}) does not overlap the '
                                             f'inputs and the seat')
    return max(a, sa), min(b, sb), ''


# --------------------------------------------------------------------------- analysis


def _n_segments(ok: np.ndarray, nperseg: int, overlap: float) -> int:
    """Welch segments of ``nperseg`` rows lying entirely in valid rows."""
    step = max(1, nperseg - int(math.floor(overlap * nperseg + 0.5)))
    starts = np.arange(0, ok.size - nperseg + 1, step)
    bad = np.concatenate([[0], np.cumsum(~ok)])
    return int((bad[starts + nperseg] == bad[starts]).sum())


def _segment_length(res: AnalysisResult, ok: np.ndarray, fs: float,
                    params: AnalysisParams) -> int:
    """
    Return ``segment_s`` in rows, shortened (with a warning) to get ``min_averages``.

    Halves the length down to ``min_segment_s`` while fewer than ``min_averages``
    complete valid segments fit; raises when not even two fit.
    """
    n = int(round(params.segment_s * fs))
    n_min = max(8, int(round(params.min_segment_s * fs)))
    k = _n_segments(ok, n, params.overlap) if ok.size >= n else 0
    n0, k0 = n, k
    while k < params.min_averages and n // 2 >= n_min:
        n //= 2
        k = _n_segments(ok, n, params.overlap)
    if k < 2:
        raise BagError(f'{res.bag}: only {ok.sum() / fs:.1f} s of valid, settled data where '
                       f'all topics overlap: fewer than 2 Welch segments of '
                       f'{n / fs:g} s (segment_s={params.segment_s:g} s, min_segment_s='
                       f'{params.min_segment_s:g} s)')
    if n != n0:
        res.warnings.append(f'Welch segment shortened from {n0 / fs:g} s ({k0} averages) to '
                            f'{n / fs:g} s ({k} averages, resolution {fs / n:.3g} Hz) to get '
                            f'min_averages={params.min_averages} from '
                            f'{ok.sum() / fs:.1f} s of valid data')
    elif k < params.min_averages:
        res.warnings.append(f'only {k} Welch averages of {n / fs:g} s: coherence and random '
                            'errors are coarse')
    return n


def _analyze(res: AnalysisResult, streams: dict, counts: dict, model: Model,
             params: AnalysisParams, predict: Predictor) -> None:
    """Fill ``res`` from the cleaned streams (raises VibtxError when impossible)."""
    bag = res.bag
    out = model.output
    inputs = [streams[inp.topic] for inp in model.inputs]
    seat = streams[out.measured_topic]
    rec = streams.get(out.topic) if params.prediction != 'offline' else None
    t_a, t_b, why = _check_overlap(bag, inputs, seat, rec)
    if why:
        if params.prediction == 'recorded':
            raise BagError(f'{bag}: {why}')
        res.warnings.append(why + '; predicting offline instead')
        rec = None
    fs = float(params.fs) if params.fs else _nominal_rate(seat)
    if rec is None and fs < MIN_FS_HZ:
        src = (f'--fs / sample_rate={fs:g} Hz' if params.fs else
               f'{fs:g} Hz, the rate of the measured seat topic {seat.topic!r}')
        raise SignalError(f'{bag}: the analysis grid ({src}) is below the {MIN_FS_HZ:g} Hz '
                          'the offline prediction and the ISO 2631-1 weighting need; give '
                          f'--fs {MIN_FS_HZ:g} (the node: sample_rate) or more')
    q = len(model.channels)
    al, cols = _grid(bag, inputs + [seat] + ([rec] if rec is not None else []), fs, params)
    res.topics = _topic_counts(streams, counts, cols, al, fs)
    t, X, valid = al.t, al.X.copy(), al.valid_mask
    n = t.size
    settle = _settle_rows(model, params, fs)
    # the predictor's DC blocker (gravity, bias, static loads) on the inputs and the
    # measured seat alike, each valid run started from its mean (offline: no start step)
    for a, b in row_runs(valid):
        X[a:b, :q + 1] = highpass(X[a:b, :q + 1], fs, params.dc_window_s, start='mean')
    if rec is not None:
        # a node's prediction also carries its DC blocker's start (from its first samples,
        # 2 T of history): compare after that too
        rec_settle = settle + (int(round(2 * params.dc_window_s * fs))
                               if params.settle_s is None else 0)
        ok = valid & settled_rows(~al.channel_valid[:, q + 1], rec_settle)
        n_min = 2 * max(8, int(round(params.min_segment_s * fs)))
        if ok.sum() < n_min and params.prediction == 'auto':
            res.warnings.append(f'the recorded prediction has {ok.sum() / fs:.1f} s after its '
                                f'settling ({rec_settle / fs:.1f} s: the model and the DC '
                                f'blocker) where {n_min / fs:.1f} s are needed; predicting '
                                f'offline instead')
            rec = None
    if rec is not None:
        y_pred = X[:, q + 1]
        engine = 'recorded'
        settle = rec_settle
    else:
        in_ok = al.channel_valid[:, :q].all(axis=1)
        Xin = np.where(in_ok[:, None], X[:, :q], 0.0)
        y_pred = np.asarray(predict(model, t, Xin, fs), dtype=float).reshape(-1)
        if y_pred.shape != (n,):
            raise SignalError(f'predictor returned shape {y_pred.shape}, expected ({n},)')
        ok = valid & settled_rows(~in_ok, settle)
        engine = getattr(predict, '__qualname__', type(predict).__name__)
    y_meas = X[:, q]
    res.prediction = {'source': 'recorded' if rec is not None else 'offline',
                      'engine': engine, 'topic': out.topic if rec is not None else '',
                      'settle_s': settle / fs, 'n_compared': int(ok.sum())}
    res.grid = {'fs': fs, 't_start': float(t[0]), 't_end': float(t[-1]),
                'duration_s': float(t[-1] - t[0]), 'n_rows': int(n),
                'n_valid': int(valid.sum()), 'valid_s': float(valid.sum() / fs),
                'n_compared': int(ok.sum()), 'compared_s': float(ok.sum() / fs),
                'overlap': [t_a, t_b]}
    if valid.sum() < n:
        res.warnings.append(f'{n - int(valid.sum())} grid rows ({(n - valid.sum()) / fs:.2f} s) '
                            f'are invalid (gaps longer than max_gap_s={params.max_gap_s:g} s)')
    nperseg = _segment_length(res, ok, fs, params)
    S = np.column_stack([np.where(ok[:, None], X[:, :q], 0.0),
                         np.where(ok, y_meas, 0.0), np.where(ok, y_pred, 0.0)])
    names = [f'input {inp.name} ({inp.topic}: {ch.field})' for inp in model.inputs
             for ch in inp.channels]
    names += [f'the measured seat acceleration ({out.measured_topic})',
              f'the recorded prediction ({out.topic})' if rec is not None
              else 'the offline prediction']
    _check_magnitudes(S[ok], names, t[ok])
    _frequency_domain(res, S, ok, fs, nperseg, model, params)
    _time_domain(res, t, y_meas, y_pred, ok, fs, params)


def _check_grid_memory(bag: str, fs: float, duration_s: float, n_cols: int,
                       params: AnalysisParams) -> None:
    """
    Refuse an analysis grid that would not fit in the memory budget, before aligning.

    About 16 doubles per grid row and column (alignment, validity, spectra inputs) plus
    the Welch segments of every column pair (measured: 0.4 GB at 50 kHz over 20 s with
    4 columns; this estimate gives 0.7 GB).
    """
    rows = max(duration_s, 0.0) * fs
    nfft = min(rows, params.segment_s * fs)
    check_memory(8.0 * (16 * rows * n_cols + 8 * nfft * n_cols ** 2),
                 f'{bag}: the analysis grid at fs={fs:g} Hz over {duration_s:.1f} s '
                 f'({n_cols} columns, Welch segments of {params.segment_s:g} s)',
                 'lower --fs (the node: sample_rate) or --segment', SignalError)


def _grid(bag: str, streams: list, fs: float, params: AnalysisParams):
    """Align the streams' fields on one uniform grid; their column numbers by topic."""
    stamps, values, cols = [], [], {}
    for st in streams:
        cols[st.topic] = list(range(len(stamps), len(stamps) + len(st.fields)))
        for j in range(len(st.fields)):
            stamps.append(st.stamps)
            values.append(st.values[:, j])
    span = (min(float(st.stamps.max()) for st in streams)
            - max(float(st.stamps.min()) for st in streams)) if streams else 0.0
    _check_grid_memory(bag, fs, span, len(stamps) + 1, params)  # + an offline prediction
    try:
        return align(stamps, values, fs, max_gap_s=params.max_gap_s), cols
    except SignalError as exc:
        raise BagError(f'{bag}: {exc}') from exc


@dataclass
class AlignedRecord:
    """
    The cleaned input channels and measured seat of one bag on one uniform grid.

    Parameters
    ----------
    bag : str
        Bag path.
    t : numpy.ndarray
        Grid stamps, s, ``(n,)``.
    X : numpy.ndarray
        Input channels, ``(n, n_channels)`` in ``model.channels`` order (SI:
        m/s^2, N, N m); ``0`` on rows where an input is invalid.
    y : numpy.ndarray
        Measured seat acceleration, m/s^2, ``(n,)``.
    valid : numpy.ndarray of bool
        Rows where every input and the seat are valid (gaps longer than
        ``max_gap_s`` are not).
    inputs_valid : numpy.ndarray of bool
        Rows where every input is valid.
    fs : float
        Grid rate, Hz.
    topics : dict
        Per-topic accounting, as :attr:`AnalysisResult.topics`.
    warnings : list of str
        Conditions the reader must know about.
    """

    bag: str
    t: np.ndarray
    X: np.ndarray
    y: np.ndarray
    valid: np.ndarray
    inputs_valid: np.ndarray
    fs: float
    topics: dict
    warnings: list[str]


def read_aligned(path: str | Path, model: Model, *,
                 params: AnalysisParams | None = None) -> AlignedRecord:
    """
    Read, clean and grid the input topics and the measured seat of one bag.

    The same reading, cleaning and alignment as :func:`analyze_bag` (bad samples
    dropped and counted, stamps on one uniform grid, long gaps never bridged);
    a recorded prediction is not read.

    Parameters
    ----------
    path : str or pathlib.Path
        rosbag2 bag (directory or file).
    model : Model
        Declares the input topics and fields and the measured seat topic.
    params : AnalysisParams, optional
        ``fs``, ``max_gap_s`` matter.

    Returns
    -------
    AlignedRecord
        The gridded channels.

    Raises
    ------
    BagError
        The bag cannot be read whole, lacks a topic the model needs (named), or
        its topics do not overlap in time.
    """
    params = replace(params or AnalysisParams(), prediction='offline')
    path = Path(path)
    streams, counts, partial, _missing, warnings = _read(path, model, params)
    if partial is not None:
        raise BagError(str(partial))
    return _aligned(str(path), streams, counts, model, params, warnings)


def aligned_streams(streams: Mapping[str, StampedSeries], model: Model, *,
                    params: AnalysisParams | None = None, name: str = 'streams'
                    ) -> AlignedRecord:
    """
    Clean and grid samples already in memory (live topics), as :func:`read_aligned`.

    Parameters
    ----------
    streams : mapping of str to StampedSeries
        ``topic -> series``, as :func:`analyze_streams` takes.
    model : Model
        Declares the topics and fields.
    params : AnalysisParams, optional
        ``fs``, ``max_gap_s`` matter.
    name : str
        Name used in messages and as :attr:`AlignedRecord.bag`.

    Returns
    -------
    AlignedRecord
        The gridded channels.
    """
    params = replace(params or AnalysisParams(), prediction='offline')
    return _aligned(name, *_memory_streams(streams, model, params, name), model, params, [])


def _aligned(name: str, streams: dict, counts: dict, model: Model, params: AnalysisParams,
             warnings: list[str]) -> AlignedRecord:
    inputs = [streams[inp.topic] for inp in model.inputs]
    seat = streams[model.output.measured_topic]
    _check_overlap(name, inputs, seat, None)
    fs = float(params.fs) if params.fs else _nominal_rate(seat)
    q = len(model.channels)
    al, cols = _grid(name, inputs + [seat], fs, params)
    in_ok = al.channel_valid[:, :q].all(axis=1)
    return AlignedRecord(bag=name, t=al.t, X=np.where(in_ok[:, None], al.X[:, :q], 0.0),
                         y=al.X[:, q], valid=al.valid_mask, inputs_valid=in_ok, fs=fs,
                         topics=_topic_counts(streams, counts, cols, al, fs),
                         warnings=warnings)


# --------------------------------------------------------------------------- spectra


def _unit(quantity: str) -> str:
    return '(m/s^2)/N' if quantity == 'force' else '1'


def _peak(f: np.ndarray, H: np.ndarray, band: tuple[float, float],
          usable: np.ndarray | None = None) -> dict:
    """
    Peak frequency, half-power damping and peak magnitude of ``|H|`` in ``band``.

    Only ``usable`` bins (e.g. coherence above the threshold) can hold the peak; the
    half-power points are read from all bins around it.
    """
    a = np.abs(H)
    sel = (f >= band[0]) & (f <= band[1]) & np.isfinite(a)
    if usable is not None:
        sel &= usable
    nan = {'f_hz': math.nan, 'zeta': math.nan, 'magnitude': math.nan}
    if not sel.any():
        return nan | {'note': f'no usable bin in {band[0]:g}..{band[1]:g} Hz'}
    i = int(np.flatnonzero(sel)[np.argmax(a[sel])])
    try:
        fp, zeta = est.peak_and_damping(f, H, band=(f[max(i - 1, 0)], f[min(i + 1,
                                                                           f.size - 1)]))
    except SignalError as exc:
        return nan | {'note': str(exc)}
    if 0 < i < f.size - 1:
        c2, c1, c0 = np.polyfit(f[i - 1:i + 2] - f[i], a[i - 1:i + 2], 2)
        d = -c1 / (2 * c2) if c2 < 0 else 0.0
        mag = float(max(a[i], c0 + c1 * d + c2 * d * d))
    else:
        mag = float(a[i])
    return {'f_hz': fp, 'zeta': zeta, 'magnitude': mag}


def _band_table(f, lo, hi, H, R, coh, rel_err, z: float) -> list[dict]:
    """Per band: bins, mean coherence, magnitude/phase error of H against R, FRAC, bound."""
    bs = est.band_statistics(f, H, R, lo, hi)
    rows = []
    for b in range(lo.size):
        inb = (f >= lo[b]) & (f < hi[b])
        eps = float(np.median(rel_err[inb])) if inb.any() else math.nan
        rows.append({
            'fc': float(np.sqrt(lo[b] * hi[b])), 'lo': float(lo[b]), 'hi': float(hi[b]),
            'n_bins': int(bs.n_bins[b]),
            'coherence': float(np.mean(coh[inb])) if inb.any() else math.nan,
            'mag_error_db': float(bs.magnitude_error_db[b]),
            'phase_error_deg': float(np.degrees(bs.phase_error_rad[b])),
            'frac': float(bs.frac[b]),
            'bound_db': float(20 * np.log10(1 + z * eps)) if z * eps < 1 else math.inf,
        })
    return rows


def _resolution_limited(res: AnalysisResult, model: Model, df: float, lo, hi
                        ) -> np.ndarray:
    r"""
    Mark the bands holding a model mode narrower than the Welch resolution can follow.

    Bendat & Piersol: the resolution bias of ``|H|`` at a peak is about
    :math:`-(B_e / B_r)^2 / 6` with :math:`B_e = 1.5\,df` (Hann) and the half-power
    bandwidth :math:`B_r = 2 \zeta f_n`; above 10 % (``B_e / B_r > 0.77``) a band is
    resolution limited: the comparison with the model FRF is biased there (the flags,
    estimate against estimate, are not).
    """
    try:
        fn, zeta = model.modes()
    except (np.linalg.LinAlgError, ValueError, ModelError):  # an FRF model has no poles
        return np.zeros(len(lo), bool)
    ratio = 1.5 * df / (2 * zeta * fn)
    bad = (ratio > 0.77) & (fn >= lo[0]) & (fn < hi[-1])
    out = np.array([bool(np.any(bad & (fn >= a) & (fn < b))) for a, b in zip(lo, hi,
                                                                               strict=True)])
    if bad.any():
        modes = ', '.join(f'{a:.3g} Hz (zeta {z:.3f})' for a, z in zip(fn[bad], zeta[bad],
                                                                       strict=True))
        res.warnings.append(f'resolution {df:.3g} Hz is too coarse for the model modes at '
                            f'{modes}: the estimates are biased by over 10 % at their peaks, '
                            'so the comparison with the model FRF (vs_model) is too; the flags '
                            'compare like with like (use longer segments for vs_model)')
    return out


def _mimo(res: AnalysisResult, f, G, live: list[int], im: int, ip: int, n_d: float, lo, hi,
          centres, chans, params: AnalysisParams) -> dict:
    r"""
    MIMO H1 of the live input channels, with its per-band, per-channel trust.

    An input's estimate is trusted in a band when its multiple coherence with the other
    inputs, :math:`\gamma^2_{i:rest} = 1 - 1/[C^{-1}]_{ii}` of the coherence-normalized
    input matrix :math:`C = D^{-1/2} G_{xx} D^{-1/2}`, stays below
    ``input_coherence_max``: it inflates the variance of :math:`H_i` by
    :math:`1/(1 - \gamma^2_{i:rest})` (5x at 0.8) and, near 1, the Bendat & Piersol
    bound stops holding. For two inputs it is their ordinary coherence. Noise alone
    (low multiple coherence with the output) is not a reason: the coherence test of the
    flags handles it. ``cond(Gxx)`` is reported as is (it mixes units: N and m/s^2) and
    normalized (``cond(C)``, scale-free), the latter checked against ``cond_max``.
    """
    mm = est.mimo_h1(G, live, im, n_d=n_d)
    mp = est.mimo_h1(G, live, ip)
    Gxx = G[:, live][:, :, live]
    d = np.sqrt(np.real(np.diagonal(Gxx, axis1=1, axis2=2)))
    with np.errstate(divide='ignore', invalid='ignore'):
        C = Gxx / (d[:, :, None] * d[:, None, :])
        vif = np.real(np.diagonal(np.linalg.pinv(C, hermitian=True), axis1=1, axis2=2))
        coh_rest = np.clip(1.0 - 1.0 / vif, 0.0, 1.0)
    cond_n = np.linalg.cond(C)
    names = [chans[i].name for i in live]
    q = len(live)
    iu = np.triu_indices(q, 1)
    bands = []
    for b in range(lo.size):
        inb = (f >= lo[b]) & (f < hi[b])
        row = {'fc': float(centres[b]), 'n_bins': int(inb.sum())}
        if not inb.any():
            row.update(cond=math.nan, cond_normalized=math.nan, multiple_coherence=math.nan,
                       input_coherence={}, channels={n: {'input_coherence': math.nan,
                                                         'rel_error': math.nan,
                                                         'trusted': True} for n in names},
                       trusted=True, ill_conditioned=False)
            bands.append(row)
            continue
        chs = {}
        for k, n in enumerate(names):
            c = float(np.mean(coh_rest[inb, k]))
            chs[n] = {'input_coherence': c, 'rel_error': float(np.median(mm.random_error[inb,
                                                                                          k])),
                      'trusted': bool(c <= params.input_coherence_max)}
        cn = float(np.median(cond_n[inb]))
        row.update(
            cond=float(np.median(mm.cond[inb])), cond_normalized=cn,
            multiple_coherence=float(np.mean(mm.multiple_coherence[inb])),
            input_coherence={f'{names[i]}~{names[j]}': float(np.mean(
                mm.input_coherence[inb, i, j])) for i, j in zip(*iu, strict=True)},
            channels=chs, ill_conditioned=bool(cn > params.cond_max),
            trusted=all(v['trusted'] for v in chs.values()))
        bands.append(row)
    for n in names:
        bad = [r['fc'] for r in bands if not r['channels'][n]['trusted']]
        if bad:
            res.warnings.append(
                f'MIMO H1 of {n} untrustworthy in {len(bad)} of {len(bands)} bands '
                f'({", ".join(f"{x:.3g}" for x in bad)} Hz): its coherence with the other '
                f'inputs exceeds {params.input_coherence_max:g} (front and rear wheels see '
                'the same profile delayed by the wheelbase); there the measured SISO H1 is '
                'compared with the SISO H1 of the predicted seat instead')
    ill = [r['fc'] for r in bands if r['ill_conditioned']]
    if ill:
        res.warnings.append(f'G_xx ill-conditioned (normalized cond > {params.cond_max:g}) in '
                            f'{len(ill)} bands ({", ".join(f"{x:.3g}" for x in ill)} Hz)')
    return {'multiple_coherence': mm.multiple_coherence, 'cond': mm.cond,
            'cond_normalized': cond_n, 'input_coherence': mm.input_coherence,
            'input_coherence_rest': coh_rest, 'channels': names, 'bands': bands,
            'trusted': all(r['trusted'] for r in bands), '_m': mm, '_p': mp}


def _frequency_domain(res: AnalysisResult, S: np.ndarray, ok: np.ndarray, fs: float,
                      nperseg: int, model: Model, params: AnalysisParams) -> None:
    """Cross spectra, SISO/MIMO FRFs, errors, bands, peaks; seat PSD comparison."""
    from scipy.stats import norm  # noqa: PLC0415

    q = len(model.channels)
    im, ip = q, q + 1
    f_all, G_all, n_avg = est.cross_spectral_matrix(
        S, fs, nperseg=nperseg, overlap=params.overlap, window=params.window,
        detrend=params.detrend, valid=ok)
    keep = (f_all > 0) & (f_all <= params.f_keep_hz)
    f, G = f_all[keep], G_all[keep]
    n_d = est.equivalent_averages(n_avg, nperseg, params.overlap, params.window)
    res.f = f
    res.spectral = {'nperseg': nperseg, 'noverlap': int(round(params.overlap * nperseg)),
                    'n_avg': int(n_avg), 'n_d': float(n_d), 'df': float(fs / nperseg),
                    'window': params.window, 'detrend': params.detrend,
                    'f_max_hz': float(f[-1]) if f.size else math.nan}
    z = float(norm.ppf(0.5 + params.confidence / 2))
    centres, lo, hi = est.third_octave_bands(params.band_lo_hz, params.band_hi_hz)
    in_range = (f >= lo[0]) & (f < hi[-1])
    band = (float(lo[0]), float(hi[-1]))
    H_model = np.full((f.size, q), np.nan + 0j)  # NaN where an FRF model has no data
    inside = f <= model.band_hz[1] if model.band_hz is not None else np.ones(f.size, bool)
    H_model[inside] = model.frf_to_output(f[inside])
    gyy = G[:, im, im].real
    chans = model.channels
    topics = {inp.name: inp.topic for inp in model.inputs}
    limited = _resolution_limited(res, model, fs / nperseg, lo, hi)
    # Channels without signal (constant over the compared rows) cannot be estimated and
    # would make G_xx singular: they are left out of every estimate.
    live = [i for i in range(q) if np.std(S[ok, i]) > 1e-12 * (1 + abs(np.mean(S[ok, i])))]
    dead = [chans[i].name for i in range(q) if i not in live]
    if dead:
        res.warnings.append(f'input channel(s) {dead} carry no signal (constant) in the '
                            'compared rows; left out of the FRF estimates')
    mimo = _mimo(res, f, G, live, im, ip, n_d, lo, hi, centres, chans, params) \
        if len(live) > 1 else None
    res.mimo = mimo
    res.channels = []
    nan = np.full(f.size, np.nan)
    for i, ch in enumerate(chans):
        if i not in live:
            empty = [dict(fc=float(np.sqrt(lo[b] * hi[b])), lo=float(lo[b]), hi=float(hi[b]),
                          n_bins=0, coherence=math.nan, mag_error_db=math.nan,
                          phase_error_deg=math.nan, frac=math.nan, bound_db=math.nan,
                          basis='none', trusted=False, flagged=False)
                     for b in range(lo.size)]
            none = {'f_hz': math.nan, 'zeta': math.nan, 'magnitude': math.nan}
            res.channels.append(ChannelResult(
                name=ch.name, input=ch.input, quantity=ch.quantity, unit=_unit(ch.quantity),
                topic=topics.get(ch.input, ''), message_field=ch.field, estimator='none',
                H=nan + 0j, H1=nan + 0j, H2=nan + 0j, coherence=nan,
                coherence_used=nan, rel_error=nan, H_model=H_model[:, i], H_pred=nan + 0j,
                bands=empty, peak={'measured': none, 'model': none, 'comparison': {
                    'basis': 'none', 'height_error_db': math.nan, 'f_error_hz': math.nan,
                    'zeta_ratio': math.nan}}))
            continue
        H1, H2, coh = est.siso(G[:, i, i], gyy, G[:, i, im])
        H1p, _, coh_p = est.siso(G[:, i, i], G[:, ip, ip].real, G[:, i, ip])
        if mimo is None:
            H, coh_used, estimator, Hp = H1, coh, 'siso_h1', H1p
            rel = est.random_error_magnitude(coh, n_d)
        else:
            k = live.index(i)
            H, coh_used, estimator, Hp = (mimo['_m'].H[:, k], mimo['_m'].partial_coherence[:, k],
                                          'mimo_h1', mimo['_p'].H[:, k])
            rel = mimo['_m'].random_error[:, k]
        cr = ChannelResult(name=ch.name, input=ch.input, quantity=ch.quantity,
                           unit=_unit(ch.quantity), topic=topics.get(ch.input, ''),
                           message_field=ch.field, estimator=estimator, H=H, H1=H1, H2=H2,
                           coherence=coh, coherence_used=coh_used, rel_error=rel,
                           H_model=H_model[:, i], H_pred=Hp)
        # Flags compare like with like: the estimate from the measured seat against the
        # same estimator applied to the predicted seat (same inputs, rows, segments and
        # window), so estimator bias (resolution, leakage, input correlation) cancels and
        # what remains is model error and noise. The estimate against the model FRF
        # itself is reported next to it (``vs_model``).
        rel_siso = est.random_error_magnitude(coh, n_d)
        vs_model = _band_table(f, lo, hi, H, H_model[:, i], coh_used, rel, z)
        vs_pred = _band_table(f, lo, hi, H, Hp, coh_used, rel, z)
        vs_pred_siso = _band_table(f, lo, hi, H1, H1p, coh, rel_siso, z)
        keys = ('mag_error_db', 'phase_error_deg', 'frac')
        trusted_bands = 0
        for b in range(lo.size):
            trusted = True if mimo is None else mimo['bands'][b]['channels'][ch.name]['trusted']
            trusted_bands += trusted
            row = dict(vs_pred[b] if trusted else vs_pred_siso[b],
                       basis='predicted' if trusted else 'predicted_siso', trusted=trusted,
                       resolution_limited=bool(limited[b]),
                       vs_model={k: vs_model[b][k] if trusted else math.nan for k in keys})
            row['flagged'] = bool(row['n_bins'] > 0 and row['coherence'] > params.coherence_min
                                  and abs(row['mag_error_db']) > params.error_db
                                  and abs(row['mag_error_db']) > row['bound_db'])
            cr.bands.append(row)
        matched = trusted_bands * 2 >= len(cr.bands)
        if matched:
            Hm, Hr, cu, cr_ok = H, Hp, coh_used, coh_used > params.coherence_min
        else:
            Hm, Hr, cu, cr_ok = H1, H1p, coh, coh_p > params.coherence_min
        sel = in_range & (cu > params.coherence_min)
        cr.frac = float(est.frac(Hm[sel], Hr[sel])) if sel.any() else math.nan
        # The dominant model peak; the measured and predicted-estimate peaks within half
        # an octave of it, among the coherent bins.
        pmod = _peak(f, H_model[:, i], band)
        near = band if not math.isfinite(pmod['f_hz']) else (
            max(band[0], pmod['f_hz'] / math.sqrt(2)), min(band[1], pmod['f_hz'] * math.sqrt(2)))
        pm = _peak(f, Hm, near, cu > params.coherence_min)
        pp = _peak(f, Hr, near, cr_ok)

        def compare(a, r):
            return {'height_error_db': float(20 * np.log10(a['magnitude'] / r['magnitude'])),
                    'f_error_hz': float(a['f_hz'] - r['f_hz']),
                    'zeta_ratio': float(a['zeta'] / r['zeta'])}

        cr.peak = {'measured': pm, 'predicted': pp, 'model': pmod,
                   'comparison': dict(compare(pm, pp),
                                      basis='predicted' if matched else 'predicted_siso'),
                   'vs_model': compare(pm, pmod) if matched else {
                       'height_error_db': math.nan, 'f_error_hz': math.nan,
                       'zeta_ratio': math.nan}}
        res.channels.append(cr)
    if mimo is not None:
        del mimo['_m'], mimo['_p']
    # Seat level: predicted -> measured, and the two PSDs.
    Hpm, _, coh_pm = est.siso(G[:, ip, ip], gyy, G[:, ip, im])
    psd_m, psd_p = gyy, G[:, ip, ip].real
    rows = []
    df = fs / nperseg
    for b in range(lo.size):
        inb = (f >= lo[b]) & (f < hi[b])
        em, ep = float(np.sum(psd_m[inb]) * df), float(np.sum(psd_p[inb]) * df)
        cross = np.sum(Hpm[inb] * np.sqrt(psd_p[inb])) if inb.any() else np.nan
        rows.append({
            'fc': float(centres[b]), 'lo': float(lo[b]), 'hi': float(hi[b]),
            'n_bins': int(inb.sum()),
            'rms_measured': math.sqrt(em), 'rms_predicted': math.sqrt(ep),
            'level_error_db': float(10 * np.log10(em / ep)) if ep > 0 else math.nan,
            'coherence': float(np.mean(coh_pm[inb])) if inb.any() else math.nan,
            'phase_error_deg': float(np.degrees(np.angle(cross))) if inb.any() else math.nan,
        })
        rows[-1]['resolution_limited'] = bool(limited[b])
        rows[-1]['flagged'] = bool(rows[-1]['coherence'] > params.coherence_min
                                   and abs(rows[-1]['level_error_db']) > params.error_db
                                   and not limited[b])
    res.seat = {'psd_measured': psd_m, 'psd_predicted': psd_p, 'H_pm': Hpm,
                'coherence_pm': coh_pm, 'bands': rows, 'topic': model.output.measured_topic,
                'message_field': model.output.field,
                'flagged_bands_hz': [r['fc'] for r in rows if r['flagged']]}


# --------------------------------------------------------------------------- time domain


def exposure_over(a: np.ndarray, runs: list[tuple[int, int]], fs: float,
                  exposure_s: float = 8 * 3600.0) -> dict:
    """
    ISO 2631-1 values (Wk, k = 1) of a vertical acceleration over runs of rows, combined.

    Each run is evaluated on its own (mean removed); the runs combine as one
    exposure: energy-weighted :math:`a_w`, fourth-power sum for VDV, maximum MTVV.

    Parameters
    ----------
    a : numpy.ndarray
        ``(n,)`` acceleration, m/s^2.
    runs : list of (int, int)
        ``[start, stop)`` rows of each valid run (:func:`row_runs`).
    fs : float
        Sample rate, Hz (resampled to 200 Hz or more for the weighting).
    exposure_s : float
        Daily exposure duration for A(8) and VDV(8), s.

    Returns
    -------
    dict
        ``a_w, mtvv, vdv, crest_factor, a8, vdv8`` (m/s^2, m/s^1.75),
        ``duration_s``, ``runs`` and the exposure ``level``.
    """
    up = 1 if fs >= 200 else math.ceil(200 / fs)     # the weighting filters need >= 200 Hz
    parts = []
    for i0, i1 in runs:
        x = a[i0:i1] - np.mean(a[i0:i1])
        if up > 1:
            from scipy.signal import resample_poly  # noqa: PLC0415

            x = resample_poly(x, up, 1)
        m = exposure_metrics(x, fs * up, kind='Wk', k=1.0, exposure_s=exposure_s)
        parts.append((i1 - i0, {k: float(m[k]) for k in EXPOSURE_KEYS}))
    if not parts:
        return {k: math.nan for k in EXPOSURE_KEYS} | {'duration_s': 0.0, 'runs': 0,
                                                       'level': ''}
    if len(parts) == 1:
        n, m = parts[0]
        return m | {'duration_s': n / fs, 'runs': 1, 'level': exposure_level(m['a8'],
                                                                             m['vdv8'])}
    n_tot = sum(n for n, _ in parts)
    a_w = math.sqrt(sum(n * m['a_w'] ** 2 for n, m in parts) / n_tot)
    vdv = sum(m['vdv'] ** 4 for _, m in parts) ** 0.25
    t_meas = n_tot / fs
    a8 = a_w * math.sqrt(exposure_s / 28800.0)
    vdv8 = vdv * (exposure_s / t_meas) ** 0.25
    return {'a_w': a_w, 'mtvv': max(m['mtvv'] for _, m in parts), 'vdv': vdv,
            'crest_factor': max(m['crest_factor'] * m['a_w'] for _, m in parts) / a_w,
            'a8': a8, 'vdv8': vdv8, 'duration_s': t_meas, 'runs': len(parts),
            'level': exposure_level(a8, vdv8)}


def _excerpt(t: np.ndarray, ym: np.ndarray, yp: np.ndarray, ok: np.ndarray, fs: float,
             length_s: float) -> dict:
    """Pick the fully valid stretch of ``length_s`` with the most measured vibration."""
    runs = row_runs(ok)
    longest = max((b - a for a, b in runs), default=0)
    L = max(2, min(int(round(length_s * fs)), longest))
    bad = np.concatenate([[0], np.cumsum(~ok)])
    e = np.where(ok, ym - np.mean(ym[ok]), 0.0) ** 2 if ok.any() else np.zeros(ok.size)
    ce = np.concatenate([[0.0], np.cumsum(e)])
    # every half second, and the start and end of each valid run (a run shorter than
    # the grid of starts, or ending off it, still gives its excerpt)
    ends = [x for a, b in runs if b - a >= L for x in (a, b - L)]
    starts = np.unique(np.concatenate([np.arange(0, t.size - L + 1, max(1, int(fs / 2))),
                                       np.asarray(ends, dtype=int)])).astype(int)
    full = starts[bad[starts + L] == bad[starts]]
    if full.size == 0:
        return {'t': np.zeros(0), 'measured': np.zeros(0), 'predicted': np.zeros(0)}
    i0 = int(full[np.argmax(ce[full + L] - ce[full])])
    sl = slice(i0, i0 + L)
    return {'t': t[sl] - t[0], 'measured': ym[sl].copy(), 'predicted': yp[sl].copy(),
            't0_abs': float(t[0])}


def _check_magnitudes(S: np.ndarray, names: Sequence[str], t: np.ndarray) -> None:
    """Name the column whose compared rows are non-finite or too large for the spectra."""
    for j, name in enumerate(names):
        col = S[:, j]
        bad = ~(np.abs(col) <= MAX_VALUE)   # NaN and inf too (a convolution overflow)
        if bad.any():
            i = int(np.argmax(bad))
            raise SignalError(f'{name}: value {col[i]:.3g} at t={t[i]:.3f} s ({int(bad.sum())} '
                              f'compared rows beyond +-{MAX_VALUE:g} or not finite); are '
                              'its values in SI units?')


def _time_domain(res: AnalysisResult, t: np.ndarray, ym: np.ndarray, yp: np.ndarray,
                 ok: np.ndarray, fs: float, params: AnalysisParams) -> None:
    """R.m.s. error, correlation and ISO 2631-1 exposure of measured vs predicted."""
    runs = [r for r in row_runs(ok) if r[1] - r[0] >= int(fs)]
    if not runs:
        res.warnings.append('no valid stretch of 1 s or more: no time-domain comparison')
        res.time = {'n': 0, 's': 0.0}
        return
    m = np.concatenate([ym[a:b] - np.mean(ym[a:b]) for a, b in runs])
    p = np.concatenate([yp[a:b] - np.mean(yp[a:b]) for a, b in runs])
    e = p - m
    rms_m, rms_p, rms_e = (float(np.sqrt(np.mean(x ** 2))) for x in (m, p, e))
    corr = float(np.corrcoef(m, p)[0, 1]) if rms_m > 0 and rms_p > 0 else math.nan
    res.time = {'rms_measured': rms_m, 'rms_predicted': rms_p, 'rms_error': rms_e,
                'rel_rms_error': rms_e / rms_m if rms_m > 0 else math.nan,
                'rms_ratio_db': float(20 * np.log10(rms_m / rms_p)) if rms_p > 0 else math.nan,
                'correlation': corr, 'n': int(m.size), 's': m.size / fs, 'runs': len(runs),
                'note': 'means removed per valid run (gravity, offsets)'}
    ex_m = exposure_over(ym, runs, fs, params.exposure_s)
    ex_p = exposure_over(yp, runs, fs, params.exposure_s)
    res.exposure = {'measured': ex_m, 'predicted': ex_p,
                    'error_db': {k: float(20 * np.log10(ex_p[k] / ex_m[k]))
                                 if ex_m[k] > 0 and ex_p[k] > 0 else math.nan
                                 for k in ('a_w', 'mtvv', 'vdv', 'a8', 'vdv8')},
                    'weighting': 'Wk', 'k': 1.0, 'exposure_s': params.exposure_s}
    res.excerpt = _excerpt(t, ym, yp, ok, fs, params.excerpt_s)


# --------------------------------------------------------------------------- entry points


def analyze_bag(path: str | Path, model: Model, *, params: AnalysisParams | None = None,
                predict: Predictor | None = None) -> AnalysisResult:
    """
    Compare the measured seat acceleration of one bag with the model's prediction.

    Parameters
    ----------
    path : str or pathlib.Path
        rosbag2 bag (directory, or one ``.mcap``/``.db3`` file), sqlite3 or mcap.
    model : Model
        Declares the input topics and fields, the measured and predicted seat topics,
        and gives the model FRFs.
    params : AnalysisParams, optional
        Settings; defaults as documented there.
    predict : callable, optional
        ``predict(model, t, X, fs) -> y``: seat acceleration (m/s^2, ``(n,)``) for the
        input channels ``X`` (``(n, n_channels)``, ``model.channels`` order) on the
        uniform grid ``t`` (s) at ``fs`` Hz, used when the bag has no recorded
        prediction; :func:`default_predictor` (the seat predictor engine) by default.

    Returns
    -------
    AnalysisResult
        Counts, spectra, band comparison, time-domain and exposure values.

    Raises
    ------
    PartialAnalysisError
        The bag is truncated or corrupt; the error names the file and how much was
        read, its ``result`` holds the counts and, when possible, the analysis of
        the part read (``status='partial'``).
    BagError
        The bag does not exist, lacks a topic the model needs (named), the topics
        do not overlap in time, or too little valid data remains.
    SignalError
        Bad parameters for the data (e.g. no complete Welch segment).
    """
    params = params or AnalysisParams()
    predict = predict or default_predictor
    path = Path(path)
    res = AnalysisResult(bag=str(path), model=model.name, params=params)
    streams, counts, partial, missing, warnings = _read(path, model, params)
    res.warnings += warnings
    res.topics = _topic_counts(streams, counts, {}, None, 1.0)
    if partial is None:
        _analyze(res, streams, counts, model, params, predict)
        return res
    res.status = 'partial'
    for topic in missing:
        res.topics[topic] = {'read': 0, 'used': 0, 'missing': True, 'dropped': {},
                             'dropped_total': 0}
    read = ', '.join(f'{t!r}: {c["read"]} messages'
                     + (f' over {c["duration_s"]:.2f} s' if c.get('duration_s') else '')
                     for t, c in res.topics.items())
    try:
        if missing:
            raise BagError(f'topics {missing} were not reached before the failure')
        _analyze(res, streams, counts, model, params, predict)
        done = (f'the {res.grid["duration_s"]:.2f} s read '
                f'({res.grid["compared_s"]:.2f} s compared) were analysed')
    except VibtxError as exc:
        done = f'the part read could not be analysed ({exc})'
    res.error = f'{partial}. Read {read}; {done}'
    raise PartialAnalysisError(res.error, res)


def _memory_streams(streams: Mapping[str, StampedSeries], model: Model,
                    params: AnalysisParams, name: str) -> tuple[dict, dict]:
    """Clean in-memory samples (``topic -> StampedSeries``); return them and their counts."""
    req, types, roles = _requests(model, params.prediction)
    got, counts = {}, {}
    for topic, fields in req.items():
        item = next((streams[k] for k in (topic, '/' + topic, topic.lstrip('/'))
                     if k in streams), None)
        if item is None:
            if roles[topic] == 'recorded_prediction' and params.prediction == 'auto':
                continue
            raise BagError(f'{name}: no samples of topic {topic!r} ({roles[topic]}, '
                           f'{types[topic]}); have {sorted(streams)}')
        lost = [f for f in fields if f not in item.fields]
        if lost:
            raise BagError(f'{name}: topic {topic!r} lacks fields {lost}; has '
                           f'{list(item.fields)}')
        st, c = _clean(item.select(fields), roles[topic], params.max_gap_s)
        if len(st) < 2:
            if roles[topic] == 'recorded_prediction' and params.prediction == 'auto':
                continue
            raise BagError(f'{name}: topic {topic!r} has {len(st)} usable samples '
                           f'(given {c["read"]}, dropped {c["dropped"]})')
        got[topic], counts[topic] = st, c
    return got, counts


def analyze_streams(streams: Mapping[str, StampedSeries], model: Model, *,
                    params: AnalysisParams | None = None, predict: Predictor | None = None,
                    name: str = 'streams') -> AnalysisResult:
    """
    Run the analysis of :func:`analyze_bag` on samples already in memory (live topics).

    Parameters
    ----------
    streams : mapping of str to StampedSeries
        ``topic -> series`` with the topics and fields the model declares
        (leading ``/`` optional; other fields are ignored).
    model : Model
        The model.
    params : AnalysisParams, optional
        Settings.
    predict : callable, optional
        Offline predictor, as for :func:`analyze_bag`.
    name : str
        Name used in messages and as :attr:`AnalysisResult.bag`.

    Returns
    -------
    AnalysisResult
        As :func:`analyze_bag`; ``read`` counts are the samples given.

    Raises
    ------
    BagError
        A required topic or field is missing or has fewer than 2 usable samples, or
        the topics do not overlap.
    """
    params = params or AnalysisParams()
    got, counts = _memory_streams(streams, model, params, name)
    res = AnalysisResult(bag=name, model=model.name, params=params)
    res.topics = _topic_counts(got, counts, {}, None, 1.0)
    _analyze(res, got, counts, model, params, predict or default_predictor)
    return res


def _safe(path, model, params, predict, report_dir=None, plots: bool = True
          ) -> AnalysisResult:
    """Analyse one bag (and write its report); failures become error/partial results."""
    try:
        res = analyze_bag(path, model, params=params, predict=predict)
    except PartialAnalysisError as exc:
        res = exc.result
    except VibtxError as exc:
        res = AnalysisResult(bag=str(path), model=model.name, status='error',
                             error=f'{type(exc).__name__}: {exc}', params=params)
    if report_dir is not None:
        from vibtx_ros.report import write_report  # noqa: PLC0415 - report imports us

        write_report(res, report_dir, plots=plots)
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


def analyze_bags(paths: Sequence[str | Path], model: Model, *,
                 params: AnalysisParams | None = None, predict: Predictor | None = None,
                 scheduler=None, workers: int | None = None,
                 report_dirs: Sequence[str | Path] | None = None,
                 plots: bool = True) -> list[AnalysisResult]:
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
        Offline predictor (see :func:`analyze_bag`); must be picklable.
    scheduler : str or distributed.Client, optional
        Address of a dask.distributed scheduler (``'tcp://host:8786'``) or a client;
        the bags must be readable at the same paths on the workers. Requires the
        optional ``dask[distributed]`` dependency.
    workers : int, optional
        Local worker processes (without ``scheduler``); ``os.cpu_count()`` by default,
        1 runs in this process.
    report_dirs : sequence of path-like, optional
        One folder per bag: each task writes that bag's report folder
        (:func:`vibtx_ros.report.write_report`) where it runs (with a scheduler, on
        the workers' file system).
    plots : bool
        With ``report_dirs``: also write the PNGs.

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
    tasks = [(p, model, params, predict, d, plots) for p, d in zip(paths, dirs, strict=True)]
    if scheduler is not None:
        return _analyze_dask(tasks, scheduler)
    n = min(len(paths), workers or os.cpu_count() or 1)
    if n <= 1:
        return [_safe(*task) for task in tasks]
    import multiprocessing  # noqa: PLC0415
    from concurrent.futures import ProcessPoolExecutor  # noqa: PLC0415

    # forkserver with the analysis preloaded: workers start without re-importing numpy,
    # scipy, rosbags and matplotlib, and without forking this (maybe threaded) process.
    if 'forkserver' in multiprocessing.get_all_start_methods():
        ctx = multiprocessing.get_context('forkserver')
        ctx.set_forkserver_preload(['vibtx_ros.analysis', 'vibtx_ros.report',
                                    'vibtx_ros.predictor', 'matplotlib.figure'])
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
    """Worker processes leave SIGINT to the parent, which stops them (no tracebacks)."""
    import signal  # noqa: PLC0415

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _analyze_dask(tasks, scheduler) -> list[AnalysisResult]:
    try:
        from dask.distributed import Client  # noqa: PLC0415
    except ImportError as exc:
        raise VibtxError('--scheduler needs the optional dependency dask[distributed]: '
                         'pip install "dask[distributed]"') from exc
    own = not isinstance(scheduler, Client)
    client = Client(scheduler) if own else scheduler
    try:
        [m] = client.scatter([tasks[0][1]], broadcast=True)
        futures = [client.submit(_safe, str(p), m, params, predict, d, plots, pure=False,
                                 key=f'vibtx-analyze-{i}-{p.name}')
                   for i, (p, _m, params, predict, d, plots) in enumerate(tasks)]
        return client.gather(futures)
    finally:
        if own:
            client.close()
