# SPDX-License-Identifier: Apache-2.0
"""UFF 58 export/import round trip."""

import numpy as np
import pyuff
import pytest
from numpy.testing import assert_array_equal

from vibtx_ros.dynamics.frf import FRF, receptance
from vibtx_ros.dynamics.system import Substructure
from vibtx_ros.dynamics.uff import read_uff58, write_uff58
from vibtx_ros.errors import ConfigError


def _frf():
    rng = np.random.default_rng(5)
    n = 4
    a = rng.standard_normal((n, n))
    sub = Substructure('t', ['tractor.z1', 'tractor.z2', 'rear_machine.O.ry', 'tractor.th2'],
                       np.diag([80.0, 3e3, 40.0, 900.0]), 10 * (a @ a.T + np.eye(n)),
                       1e5 * (a @ a.T + np.eye(n)))
    f = np.sort(rng.uniform(0.1, 40.0, 77))  # uneven lines, full double precision
    return receptance(sub, f, ['tractor.z1', 'rear_machine.O.ry', 'tractor.th2'],
                      ['tractor.z2', 'rear_machine.O.ry'])


def test_round_trip_is_exact(tmp_path):
    frf = _frf()
    for conv in (lambda h: h, FRF.to_inertance):
        src = conv(frf)
        path = tmp_path / f'{src.kind}.uff'
        write_uff58(path, src)
        back = read_uff58(path)
        assert back.outputs == src.outputs and back.inputs == src.inputs
        assert back.kind == src.kind
        assert_array_equal(back.f_hz, src.f_hz)
        assert_array_equal(back.data, src.data)


def test_file_is_standard_uff58(tmp_path):
    path = tmp_path / 'h.uff'
    write_uff58(path, _frf())
    sets = pyuff.UFF(str(path)).read_sets()
    assert len(sets) == 6 and all(s['type'] == 58 for s in sets)
    assert sets[0]['id2'].strip() == 'out=tractor.z1'
    assert sets[0]['func_type'] == 4 and sets[2]['id2'].strip() == 'out=rear_machine.O.ry'
    assert sets[2]['rsp_dir'] == 5  # ry


def test_errors(tmp_path):
    with pytest.raises(ConfigError, match='does not exist'):
        read_uff58(tmp_path / 'missing.uff')
    frf = _frf()
    long = FRF(frf.f_hz, frf.data[:, :1, :1], ['x' * 90], ['y'])
    with pytest.raises(ConfigError, match='76'):
        write_uff58(tmp_path / 'l.uff', long)
