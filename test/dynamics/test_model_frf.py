# SPDX-License-Identifier: Apache-2.0
"""
MatrixModel.frf_to_output: modal superposition against the direct solve and closed forms.

Truths: the per-line complex solve of the dynamic stiffness (a different
method), and the closed-form transmissibility of a single DoF seat.
"""

import numpy as np
import pytest

from vibtx_ros.dynamics.config import load_model
from vibtx_ros.dynamics.model import Channel, MatrixModel, InputSpec, OutputSpec
from vibtx_ros.dynamics.system import Substructure
from vibtx_ros.errors import ModelError

F = np.linspace(0.0, 250.0, 2001)   # Hz: 0 to the Nyquist line of 500 Hz


@pytest.mark.parametrize('config', ['tractor', 'rear_mounted', 'front_mounted', 'trailed'])
def test_modal_equals_direct_for_every_shipped_model(config):
    model = load_model(config)
    direct = model.frf_to_output(F, method='direct')
    modal = model.frf_to_output(F, method='modal')
    peak = np.abs(direct).max(axis=0)
    assert np.max(np.abs(modal - direct) / peak) < 1e-9
    # 'auto' checks itself against three direct lines and keeps the modal answer.
    np.testing.assert_array_equal(model.frf_to_output(F), modal)
    sub = model.frf_to_output(F[::7], [model.channels[-1].name])
    np.testing.assert_allclose(sub[:, 0], modal[::7, -1], rtol=1e-12, atol=1e-12 * peak[-1])


def _seat(m=88.0, k=16e3, c=712.0, seat_mass=None):
    K = k * np.array([[1.0, -1.0], [-1.0, 1.0]])
    C = c * np.array([[1.0, -1.0], [-1.0, 1.0]])
    sub = Substructure('q', ('q.z', 'q.zg'), np.diag([m if seat_mass is None else seat_mass,
                                                      0.0]), C, K)
    ground = InputSpec('ground', 'ground/accel', 'sensor_msgs/msg/Imu', 'ground_acceleration',
                       (Channel('ground', 'ground', 'linear_acceleration.z', 'q.zg',
                                'ground_acceleration'),))
    return MatrixModel(sub, ('q.zg',), (ground,),
                        OutputSpec('seat', 'q.z', 'seat/accel_predicted', 'seat/accel'), 'sdof')


def test_single_dof_seat_closed_form():
    m, k, c = 88.0, 16e3, 712.0
    w = 2 * np.pi * F
    exact = (k + 1j * w * c) / (k - m * w ** 2 + 1j * w * c)
    for method in ('auto', 'modal', 'direct'):
        got = _seat(m, k, c).frf_to_output(F, method=method)[:, 0]
        np.testing.assert_allclose(got, exact, rtol=1e-12, atol=1e-14)


def test_massless_output_falls_back_to_direct():
    """A zero mass: no modal decomposition; 'auto' solves directly, 'modal' says why."""
    model = _seat(seat_mass=0.0)
    direct = model.frf_to_output(F[1:], method='direct')
    np.testing.assert_array_equal(model.frf_to_output(F[1:]), direct)
    with pytest.raises(ModelError, match="method='direct'"):
        model.frf_to_output(F, method='modal')
    with pytest.raises(ModelError, match='must be'):
        model.frf_to_output(F, method='fast')
