# SPDX-License-Identifier: Apache-2.0
"""
Time-domain truth: the simulator the sample bags and the tests are made with.

:mod:`~vibtx_ros.sim.simulator` drives a model with the test scenarios (field tests over
an ISO 8608 track), from its parts: :mod:`~vibtx_ros.sim.time_integration` (the exact
discretization of a coupled model), :mod:`~vibtx_ros.sim.excitation` (track, hitch
forces), :mod:`~vibtx_ros.sim.simulated_model` (the perturbed model, its hashes),
:mod:`~vibtx_ros.sim.sensor_recording` and :mod:`~vibtx_ros.sim.output_sensors` (what the
sensors record). It imports the core (dynamics, signal, bagio) and the engine; jobs,
commands, benchmarks and tests import it; the core never does.
"""
