# SPDX-License-Identifier: Apache-2.0
"""
Bag playback without ROS: which message goes out when, with which QoS, and ``/clock``.

The ROS-free half of ``vibtx play``; the rclpy half (:mod:`vibtx_ros.nodes.bag_player`)
only creates the publishers and sends what :class:`Playback` yields when :func:`pace`
says. As ``ros2 bag play`` does:

* **Timing.** Messages leave in file order at their recorded receive (log) times,
  relative to the first message played and divided by ``rate``: a message logged at
  ``t`` is due ``(t - t0) / rate`` seconds after playback starts. Every deadline is an
  offset from one start instant on the monotonic clock, so a late message delays none
  after it and the timing does not drift over a long bag. A message logged before the
  one ahead of it in the file (a clock jump, unsorted files) is due at once after it
  (counted in :attr:`Playback.out_of_order`).
* **Loop.** With ``loop`` the bag starts again after its last message. One lap lasts the
  bag's span plus its mean message interval (a 500 Hz bag loops as a 500 Hz stream; a bag
  of one instant repeats every second), divided by ``rate``. Messages are raw CDR, so
  their header stamps are not rewritten: a receiver sees them jump back at each lap, as
  with ros2 bag play.
* **Clock.** With ``clock`` (Hz), a tick every ``1 / clock`` s of wall time carries the
  bag time at that instant (``t0 + elapsed * rate`` within the current lap), for
  ``rosgraph_msgs/Clock`` on ``/clock``; ticks run while messages do.
* **QoS** (:func:`offered_qos`). The recorded offer when all of a topic's recorded
  publishers agree on reliability and durability (its history and depth included),
  else :data:`DEFAULT_QOS`: reliable, volatile, keep the last 1000 (ros2 bag play keeps
  10; a reliable writer overwrites samples a slow reader has not acknowledged beyond its
  depth, so 2 s at 500 Hz).

Times: bag times are integer nanoseconds (the storage's log times), playback offsets
are float seconds.
"""

from __future__ import annotations

import collections
import itertools
import sys
import threading
import time
from collections.abc import Callable, Collection, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

from vibtx_ros import interrupt
from vibtx_ros.errors import BagError, did_you_mean
from vibtx_ros.settings import Setting, Table

__all__ = ['CLOCK_HZ', 'DEFAULT_QOS', 'SETTINGS', 'Due', 'PlayTopic', 'Playback', 'Timing',
           'offered_qos', 'pace', 'play_topics']

CLOCK_HZ = 40.0
"""``--clock`` without a value: 40 Hz, as ``ros2 bag play --clock``."""

SETTINGS = Table('vibtx play', [
    Setting('rate', 1.0, 'Playback speed: bag seconds per wall-clock second', '', 0.001,
            1000.0),
    Setting('loop', False, 'Start again from the first message after the last, until '
            'stopped'),
    Setting('wait_s', 5.0, 'Before the first message, wait until every topic to play has a '
            'subscriber, at most this long (a message sent before a subscriber has matched '
            'is lost to it; discovery takes 0.1 to 3 s)', 's', 0.0, 3600.0),
    Setting('clock', None, 'Publish rosgraph_msgs/Clock with the bag time on /clock at this '
            'wall-clock rate', 'Hz', 0.01, 10000.0, kind=float, none='no /clock'),
])
"""The settings of ``vibtx play`` (its options ``--rate``, ``--loop``, ``--wait-s``,
``--clock``)."""

DEFAULT_QOS = {'reliability': 'reliable', 'durability': 'volatile', 'history': 'keep_last',
               'depth': 1000}
"""The offer of a topic whose recorded QoS is missing or mixed (see the module docstring)."""

_RELIABILITY = {'reliable': 'reliable', 'best_effort': 'best_effort',
                'best_available': 'reliable'}   # a publisher's best available is reliable
_DURABILITY = {'volatile': 'volatile', 'transient_local': 'transient_local',
               'best_available': 'transient_local'}


