"""
The installed executables' entry points: signals handled before the node's imports.

``ros2 run vibtx_ros seat_predictor`` runs a console script that imports its entry point's
module first. The node modules import rclpy, numpy and scipy (3-5 s on a loaded 2-core
machine), and a SIGINT/SIGTERM in that time would end the process by the default action
(killed by SIGTERM, or a ``KeyboardInterrupt`` traceback for SIGINT). These entry points
install the handlers of :mod:`vibtx_ros.interrupt` first and then import the node, so a
signal at any moment of the start is a clean stop: exit 0, nothing created.
"""

from __future__ import annotations

import importlib

from vibtx_ros import blas, interrupt

__all__ = ['seat_predictor', 'transmissibility_analyzer']


def _run(module: str) -> int:
    """Import ``vibtx_ros.nodes.<module>`` and run its ``main`` under the signal handlers."""
    blas.apply()  # the product's BLAS thread policy (vibtx_ros.blas), before numpy loads
    with interrupt.handle_signals():
        try:
            importlib.import_module(f'vibtx_ros.nodes.{module}').main()
        except KeyboardInterrupt:
            pass    # stopped before the node was built (or after it ended): nothing to finish
    return 0


def seat_predictor() -> int:
    """Run ``ros2 run vibtx_ros seat_predictor``."""
    return _run('seat_predictor')


def transmissibility_analyzer() -> int:
    """Run ``ros2 run vibtx_ros transmissibility_analyzer``."""
    return _run('transmissibility_analyzer')
