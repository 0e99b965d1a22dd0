# SPDX-License-Identifier: Apache-2.0
r"""
Measured against predicted, per input channel and at the seat: bands, FRAC and peaks.

Per input channel the estimate from the measured seat (SISO H1, or MIMO H1 with several
live inputs) is compared with the same estimator applied to the predicted seat (same
inputs, rows, segments and window), so estimator bias (resolution, leakage, input
correlation) cancels and what remains is model error and noise; the estimate against the
model FRF itself (:meth:`Model.frf_to_output`) is reported next to it (``vs_model``). Per
1/3-octave band: magnitude error (dB, energy ratio), phase error (deg), FRAC and the
random-error bound; a band is *flagged* where the magnitude error exceeds ``error_db`` and
the bound while the coherence exceeds ``coherence_min``. At the seat, the PSD levels of
the measured and predicted accelerations per band.

Frequencies are in Hz; FRFs in ``1`` (transmissibility) or ``(m/s^2)/N`` (inertance).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from vibtx_ros.analysis.mimo import Mimo, MimoSummary, mimo
from vibtx_ros.analysis.params import AnalysisParams
from vibtx_ros.analysis.result import (BandErrors, BandRow, ChannelPeaks, ChannelResult, Peak,
                                      PeakErrors)
from vibtx_ros.analysis.seat_levels import SeatBand, SeatComparison
from vibtx_ros.analysis.spectra import Bands, Spectra, comparison_bands
from vibtx_ros.dynamics.input_quantities import input_quantity
from vibtx_ros.dynamics.model import Model, frf_unit
from vibtx_ros.errors import ModelError, SignalError
from vibtx_ros.signal import estimation as est

__all__ = ['Comparison', 'band_table', 'channel_peaks', 'compare', 'live_channels',
           'mode_band', 'model_as_siso', 'model_frf', 'peak_summary', 'resolution_limited',
           'seat_bands']

NAN_PEAK = Peak(math.nan, math.nan, math.nan)
PEAK_KEYS = ('height_error_db', 'f_error_hz', 'zeta_ratio')
BAND_KEYS = ('mag_error_db', 'phase_error_deg', 'frac')


@dataclass(frozen=True)
class Comparison:
    """
    The frequency-domain comparison of one record.

    Parameters
    ----------
    channels : list of ChannelResult
        One per model input channel.
    mimo : MimoSummary or None
        :attr:`AnalysisResult.mimo <vibtx_ros.analysis.AnalysisResult>` (several live
        inputs).
    seat : SeatComparison
        :attr:`AnalysisResult.seat <vibtx_ros.analysis.AnalysisResult>`.
    warnings : list of str
        Resolution, dead channels, MIMO trust.
    """

    channels: list[ChannelResult]
    mimo: MimoSummary | None
    seat: SeatComparison
    warnings: list[str] = field(default_factory=list)


def _unit(quantity: str, dof: str = '', output_dof: str = '') -> str:
    """FRF unit of a channel to the seat: inertance for a force or torque, else motion ratio."""
    if not input_quantity(quantity).motion:
        return frf_unit('inertance', output_dof, dof)
    unit = frf_unit('transmissibility', output_dof, dof)
    return '1' if unit == '-' else unit


def model_frf(model: Model, f: np.ndarray) -> np.ndarray:
    """Model FRFs of every channel to the seat, ``(n_freq, n_channels)``; NaN beyond the data."""
    H = np.full((f.size, len(model.channels)), np.nan + 0j)
    inside = f <= model.band_hz[1] if model.band_hz is not None else np.ones(f.size, bool)
    H[inside] = model.frf_to_output(f[inside])
    return H


def model_as_siso(G: np.ndarray, H_model: np.ndarray, i: int,
                  live: Sequence[int]) -> np.ndarray:
    r"""
    Return the model FRF of input ``i`` as a SISO H1 estimate sees it, given the measured inputs.

    With the seat :math:`Y = \sum_j H_j X_j`, :math:`G_{iy} = \sum_j H_j G_{ij}`, so
    :math:`H_1 = G_{iy} / G_{ii} = \sum_j H_j G_{ij} / G_{ii}` over the live inputs:
    correlated inputs (the wheels of one track) mix their paths into one H1, whose
    peaks are not the channel's own. The SISO estimates are compared with this.

    Parameters
    ----------
    G : numpy.ndarray
        ``(n_freq, n_columns, n_columns)`` cross spectra, the inputs first.
    H_model : numpy.ndarray
        ``(n_freq, n_channels)`` model FRFs (:func:`model_frf`).
    i : int
        The input channel.
    live : sequence of int
        The input channels with signal (:func:`live_channels`).
    """
    with np.errstate(divide='ignore', invalid='ignore'):
        return sum(H_model[:, j] * G[:, i, j] for j in live) / G[:, i, i].real


def live_channels(S: np.ndarray, ok: np.ndarray, q: int) -> list[int]:
    """
    Return the input columns that carry signal over the compared rows.

    Channels without signal (constant) cannot be estimated and would make ``G_xx``
    singular: they are left out of every estimate.
    """
    return [i for i in range(q) if np.std(S[ok, i]) > 1e-12 * (1 + abs(np.mean(S[ok, i])))]


def resolution_limited(model: Model, df: float, bands: Bands
                       ) -> tuple[np.ndarray, list[str]]:
    r"""
    Mark the bands holding a model mode narrower than the Welch resolution can follow.

    Bendat & Piersol: the resolution bias of ``|H|`` at a peak is about
    :math:`-(B_e / B_r)^2 / 6` with :math:`B_e = 1.5\,df` (Hann) and the half-power
    bandwidth :math:`B_r = 2 \zeta f_n`; above 10 % (``B_e / B_r > 0.77``) a band is
    resolution limited: the comparison with the model FRF is biased there (the flags,
    estimate against estimate, are not).

    Returns
    -------
    limited : numpy.ndarray of bool
        Per band.
    warnings : list of str
        The modes concerned.
    """
    lo, hi = bands.lo, bands.hi
    try:
        fn, zeta = model.modes()
    except (np.linalg.LinAlgError, ValueError, ModelError):  # an FRF model has no poles
        return np.zeros(len(lo), bool), []
    ratio = 1.5 * df / (2 * zeta * fn)
    bad = (ratio > 0.77) & (fn >= lo[0]) & (fn < hi[-1])
    out = np.array([bool(np.any(bad & (fn >= a) & (fn < b))) for a, b in zip(lo, hi,
                                                                               strict=True)])
    if not bad.any():
        return out, []
    modes = ', '.join(f'{a:.3g} Hz (zeta {z:.3f})' for a, z in zip(fn[bad], zeta[bad],
                                                                   strict=True))
    return out, [f'resolution {df:.3g} Hz is too coarse for the model modes at '
                 f'{modes}: the estimates are biased by over 10 % at their peaks, '
                 'so the comparison with the model FRF (vs_model) is too; the flags '
                 'compare like with like (use longer segments for vs_model)']


def band_table(f: np.ndarray, bands: Bands, H: np.ndarray, R: np.ndarray, coh: np.ndarray,
               rel_err: np.ndarray, z: float) -> list[dict]:
    """Per band: bins, mean coherence, magnitude/phase error of H against R, FRAC, bound."""
    lo, hi = bands.lo, bands.hi
    bs = est.band_statistics(f, H, R, lo, hi)
    rows = []
    for b in range(lo.size):
        inb = bands.inside(f, b)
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


def peak_summary(f: np.ndarray, H: np.ndarray, band: tuple[float, float],
                 usable: np.ndarray | None = None, *, near: float | None = None,
                 min_rise: float = est.PEAK_RISE) -> Peak:
    """
    ``f_hz, zeta, magnitude`` of a peak of ``|H|`` in ``band`` at ``usable`` bins.

    :func:`vibtx_ros.signal.estimation.peak_and_damping`: the highest peak, or the one
    nearest to ``near`` (Hz; NaN or None: the highest); where it finds none, NaN values
    and its reason as ``note``.
    """
    try:
        p = est.peak_and_damping(f, H, band=band, usable=usable,
                                 near=near if near is not None and math.isfinite(near)
                                 else None, min_rise=min_rise)
    except SignalError as exc:
        return replace(NAN_PEAK, note=str(exc))
    return Peak(p.f_hz, p.zeta, p.magnitude)


def mode_band(f_hz: float, span: tuple[float, float]) -> tuple[float, float]:
    """
    Return the band where an estimate's peak is sought: half an octave around a mode.

    Parameters
    ----------
    f_hz : float
        The model mode (or peak) frequency, Hz; NaN: the whole ``span``.
    span : (float, float)
        The comparison range, Hz.
    """
    if not math.isfinite(f_hz):
        return span
    return max(span[0], f_hz / math.sqrt(2)), min(span[1], f_hz * math.sqrt(2))


def _peak_errors(a: Peak, r: Peak, basis: str | None = None) -> PeakErrors:
    return PeakErrors(float(20 * np.log10(a.magnitude / r.magnitude)), float(a.f_hz - r.f_hz),
                      float(a.zeta / r.zeta), basis)


def channel_peaks(f: np.ndarray, measured: np.ndarray, predicted: np.ndarray,
                  measured_ok: np.ndarray, predicted_ok: np.ndarray, model: dict,
                  band: tuple[float, float], *, matched: bool) -> dict:
    """
    Find the measured and predicted-estimate peaks nearest to the model's; compare them.

    A peak of an estimate needs only half the rise of a model peak
    (:data:`~vibtx_ros.signal.estimation.PEAK_RISE`): a peak of the model may lose some
    of its rise to the estimate's random error.

    Parameters
    ----------
    f : numpy.ndarray
        Frequencies, Hz.
    measured, predicted : numpy.ndarray
        The estimates from the measured and from the predicted seat.
    measured_ok, predicted_ok : numpy.ndarray of bool
        Their usable bins (only those may hold a peak).
    model : dict
        The model peak (:func:`peak_summary` of the model's counterpart of the
        estimates); the estimates' peaks nearest to its ``f_hz`` are followed.
    band : (float, float)
        The band searched, Hz (:func:`mode_band` of the model peak).
    matched : bool
        The estimates are the trusted ones (else SISO H1 of correlated inputs, compared
        with the model as H1 sees it: :func:`model_as_siso`).

    Returns
    -------
    ChannelPeaks
        :attr:`ChannelResult.peak <vibtx_ros.analysis.ChannelResult>`.
    """
    rise = est.PEAK_RISE / 2
    pm = peak_summary(f, measured, band, measured_ok, near=model.f_hz, min_rise=rise)
    pp = peak_summary(f, predicted, band, predicted_ok, near=model.f_hz, min_rise=rise)
    return ChannelPeaks(pm, pp, model,
                        _peak_errors(pm, pp, 'predicted' if matched else 'predicted_siso'),
                        _peak_errors(pm, model, model.basis))


def _dead_channel(ch, H_model: np.ndarray, bands: Bands, output_dof: str = '') -> ChannelResult:
    """Return the result of a channel without signal: no estimate."""
    lo, hi = bands.lo, bands.hi
    nan = np.full(H_model.size, np.nan)
    empty = [BandRow(fc=float(np.sqrt(lo[b] * hi[b])), lo=float(lo[b]), hi=float(hi[b]),
                     n_bins=0, coherence=math.nan, mag_error_db=math.nan,
                     phase_error_deg=math.nan, frac=math.nan, bound_db=math.nan,
                     basis='none', trusted=False, flagged=False)
             for b in range(lo.size)]
    return ChannelResult(
        name=ch.name, input=ch.input, quantity=ch.quantity,
        unit=_unit(ch.quantity, ch.dof, output_dof),
        estimator='none', H=nan + 0j, H1=nan + 0j, H2=nan + 0j, coherence=nan,
        coherence_used=nan, rel_error=nan, H_model=H_model, H_pred=nan + 0j,
        bands=empty, peak=ChannelPeaks(NAN_PEAK, None, NAN_PEAK,
                                       PeakErrors(math.nan, math.nan, math.nan, 'none')))


def _channel(i: int, ch, spectra: Spectra, H_models: np.ndarray, live: Sequence[int],
             mm: Mimo | None, bands: Bands, limited: np.ndarray, z: float,
             params: AnalysisParams, output_dof: str = '') -> ChannelResult:
    """Estimates, band table, FRAC and peaks of one live input channel."""
    f, G, n_d = spectra.f, spectra.G, spectra.n_d
    H_model = H_models[:, i]
    q = G.shape[1] - 2
    im, ip = q, q + 1
    H1, H2, coh = est.siso(G[:, i, i], G[:, im, im].real, G[:, i, im])
    H1p = est.siso(G[:, i, i], G[:, ip, ip].real, G[:, i, ip])[0]
    if mm is None:
        H, coh_used, estimator, Hp = H1, coh, 'siso_h1', H1p
        rel = est.random_error_magnitude(coh, n_d)
    else:
        k = live.index(i)
        H, coh_used, estimator, Hp = (mm.measured.H[:, k], mm.measured.partial_coherence[:, k],
                                      'mimo_h1', mm.predicted.H[:, k])
        rel = mm.measured.random_error[:, k]
    rel_siso = est.random_error_magnitude(coh, n_d)
    vs_model = band_table(f, bands, H, H_model, coh_used, rel, z)
    vs_pred = band_table(f, bands, H, Hp, coh_used, rel, z)
    vs_pred_siso = band_table(f, bands, H1, H1p, coh, rel_siso, z)
    rows = []
    for b in range(bands.lo.size):
        trusted = True if mm is None else mm.trusted(b, ch.name)
        row = vs_pred[b] if trusted else vs_pred_siso[b]
        flagged = bool(row['n_bins'] > 0 and row['coherence'] > params.coherence_min
                       and abs(row['mag_error_db']) > params.error_db
                       and abs(row['mag_error_db']) > row['bound_db'])
        rows.append(BandRow(**row, basis='predicted' if trusted else 'predicted_siso',
                            trusted=trusted, resolution_limited=bool(limited[b]),
                            vs_model=BandErrors(*(vs_model[b][k] if trusted else math.nan
                                                  for k in BAND_KEYS)),
                            flagged=flagged))
    matched = sum(r.trusted for r in rows) * 2 >= len(rows)
    Hm, Hr, cu = (H, Hp, coh_used) if matched else (H1, H1p, coh)
    in_range = (f >= bands.lo[0]) & (f < bands.hi[-1])
    sel = in_range & (cu > params.coherence_min)
    # Peaks follow the model's mode (the highest peak of the channel's model FRF): the
    # peak nearest to it of the model's counterpart of the estimate (its FRF for the MIMO
    # estimate, the model through H1 for the SISO fallback, where the wheels of one track
    # show one mode as two humps beside a notch), then the estimates' peaks nearest to
    # that within half an octave, read where their random error (1 sigma) is below the
    # rise that makes a model peak (a side bump or random ripple is not followed).
    # The model peak reported is the model FRF's own (what `vibtx frf` shows); the peak of
    # the model as the SISO estimator sees it is kept beside it, labelled as such.
    frf_peak = peak_summary(f, H_model, bands.span)
    mode = frf_peak.f_hz
    frf_peak = replace(frf_peak, basis='frf', mode_hz=mode)
    if matched:
        pmod = frf_peak
    else:
        pmod = replace(peak_summary(f, model_as_siso(G, H_models, i, live), bands.span,
                                    near=mode), basis='siso', mode_hz=mode)
    usable = (rel if matched else rel_siso) < est.PEAK_RISE
    peak = channel_peaks(f, Hm, Hr, usable, usable, pmod,
                         mode_band(pmod.f_hz, bands.span), matched=matched)
    if not matched:
        peak = replace(peak, model=frf_peak, model_siso=peak.model)
    return ChannelResult(name=ch.name, input=ch.input, quantity=ch.quantity,
                         unit=_unit(ch.quantity, ch.dof, output_dof), estimator=estimator,
                         H=H, H1=H1, H2=H2,
                         coherence=coh, coherence_used=coh_used, rel_error=rel,
                         H_model=H_model, H_pred=Hp, bands=rows, peak=peak,
                         frac=float(est.frac(Hm[sel], Hr[sel])) if sel.any() else math.nan,
                         H1_pred=H1p, H_model_siso=model_as_siso(G, H_models, i, live),
                         rel_error_siso=rel_siso)


def seat_bands(spectra: Spectra, bands: Bands, limited: np.ndarray,
               params: AnalysisParams) -> SeatComparison:
    """
    Measured against predicted seat: PSDs, predicted -> measured FRF and per-band levels.

    Returns
    -------
    SeatComparison
        :attr:`AnalysisResult.seat <vibtx_ros.analysis.AnalysisResult>` without its topic.
    """
    f, G, df = spectra.f, spectra.G, spectra.df
    q = G.shape[1] - 2
    im, ip = q, q + 1
    psd_m, psd_p = G[:, im, im].real, G[:, ip, ip].real
    Hpm, _, coh_pm = est.siso(G[:, ip, ip], psd_m, G[:, ip, im])
    rows = []
    for b in range(bands.lo.size):
        inb = bands.inside(f, b)
        em, ep = float(np.sum(psd_m[inb]) * df), float(np.sum(psd_p[inb]) * df)
        cross = np.sum(Hpm[inb] * np.sqrt(psd_p[inb])) if inb.any() else np.nan
        level = float(10 * np.log10(em / ep)) if ep > 0 else math.nan
        coh = float(np.mean(coh_pm[inb])) if inb.any() else math.nan
        rows.append(SeatBand(
            fc=float(bands.centres[b]), lo=float(bands.lo[b]), hi=float(bands.hi[b]),
            n_bins=int(inb.sum()), rms_measured=math.sqrt(em), rms_predicted=math.sqrt(ep),
            level_error_db=level, coherence=coh,
            phase_error_deg=float(np.degrees(np.angle(cross))) if inb.any() else math.nan,
            resolution_limited=bool(limited[b]),
            flagged=bool(coh > params.coherence_min and abs(level) > params.error_db
                         and not limited[b])))
    return SeatComparison(psd_m, psd_p, Hpm, coh_pm, tuple(rows))


def compare(spectra: Spectra, S: np.ndarray, ok: np.ndarray, model: Model,
            params: AnalysisParams) -> Comparison:
    """
    Compare every input channel's estimates with the predicted seat's and the model's.

    Parameters
    ----------
    spectra : Spectra
        Cross spectra of ``S``: the model's input channels, measured and predicted seat.
    S : numpy.ndarray
        ``(n, n_channels + 2)`` the compared signals.
    ok : numpy.ndarray of bool
        ``(n,)`` compared rows.
    model : Model
        Gives the channels, the model FRFs and modes.
    params : AnalysisParams
        Bands, thresholds and confidence.

    Returns
    -------
    Comparison
        Channels, MIMO trust, seat levels and warnings.
    """
    from scipy.stats import norm  # noqa: PLC0415 -- start-up: scipy.stats

    q = len(model.channels)
    chans = model.channels
    z = float(norm.ppf(0.5 + params.confidence / 2))
    bands = comparison_bands(params)
    H_model = model_frf(model, spectra.f)
    limited, warnings = resolution_limited(model, spectra.df, bands)
    live = live_channels(S, ok, q)
    dead = [chans[i].name for i in range(q) if i not in live]
    if dead:
        warnings.append(f'input channel(s) {dead} carry no signal (constant) in the '
                        'compared rows; left out of the FRF estimates')
    mm = None
    if len(live) > 1:
        mm = mimo(spectra, live, [chans[i].name for i in live], q, q + 1, bands, params,
                  kinds=[chans[i].quantity for i in live])
        warnings += mm.warnings
    out_dof = model.output.dof
    channels = [_channel(i, ch, spectra, H_model, live, mm, bands, limited, z, params, out_dof)
                if i in live else _dead_channel(ch, H_model[:, i], bands, out_dof)
                for i, ch in enumerate(chans)]
    # where each signal came from, for the report's titles
    topics = {inp.name: inp.topic for inp in model.inputs}
    for cr, ch in zip(channels, chans, strict=True):
        cr.topic, cr.message_field = topics.get(ch.input, ''), ch.field
    seat = replace(seat_bands(spectra, bands, limited, params),
                   topic=model.output.measured_topic, message_field=model.output.field)
    return Comparison(channels=channels, mimo=None if mm is None else mm.summary,
                      seat=seat, warnings=warnings)