def offered_qos(profiles: Sequence[dict]) -> tuple[dict, str]:
    """
    Return the QoS to offer when playing a topic, from its recorded offers.

    Parameters
    ----------
    profiles : sequence of dict
        The topic's recorded offered QoS profiles, rosbag2 v9 form
        (:attr:`vibtx_ros.bagio.Connection.qos`).

    Returns
    -------
    qos : dict
        ``reliability`` (``'reliable'``, ``'best_effort'``), ``durability``
        (``'volatile'``, ``'transient_local'``), ``history`` (``'keep_last'``,
        ``'keep_all'``) and ``depth`` (messages).
    note : str
        Why the recorded offer was not taken (mixed offers), ``''`` otherwise.
    """
    if not profiles:
        return dict(DEFAULT_QOS), ''
    pairs = {(_RELIABILITY.get(str(p.get('reliability')), DEFAULT_QOS['reliability']),
              _DURABILITY.get(str(p.get('durability')), DEFAULT_QOS['durability']))
             for p in profiles}
    if len(pairs) > 1:
        return dict(DEFAULT_QOS), (
            f'its {len(profiles)} recorded publishers offered different QoS '
            f'({", ".join(sorted("/".join(p) for p in pairs))}); offering '
            f'{DEFAULT_QOS["reliability"]}/{DEFAULT_QOS["durability"]}')
    (reliability, durability), = pairs
    first = profiles[0]
    history = 'keep_all' if first.get('history') == 'keep_all' else 'keep_last'
    try:
        depth = int(first.get('depth') or 0)
    except (TypeError, ValueError):
        depth = 0
    return {'reliability': reliability, 'durability': durability, 'history': history,
            'depth': depth if depth > 0 else DEFAULT_QOS['depth']}, ''


@dataclass(frozen=True)
class PlayTopic:
    """
    A topic to play: name, type and offered QoS.

    Parameters
    ----------
    topic : str
        Topic name as the bag stores it.
    msgtype : str
        Message type (``'std_msgs/msg/String'``).
    qos : dict
        The offer (:func:`offered_qos`).
    note : str
        Why the recorded QoS was not taken, ``''`` otherwise.
    requested : bool
        Named in ``--topics`` (an unusable topic is then an error, not a warning).
    """

    topic: str
    msgtype: str
    qos: dict = field(default_factory=lambda: dict(DEFAULT_QOS))
    note: str = ''
    requested: bool = False


def _name(topic: str) -> str:
    return topic.lstrip('/')


def play_topics(connections, topics: Collection[str] | None = None) -> list[PlayTopic]:
    """
    Choose the topics to play from a bag's connections.

    Parameters
    ----------
    connections : sequence of vibtx_ros.bagio.Connection
        The bag's connections (:func:`vibtx_ros.bagio.connections`).
    topics : collection of str, optional
        Only these (with or without the leading ``/``); every topic by default.

    Returns
    -------
    list of PlayTopic
        In the bag's declaration order.

    Raises
    ------
    BagError
        A requested topic is not in the bag (named, with the closest one it has), or a
        topic to play carries several message types.
    """
    by_topic: dict[str, list] = {}
    for c in connections:
        by_topic.setdefault(c.topic, []).append(c)
    wanted = None if topics is None else {_name(t): t for t in topics}
    if wanted is not None:
        have = {_name(t) for t in by_topic}
        missing = [t for n, t in wanted.items() if n not in have]
        if missing:
            hint = did_you_mean(missing[0], sorted(by_topic))
            raise BagError(f'--topics: {", ".join(repr(t) for t in missing)} '
                           f'{"is" if len(missing) == 1 else "are"} not in the bag'
                           f'{"; " + hint if hint else ""} (it has '
                           f'{", ".join(sorted(by_topic)) or "no topics"})')
    out = []
    for topic, conns in by_topic.items():
        if wanted is not None and _name(topic) not in wanted:
            continue
        types = sorted({c.msgtype for c in conns})
        if len(types) > 1:
            raise BagError(f'topic {topic!r} carries several message types {types}; '
                           'vibtx play publishes one type per topic')
        qos, note = offered_qos([p for c in conns for p in c.qos])
        out.append(PlayTopic(topic, types[0], qos, note, wanted is not None))
    return out


class Due(NamedTuple):
    """
    One thing to publish and when.

    Parameters
    ----------
    at_s : float
        When, s after playback started.
    topic : str or None
        The topic; None for a ``/clock`` tick.
    data : bytes
        The raw CDR message (``b''`` for a tick).
    bag_ns : int
        The message's log time, or the bag time the tick carries, ns.
    lap : int
        The lap it belongs to (0 for the first pass through the bag).
    """

    at_s: float
    topic: str | None
    data: bytes
    bag_ns: int
    lap: int = 0


