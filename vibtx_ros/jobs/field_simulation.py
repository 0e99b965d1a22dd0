# SPDX-License-Identifier: Apache-2.0
"""
The ``vibtx simulate`` use-case: record a simulated field test as a rosbag2 bag.

:func:`simulate_bag` checks and locks the bag target before any work
(:class:`~vibtx_ros.files.outputs.SafeOutput`), loads the model, simulates the scenario
(:func:`~vibtx_ros.sim.simulator.simulate_scenario`), writes the topics with the scenario
settings in the bag's ``custom_data`` (``vibtx.simulate``, and ``vibtx.command`` when
given) and returns a :class:`SimulationRun`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vibtx_ros import bagio
from vibtx_ros.dynamics.config import load_model
from vibtx_ros.sensors.layout import sensor_layout
from vibtx_ros.files.jsonio import dumps
from vibtx_ros.files.outputs import SafeOutput
from vibtx_ros.resources import config_path
from vibtx_ros.sim.simulator import simulate_scenario

__all__ = ['COMMAND', 'SimulationRun', 'simulate_bag']

COMMAND = 'vibtx simulate'
"""The writer named in the refusals of :class:`~vibtx_ros.files.outputs.SafeOutput`."""


@dataclass(frozen=True)
class SimulationRun:
    """
    What one ``vibtx simulate`` recorded.

    Parameters
    ----------
    bag : pathlib.Path
        The bag written.
    model : str
        The model's name.
    params : dict
        The scenario settings recorded in the bag (``vibtx.simulate``).
    seat_rms : float
        R.m.s. of the true seat acceleration, m/s^2.
    """

    bag: Path
    model: str
    params: dict
    seat_rms: float


def simulate_bag(config: str | Path, out: str | Path, *, scenario: dict,
                 perturb: dict | None = None, orientations: dict | None = None,
                 reduced: bool = False, sensors: str = 'ideal', storage: str = 'mcap',
                 compression: str | None = None, command: str = '') -> SimulationRun:
    """
    Simulate a field test of the config's model and write it as a new bag ``out``.

    Parameters
    ----------
    config : str or pathlib.Path
        The model config (name or path).
    out : str or pathlib.Path
        The bag directory to create (checked and locked before any work).
    scenario : dict
        The checked scenario settings (:data:`vibtx_ros.sim.simulator.SCENARIO`).
    perturb : dict, optional
        Config key -> factor.
    orientations : dict, optional
        Input (or seat) name -> quaternion ``[x, y, z, w]`` of its IMU.
    reduced : bool
        Simulate the reduced (Craig-Bampton) model.
    sensors : str
        The sensor preset's name, recorded with the settings.
    storage, compression : str
        The rosbag2 storage plugin and compression
        (:func:`~vibtx_ros.bagio.write_topics`).
    command : str
        The command line to record as ``vibtx.command`` (empty: none).

    Returns
    -------
    SimulationRun
        The bag written and what it holds.
    """
    output = SafeOutput(out, kind='bag', command=COMMAND,
                        inputs=[config_path(config).resolve()])
    with output:
        model = load_model(config, reduce=reduced)
        sensor_layout(model)  # its mountings checked at load, before the simulation
        res = simulate_scenario(model, perturb=perturb or None, orientations=orientations,
                                **scenario)
        params = dict(res.params, config=str(config), sensors=sensors)
        custom = {'vibtx.simulate': dumps(params, indent=None, sort_keys=True)}
        if command:
            custom['vibtx.command'] = command
        bagio.write_topics(output.path, res.topics, storage=storage,
                           compression=compression, custom_data=custom)
        output.commit()
    seat = res.seat_true
    return SimulationRun(output.target, res.model.name, params,
                         float(np.sqrt(np.mean(seat ** 2))))
