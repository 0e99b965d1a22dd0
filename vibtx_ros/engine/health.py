# SPDX-License-Identifier: Apache-2.0
"""
Health levels that say what is true now: per input, for the prediction stream, ROS-free.

The seat_predictor node passes plain values in (cumulative counters, wall times in s,
settings) and publishes what comes out; nothing here reads a clock or imports rclpy.

* Counters stay cumulative in the published values; the **level** is decided from the
  last window (the counts since the previous diagnostics, ``diagnostics_period`` s), so
  an input that recovers returns to OK one window later (:class:`WindowCounter`).
* Per input (:func:`input_status`), in this order of precedence, ERROR when
  a publisher of another type is on the topic now (it clears when that publisher
  leaves), **silent** (no messages in the window while other inputs arrive, after the
  start-up grace for an input never heard, or beyond ``input_timeout_s``), **NaN only**
  (messages, but every
  value non-finite), **stale stamps** (messages whose newest stamp is more than
  ``max_latency`` behind the newest input, so none can be used); WARN when messages were
  dropped, gaps bridged or messages undecodable in the window; STALE (no data, nothing
  wrong known) while an input was never heard and no other input arrives ("waiting for
  the first message on ..."), and when every input stopped together ("inputs stopped":
  the end of a bag); else OK.
* Stream (:func:`stream_status`): ERROR when inputs arrive and nothing has been published
  for ``max_latency`` + one block (:class:`StallWatch`), with the engine's reason;
  STALE when nothing arrives at all; WARN when the stream was reset in the window; else OK.

* Log (:class:`HealthLog`): the same statuses as log lines, once per change, not every
  window: a line when an input (or the stream) leaves OK, one when it returns, a
  reminder while a problem lasts; STALE is said once, as INFO, and never reminded, and
  does not end a problem (its recovery, once data shows it, does);
  :func:`event_severity` ranks the stream events.
* Values (:func:`value_text`): numbers as numbers; a number that does not exist (yet) is
  ``'n/a (why)'``, never ``'nan'`` or ``'-inf'``.

Messages are joined with ``'; '`` and never start with it.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

from vibtx_ros.errors import did_you_mean

if TYPE_CHECKING:
    from vibtx_ros.signal.iso2631 import Exposure

__all__ = ['LEVELS', 'Diagnostic', 'HealthLog', 'StallWatch', 'Status', 'WindowCounter',
           'event_severity', 'exposure_status', 'input_status', 'stream_status',
           'unknown_names', 'value_text', 'values_text']

LEVELS = ('OK', 'WARN', 'ERROR', 'STALE')
"""The levels of ``diagnostic_msgs/DiagnosticStatus``: STALE is "no data (yet)", not worse."""
_RANK = {'OK': 0, 'STALE': 1, 'WARN': 2, 'ERROR': 3}


@dataclass(frozen=True)
class Status:
    """A health level (``'OK'``, ``'WARN'``, ``'ERROR'``) and the sentence that explains it."""

    level: str
    message: str


@dataclass(frozen=True)
class Diagnostic:
    """
    One diagnostic status as plain values: what it is about, its level, its key/values.

    The nodes publish it as a ``diagnostic_msgs/DiagnosticStatus`` (each value as
    ``str(value)``); the analysis summaries are built as lists of these, without ROS.
    """

    name: str
    hardware_id: str
    level: str
    message: str
    values: Mapping[str, object]


def _join(parts: Iterable[str]) -> str:
    return '; '.join(p for p in parts if p)


class WindowCounter:
    """
    Differences of cumulative counters since the previous call, per key.

    The first call counts from zero (everything since the start).
    """

    def __init__(self):
        self._last: dict[str, dict] = {}

    def delta(self, key: str, counters: Mapping[str, float]) -> dict:
        """
        Return ``counters`` minus the values of the previous call for ``key``.

        Parameters
        ----------
        key : str
            What the counters belong to (an input name).
        counters : mapping of str to number
            Cumulative counters; non-numeric values are passed through.

        Returns
        -------
        dict
            Numeric entries as differences (never negative), others as given.
        """
        prev = self._last.get(key, {})
        out = {}
        for k, v in counters.items():
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                out[k] = v
            else:
                out[k] = max(0, v - prev.get(k, 0))
        self._last[key] = dict(counters)
        return out


def input_status(name: str, topic: str, window: Mapping[str, float], *, window_s: float,
                 stamp_lag_s: float = 0.0, max_latency_s: float = math.inf,
                 newest_input: str = '', n_channels: int = 1,
                 wrong_types: Iterable[str] = (), msg_type: str = '',
                 ever_received: int | None = None, since_start_s: float = math.inf,
                 quiet_s: float = math.inf, others_arrive: bool = True,
                 grace_s: float = 0.0, timeout_s: float | None = None) -> Status:
    """
    Health of one input over the last window.

    Parameters
    ----------
    name, topic : str
        Input name and topic, named in the message.
    window : mapping
        Counts in the window: ``received`` (messages), ``nonfinite``, ``dropped``,
        ``late``, ``gaps`` (samples, summed over the input's channels),
        ``undecodable`` and ``bad_orientation`` (messages refused by ``gravity:
        orientation``, :mod:`vibtx_ros.signal.mounting`; ``orientation_problem``
        says why, for the newest).
    window_s : float
        Window length, s.
    stamp_lag_s : float
        How far this input's newest stamp is behind the newest stamp of any input, s.
    max_latency_s : float
        Lag beyond which the input's samples are too old to use, s.
    newest_input : str
        The input holding the newest stamp (named for stale stamps).
    n_channels : int
        Values per message.
    wrong_types : iterable of str
        Types offered on the topic now by publishers of another type.
    msg_type : str
        Expected type.
    ever_received : int, optional
        Messages received since the start (any, decodable or not); 0: never heard.
        ``None``: not known (then a window without messages is silence, ERROR).
    since_start_s : float
        Time since the node started, s.
    quiet_s : float
        Time since this input's last message, s.
    others_arrive : bool
        Whether another input sent messages in the window.
    grace_s : float
        Start-up grace: an input never heard is not an ERROR before this, s.
    timeout_s : float, optional
        An input without messages for this long is an ERROR whatever the others do, s.

    Returns
    -------
    Status
        Level and message.
    """
    received = int(window.get('received', 0))
    bad = int(window.get('undecodable', 0))
    refused = int(window.get('bad_orientation', 0))
    errors = [f'topic {topic!r} has a publisher of {t}, expected {msg_type}: its messages '
              'are ignored' for t in sorted(set(wrong_types))]
    if refused:
        errors.append(f'input {name}: {refused} messages on {topic!r} in the last '
                      f'{window_s:g} s refused for their orientation '
                      f'({window.get("orientation_problem", "")}): gravity: orientation needs '
                      "the driver's orientation estimate; no sample was taken from them")
    if received == 0 and bad == 0 and refused == 0:
        quiet = _silence(name, topic, window_s=window_s, ever=ever_received,
                         since_start_s=since_start_s, quiet_s=quiet_s,
                         others_arrive=others_arrive, grace_s=grace_s, timeout_s=timeout_s)
        if quiet.level == 'STALE' and not errors:
            return quiet
        errors.append(quiet.message)
    elif received == 0:
        if bad:  # (refused ones are named above)
            errors.append(f'input {name}: none of the {bad} messages on {topic!r} in the '
                          f'last {window_s:g} s could be decoded')
    elif window.get('nonfinite', 0) >= received * max(1, n_channels):
        errors.append(f'input {name} sends only NaN/inf values ({received} messages on '
                      f'{topic!r} in the last {window_s:g} s)')
    elif stamp_lag_s > max_latency_s:
        who = f' ({newest_input})' if newest_input else ''
        errors.append(f'input {name} has stale stamps: its newest is {stamp_lag_s:.3g} s '
                      f'behind the newest input{who}, more than max_latency='
                      f'{max_latency_s:g} s; its samples cannot be used')
    if errors:
        return Status('ERROR', _join(errors))
    warns = []
    dropped = int(window.get('dropped', 0))
    if dropped:
        why = [f'{int(window[k])} {k}' for k in ('nonfinite', 'late') if window.get(k)]
        warns.append(f'{dropped} samples dropped' + (f' ({", ".join(why)})' if why else ''))
    if window.get('gaps'):
        warns.append(f'{int(window["gaps"])} gaps bridged')
    if bad:
        warns.append(f'{bad} undecodable messages dropped')
    if warns:
        return Status('WARN', _join(warns) + f' in the last {window_s:g} s')
    return Status('OK', 'ok')


def _silence(name: str, topic: str, *, window_s: float, ever: int | None,
             since_start_s: float, quiet_s: float, others_arrive: bool, grace_s: float,
             timeout_s: float | None) -> Status:
    """Return the level of an input without messages in the window: STALE, or ERROR."""
    timeout = timeout_s is not None and timeout_s > 0
    if ever == 0:
        if timeout and since_start_s > timeout_s:
            return Status('ERROR', f'input {name} is silent: no message on {topic!r} in the '
                          f'{since_start_s:.3g} s since the start (input_timeout_s='
                          f'{timeout_s:g} s)')
        if others_arrive and since_start_s > grace_s:
            return Status('ERROR', f'input {name} is silent: no message on {topic!r} since '
                          f'the start ({since_start_s:.3g} s) while other inputs arrive')
        return Status('STALE', f'waiting for the first message on {topic!r} '
                      f'({since_start_s:.3g} s since the start)')
    if ever is None or others_arrive:
        return Status('ERROR', f'input {name} is silent: no messages on {topic!r} in the last '
                      f'{window_s:g} s' + (' while other inputs arrive' if ever else ''))
    if timeout and quiet_s > timeout_s:
        return Status('ERROR', f'input {name} is silent: no messages on {topic!r} for '
                      f'{quiet_s:.3g} s (input_timeout_s={timeout_s:g} s)')
    return Status('STALE', f'inputs stopped: no message on {topic!r} for {quiet_s:.3g} s, '
                  'nor on any other input (the end of a bag, or the drivers stopped)')


class StallWatch:
    """
    How long inputs have been arriving without a prediction being published.

    Call :meth:`update` regularly (the node: every 50 ms) with wall times, s.
    The clock starts when inputs start to arrive (first input, or first input after a
    pause longer than ``limit_s``) and restarts at every publication.

    Parameters
    ----------
    limit_s : float
        Longest allowed wait: ``max_latency`` plus one block, s.
    """

    def __init__(self, limit_s: float):
        self.limit_s = float(limit_s)
        self._since: float | None = None   # start of the current wait, s
        self._last_input: float | None = None

    def update(self, now: float, last_input: float | None,
               last_publish: float | None) -> float:
        """
        Return for how long (s) inputs have arrived with nothing published (0: fine).

        Parameters
        ----------
        now : float
            Current wall time, s.
        last_input, last_publish : float or None
            Wall times of the newest input message and the newest publication, s
            (None: never).
        """
        if last_input is None:
            return 0.0
        if self._last_input is None or last_input - self._last_input > self.limit_s:
            self._since = last_input        # inputs (re)started
        self._last_input = last_input
        if now - last_input > self.limit_s:
            return 0.0                      # inputs stopped: the inputs' own status says so
        start = max(self._since, last_publish) if last_publish is not None else self._since
        # inputs arrived from ``start`` to ``last_input`` with nothing published: after
        # the last input, nothing arrives, so that time is no wait "while inputs arrive"
        waited = last_input - start
        return waited if waited > self.limit_s else 0.0


def stream_status(*, published: int, received: int, stalled_s: float, limit_s: float,
                  why: str, resets: int, last_reset: str, window_s: float,
                  settle_until: float | None = None, excluded_s: float = 0.0,
                  started: bool = True, never_heard: Iterable[str] = (),
                  grace_over: bool = True) -> Status:
    """
    Health of the prediction stream over the last window.

    Parameters
    ----------
    published : int
        Predictions published in the window.
    received : int
        Input messages received in the window (all inputs).
    stalled_s : float
        From :meth:`StallWatch.update`: inputs arrive and nothing was published for this
        long, s (0 when fine).
    limit_s : float
        The allowed wait (``max_latency`` + one block), s.
    why : str
        The engine's reason for not publishing (``SeatPredictor.waiting_for``).
    resets : int
        Stream resets in the window.
    last_reset : str
        Reason of the last reset.
    window_s : float
        Window length, s.
    settle_until : float, optional
        Stamp (s) until which the predictions are start-up/reset transients (published,
        kept out of the exposure); ``None`` when settled.
    excluded_s : float
        Prediction time kept out of the exposure so far, s.
    started : bool
        Whether any input message was ever received.
    never_heard : iterable of str
        Topics of the inputs not heard yet (nothing can be predicted before each has sent).
    grace_over : bool
        Whether the start-up grace has passed (then waiting for one while others arrive
        is an ERROR; before, STALE).

    Returns
    -------
    Status
        Level and message.
    """
    settling = ('' if settle_until is None else
                f'settling until t={settle_until:.3f} s (published, not counted in the '
                'exposure)')
    excluded = f'{excluded_s:.1f} s excluded from the exposure' if excluded_s > 0 else ''
    never_heard = sorted(never_heard)
    if never_heard and published == 0 and started:
        level = 'ERROR' if grace_over and received else 'STALE'
        return Status(level, 'no prediction yet: waiting for the first message on '
                      + ', '.join(never_heard) + (' (the start-up grace is over)'
                                                  if level == 'ERROR' else ''))
    if stalled_s > 0:
        return Status('ERROR', _join([
            f'no prediction published for {stalled_s:.2f} s while inputs arrive (allowed '
            f'{limit_s:.3g} s: max_latency + one block)', why]))
    if received == 0 and published == 0:
        if not started:
            return Status('STALE', 'waiting for the first input message: nothing to predict')
        return Status('STALE', f'inputs stopped: no input in the last {window_s:g} s, '
                      'nothing to predict')
    msg = f'{published} predictions in the last {window_s:g} s'
    if resets:
        return Status('WARN', _join([f'{msg}, {resets} resets',
                                     f'last reset: {last_reset}' if last_reset else '',
                                     settling, excluded]))
    return Status('OK', _join([msg, settling, excluded]))


def exposure_status(exposure: Exposure, *, settling: bool = False, axes=None) -> Status:
    """
    Health of the predicted seat's ISO 2631-1 exposure: its own level (EAV/ELV), in words.

    Parameters
    ----------
    exposure : Exposure
        :meth:`vibtx_ros.engine.predictor.SeatPredictor.exposure` (``n_samples``, ``level``,
        ``a8``, ``vdv8``, ``duration_s``, ``excluded_s``).
    settling : bool
        Whether the newest prediction lies in a settling window.
    axes : PredictedAxes, optional
        The predicted seat's axes (:meth:`~vibtx_ros.engine.predictor.SeatPredictor.seat_axes`):
        the level is then the Directive's over the axes (the highest axis decides) and the
        message names the deciding axis; without, the vertical's alone.

    Returns
    -------
    Status
        OK with 'no prediction yet' before the first, else the exposure's level.
    """
    ex = exposure
    if ex.n_samples == 0:
        return Status('OK', 'no prediction yet')
    level, over = ex.level, ''
    if axes is not None and axes.axes is not None:
        level, over = axes.axes.level, f'; {axes.sentence()}'
    return Status(level, f'A(8)={ex.a8:.3f} m/s^2, VDV(8)={ex.vdv8:.2f} m/s^1.75 '
                  f'({ex.level}) over {ex.duration_s:.1f} s; {ex.excluded_s:.1f} s of '
                  'settling after start/resets excluded' + (' (settling now)' if settling
                                                             else '') + over)


def unknown_names(given: Iterable[str], known: Iterable[str]) -> list[str]:
    """
    One phrase per name in ``given`` that is not in ``known``, with the closest known name.

    Parameters
    ----------
    given : iterable of str
        Names supplied (``-p`` parameters, config keys).
    known : iterable of str
        Names that mean something.

    Returns
    -------
    list of str
        ``"no_such_param (did you mean 'max_gap'?)"`` style phrases, sorted.
    """
    known = sorted(set(known))
    out = []
    for name in sorted(set(given) - set(known)):
        hint = did_you_mean(name, known)
        out.append(f'{name!r}' + (f' ({hint})' if hint else ''))
    return out


#: Log severity of the stream events of :class:`vibtx_ros.signal.aligner_state.AlignEvent`:
#: a start or a recovery is news, a reset or a silent channel a problem.
EVENT_SEVERITY = {'start': 'info', 'recovered': 'info', 'reset': 'warning',
                  'silent': 'warning', 'waiting': 'warning'}


def event_severity(kind: str) -> str:
    """
    Return the log severity (``'info'``, ``'warning'``) of a stream event kind.

    Parameters
    ----------
    kind : str
        ``AlignEvent.kind``.

    Returns
    -------
    str
        The severity; ``'warning'`` for a kind not listed.
    """
    return EVENT_SEVERITY.get(kind, 'warning')


def _kind(message: str) -> str:
    """Return the sort of problem a message names, without its changing numbers."""
    return re.sub(r'[-+]?\d[\d.e+-]*', '#', message)


class HealthLog:
    """
    Decide what a node logs about health: each change once, not every window.

    Feed it every status the diagnostics compute (:meth:`update`); it returns the lines
    to log. A key (an input name, ``'stream'``) that leaves OK is logged once with the
    status message (ERROR as an error, WARN as a warning); while the problem lasts it
    is logged again only when its level or kind changes, or as a reminder every
    ``remind_s``; a WARN that comes back within ``remind_s`` of its last line (drops
    that come and go) is not logged again. The return to OK of a logged problem is
    logged once, with how long it lasted.

    A logged problem stays open until data shows that it cleared. When every input stops
    (STALE, "inputs stopped") during a problem, the stop does not end it: without data
    nobody knows whether the cause is gone, so the log must not drop it silently (it did:
    an ERROR with no line after it, as if it lasted for ever, or cleared unsaid). The
    STALE line, and :meth:`open_problems` for a node's combined "inputs stopped" line, say
    which problems stay open. When data returns, the same problem is not said again (it
    never ended); its recovery line, naming the input (``input rear_wheel recovered after
    3.1 s (was: ...; seen clear when the inputs resumed after a stop)``), or the next
    problem closes it. So a service engineer finds every WARN/ERROR line of an input
    followed by its recovery or by its next problem, and an open problem at a stop named.

    Stream events (:meth:`event`: starts, resets, silent channels) are logged as they
    come, but one that repeats within ``burst_s`` of the last of its kind (a stream
    restarting every window on stale stamps) is counted instead, and the count said
    once the burst is over (:meth:`flush`).

    Parameters
    ----------
    remind_s : float
        Least time between two lines about the same problem, s.
    burst_s : float
        Events of one kind closer together than this are one burst, s.
    """

    #: The key of the prediction stream's status (:meth:`stream`).
    STREAM = 'stream'

    def __init__(self, remind_s: float = 60.0, burst_s: float = 2.0):
        self.remind_s = float(remind_s)
        self.burst_s = float(burst_s)
        self._trouble_at = -math.inf   # time of the last status not OK of an input, s
        self._bursts: dict[str, list] = {}    # event kind -> [last time, suppressed, line]
        # key -> [level, kind, start (s), last line (s), logged, worst text]
        self._state: dict[str, list] = {}
        self._stale: dict[str, str] = {}   # key -> kind of its STALE status said last
        self._stopped: set[str] = set()    # keys whose open problem spans a stop of inputs
        self._last_warn: dict[str, tuple[str, float]] = {}   # key -> (kind, time)

    def update(self, key: str, status: Status, now: float, *, subject: str = ''
               ) -> list[tuple[str, str]]:
        """
        Return the ``(severity, line)`` pairs to log for this status of ``key``.

        Parameters
        ----------
        key : str
            What the status is about (an input name, ``'stream'``).
        status : Status
            Its status now.
        now : float
            Current time (any monotonic clock), s.
        subject : str
            Prefix of the recovery line (``'input front_wheel'``); ``key`` by default.

        Returns
        -------
        list of (str, str)
            Severity (``'info'``, ``'warning'``, ``'error'``) and text; often empty.
        """
        who = subject or key
        if status.level not in ('OK', 'STALE') and key != self.STREAM:
            self._trouble_at = now
        st = self._state.get(key)
        if status.level == 'STALE':
            # no data, nothing known wrong: said once (INFO), never reminded, no recovery;
            # an open problem stays open (no data cannot show that it cleared)
            kind = _kind(status.message)
            if self._stale.get(key) == kind:
                return []
            self._stale[key] = kind
            text = status.message if who in status.message else f'{who}: {status.message}'
            if st is not None and st[4]:
                self._stopped.add(key)
                text += (f'; its {st[0]} (for {now - st[2]:.3g} s) is still open: not seen '
                         'to clear')
            return [('info', text)]
        self._stale.pop(key, None)      # data again: the STALE episode ends silently
        stopped = key in self._stopped  # and this status is the first after the stop
        self._stopped.discard(key)
        if status.level == 'OK':
            if st is None:
                return []
            del self._state[key]
            if not st[4]:
                return []
            was = st[5].split('; ')[0]
            seen = '; seen clear when the inputs resumed after a stop' if stopped else ''
            return [('info', f'{who} recovered after {now - st[2]:.3g} s (was: {was}{seen})')]
        severity = 'error' if status.level == 'ERROR' else 'warning'
        kind = _kind(status.message)
        text = status.message if who in status.message else f'{who}: {status.message}'
        if st is None or st[0] != status.level or st[1] != kind:
            start = now if st is None else st[2]
            warned = self._last_warn.get(key)
            quiet = (status.level == 'WARN' and warned is not None and warned[0] == kind
                     and now - warned[1] < self.remind_s)
            logged = not quiet or (st is not None and st[4])   # the episode was logged
            # the recovery names the worst the episode was
            worst = text if st is None or _RANK[status.level] >= _RANK[st[0]] else st[5]
            self._state[key] = [status.level, kind, start, now, logged, worst]
            if quiet:
                return []
            if status.level == 'WARN':
                self._last_warn[key] = (kind, now)
            return [(severity, text)]
        if now - st[3] >= self.remind_s:
            st[3] = now
            st[4] = True
            return [(severity, f'{text} (for {now - st[2]:.3g} s)')]
        return []

    def open_problems(self, now: float) -> list[str]:
        """
        Return the logged problems of the inputs not seen to clear yet, one phrase each.

        Parameters
        ----------
        now : float
            Current time (the clock of :meth:`update`), s.

        Returns
        -------
        list of str
            ``'rear_wheel (ERROR for 2.2 s)'`` style phrases, by key (the stream's stall
            is left out: no input, no stall); the words were said when each began.
        """
        return [f'{key} ({st[0]} for {now - st[2]:.3g} s)'
                for key, st in sorted(self._state.items()) if st[4] and key != self.STREAM]

    def stream(self, status: Status, now: float, *, stalled_s: float, window_s: float,
               subject: str = 'prediction stream') -> list[tuple[str, str]]:
        """
        Return the lines to log for the prediction stream's status.

        A stall (ERROR) is logged when it starts and when predictions flow again, unless
        it began while an input was in trouble (that input's own line says why: silent,
        NaN only ...); the stream's WARNs (resets, no input at all) are said by the
        stream events and the inputs' lines, not again here.

        Parameters
        ----------
        status : Status
            :func:`stream_status` now.
        now : float
            Current time (the clock of :meth:`update`), s.
        stalled_s : float
            How long the stream has waited for a prediction while inputs arrive, s.
        window_s : float
            The diagnostics window, s.
        subject : str
            Prefix of the recovery line.

        Returns
        -------
        list of (str, str)
            Severity and text; often empty.
        """
        explained = now - stalled_s <= self._trouble_at + window_s
        if status.level == 'OK' or (status.level == 'ERROR' and not explained):
            return self.update(self.STREAM, status, now, subject=subject)
        return []

    def event(self, kind: str, text: str, now: float) -> list[tuple[str, str]]:
        """
        Return the lines to log for one stream event.

        Parameters
        ----------
        kind : str
            ``AlignEvent.kind`` (``'start'``, ``'reset'``, ``'silent'`` ...).
        text : str
            ``str(event)``.
        now : float
            Current time (any monotonic clock), s.

        Returns
        -------
        list of (str, str)
            Severity (:func:`event_severity`) and text; empty inside a burst.
        """
        key = f'{kind}: {_kind(text)}'
        b = self._bursts.get(key)
        if b is not None and now - b[0] < self.burst_s:
            b[0], b[1], b[2] = now, b[1] + 1, text
            return []
        out = self._said(key, b, now)
        self._bursts[key] = [now, 0, text]
        return out + [(event_severity(kind), text)]

    def flush(self, now: float) -> list[tuple[str, str]]:
        """
        Return the counts of the event bursts that are over (call it regularly).

        Parameters
        ----------
        now : float
            Current time (the clock of :meth:`event`), s.

        Returns
        -------
        list of (str, str)
            One line per finished burst: how many more events of its kind came.
        """
        out = []
        for key, b in list(self._bursts.items()):
            if now - b[0] >= self.burst_s:
                out += self._said(key, b, now)
                del self._bursts[key]
        return out

    @staticmethod
    def _said(key: str, b: list | None, now: float) -> list[tuple[str, str]]:
        if b is None or b[1] == 0:
            return []
        kind = key.split(':', 1)[0]
        return [(event_severity(kind), f'{b[1]} more like this, the last: {b[2]}')]


def value_text(value, why: str = 'not defined yet') -> str:
    """
    Write one diagnostic value: numbers as numbers, a missing number as ``'n/a (why)'``.

    Parameters
    ----------
    value : object
        The value.
    why : str
        Why a non-finite number has no value (``'no message yet'``).

    Returns
    -------
    str
        ``str(value)`` for finite numbers and other values (``repr`` precision, so a
        float parses back to the same number), ``'n/a (why)'`` for NaN and infinities.
    """
    if isinstance(value, float) and not math.isfinite(value):
        return f'n/a ({why})'
    return str(value)


def values_text(values: Mapping[str, object], why: Mapping[str, str] | None = None
                ) -> dict[str, str]:
    """
    Write every value of a diagnostic with :func:`value_text`.

    Parameters
    ----------
    values : mapping
        Key -> value.
    why : mapping, optional
        Key -> why that value can be missing; ``'not defined yet'`` by default.

    Returns
    -------
    dict of str to str
        The texts.
    """
    why = why or {}
    return {k: value_text(v, why.get(k, 'not defined yet')) for k, v in values.items()}
