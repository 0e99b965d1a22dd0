# SPDX-License-Identifier: Apache-2.0
"""
Settings of the measured-versus-predicted analysis: :data:`SETTINGS` and :class:`AnalysisParams`.

Every field has a default and a range (:mod:`vibtx_ros.settings`), checked on construction
(:class:`~vibtx_ros.settings.SettingError` naming the field); :data:`OPTIONS` are the ones
``vibtx analyze`` and the transmissibility_analyzer node expose under the same names.
"""

from __future__ import annotations

import math
from dataclasses import asdict

from vibtx_ros.settings import Setting, Table
from vibtx_ros.signal.alignment import MAX_GAP_S
from vibtx_ros.signal.estimation import OVERLAP
from vibtx_ros.signal.highpass import DC_WINDOW_S
from vibtx_ros.signal.iso2631 import EXPOSURE_S

__all__ = ['OPTIONS', 'SETTINGS', 'AnalysisParams']


def _band_in_order(v) -> tuple[str, str] | None:
    if v.get('band_lo_hz', 0.0) >= v.get('band_hi_hz', math.inf):
        return 'band_lo_hz', f"must be below band_hi_hz={v['band_hi_hz']:g} Hz"
    return None


SETTINGS = Table('analysis', [
    Setting('segment_s', 16.0, 'Welch segment length of the transmissibility estimate: '
            'resolution 1 / segment_s Hz; shortened (with a warning) when the record is too '
            'short for min_averages (a setting of its own: vibtx update fits with the fit '
            'segment_s)', 's', 0.5, 600.0, aliases=('segment', 'segment_length')),
    Setting('min_averages', 8, 'Fewest Welch averages accepted: a record too short for them '
            'gets the segment halved down to min_segment_s', '', 1, 100000),
    Setting('min_segment_s', 2.0, 'Shortest segment the halving may reach', 's', 0.01, 600.0),
    OVERLAP,
    Setting('window', 'hann', 'Welch window (a scipy.signal.get_window name)'),
    Setting('detrend', 'linear', 'Per-segment detrending', choices=('linear', 'constant')),
    DC_WINDOW_S,
    Setting('fs', None, 'Analysis grid rate', 'Hz', 1.0, 100000.0, kind=float,
            none='the nominal rate of the measured seat topic', aliases=('sample_rate',)),
    MAX_GAP_S,
    Setting('band_lo_hz', 0.5, 'Lowest frequency of the 1/3-octave comparison', 'Hz',
            0.01, 1000.0),
    Setting('band_hi_hz', 20.0, 'Highest frequency of the 1/3-octave comparison', 'Hz',
            0.01, 1000.0),
    Setting('error_db', 1.5, 'A 1/3-octave band is flagged when its |magnitude error| '
            'exceeds error_db while its mean coherence exceeds coherence_min', 'dB',
            0.01, 40.0),
    Setting('coherence_min', 0.9, 'Coherence above which a band can be flagged', '',
            0.0, 0.999),
    Setting('cond_max', 100.0, 'MIMO: condition number of the coherence-normalized Gxx above '
            'which a band is reported ill-conditioned', '', 1.0, 1e12),
    Setting('input_coherence_max', 0.8, 'MIMO: multiple coherence of an input with the other '
            'inputs above which its estimate is untrustworthy in a band (it inflates the '
            'variance of that FRF by 1 / (1 - coherence))', '', 0.01, 1.0),
    Setting('confidence', 0.95, 'Two-sided confidence of the random-error bounds (normal '
            'approximation)', '', 0.5, 0.9999),
    Setting('prediction', 'auto', "Predicted seat: 'auto' (the recorded prediction topic "
            "when present, else offline), 'recorded' or 'offline'",
            choices=('auto', 'recorded', 'offline')),
    Setting('settle_s', None, 'Rows within this time after the start of the prediction or '
            'after an invalid row are not compared (the convolution starts from rest)', 's',
            0.0, 3600.0, kind=float,
            none='the time the slowest model mode takes to decay to 1 % (1-30 s)'),
    EXPOSURE_S,
    Setting('excerpt_s', 10.0, 'Length of the time-series excerpt kept for the report', 's',
            0.1, 3600.0),
    Setting('f_keep_hz', 40.0, 'Highest frequency kept in the result arrays', 'Hz',
            0.1, 100000.0),
], rules=[_band_in_order])
"""The analysis settings: :class:`AnalysisParams`; ``vibtx analyze`` and the
transmissibility_analyzer node expose :data:`OPTIONS` under the same names."""

OPTIONS = SETTINGS.only('segment_s', 'overlap', 'fs', 'max_gap_s', 'error_db', 'coherence_min',
                        'prediction', 'exposure_s')
"""The analysis settings a user sets (``vibtx analyze`` options, analyzer node parameters)."""


@SETTINGS.dataclass
class AnalysisParams:
    """Settings of the measured-versus-predicted analysis (:data:`SETTINGS`)."""

    segment_s: float
    min_averages: int
    min_segment_s: float
    overlap: float
    window: str
    detrend: str
    dc_window_s: float
    fs: float | None
    max_gap_s: float
    band_lo_hz: float
    band_hi_hz: float
    error_db: float
    coherence_min: float
    cond_max: float
    input_coherence_max: float
    confidence: float
    prediction: str
    settle_s: float | None
    exposure_s: float
    excerpt_s: float
    f_keep_hz: float

    def as_dict(self) -> dict:
        """Return the parameters as a plain dict."""
        return asdict(self)
