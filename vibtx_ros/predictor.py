"""
The seat predictor engine: stamped inputs in, predicted seat acceleration out.

``config -> CoupledModel -> FRFs -> impulse responses -> streaming convolution
-> seat acceleration -> ISO 2631-1 exposure``, with no clock and no ROS: the
seat_predictor node and ``vibtx predict`` both drive this class, so a bag
replayed offline gives bit for bit what the node publishes.

Each grid row ``t_k`` (uniform at ``sample_rate``) gets one prediction,
stamped ``t_k``: the seat acceleration that the inputs up to ``t_k`` cause.
Predictions leave in blocks of ``block`` samples, so the extra latency is at
most ``block / sample_rate`` on top of the alignment wait.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, replace

import numpy as np

from vibtx_ros.dynamics.model import CoupledModel
from vibtx_ros.signal.alignment import StreamAligner
from vibtx_ros.signal.convolver import StreamingConvolver
from vibtx_ros.signal.impulse import impulse_response
from vibtx_ros.signal.iso2631 import ExposureMeter

__all__ = ['PredictorParams', 'SeatPredictor', 'load_predictor_model', 'predict_series']

CHUNK_BLOCKS = 4


@dataclass(frozen=True)
class PredictorParams:
    """
    Settings of the predictor (the node's parameters of the same meaning).

    Parameters
    ----------
    sample_rate : float
        Processing grid, Hz.
    ir_tolerance : float
        Relative L2 truncation error allowed for each impulse response.
    block : int
        Convolution block, samples.
    max_latency_s : float
        Longest wait for all inputs, s.
    max_gap_s : float
        Longest gap bridged by interpolation, s.
    on_silent : str
        ``'stop'``, ``'hold'`` or ``'zero'`` (see :class:`StreamAligner`).
    exposure_s : float
        Daily exposure time for A(8)/VDV(8), s.
    max_input_rate_hz : float
        Highest expected input rate, Hz (sizes the bounded buffers).
    max_ir_s : float
        Longest impulse response allowed, s.
    """

    sample_rate: float = 500.0
    ir_tolerance: float = 1e-4
    block: int = 32
    max_latency_s: float = 0.25
    max_gap_s: float = 0.05
    on_silent: str = 'stop'
    exposure_s: float = 8 * 3600.0
    max_input_rate_hz: float = 5000.0
    max_ir_s: float = 120.0


def load_predictor_model(model_config: str, frf_file: str = '') -> CoupledModel:
    """
    Load the model the predictor runs: a coupled config or measured FRFs.

    Parameters
    ----------
    model_config : str
        Config name (``'rear_mounted.yaml'``) or path.
    frf_file : str
        UFF 58 file with measured FRFs from every input DoF to the seat; when
        given, those FRFs replace the model's (``model_config`` still declares
        the inputs and their topics).

    Returns
    -------
    CoupledModel
        The model; with ``frf_file`` its ``meta['frf_override']`` holds the FRF.
    """
    from vibtx_ros.dynamics.config import load_model
    model = load_model(model_config)
    if frf_file:
        from vibtx_ros.dynamics.uff import read_uff58
        model.meta['frf_override'] = read_uff58(frf_file)
    return model


class SeatPredictor:
    """
    Streaming seat-acceleration predictor.

    Parameters
    ----------
    model : CoupledModel
        The coupled model (inputs, output and FRFs).
    params : PredictorParams
        Settings.
    """

    def __init__(self, model: CoupledModel, params: PredictorParams | None = None):
        self.params = params or PredictorParams()
        self.model = model
        p = self.params
        self.ir = impulse_response(model, p.sample_rate, tol=p.ir_tolerance,
                                   max_taps=int(p.max_ir_s * p.sample_rate))
        self.channels = model.channels
        self._index = {ch.name: k for k, ch in enumerate(self.channels)}
        self.aligner = StreamAligner(
            len(self.channels), p.sample_rate, max_latency_s=p.max_latency_s,
            max_gap_s=p.max_gap_s, on_silent=p.on_silent,
            max_input_rate_hz=p.max_input_rate_hz, names=[c.name for c in self.channels])
        self.convolver = StreamingConvolver(self.ir.h, p.block)
        self.meter = ExposureMeter(p.sample_rate, kind='Wk', k=1.0, exposure_s=p.exposure_s)
        self._pending: deque[float] = deque()
        self._resets_seen = 0
        self._events: list[str] = []
        self.published = 0
        self.last_reset = ''

    # -- description -------------------------------------------------------------------
    @property
    def model_name(self) -> str:
        """Name of the model."""
        return self.model.name

    @property
    def inputs(self):
        """The model's input declarations."""
        return self.model.inputs

    @property
    def output_topic(self) -> str:
        """Topic of the prediction."""
        return self.model.output.topic

    @property
    def ir_info(self) -> dict:
        """Impulse-response length (taps, s) and its truncation error bound."""
        return {'n_taps': int(self.ir.n_taps), 'length_s': float(self.ir.duration_s),
                'error_bound': float(np.max(self.ir.error_bound))}

    def channel_index(self, name: str) -> int:
        """Column of channel ``name``."""
        return self._index[name]

    def configure(self, **changes) -> None:
        """
        Change the alignment/exposure settings without rebuilding the FIRs.

        Parameters
        ----------
        **changes
            Any of ``max_latency_s``, ``max_gap_s``, ``on_silent``, ``exposure_s``.
        """
        self.params = replace(self.params, **changes)
        a = self.aligner
        a.max_latency_s = self.params.max_latency_s
        a.max_gap_s = self.params.max_gap_s
        a.on_silent = self.params.on_silent
        self.meter.exposure_s = self.params.exposure_s

    # -- data path ---------------------------------------------------------------------
    def push(self, k: int, stamp_s: float, value: float) -> None:
        """Add one sample of channel ``k`` stamped ``stamp_s`` (s)."""
        self.aligner.push(k, stamp_s, value)

    def push_many(self, k: int, stamps_s, values) -> None:
        """Add samples of channel ``k`` (arrays of stamps, s, and values)."""
        self.aligner.push_many(k, stamps_s, values)

    def poll(self, now_s: float) -> tuple[np.ndarray, np.ndarray]:
        """
        Return the predictions that are ready.

        Parameters
        ----------
        now_s : float
            Current time on the stamps' clock, s.

        Returns
        -------
        t : numpy.ndarray
            Stamps of the predictions, s (grid rows).
        y : numpy.ndarray
            Predicted seat acceleration, m/s^2.
        """
        t, X = self.aligner.pop_ready(now_s)
        resets = self.aligner.stats.resets
        if resets != self._resets_seen:
            # The history before a reset belongs to another stream: start from rest.
            self._resets_seen = resets
            self.convolver.reset()
            self._pending.clear()
        for ev in self.aligner.events():
            self._events.append(str(ev))
            if ev.kind == 'reset':
                self.last_reset = ev.reason
        if len(t) == 0:
            return t, np.zeros(0)
        self._pending.extend(t.tolist())
        y = self._convolve(X)
        n = len(y)
        stamps = np.array([self._pending.popleft() for _ in range(n)])
        if n:
            self.meter.update(y)
            self.published += n
        return stamps, y

    def _convolve(self, X: np.ndarray) -> np.ndarray:
        # At most CHUNK_BLOCKS blocks per call keeps every block on the convolver's
        # per-block path, so the output does not depend on how rows arrive: the node
        # and the offline replay agree bit for bit.
        step = CHUNK_BLOCKS * self.convolver.block
        if len(X) <= step:
            return self.convolver.process(X)
        return np.concatenate([self.convolver.process(X[i:i + step])
                               for i in range(0, len(X), step)])

    def events(self) -> list[str]:
        """Return and clear the stream events (resets, silent inputs ...)."""
        out, self._events = self._events, []
        return out

    # -- health ------------------------------------------------------------------------
    def exposure(self) -> dict:
        """ISO 2631-1 values of the predicted seat acceleration so far (with ``level``)."""
        return self.meter.metrics()

    def health(self, now_s: float) -> dict:
        """Per-input counters: received, dropped, gaps, silent."""
        stats = self.aligner.stats
        silent = set(self.aligner.silent_channels(now_s)) if np.isfinite(now_s) else set()
        out = {}
        for inp in self.inputs:
            ks = [self._index[ch.name] for ch in inp.channels]
            cs = [stats.channels[k] for k in ks]
            rate = cs[0].nominal_interval_s
            out[inp.name] = {
                'received': cs[0].received,
                'rate_hz': round(1.0 / rate, 3) if rate and np.isfinite(rate) else 0.0,
                'dropped': sum(c.dropped for c in cs),
                'nonfinite': sum(c.nonfinite for c in cs),
                'late': sum(c.late for c in cs),
                'reordered': cs[0].reordered,
                'gaps': cs[0].gaps,
                'long_gaps': cs[0].long_gaps,
                'silent': any(k in silent for k in ks) or cs[0].received == 0,
            }
        return out

    def stream_stats(self) -> dict:
        """Stream counters: predictions published, resets, breaks."""
        s = self.aligner.stats
        return {'published': self.published, 'resets': s.resets, 'breaks': s.breaks,
                'publishing': not self.aligner.broken and self.published > 0,
                'last_reset': self.last_reset}


