# SPDX-License-Identifier: Apache-2.0
"""
Time-domain truth: the simulator the sample bags and the tests are made with.

:mod:`~vibtx_ros.sim.simulator` discretizes a coupled model exactly and drives it with
the test scenarios. It imports the core (dynamics, signal, bagio) and the engine; jobs,
commands, benchmarks and tests import it; the core never does.
"""
