"""
Settings of the measured-versus-predicted analysis (:class:`AnalysisParams`).

Every field has a default and a range checked on construction (:class:`SignalError`
naming the field).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

from vibtx_ros.errors import SignalError
from vibtx_ros.signal.highpass import WINDOW_S

__all__ = ['AnalysisParams']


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
