# SPDX-License-Identifier: Apache-2.0
"""
rclpy helpers shared by the nodes: message types by name, fields, stamps, QoS, spin.

The QoS compatibility checks are in :mod:`vibtx_ros.nodes.qos_checks`, the params-file
checks in :mod:`vibtx_ros.nodes.params_files`.

This is the only place (with the node modules) that imports rclpy and message
packages; the algorithms live in the ROS-free core.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import InvalidParameterValueException, ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.task import Future
from rclpy.signals import SignalHandlerOptions
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy,
                       qos_profile_sensor_data)

from vibtx_ros import interrupt
from vibtx_ros.errors import VibtxError, excerpt
from vibtx_ros.engine.health import Diagnostic, unknown_names, value_text
from vibtx_ros.settings import Setting, SettingError, Table

__all__ = [
    'LATCHED_QOS', 'LEVELS', 'RELIABLE_INPUT_QOS', 'RELIABLE_QOS', 'SENSOR_QOS', 'SPIN_SLICE_S',
    'declare_settings', 'describe', 'descriptor', 'diagnostic_array', 'diagnostic_status',
    'field_getter', 'launch_args', 'message_class', 'on_set_settings', 's_to_stamp',
    'spin_node', 'stamp_to_s', 'steady_timer', 'unknown_parameters',
]

LEVELS = {'OK': DiagnosticStatus.OK, 'WARN': DiagnosticStatus.WARN,
          'ERROR': DiagnosticStatus.ERROR, 'STALE': DiagnosticStatus.STALE}
"""Health level names (:mod:`vibtx_ros.engine.health`) -> ``DiagnosticStatus`` levels."""

SENSOR_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=256,
                        reliability=qos_profile_sensor_data.reliability,
                        durability=qos_profile_sensor_data.durability)
"""Inputs: sensor-data QoS (best effort, volatile), but a 256-deep queue so a burst or a
slow callback does not drop samples (memory stays bounded: 256 messages per input)."""

RELIABLE_INPUT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=4096,
                                reliability=ReliabilityPolicy.RELIABLE)
"""Inputs when lossless delivery matters more than latency (``ros2 bag play``, tests): a
reliable reader still overwrites untaken samples beyond its depth, so 4096 (8 s at 500 Hz)
lets a briefly slow node catch up without a gap; bounded (about 1.5 MB per input)."""

RELIABLE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                          reliability=ReliabilityPolicy.RELIABLE)
"""Results others record or test: reliable, with 2 s of history at 500 Hz so a briefly
slow subscriber still hears every prediction."""

LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""Summaries: transient local, so a late subscriber gets the last one."""


def message_class(msg_type: str):
    """
    Import a message class from its ROS name.

    Parameters
    ----------
    msg_type : str
        ``'sensor_msgs/msg/Imu'`` (or ``'sensor_msgs/Imu'``).

    Returns
    -------
    type
        The message class.

    Raises
    ------
    ValueError
        If the name is malformed or the package/type does not exist.
    """
    parts = msg_type.split('/')
    if len(parts) == 2:
        parts = [parts[0], 'msg', parts[1]]
    if len(parts) != 3 or parts[1] != 'msg':
        raise ValueError(f'message type {msg_type!r} is not of the form pkg/msg/Type')
    try:
        return getattr(importlib.import_module(f'{parts[0]}.msg'), parts[2])
    except (ImportError, AttributeError) as exc:
        raise ValueError(f'message type {msg_type!r} not found: {exc}') from None


def field_getter(msg_type: str, field: str) -> Callable[[object], float]:
    """
    Return a function reading a dotted float field from a message.

    Parameters
    ----------
    msg_type : str
        Message type, used to check the field exists.
    field : str
        Dotted path, e.g. ``'linear_acceleration.z'`` or ``'orientation_covariance[0]'``
        (:mod:`vibtx_ros.bagio.fields`).

    Returns
    -------
    callable
        ``getter(msg) -> float``.
    """
    from vibtx_ros.bagio.fields import getter  # noqa: PLC0415 -- start-up: bagio.fields

    try:
        get = getter(field)
        get(message_class(msg_type)())
    except (VibtxError, AttributeError, IndexError, TypeError):
        raise ValueError(f'{msg_type} has no field {field!r}') from None
    return lambda msg: float(get(msg))