class Playback:
    """
    The playback schedule of a bag: every message and clock tick with its due time.

    Parameters
    ----------
    messages : callable
        ``messages()`` returns a fresh iterable of ``(topic, log time ns, raw bytes)`` in
        file order (called once per lap), e.g. over :func:`vibtx_ros.bagio.messages`.
    rate : float
        Playback speed, bag seconds per wall-clock second (> 0).
    loop : bool
        Start again after the last message, for ever.
    topics : collection of str, optional
        Play only these (with or without the leading ``/``).
    clock : float, optional
        Rate of ``/clock`` ticks, Hz of wall-clock time; None for none.

    Attributes
    ----------
    first_ns : int or None
        Log time of the first message played.
    lap_s : float or None
        Playback time of one lap, s (known after the first lap).
    laps : int
        Laps read through (a reader may be ahead of what was sent: :attr:`Timing.laps`).
    out_of_order : int
        Messages logged before the message ahead of them (sent at once after it).
    """

    def __init__(self, messages: Callable[[], Iterable[tuple[str, int, bytes]]], *,
                 rate: float = 1.0, loop: bool = False,
                 topics: Collection[str] | None = None, clock: float | None = None):
        if not rate > 0:
            raise ValueError(f'rate={rate!r}: must be > 0')
        if clock is not None and not clock > 0:
            raise ValueError(f'clock={clock!r}: must be > 0 Hz or None')
        self._messages, self.rate, self.loop, self.clock = messages, float(rate), loop, clock
        self._keep = None if topics is None else {_name(t) for t in topics}
        self.first_ns: int | None = None
        self.lap_s: float | None = None
        self.laps = 0
        self.out_of_order = 0

    def bag_ns(self, at_s: float) -> int:
        """Return the bag time at ``at_s`` s of playback (the value of a clock tick), ns."""
        if self.first_ns is None:
            return 0
        within = at_s % self.lap_s if self.lap_s else at_s
        return self.first_ns + round(within * self.rate * 1e9)

    def __iter__(self) -> Iterator[Due]:
        rate, keep, hz = self.rate, self._keep, self.clock
        prev = 0.0      # due time of the last message, s
        tick = 0
        lap = 0
        while True:
            offset = lap * self.lap_s if lap else 0.0
            n, last = 0, None
            for topic, ns, data in self._messages():
                if keep is not None and _name(topic) not in keep:
                    continue
                if self.first_ns is None:
                    self.first_ns = ns
                at = offset + (ns - self.first_ns) / 1e9 / rate
                if at < prev:
                    at = prev
                    self.out_of_order += lap == 0
                while hz is not None and tick / hz <= at:
                    yield Due(tick / hz, None, b'', self.bag_ns(tick / hz), lap)
                    tick += 1
                prev = at
                n += 1
                last = ns if last is None else max(last, ns)
                yield Due(at, topic, data, ns, lap)
            if n == 0:
                return
            self.laps += 1
            if lap == 0:
                span = last - self.first_ns
                step = span / (n - 1) if span > 0 else 1e9   # one instant: 1 s a lap
                self.lap_s = (span + step) / 1e9 / rate
            if not self.loop:
                return
            lap += 1


@dataclass
class Timing:
    """
    What was sent, and how closely to its due time (lateness = sent - due, s).

    Attributes
    ----------
    sent : dict of str to int
        Messages sent per topic.
    ticks : int
        Clock ticks sent.
    n : int
        Items sent (messages and ticks).
    max_late_s, mean_late_s : float
        Largest and mean lateness, s.
    over_1ms : int
        Items sent more than 1 ms late.
    wall_s : float
        Playback time from the start to the last item, s.
    laps : int
        Laps begun (the lap of the last item sent, plus one).
    """

    sent: dict = field(default_factory=dict)
    ticks: int = 0
    n: int = 0
    max_late_s: float = 0.0
    total_late_s: float = 0.0
    over_1ms: int = 0
    wall_s: float = 0.0
    laps: int = 0

    def add(self, item: Due, late_s: float) -> None:
        """Count ``item``, sent ``late_s`` seconds after its due time."""
        self.laps = item.lap + 1
        if item.topic is None:
            self.ticks += 1
        else:
            self.sent[item.topic] = self.sent.get(item.topic, 0) + 1
        self.n += 1
        self.max_late_s = max(self.max_late_s, late_s)
        self.total_late_s += late_s
        self.over_1ms += late_s > 1e-3

    @property
    def mean_late_s(self) -> float:
        """Mean lateness, s."""
        return self.total_late_s / self.n if self.n else 0.0


