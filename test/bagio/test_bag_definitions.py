# SPDX-License-Identifier: Apache-2.0
"""
A default read decodes with the bag's own message definitions, and gives Jazzy's bits.

The truth is rosbags' Jazzy typestore (``get_typestore(Stores.ROS2_JAZZY)``, what
:func:`vibtx_ros.bagio.read_fields` used before): passed explicitly, it must give the same
stamps and values, bit for bit, as the default read from the bag's MCAP schemas, on every
shipped bag. The default read must not build that store (importing every distribution's
message classes, ~0.35 s a process): checked in a fresh process. Bags without definitions
(rosbag2 Foxy..Humble SQLite) fall back to Jazzy's: ``test_bag_edges.py``.
"""

import json
import subprocess
import sys

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from conftest import REPO
from vibtx_ros import bagio
from vibtx_ros.dynamics.config import load_config, model_from_config

BAGS = REPO / 'bags'
SHIPPED = sorted(p.name for p in BAGS.iterdir() if (p / 'metadata.yaml').is_file())


def _requests(name: str) -> dict[str, list[str]]:
    """Every topic of the bag's own config, each with its fields as the config reads them."""
    model = model_from_config(load_config(_config(name)))
    req: dict[str, list[str]] = {}
    for inp in model.inputs:
        req.setdefault(inp.topic, []).extend(c.field for c in inp.channels)
    req.setdefault(model.output.measured_topic, []).append(model.output.field)
    return {t: sorted(set(f)) for t, f in req.items()}


def _config(name: str) -> str:
    """Return the config the bag records (``vibtx.simulate``)."""
    custom = bagio.bag_summary(BAGS / name).custom
    return json.loads(custom['vibtx.simulate'])['config']


@pytest.mark.parametrize('name', SHIPPED)
def test_the_bags_definitions_give_the_jazzy_stores_bits(name):
    req = _requests(name)
    own = bagio.read_fields(BAGS / name, req, strict=True)
    jazzy = bagio.read_fields(BAGS / name, req, strict=True,
                              typestore=get_typestore(Stores.ROS2_JAZZY))
    for topic in req:
        a, b = own[topic], jazzy[topic]
        assert a.values.shape[0] > 100 and a.fields == b.fields, topic
        assert np.array_equal(a.stamps, b.stamps) and np.array_equal(a.values, b.values), topic
        assert np.array_equal(a.receive_times, b.receive_times) and a.fast == b.fast, topic


def test_a_default_read_does_not_build_the_jazzy_store():
    code = ('import sys; from vibtx_ros import bagio; '
            f"bagio.read_fields({str(BAGS / 'rear_mounted')!r}, "
            "{'seat/accel': ['linear_acceleration.z']}, strict=True); "
            "print('rosbags.typesys.stores.ros2_jazzy' in sys.modules)")
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True, cwd=REPO).stdout.split()
    assert out == ['False'], out
