# SPDX-License-Identifier: Apache-2.0
"""
The ``vibtx modes`` use-case: natural frequencies and damping ratios of a coupled model.

:func:`natural_modes` loads the config's model (Craig-Bampton reduced as the config
says, or unreduced) and returns its modes in ascending frequency as :class:`Mode`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

from vibtx_ros.dynamics.config import load_model

__all__ = ['Mode', 'natural_modes']


@dataclass(frozen=True)
class Mode:
    """
    One mode of the coupled model.

    Parameters
    ----------
    f_hz : float
        Undamped natural frequency ``|lambda| / 2 pi`` of the damped root, Hz.
    zeta : float
        Damping ratio.
    """

    f_hz: float
    zeta: float

    def to_dict(self) -> dict:
        """Return ``{'f_hz', 'zeta'}`` (one entry of ``vibtx modes --json``)."""
        return asdict(self)


def natural_modes(config: str | Path, fmax: float | None = None,
                  full: bool = False) -> list[Mode]:
    """
    Return the natural frequencies and damping ratios of a config's coupled model.

    Parameters
    ----------
    config : str or pathlib.Path
        Config name or path.
    fmax : float, optional
        Keep modes up to this frequency, Hz.
    full : bool
        Unreduced FE substructures.

    Returns
    -------
    list of Mode
        In ascending frequency.
    """
    f, zeta = load_model(config, reduce=not full).modes()
    return [Mode(float(fk), float(zk)) for fk, zk in zip(f, zeta, strict=True)
            if fmax is None or fk <= fmax]