SLEEP_SLICE_S = 0.1
"""Longest single sleep of :func:`pace`, s: also the longest wait for a stop to be noticed."""

SWITCH_INTERVAL_S = 2e-4
"""The interpreter's thread switch interval while playing, s (Python's default: 5 ms)."""


class _ReadAhead:
    """
    Iterate ``items`` in a reader thread, at most ``max_items`` / ``max_bytes`` ahead.

    The bag's chunks are decompressed and indexed there (several ms each), not between
    two sends; the bound keeps memory flat however long the bag. An exception of the
    reader is raised in the consumer.
    """

    _END = object()

    def __init__(self, items: Iterable[Due], max_items: int, max_bytes: int):
        self._buf: collections.deque = collections.deque()
        self._bytes = 0
        self._max = (max_items, max_bytes)
        self._cond = threading.Condition()
        self._stop = False
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._read, args=(iter(items),),
                                        name='vibtx-play-read', daemon=True)
        self._thread.start()

    def _read(self, items: Iterator[Due]) -> None:
        try:
            for item in items:
                with self._cond:
                    if self._full():  # refill only once half is gone: few thread switches
                        self._cond.notify_all()
                        while self._full(0.5) and not self._stop:
                            self._cond.wait(0.1)
                    if self._stop:
                        return
                    self._buf.append(item)
                    self._bytes += len(item.data)
                    if len(self._buf) == 1:
                        self._cond.notify_all()
        except BaseException as exc:  # noqa: BLE001 - handed to the consumer
            self._error = exc
        with self._cond:
            self._buf.append(self._END)
            self._cond.notify_all()

    def _full(self, fraction: float = 1.0) -> bool:
        return bool(self._buf) and (len(self._buf) >= fraction * self._max[0]
                                    or self._bytes >= fraction * self._max[1])

    def __iter__(self) -> Iterator[Due]:
        try:
            while True:
                with self._cond:
                    while not self._buf:
                        self._cond.wait(0.1)  # in slices: signals stay prompt
                    item = self._buf.popleft()
                    if item is self._END:
                        break
                    self._bytes -= len(item.data)
                    if not self._full(0.5):
                        self._cond.notify_all()
                yield item
        finally:
            with self._cond:
                self._stop = True
                self._cond.notify_all()
        if self._error is not None:
            raise self._error


def pace(items: Iterable[Due], send: Callable[[Due], None], *, timing: Timing | None = None,
         read_ahead: tuple[int, int] = (1000, 64 << 20),
         now: Callable[[], float] = time.monotonic,
         sleep: Callable[[float], None] = time.sleep) -> Timing:
    """
    Send each item at its due time: sleep until ``start + at_s``, then ``send(item)``.

    Parameters
    ----------
    items : iterable of Due
        The schedule (:class:`Playback`), in due order.
    send : callable
        Publishes one item.
    timing : Timing, optional
        Filled in place, so the caller still has it when a stop request ends the
        playback; a new one by default.
    read_ahead : tuple of int
        At most this many items and bytes are read ahead, in a thread (ros2 bag play's
        read-ahead queue holds 1000 messages).
    now, sleep : callable
        The monotonic clock (s) and the sleep to wait with.

    Returns
    -------
    Timing
        Lateness of every item, measured when ``send`` is called.

    Raises
    ------
    KeyboardInterrupt
        SIGINT/SIGTERM asked to stop (:func:`vibtx_ros.interrupt.check`, between items and
        sleep slices: with ``interrupt.set_raise(False)`` an item is sent and counted
        whole, or not at all).
    """
    timing = Timing() if timing is None else timing
    switch = sys.getswitchinterval()
    # a send waits for the reader thread to give up the GIL: at most this long, not 5 ms
    sys.setswitchinterval(SWITCH_INTERVAL_S)
    ahead = iter(_ReadAhead(items, *read_ahead))
    try:
        first = next(ahead, None)  # opening the bag is not the first message's lateness
        if first is None:
            return timing
        start = now()
        for item in itertools.chain((first,), ahead):
            due = start + item.at_s
            while (wait := due - now()) > 0:
                sleep(min(wait, SLEEP_SLICE_S))
                interrupt.check()
            interrupt.check()
            t = now()
            send(item)
            timing.add(item, t - due)
            timing.wall_s = t - start
    finally:
        ahead.close()
        sys.setswitchinterval(switch)
    return timing
