# SPDX-License-Identifier: Apache-2.0
"""
The stamped samples of one topic: what a bag topic reads as and is written from.

One type for every place that holds "some fields of one topic over time": bag
reading (:func:`vibtx_ros.bagio.read_fields`) and writing
(:func:`vibtx_ros.bagio.write_topics`), the simulator
(:func:`vibtx_ros.sim.simulator.simulate_scenario`), the predictor's replay
(:func:`vibtx_ros.engine.predictor.replay`), the analysis
(:func:`vibtx_ros.analysis.analyze_streams`) and the analyzer node's buffers.
Times are float64 seconds, ``sec + nanosec * 1e-9`` for header stamps and
bag receive (log) times alike, so equal instants compare equal.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from vibtx_ros.errors import BagError

__all__ = ['StampedSeries']


@dataclass(frozen=True, eq=False)
class StampedSeries:
    """
    Some numeric fields of one topic, one row per message.

    Parameters
    ----------
    topic : str
        Topic name (bags store absolute names; a relative one is written under ``/``).
    msg_type : str
        Message type, e.g. ``'sensor_msgs/msg/Imu'``.
    fields : sequence of str
        Dotted field names, the columns of ``values`` (``'linear_acceleration.z'``,
        ``'orientation_covariance[0]'``).
    stamps : array_like
        ``(n,)`` header stamps, s (NaN for types without a header).
    values : array_like
        ``(n, n_fields)`` float64 values in the fields' SI units; ``(n,)`` is
        accepted for one field.
    receive_times : array_like, optional
        ``(n,)`` receive (bag log) times, s; the stamps when not given.
    frame_id : str
        ``header.frame_id`` (of the first message read; written to every message).
    n_bad : int
        Messages of the topic that could not be decoded (not among the rows).
    fast : bool
        Whether the rows were decoded straight from the CDR bytes
        (:mod:`vibtx_ros.bagio.codec`) rather than by full deserialization.
    """

    topic: str
    msg_type: str
    fields: tuple[str, ...]
    stamps: np.ndarray
    values: np.ndarray
    receive_times: np.ndarray | None = None
    frame_id: str = ''
    n_bad: int = 0
    fast: bool = field(default=False, compare=False)

    def __post_init__(self):
        fields = (self.fields,) if isinstance(self.fields, str) else tuple(self.fields)
        stamps = np.asarray(self.stamps, dtype=np.float64).reshape(-1)
        values = np.asarray(self.values, dtype=np.float64)
        if values.ndim == 1 and len(fields) == 1:
            values = values[:, None]
        if values.ndim != 2 or values.shape != (stamps.size, len(fields)):
            raise BagError(f'topic {self.topic!r}: values have shape {values.shape}, expected '
                           f'({stamps.size}, {len(fields)}) for {stamps.size} stamps and '
                           f'fields {list(fields)}')
        recv = stamps if self.receive_times is None else np.asarray(
            self.receive_times, dtype=np.float64).reshape(-1)
        if recv.shape != stamps.shape:
            raise BagError(f'topic {self.topic!r}: {recv.size} receive times for '
                           f'{stamps.size} stamps')
        object.__setattr__(self, 'fields', fields)
        object.__setattr__(self, 'stamps', stamps)
        object.__setattr__(self, 'values', values)
        object.__setattr__(self, 'receive_times', recv)

    def __len__(self) -> int:
        return int(self.stamps.size)

    @property
    def n_read(self) -> int:
        """Messages read on the topic: the rows plus :attr:`n_bad`."""
        return len(self) + self.n_bad

    @property
    def n_decoded(self) -> int:
        """Messages decoded, the rows."""
        return len(self)

    @property
    def counts(self) -> dict[str, int]:
        """Message counts: ``{'read': ..., 'decoded': ..., 'bad': ...}``."""
        return {'read': self.n_read, 'decoded': self.n_decoded, 'bad': self.n_bad}

    def column(self, name: str) -> np.ndarray:
        """
        Return the values of one field.

        Parameters
        ----------
        name : str
            One of :attr:`fields`.

        Returns
        -------
        numpy.ndarray
            ``(n,)`` float64.
        """
        return self.values[:, self._index(name)]

    def select(self, fields: Sequence[str]) -> StampedSeries:
        """
        Return the series with only ``fields``, in that order.

        Parameters
        ----------
        fields : sequence of str
            Fields of this series.

        Returns
        -------
        StampedSeries
            Same topic, stamps and receive times.
        """
        cols = [self._index(f) for f in fields]
        return replace(self, fields=tuple(fields), values=self.values[:, cols])

    def _index(self, name: str) -> int:
        try:
            return self.fields.index(name)
        except ValueError:
            raise BagError(f'topic {self.topic!r}: field {name!r} was not read; '
                           f'read fields: {list(self.fields)}') from None
