# SPDX-License-Identifier: Apache-2.0
"""
The sensor layout apart from the physics: how channels and outputs are read, once per model.

The physics (``load_model``) names the channels and knows nothing of mountings; the layout
(:mod:`vibtx_ros.sensors.layout`) reads them. Checked against names and unit directions
worked by hand, and against :class:`~vibtx_ros.signal.mounting.Mount` built directly.
"""

import textwrap

import pytest

from vibtx_ros.dynamics.config import load_model
from vibtx_ros.errors import ConfigError
from vibtx_ros.sensors.layout import sensor_layout
from vibtx_ros.signal.mounting import ORIENTATION, Mount


def _config(tmp_path, channels: str, gravity: str = 'orientation'):
    path = tmp_path / 'two_on_one.yaml'
    path.write_text(textwrap.dedent(f"""\
        include: rear_mounted_sensors.yaml
        name: two_on_one
        inputs:
          - name: front_axle
            gravity: {gravity}
            channels: {channels}
        """))
    return path


def test_two_channels_on_one_field_are_named_by_how_the_layout_reads_them(tmp_path):
    path = _config(tmp_path, '[{field: linear_acceleration, direction: [0, 1, 3], '
                             'dof: tractor.z3}, {field: linear_acceleration, '
                             'direction: [0.3, -0.2, 0.9], scale: -2.5, dof: tractor.th2}]')
    model = load_model(path)
    inp = next(i for i in model.inputs if i.name == 'front_axle')
    # by hand: [0, 1, 3] / sqrt(10) and [0.3, -0.2, 0.9] / sqrt(0.94), to 4 digits
    assert [c.name for c in inp.channels] == [
        'front_axle:dot(linear_acceleration - g, [0, 0.3162, 0.9487])',
        'front_axle:-2.5*dot(linear_acceleration - g, [0.3094, -0.2063, 0.9283])']
    layout = sensor_layout(model)
    built = (Mount('linear_acceleration', 1.0, (0, 1, 3), 'orientation'),
             Mount('linear_acceleration', -2.5, (0.3, -0.2, 0.9), 'orientation'))
    for got, want in zip(layout.mounts(inp), built, strict=True):
        assert (got.field, got.scale, got.gravity) == (want.field, want.scale, want.gravity)
        assert got.direction == pytest.approx(want.direction, rel=1e-15, abs=1e-16)
    assert [f'front_axle:{m.label}' for m in built] == [c.name for c in inp.channels]
    assert layout.reading(inp).fields == ('linear_acceleration.x', 'linear_acceleration.y',
                                          'linear_acceleration.z') + ORIENTATION
    assert sensor_layout(model) is layout          # built once per model (the hot path)


def test_a_model_built_in_code_reads_each_value_as_its_field():
    from analysis_support import sdof_model

    model = sdof_model()
    layout = sensor_layout(model)
    for inp in model.inputs:
        assert layout.mounts(inp) == tuple(Mount(c.field) for c in inp.channels)
        assert layout.reading(inp).identity
    seat = layout.output(model.output)
    assert seat.mount == Mount(model.output.field) and seat.measured_topic == 'seat/accel'
    assert seat.prediction_field == model.output.field


def test_the_physics_loads_a_bad_mounting_and_the_layout_refuses_it_with_its_line(tmp_path):
    path = _config(tmp_path, '[{field: linear_acceleration.z, scale: 0, dof: tractor.z3}]',
                   gravity='none')
    model = load_model(path)                       # the physics has no mounting to refuse
    assert model.channel('front_axle').dof == 'tractor.z3'
    with pytest.raises(ConfigError, match=r'two_on_one\.yaml:\d+: inputs\[0\]\.channels\[0\]: '
                                          r'scale 0\.0 of .* must be a non-zero'):
        sensor_layout(model)
