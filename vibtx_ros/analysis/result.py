# SPDX-License-Identifier: Apache-2.0
"""
What an analysis found: one bag, one input channel, or a bag read in part.

:class:`AnalysisResult` (one bag), :class:`ChannelResult` (one input channel) and
:class:`PartialAnalysisError` (a bag read in part).

Frequencies are in Hz, accelerations in m/s^2, forces in N, times in s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import TYPE_CHECKING

import numpy as np

from vibtx_ros.analysis.exposure import Excerpt, ExposureComparison, TimeComparison
from vibtx_ros.analysis.params import AnalysisParams
from vibtx_ros.errors import BagError
from vibtx_ros.files.jsonio import jsonable

if TYPE_CHECKING:
    from vibtx_ros.analysis.drops import DroppedData
    from vibtx_ros.analysis.seat_levels import SeatComparison
    from vibtx_ros.analysis.grid import GridSummary, TopicCounts
    from vibtx_ros.analysis.mimo import MimoSummary
    from vibtx_ros.analysis.prediction import PredictionSummary
    from vibtx_ros.analysis.seat_axes import SeatAxes
    from vibtx_ros.analysis.spectra import SpectralSummary

__all__ = ['AnalysisResult', 'BandErrors', 'BandRow', 'ChannelPeaks', 'ChannelResult',
           'FlaggedBand', 'PartialAnalysisError', 'Peak', 'PeakErrors']


def _set(obj) -> dict:
    """Return the fields of ``obj`` that are set (not ``None``), in their order."""
    return {f.name: v for f in fields(obj) if (v := getattr(obj, f.name)) is not None}


@dataclass(frozen=True)
class BandErrors:
    """
    An estimate against a reference in one band.

    Attributes
    ----------
    mag_error_db : float
        Magnitude error (energy ratio), dB.
    phase_error_deg : float
        Phase error, degrees.
    frac : float
        FRAC of the two over the band.
    """

    mag_error_db: float
    phase_error_deg: float
    frac: float

    def to_dict(self) -> dict:
        """Return the values as a JSON-ready dict."""
        return _set(self)


@dataclass(frozen=True)
class BandRow:
    """
    One 1/3-octave band of a channel's comparison (:attr:`ChannelResult.bands`).

    Attributes
    ----------
    fc, lo, hi : float
        Centre and edges, Hz.
    n_bins : int
        Frequency lines in the band.
    coherence : float
        Mean coherence that governs the estimate.
    mag_error_db, phase_error_deg, frac : float
        The estimate from the measured seat against the same estimator on the predicted
        seat: magnitude error (energy ratio, dB), phase error (degrees), FRAC.
    bound_db : float
        95 % random-error bound of a bin, dB.
    basis : str
        ``'predicted'``, ``'predicted_siso'`` (SISO H1 where the MIMO estimate is not
        trusted) or ``'none'`` (a channel without signal).
    trusted : bool
        Whether the estimate of this band is trusted.
    resolution_limited : bool or None
        A model mode narrower than the resolution (``vs_model`` is biased there);
        ``None``: a channel without signal.
    vs_model : BandErrors or None
        The estimate against the model FRF (``None``: a channel without signal).
    flagged : bool
        Coherence above ``coherence_min`` and ``|mag_error_db|`` above both
        ``error_db`` and ``bound_db``.
    """

    fc: float
    lo: float
    hi: float
    n_bins: int
    coherence: float
    mag_error_db: float
    phase_error_deg: float
    frac: float
    bound_db: float
    basis: str
    trusted: bool
    resolution_limited: bool | None = None
    vs_model: BandErrors | None = None
    flagged: bool = False

    def to_dict(self) -> dict:
        """Return the values set as a JSON-ready dict (``report.json`` ``channels[].bands``)."""
        d = _set(self)
        if self.vs_model is not None:
            d['vs_model'] = self.vs_model.to_dict()
        return d


@dataclass(frozen=True)
class FlaggedBand:
    """
    A flagged band of one channel (:attr:`AnalysisResult.flagged`).

    Attributes
    ----------
    channel : str
        The channel's name.
    band : BandRow
        The band.
    """

    channel: str
    band: BandRow

    def to_dict(self) -> dict:
        """Return report.json's ``flagged`` row: the band's values, then ``channel``."""
        return dict(self.band.to_dict(), channel=self.channel)


@dataclass(frozen=True)
class Peak:
    """
    A resonance peak of an FRF magnitude (:func:`vibtx_ros.signal.estimation.peak_and_damping`).

    Attributes
    ----------
    f_hz : float
        Peak frequency, Hz (NaN: no peak found, :attr:`note` says why).
    zeta : float
        Damping ratio from the half-power width.
    magnitude : float
        Peak magnitude, in the FRF's unit.
    note : str or None
        Why there is no peak.
    basis : str or None
        Of a model peak: ``'frf'`` (the model FRF itself) or ``'siso'`` (the model as a
        SISO H1 sees it with the measured inputs).
    mode_hz : float or None
        Of a model peak: the model FRF's highest peak in the comparison range, Hz.
    """

    f_hz: float
    zeta: float
    magnitude: float
    note: str | None = None
    basis: str | None = None
    mode_hz: float | None = None

    def to_dict(self) -> dict:
        """Return the values set as a JSON-ready dict."""
        return _set(self)


@dataclass(frozen=True)
class PeakErrors:
    """
    One peak against another: measured against predicted, or against the model.

    Attributes
    ----------
    height_error_db : float
        ``20 log10`` of the magnitudes' ratio, dB.
    f_error_hz : float
        Frequency difference, Hz.
    zeta_ratio : float
        Damping ratio over damping ratio.
    basis : str or None
        What was compared: ``'predicted'``, ``'predicted_siso'`` or ``'none'`` (a channel
        without signal) for the comparison; ``'frf'`` or ``'siso'`` against the model.
    """

    height_error_db: float
    f_error_hz: float
    zeta_ratio: float
    basis: str | None = None

    def to_dict(self) -> dict:
        """
        Return the values set as a JSON-ready dict.

        A channel without signal (``basis`` ``'none'``) has its basis first, as
        ``report.json`` has always written it.
        """
        d = _set(self)
        return {'basis': d.pop('basis'), **d} if self.basis == 'none' else d


@dataclass(frozen=True)
class ChannelPeaks:
    """
    The peaks of one channel's estimates and model, compared (:attr:`ChannelResult.peak`).

    Attributes
    ----------
    measured, predicted : Peak or None
        The peak of the estimate from the measured and from the predicted seat nearest to
        the compared model peak within half an octave (``predicted`` ``None``: a channel
        without signal).
    model : Peak
        The model FRF's own peak (``basis`` ``'frf'``).
    comparison : PeakErrors
        Measured against predicted.
    vs_model : PeakErrors or None
        Measured against the compared model peak.
    model_siso : Peak or None
        Where the SISO estimate is the basis: the model as a SISO H1 sees it, the peak
        the estimates are compared with.
    """

    measured: Peak
    predicted: Peak | None
    model: Peak
    comparison: PeakErrors
    vs_model: PeakErrors | None = None
    model_siso: Peak | None = None

    @property
    def matched(self) -> bool:
        """Whether the trusted estimates were compared (not the SISO H1 fallback)."""
        return self.comparison.basis == 'predicted'

    def to_dict(self) -> dict:
        """Return the peaks as a JSON-ready dict (``report.json`` ``channels[].peak``)."""
        return {k: v.to_dict() for k, v in _set(self).items()}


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
    bands : list of BandRow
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
    peak : ChannelPeaks or None
        ``'model'``: the peak of the model FRF itself (``basis`` ``'frf'``: the highest
        peak in the comparison range, what ``vibtx frf`` shows; ``mode_hz`` its
        frequency). Where the SISO estimate is the basis (the MIMO estimate untrusted),
        ``'model_siso'``: the model as a SISO H1 sees it with the measured inputs
        (``basis`` ``'siso'``, :func:`~vibtx_ros.analysis.compare.model_as_siso`:
        correlated inputs such as the wheels of one track mix their paths, so one mode
        may show as two humps beside a notch), the peak nearest to the mode, which the
        estimates are compared with. ``'measured'`` and ``'predicted'``: the peak of the
        estimate from the measured and from the predicted seat nearest to the compared
        model peak within half an octave, where the estimate's random error is below the
        rise of a peak (:func:`vibtx_ros.signal.estimation.peak_and_damping`); each with
        ``f_hz``, ``zeta`` (half-power) and ``magnitude`` (and a ``note`` when there is
        none).
        ``'comparison'``: measured against predicted (``height_error_db``,
        ``f_error_hz``, ``zeta_ratio``, ``basis``); ``'vs_model'``: measured against the
        compared model peak (``basis``: ``'frf'`` or ``'siso'``).
    frac : float
        FRAC of the measured against the predicted estimate over the comparison range
        (bins with coherence above ``coherence_min``).
    topic, message_field : str
        The input's topic and message field (for titles).
    H1_pred : numpy.ndarray, optional
        SISO H1 of the predicted seat (the predicted counterpart of :attr:`H1`).
    H_model_siso : numpy.ndarray, optional
        The model as a SISO H1 sees it with the measured inputs
        (:func:`~vibtx_ros.analysis.compare.model_as_siso`).
    rel_error_siso : numpy.ndarray, optional
        Normalized random error of ``|H1|``, 1 sigma.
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
    bands: list[BandRow] = field(default_factory=list)
    peak: ChannelPeaks | None = None
    frac: float = math.nan
    topic: str = ''
    message_field: str = ''
    H1_pred: np.ndarray | None = None
    H_model_siso: np.ndarray | None = None
    rel_error_siso: np.ndarray | None = None

    @property
    def flagged(self) -> list[BandRow]:
        """The flagged bands."""
        return [b for b in self.bands if b.flagged]

    def summary(self) -> dict:
        """Return the JSON-ready numbers (no spectra)."""
        return {'name': self.name, 'input': self.input, 'quantity': self.quantity,
                'unit': self.unit, 'estimator': self.estimator, 'frac': self.frac,
                'topic': self.topic, 'message_field': self.message_field,
                'peak': self.peak.to_dict() if self.peak is not None else {},
                'bands': [b.to_dict() for b in self.bands],
                'flagged_bands_hz': [b.fc for b in self.flagged]}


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
    topics : dict of str to TopicCounts
        Per topic: ``msg_type, role, read, used, dropped {reason: n}, reordered, gaps,
        long_gaps, gap_s, longest_gap_s, t_start, t_end, duration_s, rate_hz``
        (:class:`~vibtx_ros.analysis.grid.TopicCounts`).
    grid : GridSummary or None
        The grid's rate, span and rows used
        (:class:`~vibtx_ros.analysis.grid.GridSummary`; ``None``: not reached).
    prediction : dict
        ``source`` (``'recorded'``/``'offline'``), ``engine``, ``n_compared``.
    spectral : dict
        ``nperseg, noverlap, n_avg, df, window, detrend``.
    f : numpy.ndarray
        Frequencies, Hz ``(n_freq,)``.
    channels : list of ChannelResult
        One per model input channel.
    mimo : MimoSummary or None
        Several live inputs (:class:`~vibtx_ros.analysis.mimo.MimoSummary`): spectra
        ``multiple_coherence, cond, cond_normalized, input_coherence`` (pairs) and
        ``input_coherence_rest`` (each input with all the others), ``channels`` (their
        names), ``bands`` (per 1/3-octave band: ``cond``, ``cond_normalized``,
        ``multiple_coherence``, pairwise ``input_coherence``, per channel
        ``input_coherence``/``rel_error``/``trusted``), ``trusted`` (all).
    seat : SeatComparison or None
        Measured vs predicted seat: PSDs ``psd_measured, psd_predicted`` ((m/s^2)^2/Hz),
        ``H_pm, coherence_pm`` (predicted -> measured), ``bands``, ``topic`` and
        ``message_field`` of the measured seat
        (:class:`~vibtx_ros.analysis.seat_levels.SeatComparison`; ``None``: not reached).
    time : TimeComparison or None
        Measured vs predicted seat in the time domain
        (:class:`~vibtx_ros.analysis.exposure.TimeComparison`; ``None``: not reached).
    exposure : ExposureComparison or None
        ISO 2631-1 values of the measured and the predicted seat
        (:class:`~vibtx_ros.analysis.exposure.ExposureComparison`; ``None``: not reached).
    excerpt : Excerpt or None
        The stretch with the most measured vibration, for the report's plot
        (:class:`~vibtx_ros.analysis.exposure.Excerpt`; ``None``: not reached).
    warnings : list of str
        Conditions the reader must know about.
    dropped : DroppedData or None
        What was lost from the inputs and the measured seat, and whether the bag was read
        only in part (:class:`~vibtx_ros.analysis.drops.DroppedData`; ``None``: not
        reached).
    axes : SeatAxes or None
        The seat's x, y, z per ISO 2631-1, the Directive's exposure over them with its
        deciding axis, a_v and SEAT %, measured and predicted
        (:class:`~vibtx_ros.analysis.seat_axes.SeatAxes`; ``None``: not reached).
    """

    bag: str
    model: str
    status: str = 'ok'
    error: str = ''
    params: AnalysisParams = field(default_factory=AnalysisParams)
    topics: dict[str, TopicCounts] = field(default_factory=dict)
    grid: GridSummary | None = None
    prediction: PredictionSummary | None = None
    spectral: SpectralSummary | None = None
    f: np.ndarray = field(default_factory=lambda: np.zeros(0))
    channels: list[ChannelResult] = field(default_factory=list)
    mimo: MimoSummary | None = None
    seat: SeatComparison | None = None
    time: TimeComparison | None = None
    exposure: ExposureComparison | None = None
    excerpt: Excerpt | None = None
    warnings: list[str] = field(default_factory=list)
    dropped: DroppedData | None = None
    axes: SeatAxes | None = None

    @property
    def flagged(self) -> list[FlaggedBand]:
        """Flagged bands of every channel, each with its channel's name."""
        return [FlaggedBand(ch.name, b) for ch in self.channels for b in ch.flagged]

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
            mimo = self.mimo.report_dict()
        return jsonable({
            'bag': self.bag, 'model': self.model, 'status': self.status, 'error': self.error,
            'params': self.params.as_dict(),
            'topics': {t: c.to_dict() for t, c in self.topics.items()},
            'grid': self.grid.to_dict() if self.grid is not None else {},
            'prediction': self.prediction.to_dict() if self.prediction is not None else {},
            'spectral': self.spectral.to_dict() if self.spectral is not None else {},
            'channels': [ch.summary() for ch in self.channels], 'mimo': mimo,
            'seat': self.seat.to_dict() if self.seat is not None else {},
            'time': self.time.to_dict() if self.time is not None else {},
            'exposure': self.exposure.to_dict() if self.exposure is not None else {},
            'axes': self.axes.to_dict() if self.axes is not None else {},
            'flagged': [b.to_dict() for b in self.flagged], 'warnings': self.warnings,
            'dropped': self.dropped.to_dict() if self.dropped is not None else {},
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