def stamp_to_s(stamp) -> float:
    """Convert a ``builtin_interfaces/Time`` to seconds (float)."""
    return stamp.sec + 1e-9 * stamp.nanosec


def s_to_stamp(t: float, stamp) -> None:
    """Write time ``t`` (s) into the ``builtin_interfaces/Time`` ``stamp`` in place."""
    from vibtx_ros.bagio.codec import split_stamp  # noqa: PLC0415 -- start-up: bagio.codec

    stamp.sec, stamp.nanosec = split_stamp(t)  # as every message the package writes


def describe(text: str, *, lo: float | None = None, hi: float | None = None,
             integer: bool = False, read_only: bool = False) -> ParameterDescriptor:
    """
    Build a parameter descriptor with a description and an optional range.

    Parameters
    ----------
    text : str
        What the parameter means, with its unit.
    lo, hi : float, optional
        Inclusive range.
    integer : bool
        Use an integer range instead of a floating-point one.
    read_only : bool
        Whether the parameter can change after start.

    Returns
    -------
    rcl_interfaces.msg.ParameterDescriptor
        The descriptor.
    """
    d = ParameterDescriptor(description=text, read_only=read_only)
    if lo is not None and hi is not None:
        if integer:
            d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
        else:
            d.floating_point_range = [FloatingPointRange(from_value=float(lo),
                                                         to_value=float(hi), step=0.0)]
    return d


def descriptor(setting: Setting) -> ParameterDescriptor:
    """
    Return a setting's ROS parameter descriptor: description, range, read-only.

    Parameters
    ----------
    setting : vibtx_ros.settings.Setting
        The table entry.

    Returns
    -------
    rcl_interfaces.msg.ParameterDescriptor
        Its ``description`` is :attr:`Setting.help`; choices go to
        ``additional_constraints``; an optional number's range starts at 0 (its unset value).
    """
    lo = 0 if setting.optional and setting.lo is not None else setting.lo
    number = setting.kind in (int, float) and lo is not None and setting.hi is not None
    d = describe(setting.help, lo=lo if number else None, hi=setting.hi if number else None,
                 integer=setting.kind is int, read_only=not setting.runtime)
    if setting.choices:
        d.additional_constraints = 'one of ' + ', '.join(setting.choices)
    return d


def declare_settings(node: Node, table: Table) -> dict:
    """
    Declare one parameter per setting of ``table`` and return the checked values.

    An earlier name of a setting (:attr:`Setting.aliases`) given as ``-p`` or in a
    params file is taken for it, with a warning naming the new name.

    Parameters
    ----------
    node : rclpy.node.Node
        The node.
    table : vibtx_ros.settings.Table
        Its settings.

    Returns
    -------
    dict
        Setting name -> value (``None`` for an optional setting left at 0 / ``''``).

    Raises
    ------
    SettingError
        A value outside the table, naming the parameter.
    """
    given = getattr(node, '_parameter_overrides', {})  # rclpy: the overrides for this node
    values = {s.name: _declare(node, s, given) for s in table}
    table.check(values, label=lambda n: f'parameter {n}')
    return values


def _declare(node: Node, s: Setting, given: dict):
    """Declare the parameter of ``s`` (an earlier name's value taken, with a warning)."""
    default = s.ros_default
    old = [a for a in s.aliases if a in given]
    if old and s.name not in given:
        default = given[old[0]].value
        node.get_logger().warning(f'parameter {old[0]} is now called {s.name}; taking '
                                  f'{old[0]}={excerpt(default)} as {s.name}')
    try:
        node.declare_parameter(s.name, default, descriptor(s))
    except InvalidParameterValueException:
        value = given[s.name].value if s.name in given else default
        raise SettingError(f'parameter {s.name}', s.name, value,
                           s.problem(value) or 'is not allowed') from None
    return s.normalize(node.get_parameter(s.name).value)


