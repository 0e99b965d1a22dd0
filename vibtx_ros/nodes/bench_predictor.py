"""
bench_predictor: the seat_predictor node under a chosen executor and input path.

The node benchmark's entry point (``python -m vibtx_ros.nodes.bench_predictor
--ros-args -p model_config:=tractor.yaml ...``): exactly the seat_predictor
node, spun by the executor ``VIBTX_EXECUTOR`` names (``events``, the
default, as ``ros2 run vibtx_ros seat_predictor`` runs it; ``single``;
``events-bounded``, see :mod:`vibtx_ros.nodes.bench_spin`), with the input
path ``VIBTX_CALLBACK`` names:

* ``node`` (default): the node's own callbacks, unchanged;
* ``fast``: :class:`vibtx_ros.nodes.fast_input.FastSeatPredictorNode`, the
  cheaper input path proposed for the node (same predictions).
"""

from __future__ import annotations

import os
import sys

from vibtx_ros.nodes.bench_spin import spin_from_env

__all__ = ['CALLBACKS', 'main', 'node_factory']

CALLBACKS = ('node', 'fast')


def node_factory():
    """
    Return the node class ``VIBTX_CALLBACK`` selects.

    Raises
    ------
    ValueError
        If the variable holds anything but one of :data:`CALLBACKS`.
    """
    name = os.environ.get('VIBTX_CALLBACK', 'node') or 'node'
    if name == 'node':
        from vibtx_ros.nodes.seat_predictor import SeatPredictorNode
        return SeatPredictorNode
    if name == 'fast':
        from vibtx_ros.nodes.fast_input import FastSeatPredictorNode
        return FastSeatPredictorNode
    raise ValueError(f'VIBTX_CALLBACK={name!r}: must be one of {CALLBACKS}')


def main(args=None) -> None:
    """Run the seat_predictor node with the executor and input path from the environment."""
    try:
        factory = node_factory()
    except ValueError as exc:
        print(f'error: {exc}', file=sys.stderr, flush=True)
        raise SystemExit(2) from None
    raise SystemExit(spin_from_env(factory, args))


if __name__ == '__main__':
    main()
