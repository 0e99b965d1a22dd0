# SPDX-License-Identifier: Apache-2.0
"""
Dropped data, said where the user reads: counts, seconds, and the share of the drive.

:func:`dropped_data` turns the per-topic accounting of an analysis
(:func:`vibtx_ros.analysis.grid.topic_accounting`) into what was lost from each input and
the measured seat: messages that could not be decoded, held NaN or inf, came after a
backward stamp jump, the time in gaps, and the stretches where a signal (the recorded
prediction's too) was dead or frozen (:func:`vibtx_ros.analysis.liveness.dead_stretches`:
left out of the comparison). Each loss is in seconds (its count over the
topic's rate) and as a share of the drive (the topic's messages over its rate).

* at or above :data:`NOTE_SHARE` of the drive, a loss is stated (console, ``report.json``
  and ``summary.json`` under ``dropped``, index.html);
* at or above :data:`PARTIAL_SHARE`, the analysis status is ``partial``: the report
  is written, but rests on less of the drive than the bag holds, and the commands exit
  :data:`EXIT_PARTIAL`. ``vibtx whatif`` (:class:`~vibtx_ros.updating.whatif.ReplayResult`)
  and ``vibtx update`` (per record, :class:`~vibtx_ros.updating.results.RecordStatus`) take
  the same rule and :func:`exit_code`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from collections.abc import Sequence

    from vibtx_ros.analysis.grid import TopicCounts
    from vibtx_ros.analysis.liveness import DeadStretch

__all__ = ['EXIT_PARTIAL', 'NOTE_SHARE', 'PARTIAL_SHARE', 'REASONS', 'DroppedData', 'DroppedItem',
           'dropped_data', 'exit_code']

NOTE_SHARE = 0.01
"""Share of the drive from which a loss is stated."""

PARTIAL_SHARE = 0.10
"""Share of the drive from which the analysis is ``partial``."""

EXIT_PARTIAL = 3
"""Exit code of ``vibtx report``/``analyze``/``whatif``/``update`` for ``partial`` data."""

#: Counter -> words, in the order they are said.
REASONS = {'undecodable': 'undecodable messages', 'nonfinite': 'messages with NaN or inf',
           'backwards': 'messages after a backward stamp jump'}


def _s(x: float) -> str:
    return f'{x:.3g}' if x < 10 else f'{x:.1f}'


@dataclass(frozen=True)
class DroppedItem:
    """
    One loss of one topic (:attr:`DroppedData.items`).

    Attributes
    ----------
    topic : str
        The topic (an input or the measured seat).
    reason : str
        A key of :data:`REASONS` (``'undecodable'``, ``'nonfinite'``, ``'backwards'``),
        ``'gaps'``: the time in gaps that the dropped messages do not explain, or
        ``'dead'`` / ``'frozen'``: stretches where it read exactly 0 or one value.
    count : int
        Messages dropped for this reason (``'gaps'``: the topic's gaps; ``'dead'``,
        ``'frozen'``: its stretches).
    seconds : float
        The loss in seconds of the drive: the count over the topic's rate (``'gaps'``: the
        time in gaps beyond the dropped messages), s.
    share : float
        :attr:`seconds` over the topic's drive (its messages over its rate, plus the time
        in gaps the dropped messages do not explain), a fraction (0..1).
    """

    topic: str
    reason: str
    count: int
    seconds: float
    share: float

    def to_dict(self) -> dict:
        """Return ``report.json``'s ``dropped.items[]`` row."""
        return {'topic': self.topic, 'reason': self.reason, 'count': self.count,
                'seconds': self.seconds, 'share': self.share}


@dataclass(frozen=True)
class DroppedData:
    """
    What was lost from the inputs and the measured seat (:func:`dropped_data`).

    Attributes
    ----------
    share : float
        The largest loss of one topic, a fraction (0..1) of that topic's drive.
    seconds : float
        That topic's loss, s.
    partial : bool
        :attr:`share` at or above :data:`PARTIAL_SHARE`: the analysis is ``partial``.
    items : tuple of DroppedItem
        Per topic and reason, in the order of the topics and of :data:`REASONS`, the
        gaps last.
    lines : tuple of str
        One sentence per topic that lost at least :data:`NOTE_SHARE` of its drive (they
        are among the analysis' warnings).
    truncated : bool
        The bag could be read only in part (truncated or corrupt file): the analysis is
        of the part read, whatever the share.
    """

    share: float = 0.0
    seconds: float = 0.0
    partial: bool = False
    items: tuple[DroppedItem, ...] = ()
    lines: tuple[str, ...] = ()
    truncated: bool = False

    def to_dict(self) -> dict:
        """
        Return ``report.json``'s and ``summary.json``'s ``dropped``.

        Returns
        -------
        dict
            ``share, seconds, partial, items, lines``, and ``truncated`` (``True``) for a
            bag read only in part.
        """
        d = {'share': self.share, 'seconds': self.seconds, 'partial': self.partial,
             'items': [i.to_dict() for i in self.items], 'lines': list(self.lines)}
        if self.truncated:
            d['truncated'] = True
        return d