def unknown_parameters(node: Node, table: Table) -> list[str]:
    """
    Name the ``-p`` / params-file entries the node does not have (they do nothing).

    Returns
    -------
    list of str
        ``"'max_gapp' (did you mean 'max_gap_s'?)"`` phrases; earlier names of settings
        are not unknown.
    """
    given = getattr(node, '_parameter_overrides', {})
    aliases = {a for s in table for a in s.aliases}
    return unknown_names(set(given) - aliases, node.list_parameters([], 0).names)


def on_set_settings(node: Node, table: Table,
                    apply: Callable[[dict], None]) -> Callable[[list], SetParametersResult]:
    """
    Build the ``add_on_set_parameters_callback`` callback that checks changes against a table.

    Read-only parameters (settings that are not ``runtime``) are refused by rclpy
    before the callback runs; the callback checks the new values with the other
    current ones (:meth:`Table.problem`, so the rules between settings hold too) and
    hands the accepted changes to ``apply``.

    Parameters
    ----------
    node : rclpy.node.Node
        The node.
    table : vibtx_ros.settings.Table
        Its settings.
    apply : callable
        ``apply(changes)`` with ``{name: value}``; a :class:`VibtxError` it raises
        refuses the change.
    """
    def callback(params) -> SetParametersResult:
        changes = {p.name: table[p.name].normalize(p.value) for p in params if p.name in table}
        values = {s.name: s.normalize(node.get_parameter(s.name).value) for s in table}
        bad = table.problem({**values, **changes})
        if bad:
            name, why = bad
            value = changes.get(name, values.get(name))
            return SetParametersResult(successful=False,
                                       reason=f'parameter {name}={excerpt(value)}: {why}')
        try:
            apply(changes)
        except VibtxError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)
    return callback


def diagnostic_status(d: Diagnostic) -> DiagnosticStatus:
    """
    Pack a :class:`~vibtx_ros.engine.health.Diagnostic`.

    Values as :func:`~vibtx_ros.engine.health.value_text`: ``str(value)``, and ``'n/a (not
    defined yet)'`` for a NaN or infinite number (never ``'nan'``, ``'-inf'``); a value
    already a string is kept.
    """
    return DiagnosticStatus(name=d.name, hardware_id=d.hardware_id, level=LEVELS[d.level],
                            message=d.message,
                            values=[KeyValue(key=str(k), value=value_text(v))
                                    for k, v in d.values.items()])


def diagnostic_array(entries, stamp) -> DiagnosticArray:
    """Pack diagnostics into a ``DiagnosticArray`` stamped ``stamp``."""
    arr = DiagnosticArray(status=[diagnostic_status(d) for d in entries])
    arr.header.stamp = stamp
    return arr


_ARGV: list[str] = []   # the arguments spin_node started the node with (params files)

SPIN_SLICE_S = 0.5
"""Longest single executor spin, s: also the longest wait for Ctrl-C to be noticed."""