def predict_series(model: CoupledModel, t: np.ndarray, X: np.ndarray,
                   params: PredictorParams | None = None) -> np.ndarray:
    """
    Predict the seat acceleration for inputs already on the uniform grid.

    Parameters
    ----------
    model : CoupledModel
        The model.
    t : numpy.ndarray
        Grid stamps, s, ``(n,)`` (uniform at ``params.sample_rate``).
    X : numpy.ndarray
        Channel values, ``(n, n_channels)`` in ``model.channels`` order.
    params : PredictorParams, optional
        Settings (only ``sample_rate``, ``ir_tolerance``, ``block`` matter).

    Returns
    -------
    numpy.ndarray
        ``(n,)`` predicted seat acceleration, m/s^2, aligned with ``t``: the
        convolution is flushed with zeros so every row gets its value.
    """
    pred = SeatPredictor(model, params)
    X = np.asarray(X, dtype=float)
    n = X.shape[0]
    y = pred._convolve(X)
    tail = pred._convolve(np.zeros((pred.params.block, X.shape[1])))
    return np.concatenate([y, tail])[:n]


def replay(model: CoupledModel, streams: dict, params: PredictorParams | None = None,
           window_s: float = 1.0) -> tuple[np.ndarray, np.ndarray, SeatPredictor]:
    """
    Replay recorded inputs through a :class:`SeatPredictor`, as the node would see them.

    Parameters
    ----------
    model : CoupledModel
        The model.
    streams : dict
        ``topic -> (stamps_s, values (n, n_fields), fields, receive_times_s)`` for
        every input topic of the model (e.g. from :func:`vibtx_ros.bagio.read_fields`).
    params : PredictorParams, optional
        Settings.
    window_s : float
        Messages are pushed in windows of this much receive time, in receive
        order between topics (the order a subscriber hears them).

    Returns
    -------
    t : numpy.ndarray
        Stamps of the predictions, s.
    y : numpy.ndarray
        Predicted seat acceleration, m/s^2 (exactly what the node publishes for
        the same messages: rows are emitted when every input has passed them).
    predictor : SeatPredictor
        The predictor, for its counters.
    """
    pred = SeatPredictor(model, params)
    cols = []
    for inp in model.inputs:
        if inp.topic not in streams:
            from vibtx_ros.errors import BagError
            raise BagError(f'input {inp.name!r}: topic {inp.topic!r} is not in the bag '
                           f'(topics: {sorted(streams)})')
        stamps, values, fields, recv = streams[inp.topic]
        for ch in inp.channels:
            cols.append((pred.channel_index(ch.name), np.asarray(stamps, float),
                         np.asarray(values, float)[:, list(fields).index(ch.field)],
                         np.asarray(recv, float)))
    starts = [c[3][0] for c in cols if len(c[3])]
    ends = [c[3][-1] for c in cols if len(c[3])]
    ts, ys = [], []
    if starts:
        edges = np.arange(min(starts), max(ends) + window_s, window_s)
        pos = [0] * len(cols)
        latest = -np.inf
        for edge in edges[1:]:
            for j, (k, s, v, r) in enumerate(cols):
                stop = int(np.searchsorted(r, edge, side='left'))
                if stop > pos[j]:
                    pred.push_many(k, s[pos[j]:stop], v[pos[j]:stop])
                    finite = s[pos[j]:stop][np.isfinite(s[pos[j]:stop])]
                    if finite.size:
                        latest = max(latest, float(finite.max()))
                    pos[j] = stop
            t, y = pred.poll(latest)
            ts.append(t)
            ys.append(y)
    t = np.concatenate(ts) if ts else np.zeros(0)
    y = np.concatenate(ys) if ys else np.zeros(0)
    return t, y, pred