def dropped_data(topics: Mapping[str, TopicCounts],
                 stuck: Sequence[DeadStretch] = ()) -> DroppedData:
    """
    Say what was lost from each input and the measured seat.

    Parameters
    ----------
    topics : mapping of str to TopicCounts
        :attr:`AnalysisResult.topics <vibtx_ros.analysis.AnalysisResult>`.
    stuck : sequence of DeadStretch
        The stretches left out where a signal was dead or frozen (of an input, the seat
        or the recorded prediction).

    Returns
    -------
    DroppedData
        The largest loss of one topic (share of its drive, seconds), whether it makes the
        analysis ``partial``, the losses per topic and reason, and one sentence per topic
        that lost at least :data:`NOTE_SHARE`.
    """
    items, lines = [], []
    worst, worst_s = 0.0, 0.0
    for topic, c in topics.items():
        dead = [s for s in stuck if s.topic.lstrip('/') == topic.lstrip('/')]
        if c.role not in ('input', 'measured') and not dead:
            continue
        read = int(c.read or 0)
        rate = c.rate_hz
        if not (isinstance(rate, (int, float)) and math.isfinite(rate) and rate > 0):
            dur = float(c.duration_s or 0.0)
            rate = (read - 1) / dur if read > 1 and dur > 0 else math.nan
        if not math.isfinite(rate) or read <= 0:
            continue
        gap = float(c.gap_s or 0.0)
        gap = gap if math.isfinite(gap) and gap > 0 else 0.0
        dropped = (c.dropped or {}) if c.role in ('input', 'measured') else {}
        losses, parts, total, inside = [], [], 0.0, 0.0
        for key, words in REASONS.items():
            n = int(dropped.get(key) or 0)
            if n <= 0:
                continue
            sec = n / rate
            total += sec
            if key != 'backwards':
                inside += sec  # a message dropped between two kept ones leaves a gap
            losses.append((key, n, sec))
            parts.append(f'{n} {words} ({_s(sec)} s)')
        extra = max(0.0, gap - inside)  # gaps the dropped messages do not explain
        if extra * rate > 0.5:  # more than half a sample: not rounding
            total += extra
            losses.append(('gaps', int(c.gaps or 0), extra))
            parts.append(f'{_s(extra)} s in gaps')
        for state in ('dead', 'frozen'):
            mine = [s for s in dead if s.state == state]
            if mine:
                sec = sum(s.seconds for s in mine)
                total += sec
                losses.append((state, len(mine), sec))
                parts.append(f'{_s(sec)} s {"of exactly 0" if state == "dead" else state} ('
                             + ', '.join(f'{s.t_start:.1f}-{s.t_end:.1f} s' for s in mine[:3])
                             + (', ...' if len(mine) > 3 else '') + ')')
        drive = read / rate + extra
        items += [DroppedItem(topic, key, n, sec, sec / drive) for key, n, sec in losses]
        share = total / drive
        if share >= NOTE_SHARE:
            lines.append(f'dropped from {topic}: {", ".join(parts)}: {_s(total)} s, '
                         f'{100 * share:.1f} % of its {_s(drive)} s')
        if share > worst:
            worst, worst_s = share, total
    return DroppedData(share=worst, seconds=worst_s, partial=worst >= PARTIAL_SHARE,
                       items=tuple(items), lines=tuple(lines))


def exit_code(results) -> int:
    """
    Return the exit code of ``vibtx report``/``analyze``/``whatif``/``update``.

    Parameters
    ----------
    results : AnalysisResult or sequence of AnalysisResult
        The analyses (or anything with their ``status`` and ``dropped``: a what-if
        replay, the records of an update).

    Returns
    -------
    int
        0 when every status is ``ok``; 2 when one is ``error`` or a bag could be read
        only in part (truncated or corrupt file); :data:`EXIT_PARTIAL` when the others
        are ``partial`` because of dropped data.
    """
    if not isinstance(results, (list, tuple)):
        results = [results]
    code = 0
    for r in results:
        if r.status == 'ok':
            continue
        d = r.dropped
        if r.status == 'partial' and d is not None and d.partial and not d.truncated:
            code = code or EXIT_PARTIAL
        else:
            return 2
    return code
