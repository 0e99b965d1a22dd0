# SPDX-License-Identifier: Apache-2.0
"""File and topic names made from channel names."""

import pytest

from vibtx_ros.files.slug import channel_slug, topic_slug


@pytest.mark.parametrize('name, file_slug, topic', [
    ('hitch:wrench.force.z', 'hitch_wrench_force_z', 'hitch_wrench_force_z'),
    ('front-wheel', 'front-wheel', 'front_wheel'),
    ('_seat:accel_', 'seat_accel', 'seat_accel'),
    ('a::b', 'a_b', 'a__b'),
    ('sitz:é.z', 'sitz_z', 'sitz___z'),
])
def test_channel_slug_for_files_and_topics(name, file_slug, topic):
    assert channel_slug(name) == file_slug
    assert topic_slug(name) == topic