def spin_node(factory: Callable[[], Node], args=None, *, executor: str = 'events') -> int:
    """
    Run a node to completion the Jazzy way and return an exit code.

    Parameters
    ----------
    factory : callable
        Builds the node (after ``rclpy.init``).
    args : list of str, optional
        Command-line arguments (``--ros-args`` ...).
    executor : {'events', 'single'}
        ``'events'``: ``rclpy.experimental.EventsExecutor`` when available (it
        sustains a higher input rate than the single-threaded executor: the node
        benchmark, README "Benchmarks"); ``'single'``: ``SingleThreadedExecutor``.

    Returns
    -------
    int
        0 on a clean stop, the node's ``exit_code`` attribute if it set one, 2
        on a configuration error.

    Notes
    -----
    A node that wants to end by itself (bag mode of the analyzer) has a
    ``done`` :class:`rclpy.task.Future`; spinning stops when it completes
    (:func:`_spin_until_done`).
    """
    if executor not in ('events', 'single'):
        raise ValueError(f"executor={executor!r}: must be 'events' or 'single'")
    global _ARGV  # noqa: PLW0603 - the command line the node was started with
    _ARGV = list(sys.argv if args is None else args)
    # Our own SIGINT/SIGTERM handlers (vibtx_ros.interrupt) instead of rclpy's: rclpy's
    # shut the context down at once, under callbacks that are still publishing
    # (RCLError "context is invalid", a FATAL traceback from the executor). Ours
    # interrupt the start-up work and, once spinning, only ask the loop to stop; the
    # context shuts down after it.
    with interrupt.handle_signals():
        return _spin(factory, args, executor)


def _spin(factory, args, executor: str) -> int:
    node = None
    code = 0
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        node = factory()
        ex = _executor(executor)
        ex.add_node(node)
        _spin_until_done(node, ex)
        code = int(getattr(node, 'exit_code', None) or 0)
    except (KeyboardInterrupt, ExternalShutdownException):
        code = int(getattr(node, 'exit_code', None) or 0) if node is not None else 0
    except (VibtxError, ValueError, ParameterException) as exc:
        # Bad config or parameters: one clear line, no traceback, non-zero exit.
        name = getattr(factory, '__name__', 'node')
        print(f'[{name}] error: {exc}', file=sys.stderr, flush=True)
        code = 2
    finally:
        interrupt.set_raise(False)  # a second signal must not interrupt the clean-up
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


def _executor(kind: str):
    """Return an ``EventsExecutor`` for ``'events'`` where this rclpy has one, else single."""
    if kind == 'events':
        try:  # experimental: not in every rclpy
            from rclpy.experimental import (  # noqa: PLC0415 -- optional: rclpy.experimental
                EventsExecutor)
            return EventsExecutor()
        except ImportError:
            pass
    return rclpy.executors.SingleThreadedExecutor()


def _spin_until_done(node: Node, ex) -> None:
    """
    Spin ``ex`` until the node's ``done`` completes, the context shuts down or a stop is asked.

    The executor spins in bounded slices (``spin_until_future_complete(done,
    SPIN_SLICE_S)``) while the context is ok: in this rclpy (Jazzy 7.1)
    ``EventsExecutor.spin()`` does not return on SIGINT/SIGTERM (the context
    does shut down), ``spin_once`` pays a Python loop turn per message (more
    CPU in the node benchmark), and an unbounded
    ``spin_until_future_complete`` busy-waits when the process has another
    thread.
    """
    done = getattr(node, 'done', None) or Future()
    interrupt.set_raise(False)
    try:
        while node.context.ok() and not done.done() and not interrupt.requested():
            ex.spin_until_future_complete(done, timeout_sec=SPIN_SLICE_S)
    finally:
        ex.shutdown()


# -- a good citizen on a shared graph ---------------------------------------------------------
def steady_timer(node: Node, period_s: float, callback):
    """
    Create a timer on the steady clock: ``use_sim_time`` cannot stop it.

    A timer on the node's clock waits for ``/clock`` once ``use_sim_time`` is true (set
    by anyone on the domain at run time): /diagnostics would fall silent while the
    predictions flow. Health and exposure run on wall time whatever the ROS time is.
    """
    clock = getattr(node, '_vibtx_steady', None)
    if clock is None:
        clock = node._vibtx_steady = Clock(clock_type=ClockType.STEADY_TIME)
    return node.create_timer(period_s, callback, clock=clock)


def launch_args() -> list[str]:
    """Return the command line :func:`spin_node` started the node with (its params files)."""
    return list(_ARGV)
