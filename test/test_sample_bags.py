"""The sample bags in bags/ hold what bags/README.md says they hold."""

import json

import numpy as np
import pytest

from vibtx_ros import bagio
from vibtx_ros.resources import bag_path

IMU, WRENCH = 'sensor_msgs/msg/Imu', 'geometry_msgs/msg/WrenchStamped'
BAGS = {
    'tractor': ['front_wheel/accel', 'rear_wheel/accel', 'seat/accel'],
    'rear_mounted': ['front_wheel/accel', 'rear_wheel/accel', 'hitch/wrench', 'seat/accel'],
    'trailed': ['front_wheel/accel', 'rear_wheel/accel', 'trailer_wheel/accel', 'seat/accel'],
    'rear_mounted_seat_damping_1.5': ['front_wheel/accel', 'rear_wheel/accel',
                                      'hitch/wrench', 'seat/accel'],
}


@pytest.mark.parametrize('name', sorted(BAGS))
def test_sample_bag_contents(name):
    bag = bag_path(name)
    summary = bagio.bag_summary(bag)
    assert summary.storage == 'mcap' and summary.compression == 'storage:zstd'
    assert summary.version == 9
    assert sorted(summary.topics) == sorted('/' + t for t in BAGS[name])
    params = json.loads(summary.custom['vibtx.simulate'])
    # bags recorded before issue 12 name the sample rate 'rate'
    assert params.get('fs', params.get('rate')) == 500.0 and params['duration'] == 20.0
    assert params['reduced'] is False and params['profile_class'] == 'C'
    assert summary.custom['vibtx.command'].startswith(f'vibtx simulate {params["config"]} ')
    req = {t: (['wrench.force.z', 'wrench.force.x', 'wrench.torque.y'] if 'wrench' in t
               else ['linear_acceleration.z']) for t in BAGS[name]}
    data = bagio.read_fields(bag, req, types={t: WRENCH if 'wrench' in t else IMU
                                              for t in BAGS[name]})
    for topic in BAGS[name]:
        got = data[topic]
        assert got.counts == {'read': 10000, 'decoded': 10000, 'bad': 0}
        np.testing.assert_allclose(got.stamps, np.arange(10000) / 500.0, rtol=0, atol=1e-9)
        np.testing.assert_array_equal(got.receive_times, got.stamps)
        assert np.isfinite(got.values).all()
    if 'hitch/wrench' in BAGS[name]:
        v = data['hitch/wrench'].values
        np.testing.assert_allclose(np.sqrt(np.mean(v[:, :2] ** 2, axis=0)), 500.0, rtol=1e-9)
        assert not v[:, 2].any()
    front = data['front_wheel/accel'].values[:, 0]
    rear = data['rear_wheel/accel'].values[:, 0]
    lag = 710  # wheelbase 2.84 m at 2 m/s, 500 Hz
    np.testing.assert_allclose(rear[lag:], front[:-lag], rtol=0, atol=1e-9 * np.abs(front).max())
    seat = data['seat/accel'].values[:, 0]
    assert 0.3 < np.sqrt(np.mean(seat ** 2)) < 3.0  # m/s^2, a tractor seat on a class C track
