# SPDX-License-Identifier: Apache-2.0
"""
The sensor layout: how the model's channels and outputs are read, apart from the physics.

``dynamics/`` says what a machine is (DoFs, matrices, FRFs, channels by DoF, quantity and
field, outputs as DoF combinations); this package says how its quantities are read on the
vehicle: how each channel's value comes from its message (a mounting: scale, direction,
gravity; :mod:`vibtx_ros.sensors.layout`), which measured topic and field is the seat's x, y
or z, which is the floor under the seat, and which model output predicts each
(:mod:`vibtx_ros.sensors.axes`). It imports ``dynamics`` and ``signal.mounting``; the engine,
the analysis, the simulator and the nodes import it, ``dynamics`` never does.
"""
