# SPDX-License-Identifier: Apache-2.0
"""
The paper's Fig. 5 statements (§4.1) on the tractor model, and what they decide.

§4.1: "at the frequency of about 2 Hz, the amplification on the seat of the rear
wheel displacement is higher than that of the front wheel [...] at around 1.5 Hz
the front axle suspension seems to increase the transmissibility", and "a
significant amplification of the displacement of the two wheels for some
frequency range". These statements, with the 40/60 front/rear weight split of
hitch-and-implement-data.md, decide which axle the paper's l2 = 1.68 m and
l3 = 1.16 m belong to (models.tractor docstring): the tests check that the
chosen assignment satisfies them and the swapped one does not.

The transmissibilities are computed two ways: ``MatrixModel.frf_to_output``
(seat acceleration per ground acceleration) and a direct solve of the
equations of motion written out here from the paper's Fig. 1 topology.
"""

from dataclasses import replace

import numpy as np
import pytest
from numpy.testing import assert_allclose

from vibtx_ros.dynamics.config import load_model
from vibtx_ros.dynamics.models.tractor import TractorParams, build_tractor, carried_masses

F = np.linspace(0.3, 10.0, 1941)  # Hz, 5 mHz steps


def _direct(p: TractorParams) -> dict[str, np.ndarray]:
    """|z1/zF|, |z1/zR|, |z2/zF|, |z2/zR| from the free-body equations of Fig. 1."""
    xs, xf, xr = p.x_seat, p.x_front_axle, p.x_rear_axle
    s = 2j * np.pi * F
    k1, k2, k3, k4 = (p.k1 + s * p.c1, p.k2 + s * p.c2, p.k3 + s * p.c3, p.k4 + s * p.c4)
    z = np.zeros_like(s)
    # unknowns z1, z2, th2, z3; seat spring on z1 - (z2 - xs th2), rear tyre on
    # (z2 - xr th2) - zR, front suspension on (z2 - xf th2) - z3, front tyre on z3 - zF
    A = np.array([
        [s * s * p.m1 + k1, -k1, k1 * xs, z],
        [-k1, s * s * p.m2 + k1 + k2 + k3, -k1 * xs - k2 * xr - k3 * xf, -k3],
        [k1 * xs, -k1 * xs - k2 * xr - k3 * xf,
         s * s * p.I2 + k1 * xs ** 2 + k2 * xr ** 2 + k3 * xf ** 2, k3 * xf],
        [z, -k3, k3 * xf, s * s * p.m3 + k3 + k4],
    ]).transpose(2, 0, 1)
    bF = np.stack([z, z, z, k4], axis=1)[..., None]
    bR = np.stack([z, k2, -k2 * xr, z], axis=1)[..., None]
    uF, uR = np.linalg.solve(A, bF)[..., 0], np.linalg.solve(A, bR)[..., 0]
    return {'z1F': abs(uF[:, 0]), 'z1R': abs(uR[:, 0]), 'z2F': abs(uF[:, 1]),
            'z2R': abs(uR[:, 1])}


@pytest.fixture(scope='module')
def model():
    return load_model('tractor')


@pytest.fixture(scope='module')
def params(model):
    return TractorParams(**model.substructures['tractor'].meta['params'])


def _peak(x: np.ndarray) -> float:
    return float(F[int(np.argmax(x))])


def _at(x: np.ndarray, f: float) -> float:
    return float(np.interp(f, F, x))


def test_model_frf_matches_free_body_equations(model, params):
    T = np.abs(model.frf_to_output(F, ['front_wheel', 'rear_wheel']))
    d = _direct(params)
    assert_allclose(T[:, 0], d['z1F'], rtol=1e-9)
    assert_allclose(T[:, 1], d['z1R'], rtol=1e-9)


def test_fig5_seat_peaks_near_1_5_hz_front_and_2_hz_rear(params):
    d = _direct(params)
    assert 1.3 <= _peak(d['z1F']) <= 1.8, _peak(d['z1F'])   # "around 1.5 Hz"
    assert 1.8 <= _peak(d['z1R']) <= 2.4, _peak(d['z1R'])   # "about 2 Hz"


