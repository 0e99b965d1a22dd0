"""
Executor choice for the benchmark entry points, from ``VIBTX_EXECUTOR``.

``VIBTX_EXECUTOR`` (environment variable; a node parameter cannot choose the
executor that spins the node): ``events`` (default, as the shipped nodes
run) or ``single`` (``SingleThreadedExecutor``), both through
:func:`vibtx_ros.nodes.common.spin_node`.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable

from rclpy.node import Node

from vibtx_ros.nodes.common import spin_node

__all__ = ['EXECUTORS', 'executor_name', 'spin_from_env']

EXECUTORS = ('events', 'single')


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
        The exit code of :func:`~vibtx_ros.nodes.common.spin_node`.
    """
    try:
        name = executor_name()
    except ValueError as exc:
        print(f'error: {exc}', file=sys.stderr, flush=True)
        return 2
    return spin_node(factory, args, executor=name)
