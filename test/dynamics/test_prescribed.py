# SPDX-License-Identifier: Apache-2.0
"""Prescribed-motion inputs: IMUs on the front axle and the frame drive model DoFs directly."""

from __future__ import annotations

import re

import numpy as np
import pytest

from vibtx_ros.cli import main
from vibtx_ros.dynamics import partition
from vibtx_ros.dynamics.config import load_model
from vibtx_ros.dynamics.model import MatrixModel
from vibtx_ros.dynamics.models.tractor import TractorParams
from vibtx_ros.dynamics.partition import Partition
from vibtx_ros.dynamics.system import promote
from vibtx_ros.errors import ModelError

F = np.linspace(0.2, 30.0, 120)
LAYOUTS = ('tractor_axle_frame', 'rear_mounted_axle_frame', 'rear_mounted_frame')


def _road_seat(road, ch, f):
    kind = 'transmissibility' if ch.motion else 'inertance'
    return road.frf('seat', ch.name, kind, f)[0], kind


@pytest.mark.parametrize('config', LAYOUTS)
def test_sensor_layout_reproduces_the_machine_on_its_road(config):
    # Truth: the machine with its wheels on the road (another partition of the same M, C, K).
    # The seat per unit road input equals the sum over the sensors of (seat per sensor, with
    # the sensed DoFs prescribed) x (sensor per road input): the prescribed DoFs' motion is all
    # the seat needs.
    model = load_model(config)
    road = model.road_model()
    H = model.frf_to_output(F)
    for rc in road.channels:
        truth, kind = _road_seat(road, rc, F)
        pred = np.zeros_like(truth)
        for k, ch in enumerate(model.channels):
            if ch.motion:
                pred += H[:, k] * road.frf(ch.dof, rc.name, kind, F)[0]
            elif ch.name == rc.name:
                pred += H[:, k]
        np.testing.assert_allclose(pred, truth, rtol=0, atol=1e-10 * np.abs(truth).max())


def test_frame_imus_make_the_seat_a_base_excited_oscillator():
    # Analytic: with the frame prescribed at F and R the seat is m1 on k1, c1 over the frame
    # point under it, z_S = R.z + (x_seat - x_R) / (x_F - x_R) (F.z - R.z).
    model = load_model('rear_mounted_frame')
    p = TractorParams.from_mapping(model.config['substructures']['tractor']['params'])
    w = 2 * np.pi * F
    base = (p.k1 + 1j * w * p.c1) / (p.k1 + 1j * w * p.c1 - w ** 2 * p.m1)
    s = (p.x_seat - p.x_rear_axle) / (p.x_front_axle - p.x_rear_axle)
    H = model.frf_to_output(F, ['front_frame', 'rear_frame'])
    np.testing.assert_allclose(H[:, 0], s * base, rtol=1e-10)
    np.testing.assert_allclose(H[:, 1], (1 - s) * base, rtol=1e-10)
    f, z = model.modes()
    assert f[0] == pytest.approx(np.sqrt(p.k1 / p.m1) / (2 * np.pi), rel=1e-9)


def test_promotion_does_not_depend_on_the_coordinate_it_replaces():
    # R.z may replace z2 (the rule) or th2 (z2 kept): the same mechanics, the same seat FRFs.
    model = load_model('tractor_axle_frame')
    sys_ = model.system
    other = promote(sys_, ['tractor.R.z'], keep=['tractor.z2', 'tractor.z1', 'tractor.zF',
                                                'tractor.zR'])
    assert 'tractor.th2' not in other.dofs and 'tractor.z2' in other.dofs
    alt = MatrixModel(other, model.grounded, model.inputs, model.output, 'alt')
    np.testing.assert_allclose(alt.frf_to_output(F), model.frf_to_output(F), rtol=1e-10)
    assert model.coordinates.meta['promoted'] == {'tractor.R.z': 'tractor.z2'}


def test_unmeasured_road_input_that_reaches_the_seat_is_refused():
    model = load_model('tractor_axle_frame')
    rear_only = tuple(i for i in model.inputs if i.name == 'rear_frame')
    with pytest.raises(ModelError, match=r'unmeasured ground input tractor\.zF') as err:
        MatrixModel(model.system, model.grounded, rear_only, model.output, 'one_imu')
    assert '\n' not in str(err.value)


