# SPDX-License-Identifier: Apache-2.0
"""
The seat predictor's settings: :class:`PredictorParams` and the seat_predictor node's parameters.

Apart from the engine (:mod:`vibtx_ros.engine.predictor`) so that the node declares and checks
its parameters, and ``vibtx predict`` builds its options, before the engine's imports
(scipy, the model code: about a second of every start). Imports the settings machinery
and the signal layer's shared settings (:mod:`vibtx_ros.signal.shared_settings`), no numpy.
"""

from __future__ import annotations

import math

from vibtx_ros.resources import MODEL_CONFIG
from vibtx_ros.settings import Setting, Table
from vibtx_ros.signal.shared_settings import (DC_WINDOW_S, EXPOSURE_S, FULL_BAND_FS_HZ,
                                              MAX_GAP_S, MAX_INPUT_RATE_HZ, MAX_LATENCY_S,
                                              MIN_FS_HZ, SILENT_POLICY)

__all__ = ['FRAME_ID', 'INCLUDE_GRAVITY', 'INPUT_QOS', 'INPUT_TIMEOUT_S', 'MODEL_CONFIG',
           'NODE_SETTINGS', 'PUBLISH', 'SETTINGS', 'STARTUP_GRACE_S', 'PredictorParams']


def _gap_within_latency(v) -> tuple[str, str] | None:
    if v.get('max_gap_s', 0.0) > v.get('max_latency_s', math.inf):
        return ('max_gap_s', f"exceeds max_latency_s={v['max_latency_s']:g} s: a gap cannot "
                'be bridged before it is known')
    return None


def _some_model(v) -> tuple[str, str] | None:
    if not v.get('model_config', 'x') and not v.get('frf_file', 'x'):
        return 'model_config', 'is empty and so is frf_file: set one'
    return None


SETTINGS = Table('predictor', [
    Setting('fs', 500.0, 'Uniform processing grid (the ISO 2631-1 weighting needs at least '
            f'{MIN_FS_HZ:g} Hz; below {FULL_BAND_FS_HZ:g} Hz its band ends at fs / 2, with a '
            'warning)', 'Hz', MIN_FS_HZ, 10000.0, aliases=('sample_rate',)),
    Setting('ir_tolerance', 1e-4, 'Impulse-response truncation tolerance: bound on the '
            'relative L2 tail energy of each impulse response', '', 1e-12, 0.1),
    Setting('block', 32, 'Convolution block: taps applied per row and FFT partition of the '
            'rest (no latency; larger costs less FFT and more per-row CPU)', 'samples', 1,
            8192, aliases=('block_size',)),
    MAX_LATENCY_S,
    MAX_GAP_S,
    SILENT_POLICY,
    EXPOSURE_S,
    MAX_INPUT_RATE_HZ,
    Setting('max_ir_s', 120.0, 'Longest impulse response allowed', 's', 0.01, 3600.0),
    DC_WINDOW_S,
], rules=[_gap_within_latency])
"""The predictor's settings: :class:`PredictorParams`, the seat_predictor node's parameters
of the same names and ``vibtx predict``'s options."""


@SETTINGS.dataclass
class PredictorParams:
    """Settings of the predictor (:data:`SETTINGS`)."""

    fs: float
    ir_tolerance: float
    block: int
    max_latency_s: float
    max_gap_s: float
    on_silent: str
    exposure_s: float
    max_input_rate_hz: float
    max_ir_s: float
    dc_window_s: float


INPUT_QOS = Setting('input_qos', 'sensor_data',
                    "Input subscriptions: 'sensor_data' (best effort, REP 2003) or 'reliable' "
                    '(lossless from reliable publishers such as ros2 bag play; a 4096-deep '
                    'reader queue)', choices=('sensor_data', 'reliable'))
PUBLISH = Setting('publish', 'row',
                  "When predictions leave: 'row' (each as the input that completes its row "
                  "arrives: no latency, for a controller's feed-forward) or 'block' (a block's "
                  'rows together when the block completes: up to block - 1 rows late, less CPU '
                  'per message, for a monitor)', choices=('row', 'block'))
FRAME_ID = Setting('frame_id', 'seat', 'header.frame_id of the published predictions',
                   runtime=True, max_len=256)
INCLUDE_GRAVITY = Setting('include_gravity', True, 'Add standard gravity (9.80665 m/s^2) to '
                          'the predicted z (never x), as an upright accelerometer at rest '
                          'reads (REP 145); false: the dynamic acceleration alone (a bag '
                          'written by vibtx predict records which in its custom_data)')
STARTUP_GRACE_S = Setting('startup_grace_s', 5.0, 'Start-up grace: an input never heard is '
                          'STALE (waiting for its first message), an ERROR only once this has '
                          'passed while another input arrives', 's', 0.0, 3600.0)
INPUT_TIMEOUT_S = Setting('input_timeout_s', None, 'An input without messages for this long '
                          'is an ERROR even when every input is quiet', 's', 0.001, 86400.0,
                          none='never: an input never heard, or all inputs stopped together '
                          '(the end of a bag), stays STALE', kind=float)

NODE_SETTINGS = Table('seat_predictor', [
    MODEL_CONFIG,
    Setting('frf_file', '', 'Measured FRFs (UFF 58) from each input DoF to the seat, used '
            "instead of the model's FRFs when set (model_config still declares the inputs)"),
    *SETTINGS,
    Setting('diagnostics_period', 1.0, 'Period of /diagnostics and seat/exposure', 's',
            0.05, 60.0, runtime=True),
    FRAME_ID,
    INPUT_QOS,
    PUBLISH,
    STARTUP_GRACE_S,
    INPUT_TIMEOUT_S,
    Setting('prediction_std', 0.1, '1-sigma of each predicted axis (z vertical, x fore-aft) '
            'without its own std in the model config, published as its variance in '
            'linear_acceleration_covariance (a stated default, not a measured error; '
            'unpredicted axes such as y: (1000 m/s^2)^2)', 'm/s^2', 1e-6, 100.0),
    INCLUDE_GRAVITY,
], rules=[*SETTINGS.rules, _some_model])
"""The seat_predictor node's parameters: :data:`SETTINGS` and the node's own."""
