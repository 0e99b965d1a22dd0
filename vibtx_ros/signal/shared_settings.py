# SPDX-License-Identifier: Apache-2.0
"""
The signal layer's settings that the predictor, the analysis and the CLI share.

Defined here, without numpy, and re-exported by the modules they belong to
(:mod:`~vibtx_ros.signal.alignment`, :mod:`~vibtx_ros.signal.highpass`,
:mod:`~vibtx_ros.signal.iso2631`): the seat_predictor declares and checks its parameters
from :mod:`vibtx_ros.engine.predictor_settings` and logs its first line before it imports
numpy (0.12-0.15 s of an idle start, a third of the time to that line).
"""

from __future__ import annotations

from vibtx_ros.settings import Setting

__all__ = ['DC_WINDOW_S', 'EIGHT_HOURS_S', 'EXPOSURE_S', 'FULL_BAND_FS_HZ', 'MAX_GAP_S',
           'MAX_INPUT_RATE_HZ', 'MAX_LATENCY_S', 'MIN_FS_HZ', 'ON_SILENT', 'SILENT_POLICY',
           'WINDOW_S']

ON_SILENT = ('stop', 'hold', 'zero')
"""What a silent channel does
(:class:`~vibtx_ros.signal.stream_aligner.StreamAligner`'s ``on_silent``)."""

# The alignment settings the predictor and the analysis expose (vibtx_ros.settings).
MAX_GAP_S = Setting('max_gap_s', 0.05,
                    'Longest stamp gap bridged by linear interpolation; longer gaps are never '
                    'bridged (streaming: the stream restarts; offline: the rows inside are '
                    'invalid)', 's', 0.0, 10.0, runtime=True, aliases=('max_gap',))
MAX_LATENCY_S = Setting('max_latency_s', 0.25,
                        'Longest wait for all inputs before an input counts as silent (also '
                        'the tolerated backwards step of its stamps)', 's', 0.001, 60.0,
                        runtime=True, aliases=('max_latency',))
SILENT_POLICY = Setting('on_silent', 'stop',
                        "What a silent input does: 'stop' (no prediction, ERROR diagnostic "
                        "naming it), 'hold' (its last value) or 'zero' (treated as zero)",
                        choices=ON_SILENT, runtime=True)
MAX_INPUT_RATE_HZ = Setting('max_input_rate_hz', 5000.0,
                            'Highest expected input rate: sizes the bounded aligner buffers '
                            '(2 x max_latency_s x max_input_rate_hz + 8 samples per input)',
                            'Hz', 1.0, 1e6)

#: Default averaging length T, s.
WINDOW_S = 10.0
DC_WINDOW_S = Setting('dc_window_s', WINDOW_S,
                      'Averaging length of the DC blocker on every input channel (and, in '
                      'the analysis, the measured seat): removes gravity, bias and static '
                      'loads; 0: off', 's', 0.0, 600.0, aliases=('dc_window',))
"""The DC blocker setting, shared by the predictor and the analysis."""

EIGHT_HOURS_S = 8 * 3600.0
MIN_FS_HZ = 100.0     #: lowest sample rate of the weighting, Hz (upper band limit fs / 2)
FULL_BAND_FS_HZ = 200.0  #: from this rate the 100 Hz band-limiting low-pass is a digital section
EXPOSURE_S = Setting('exposure_s', EIGHT_HOURS_S,
                     'Daily exposure duration of the A(8) and VDV(8) projections', 's',
                     1.0, 86400.0, runtime=True, aliases=('exposure_time',))
"""The exposure duration setting, shared by the predictor, the analysis and ``vibtx whatif``."""
