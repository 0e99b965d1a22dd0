# SPDX-License-Identifier: Apache-2.0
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

The package is one module per step, each a pure function returning its own result
object; :mod:`~vibtx_ros.analysis.pipeline` composes them:

* :mod:`~vibtx_ros.analysis.params` - :class:`AnalysisParams`;
* :mod:`~vibtx_ros.analysis.inputs` - the topics a model reads, from a bag or memory,
  cleaned once (:func:`vibtx_ros.signal.cleaning.clean_samples`);
* :mod:`~vibtx_ros.analysis.grid` - the uniform grid, the per-topic accounting,
  :func:`read_aligned` / :func:`aligned_streams`; :mod:`~vibtx_ros.analysis.rows`;
* :mod:`~vibtx_ros.analysis.prediction` - recorded or offline prediction;
* :mod:`~vibtx_ros.analysis.spectra`, :mod:`~vibtx_ros.analysis.mimo` - Welch spectra
  and the MIMO estimate's trust;
* :mod:`~vibtx_ros.analysis.compare` - bands, FRAC and peaks against the predicted seat
  and the model; :mod:`~vibtx_ros.analysis.seat_levels` - the seat's spectra and band
  levels, measured against predicted;
* :mod:`~vibtx_ros.analysis.exposure` - time domain and ISO 2631-1 exposure;
* :mod:`~vibtx_ros.analysis.fleet` - many bags on local processes or dask;
* :mod:`~vibtx_ros.analysis.result` - :class:`AnalysisResult`, :class:`ChannelResult`.

The report (:mod:`vibtx_ros.report`) builds on this package, never the reverse.
"""

from vibtx_ros.analysis.exposure import (ExposureComparison, SeatExposure, TimeComparison,
                                        exposure_over)
from vibtx_ros.analysis.fleet import analyze_bags, find_bags
from vibtx_ros.analysis.grid import aligned_streams, read_aligned
from vibtx_ros.analysis.params import OPTIONS, SETTINGS, AnalysisParams
from vibtx_ros.analysis.pipeline import analyze_bag, analyze_streams
from vibtx_ros.analysis.prediction import Predictor, default_predictor, every_output
from vibtx_ros.analysis.result import AnalysisResult, ChannelResult, PartialAnalysisError
from vibtx_ros.analysis.rows import row_runs, settled_rows

__all__ = ['OPTIONS', 'SETTINGS', 'AnalysisParams', 'AnalysisResult',
           'ChannelResult', 'ExposureComparison', 'PartialAnalysisError', 'Predictor',
           'SeatExposure', 'TimeComparison',
           'aligned_streams', 'analyze_bag', 'analyze_bags', 'analyze_streams',
           'default_predictor', 'every_output', 'exposure_over', 'find_bags', 'read_aligned',
           'row_runs', 'settled_rows']
