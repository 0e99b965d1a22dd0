"""
Executor choice for the benchmark entry points, from ``VIBTX_EXECUTOR``.

``VIBTX_EXECUTOR`` (environment variable; a node parameter cannot choose the
executor that spins the node):

* ``events`` (default): :func:`vibtx_ros.nodes.common.spin_node` as the
  nodes run it (``EventsExecutor``, one ``spin_once(timeout_sec=0.1)`` per
  event);
* ``single``: the same helper with ``SingleThreadedExecutor``;
* ``events-bounded``: :func:`spin_node_bounded`, the ``EventsExecutor``
  spun in bounded multi-event slices (``spin_until_future_complete(done,
  timeout_sec)``).

Why the third: in this rclpy (Jazzy 7.1.x) ``EventsExecutor.spin()`` and
``spin_until_future_complete`` *without* a timeout busy-wait whenever the
process has another Python thread (a core at 100 % while idle) and do not
return on SIGINT; ``spin_once(timeout_sec)`` returns after one event, so
``spin_node`` pays one Python loop turn per message. Bounded slices neither
busy-wait nor return per event.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.task import Future

from vibtx_ros.errors import VibtxError
from vibtx_ros.nodes.common import spin_node

__all__ = ['EXECUTORS', 'SLICE_S', 'executor_name', 'spin_from_env', 'spin_node_bounded']

EXECUTORS = ('events', 'single', 'events-bounded')
SLICE_S = 0.5
"""Longest bounded spin, s (also the longest wait for Ctrl-C to be noticed)."""


def executor_name() -> str:
    """
    Return the executor ``VIBTX_EXECUTOR`` selects.

    Raises
    ------
    ValueError
        If the variable holds anything but one of :data:`EXECUTORS`.
    """
    name = os.environ.get('VIBTX_EXECUTOR', 'events') or 'events'
    if name not in EXECUTORS:
        raise ValueError(f'VIBTX_EXECUTOR={name!r}: must be one of {EXECUTORS}')
    return name


def spin_node_bounded(factory: Callable[[], Node], args=None) -> int:
    """
    Run a node like :func:`~vibtx_ros.nodes.common.spin_node`, events executor in slices.

    Parameters
    ----------
    factory : callable
        Builds the node (after ``rclpy.init``).
    args : list of str, optional
        Command-line arguments (``--ros-args`` ...).

    Returns
    -------
    int
        0 on a clean stop, the node's ``exit_code`` attribute if it set one, 2
        on a configuration error.
    """
    from rclpy.experimental import EventsExecutor
    rclpy.init(args=args)
    node = None
    code = 0
    try:
        node = factory()
        executor = EventsExecutor()
        executor.add_node(node)
        done = getattr(node, 'done', None)
        if done is None:
            done = Future()
        try:
            while rclpy.ok() and not done.done():
                executor.spin_until_future_complete(done, timeout_sec=SLICE_S)
        finally:
            executor.shutdown()
        code = int(getattr(node, 'exit_code', None) or 0)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (VibtxError, ValueError, ParameterException) as exc:
        name = getattr(factory, '__name__', 'node')
        print(f'[{name}] error: {exc}', file=sys.stderr, flush=True)
        code = 2
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


def spin_from_env(factory: Callable[[], Node], args=None) -> int:
    """
    Spin a node with the executor ``VIBTX_EXECUTOR`` names.

    Parameters
    ----------
    factory : callable
        Builds the node.
    args : list of str, optional
        Command-line arguments.

    Returns
    -------
    int
        The exit code of the spin helper.
    """
    try:
        name = executor_name()
    except ValueError as exc:
        print(f'error: {exc}', file=sys.stderr, flush=True)
        return 2
    if name == 'events-bounded':
        return spin_node_bounded(factory, args)
    return spin_node(factory, args, events_executor=(name == 'events'))
