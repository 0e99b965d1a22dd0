# SPDX-License-Identifier: Apache-2.0
"""
seat_predictor_lifecycle: the seat_predictor as a managed (lifecycle) node.

The same wiring as :mod:`vibtx_ros.nodes.seat_predictor`
(:class:`~vibtx_ros.nodes.seat_predictor.SeatPredictorWiring`), on the transitions a
lifecycle manager (Nav2's, or any client of the ``lifecycle_msgs`` services
``<node>/change_state`` and ``<node>/get_state``) drives:

* **configure**: read the parameters as they are now (``-p``, params file, or set while
  unconfigured), load the model, build the impulse responses, create the publishers
  (lifecycle publishers: silent unless active). A bad parameter or model fails the
  transition (back to *unconfigured*, the reason on the log), it does not end the node.
* **activate**: subscribe to the inputs, start the health and diagnostics timers; from
  now on predictions flow.
* **deactivate**: destroy the subscriptions and timers; nothing is heard or published.
  Activating again starts a new stream (the engine resets on the stamp gap).
* **cleanup**: destroy the publishers and drop the model (the *unconfigured* state).
* **shutdown**: from any state, the same clean-up.

Without a manager, ``ros2 run vibtx_ros seat_predictor`` keeps working as before (the
plain node configures and activates itself); this executable waits in *unconfigured*.
"""

from __future__ import annotations

from rcl_interfaces.msg import SetParametersResult
from rclpy.lifecycle import LifecycleNode, State, TransitionCallbackReturn

from vibtx_ros.errors import VibtxError
from vibtx_ros.nodes.rclpy_helpers import spin_node
from vibtx_ros.nodes.seat_predictor import SeatPredictorWiring
from vibtx_ros.engine.predictor_settings import NODE_SETTINGS

__all__ = ['SeatPredictorLifecycleNode', 'main']


class SeatPredictorLifecycleNode(SeatPredictorWiring, LifecycleNode):
    """The seat predictor, configured and activated by a lifecycle manager."""

    def __init__(self):
        super().__init__('seat_predictor')
        # every parameter may change while unconfigured (the next configure reads it);
        # once configured, only the run-time ones (as the plain node's read-only rule)
        self._configured = False
        self.predictor = None
        self._declare(NODE_SETTINGS.unfixed())
        self.add_on_set_parameters_callback(self._only_unconfigured)
        self.get_logger().info('unconfigured: waiting for configure (lifecycle_msgs '
                               f'{self.get_fully_qualified_name()}/change_state)')

    def _only_unconfigured(self, params) -> SetParametersResult:
        fixed = [p.name for p in params if p.name in NODE_SETTINGS
                 and not NODE_SETTINGS[p.name].runtime]
        if fixed and self._configured:
            return SetParametersResult(successful=False, reason=(
                f'{", ".join(fixed)}: read at configure; change it while unconfigured '
                '(cleanup first)'))
        return SetParametersResult(successful=True)

    def _make_publisher(self, cls, topic, qos, **kw):
        return self.create_lifecycle_publisher(cls, topic, qos, **kw)

    def _current(self) -> dict:
        """Return the parameters as they are now, checked against the table."""
        values = {s.name: s.normalize(self.get_parameter(s.name).value) for s in NODE_SETTINGS}
        NODE_SETTINGS.check(values, label=lambda n: f'parameter {n}')
        return values

    def on_configure(self, state: State) -> TransitionCallbackReturn:
        """Load the model and build the impulse responses and publishers."""
        try:
            self._setup(self._current())
        except (VibtxError, ValueError) as exc:
            self.get_logger().error(f'configure failed: {exc}')
            return TransitionCallbackReturn.FAILURE
        self._configured = True
        self.get_logger().info('configured: model and impulse responses built')
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: State) -> TransitionCallbackReturn:
        """Subscribe to the inputs and start the timers."""
        self._start()
        self.get_logger().info('active: subscribed to '
                               + ', '.join(self._resolved[i.name]
                                           for i in self.predictor.inputs))
        return super().on_activate(state)

    def on_deactivate(self, state: State) -> TransitionCallbackReturn:
        """Stop hearing inputs and publishing."""
        self._stop()
        self.get_logger().info(f'inactive: {self.predictor.published} predictions published')
        return super().on_deactivate(state)

    def on_cleanup(self, state: State) -> TransitionCallbackReturn:
        """Drop the publishers and the model."""
        if self._configured:
            self._teardown()
            self._configured = False
        self.get_logger().info('cleaned up: unconfigured')
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: State) -> TransitionCallbackReturn:
        """Clean up from any state."""
        return self.on_cleanup(state)


def main(args=None) -> None:
    """Run the lifecycle seat_predictor (``ros2 run vibtx_ros seat_predictor_lifecycle``)."""
    raise SystemExit(spin_node(SeatPredictorLifecycleNode, args))


if __name__ == '__main__':
    main()