BAD = {
    'missing': ('{field: linear_acceleration.z, dof: tractor.Q.z}',
                r"'tractor\.Q\.z' is not a DoF of the coupled model"),
    'ground': ('{field: linear_acceleration.z, dof: tractor.zF}',
               r"'tractor\.zF' is a ground DoF"),
    'held': ('{field: linear_acceleration.z, dof: rear_machine.P.x}',
             r"'rear_machine\.P\.x' is held \(grounded\)"),
    'output': ('{field: linear_acceleration.z, dof: tractor.z1}', r'is the output'),
}


def _layout(tmp_path, name, *channels):
    inputs = '\n'.join(
        f'  - {{name: s{k}, topic: s{k}/imu, msg_type: sensor_msgs/msg/Imu, '
        f'quantity: prescribed_acceleration, channels: [{ch}]}}' for k, ch in enumerate(channels))
    path = tmp_path / f'{name}.yaml'
    path.write_text(f'include: rear_mounted.yaml\nname: {name}\ninputs: !replace\n{inputs}\n')
    return path


class _Run:
    def __init__(self, code, err):
        self.returncode, self.stderr = code, err


@pytest.fixture
def _cli(capsys):
    def run(*args):
        code = main(list(args))
        return _Run(code, capsys.readouterr().err)
    return run


@pytest.mark.parametrize('case', sorted(BAD))
def test_bad_prescribed_dof_is_one_line_exit_2(tmp_path, case, _cli):
    channel, message = BAD[case]
    path = _layout(tmp_path, case, channel, '{field: linear_acceleration.z, dof: tractor.R.z}')
    r = _cli('modes', str(path))
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and f'{case}.yaml:' in lines[0]
    assert re.search(message, lines[0]), lines[0]


def test_two_inputs_on_one_dof_and_a_redundant_frame_point_are_refused(tmp_path, _cli):
    same = _layout(tmp_path, 'twice', '{field: linear_acceleration.z, dof: tractor.R.z}',
                   '{field: linear_acceleration.z, dof: tractor.R.z}')
    r = _cli('frf', str(same), '--input', 's0', '--output', 'seat')
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert "'tractor.R.z' is prescribed by inputs[0] (s0) already" in r.stderr
    three = _layout(tmp_path, 'three', '{field: linear_acceleration.z, dof: tractor.R.z}',
                    '{field: linear_acceleration.z, dof: tractor.F.z}',
                    '{field: linear_acceleration.z, dof: tractor.P.z}')
    r = _cli('dofs', str(three))
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert "'tractor.P.z' is determined by" in r.stderr
    one = _layout(tmp_path, 'one', '{field: linear_acceleration.z, dof: tractor.R.z}')
    r = _cli('modes', str(one))
    assert r.returncode == 2 and 'unmeasured ground input tractor.zF' in r.stderr


def _reach_by_closure(part, rtol=1e-9) -> dict[str, set[str]]:
    """Per free DoF, the prescribed DoFs linked to its group: boolean matrix closure."""
    from vibtx_ros.dynamics.system import as_dense

    link = np.zeros((part.sub.n, part.sub.n), dtype=bool)
    for m in 'MCK':
        a = as_dense(getattr(part.sub, m))
        d = np.sqrt(np.abs(np.diag(a)))
        link |= np.abs(a) > rtol * np.outer(d, d)
    f, g = part.f, part.g
    inner = link[np.ix_(f, f)] | np.eye(len(f), dtype=bool)
    while True:   # reachability among free DoFs: square until nothing new
        grown = (inner.astype(int) @ inner.astype(int)) > 0
        if (grown == inner).all():
            break
        inner = grown
    to_fixed = inner.astype(int) @ link[np.ix_(f, g)].astype(int) > 0
    return {d: {part.fixed_names[j] for j in np.flatnonzero(to_fixed[i])}
            for i, d in enumerate(part.free_names)}


@pytest.mark.parametrize('dense', [True, False], ids=['dense-links', 'sparse-graph'])
@pytest.mark.parametrize('config', ['tractor', 'rear_mounted', 'tractor_axle_frame'])
def test_reaching_is_the_closure_of_the_links_and_a_union_over_several(config, dense,
                                                                       monkeypatch):
    """Partition.reaching (both paths: dense links, sparse graph) against a closure."""
    monkeypatch.setattr(partition, 'DENSE_LINKS', 10**6 if dense else -1)
    part = load_model(config).state_space.part
    part = Partition(part.sub, part.fixed_names)  # links not built yet: the path chosen
    want = _reach_by_closure(part)
    assert any(want.values())
    for d in part.free_names:
        assert part.reaching(d) == want[d], d
    some = list(part.free_names[::3])
    assert part.reaching(some) == set().union(*(want[d] for d in some))
    assert part.reaching([]) == set()
