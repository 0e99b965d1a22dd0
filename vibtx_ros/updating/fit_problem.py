# SPDX-License-Identifier: Apache-2.0
r"""
The fit problem: residuals, Jacobians, the bounded least-squares fit and its covariance.

:class:`Problem` evaluates the whitened cross-spectral output error of
:mod:`vibtx_ros.updating.fit_spectra` over a subset of the log-parameters, fits it with
:func:`scipy.optimize.least_squares` within x :data:`BOUND_FACTOR` either way of the
model values and gives the sandwich covariance; :func:`at_limit` says when an estimate
sits on that bound. Here too the lazy scipy proxies (``optimize``, ``stats``: imported
on first use) the identification's modules share. Imported by
:mod:`~vibtx_ros.updating.identify` (the estimation), :mod:`~vibtx_ros.updating.explanation`
(the candidate refits), :mod:`~vibtx_ros.updating.band_tests` and
:mod:`~vibtx_ros.updating.adequacy` (``stats``).
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Sequence

import numpy as np

from vibtx_ros.updating.fit_spectra import FitSpectra
from vibtx_ros.updating.parametric import ParametricModel


class _Lazy:
    """A scipy subpackage imported on first use: scipy.stats costs 0.4-1 s of every start."""

    def __init__(self, name: str):
        self._name = name

    def __getattr__(self, attr: str):
        return getattr(importlib.import_module(self._name), attr)


optimize, stats = _Lazy('scipy.optimize'), _Lazy('scipy.stats')

__all__ = ['BOUND_FACTOR', 'Problem', 'at_limit', 'optimize', 'stats']

#: Largest factor the fit may move a parameter either way.
BOUND_FACTOR = 10.0


class Problem:
    """Residuals and Jacobians of the fit over a subset of the parameters."""

    def __init__(self, pm: ParametricModel, specs: list[FitSpectra]):
        self.pm, self.specs = pm, specs
        self.n_eval = 0
        self.n_jac = 0

    def theta(self, free: Sequence[int], phi: np.ndarray, base: np.ndarray) -> np.ndarray:
        """Return ``base`` with the ``free`` parameters at ``exp(phi)``."""
        t = np.array(base, dtype=float)
        t[list(free)] = np.exp(phi)
        return t

    def evaluate(self, theta: np.ndarray, free: Sequence[int], jac: bool):
        """Per record: predicted cross spectrum and, with ``jac``, its derivatives."""
        out = []
        for s in self.specs:
            if jac:
                H, dH = self.pm.frf_sensitivity(theta, s.f_pred, s.channels, which=free)
                Y = s.predict(np.concatenate([H[:, :, None], dH], axis=2))
            else:
                Y = s.predict(self.pm.frf(theta, s.f_pred, s.channels))
            G = s.cross(Y)
            out.append((G[:, :, 0], G[:, :, 1:], Y[:, 0]))
        if jac:
            self.n_jac += 1
        else:
            self.n_eval += 1
        return out

    @staticmethod
    def stack(specs, parts, jac: bool) -> np.ndarray:
        """Return the whitened residuals (with ``jac``: their Jacobian), real over imag."""
        if jac:
            blocks = [s.residual(dG) for s, (_, dG, _) in zip(specs, parts, strict=True)]
            J = np.concatenate([b.reshape(-1, b.shape[-1]) for b in blocks])
            return np.concatenate([J.real, J.imag])
        r = np.concatenate([s.residual(G).ravel() for s, (G, _, _) in zip(specs, parts,
                                                                          strict=True)])
        return np.concatenate([r.real, r.imag])

    def fit(self, free: list[int], base: np.ndarray, phi0: np.ndarray, ftol: float = 1e-8):
        """
        Least-squares fit of ``free``; returns (phi, J, parts at the optimum, result).

        ``ftol``: the relative decrease of the cost below which the fit stops
        (:func:`scipy.optimize.least_squares`' default 1e-8;
        :func:`~vibtx_ros.updating.explanation.select` screens
        candidate sets at :data:`~vibtx_ros.updating.explanation.SCREEN_FTOL` first).
        """
        cache: dict = {}

        def parts(phi, jac):
            key = (phi.tobytes(), jac)
            if key not in cache:
                cache.clear()
                cache[key] = self.evaluate(self.theta(free, phi, base), free, jac)
            return cache[key]

        def fun(phi):
            key = (phi.tobytes(), True)
            p = cache[key] if key in cache else parts(phi, False)
            return self.stack(self.specs, p, False)

        def jac(phi):
            return self.stack(self.specs, parts(phi, True), True)

        lo = np.log(base[free]) - math.log(BOUND_FACTOR)
        hi = np.log(base[free]) + math.log(BOUND_FACTOR)
        x0 = np.clip(phi0, lo + 1e-9, hi - 1e-9)
        res = optimize.least_squares(fun, x0, jac=jac, bounds=(lo, hi), method='trf',
                                     x_scale='jac', max_nfev=60, ftol=ftol)
        p = parts(res.x, True)
        return res.x, self.stack(self.specs, p, True), p, res

    def covariance(self, J: np.ndarray, parts) -> np.ndarray:
        """Sandwich covariance of the log-estimates."""
        A = J.T @ J
        B = sum(s.score_covariance(dG) for s, (_, dG, _) in zip(self.specs, parts,
                                                               strict=True))
        Ai = np.linalg.pinv(A, hermitian=True)
        return Ai @ B @ Ai

    def cost(self, parts) -> float:
        """Return half the sum of squared whitened residuals."""
        r = self.stack(self.specs, parts, False)
        return 0.5 * float(r @ r)


def at_limit(delta_log: float) -> str:
    """
    Say why an estimate is no estimate when it sits at the limit of its search.

    ``delta_log``: ln(estimate / model). The fit is bounded at x :data:`BOUND_FACTOR` either
    way; an estimate there is where the fit ran out, not where the data put it, and its
    interval (from the curvature at an interior optimum) does not hold. ``''`` inside.
    """
    if abs(abs(delta_log) - math.log(BOUND_FACTOR)) > 1e-6:
        return ''
    more, f = ('more', BOUND_FACTOR) if delta_log > 0 else ('less', 1 / BOUND_FACTOR)
    return (f'at the limit of its search (x{f:g}): the data ask for {more}, so the value and '
            "interval are the search's, not the data's; the machine may lie beyond what "
            'this parameter reaches (a part the model lacks, or another config)')