def test_fig5_rear_exceeds_front_at_2_hz_and_front_dominates_at_1_5_hz(params):
    d = _direct(params)
    assert _at(d['z1R'], 2.0) > 1.5 * _at(d['z1F'], 2.0)
    assert _at(d['z1F'], 1.5) > _at(d['z1R'], 1.5)


def test_fig5_both_wheels_amplified_on_frame_and_seat(params):
    d = _direct(params)
    for key, x in d.items():
        assert x.max() > 1.5, key         # "significant amplification"
        assert x[-1] < 0.5, key            # isolation well above the suspension modes


def test_static_transmissibility_is_the_lever_rule(model, params):
    """At f -> 0 the frame is a rigid beam on its axles: z(x) = zR + (x - xr)/(xf - xr) dz."""
    xs, xf, xr = params.x_seat, params.x_front_axle, params.x_rear_axle
    T = model.frf_to_output([1e-4], ['front_wheel', 'rear_wheel'])[0]
    assert_allclose(T.real, [(xs - xr) / (xf - xr), (xf - xs) / (xf - xr)], rtol=1e-6)


def test_swapped_axles_contradict_fig5(params):
    """l2 at the rear and l3 at the front move the peaks to ~1.3 Hz and ~2.6 Hz."""
    swapped = replace(params, x_front_axle=-params.x_rear_axle,
                      x_rear_axle=-params.x_front_axle)
    d = _direct(swapped)
    assert _peak(d['z1F']) < 1.45 and _peak(d['z1R']) > 2.45
    ok_front = 1.3 <= _peak(d['z1F']) <= 1.8
    ok_rear = 1.8 <= _peak(d['z1R']) <= 2.4
    assert not (ok_front and ok_rear)


@pytest.mark.parametrize('x_seat', [-0.28, 0.28])
def test_fig5_holds_with_the_seat_on_either_side_of_the_cog(params, x_seat):
    d = _direct(replace(params, x_seat=x_seat))
    assert 1.3 <= _peak(d['z1F']) <= 1.8
    assert 1.8 <= _peak(d['z1R']) <= 2.4
    assert _at(d['z1R'], 2.0) > _at(d['z1F'], 2.0)


def test_weight_split_is_40_60(params):
    m = carried_masses(params)
    rear = m['k2'] / (params.m1 + params.m2)
    assert 0.55 <= rear <= 0.65, rear   # data file: ~40 % front / 60 % rear
    swapped = replace(params, x_front_axle=-params.x_rear_axle,
                      x_rear_axle=-params.x_front_axle)
    assert carried_masses(swapped)['k2'] / (params.m1 + params.m2) < 0.45


def test_damping_ratios_in_the_stated_ranges(params):
    """c1..c4 of tractor.yaml against the ranges of the data file (seat, tyres)."""
    from vibtx_ros.dynamics.models.tractor import damping_ratios

    z = damping_ratios(params)
    assert 0.25 <= z['c1'] <= 0.4
    assert 0.04 <= z['c2'] <= 0.10 and 0.04 <= z['c4'] <= 0.10
    assert 0.1 <= z['c3'] <= 0.4


def test_coupling_points_move_with_the_frame(params):
    """tractor.P.z = z2 - x_P th2, P.ry = th2 (and A): the rigid-frame kinematics."""
    sub = build_tractor(params)
    T = sub.constraint.T.toarray()
    names = list(sub.constraint.dofs)
    u = np.array([0.1, 0.02, 0.003, -0.01, 0.0, 0.0])   # z1 z2 th2 z3 zF zR
    allu = dict(zip(names, T @ u, strict=True))
    assert allu['tractor.P.z'] == pytest.approx(0.02 - params.x_P * 0.003, rel=1e-12)
    assert allu['tractor.A.z'] == pytest.approx(0.02 - params.x_A * 0.003, rel=1e-12)
    assert allu['tractor.P.ry'] == allu['tractor.A.ry'] == pytest.approx(0.003)
    assert params.x_P < params.x_rear_axle < 0 < params.x_front_axle < params.x_A
