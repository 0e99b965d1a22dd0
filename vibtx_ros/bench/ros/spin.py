# SPDX-License-Identifier: Apache-2.0
"""
Executor choice for the benchmark entry points, from ``VIBTX_EXECUTOR``.

``VIBTX_EXECUTOR`` (environment variable; a node parameter cannot choose the
executor that spins the node): ``events`` (default, as the shipped nodes
run) or ``single`` (``SingleThreadedExecutor``), both through
:func:`vibtx_ros.nodes.rclpy_helpers.spin_node`.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable

from rclpy.node import Node

from vibtx_ros.nodes.rclpy_helpers import spin_node

__all__ = ['EXECUTORS', 'env_choice', 'executor_name', 'spin_from_env']

EXECUTORS = ('events', 'single')


def env_choice(var: str, choices: tuple[str, ...]) -> str:
    """
    Return the value of environment variable ``var``, the first choice when unset or empty.

    Raises
    ------
    ValueError
        If the variable holds anything but one of ``choices``.
    """
    name = os.environ.get(var, '') or choices[0]
    if name not in choices:
        raise ValueError(f'{var}={name!r}: must be one of {choices}')
    return name


def executor_name() -> str:
    """Return the executor ``VIBTX_EXECUTOR`` selects (see :func:`env_choice`)."""
    return env_choice('VIBTX_EXECUTOR', EXECUTORS)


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
        The exit code of :func:`~vibtx_ros.nodes.rclpy_helpers.spin_node`.
    """
    try:
        name = executor_name()
    except ValueError as exc:
        print(f'error: {exc}', file=sys.stderr, flush=True)
        return 2
    return spin_node(factory, args, executor=name)
