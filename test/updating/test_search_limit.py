# SPDX-License-Identifier: Apache-2.0
"""
An estimate at the limit of its search is said to be none (the tractor bag read as an occupant).

The truth is the physics of the bag: ``bags/tractor`` was simulated with the paper's rigid
88 kg seat mass (``config/tractor.yaml``, recorded in its ``metadata.yaml``). Read with
``tractor_occupant`` (42.4 kg seat pan + a 45.6 kg body on a spring and a damper), the
rigid body is the limit of a stiff, heavily damped occupant: ``occupant_k`` and
``occupant_c`` can only run to the top of their search (x ``BOUND_FACTOR``). There the
"estimate" is the search's, and its curvature interval does not hold: the diagnosis,
the table and the verdict must say so rather than quote x10.00 with an interval.
"""

import json
import math

import pytest
import yaml

from conftest import REPO
from vibtx_ros.analysis.live import parameter_diagnostics
from vibtx_ros.cli import main
from vibtx_ros.report.console import format_causes
from vibtx_ros.updating.identify import BOUND_FACTOR, at_limit, identify_bags

BAG = REPO / 'bags' / 'tractor'
PARAMS = ['tractor.occupant_c', 'tractor.occupant_k']


def test_at_limit_is_said_at_both_ends_and_nowhere_inside():
    top, bottom = math.log(BOUND_FACTOR), -math.log(BOUND_FACTOR)
    assert 'ask for more' in at_limit(top) and f'x{BOUND_FACTOR:g}' in at_limit(top)
    assert 'ask for less' in at_limit(bottom) and f'x{1 / BOUND_FACTOR:g}' in at_limit(bottom)
    assert at_limit(top - 1e-3) == at_limit(bottom + 1e-3) == at_limit(0.0) == ''


@pytest.fixture(scope='module')
def occupant_fit():
    """Identify the tractor bag's two occupant parameters with tractor_occupant."""
    meta = yaml.safe_load((BAG / 'metadata.yaml').read_text())
    made = json.loads(meta['rosbag2_bagfile_information']['custom_data']['vibtx.simulate'])
    assert made['config'] == 'tractor'  # the rigid seat mass: no occupant spring or damper
    return identify_bags([BAG], 'tractor_occupant', PARAMS)


def test_a_rigid_occupant_read_as_a_body_runs_to_the_limit_and_is_said(occupant_fit):
    doc = occupant_fit.to_dict()
    for p in doc['parameters']:  # both as stiff and damped as the search allows
        assert abs(p['ratio'] - BOUND_FACTOR) < 1e-9 * BOUND_FACTOR, p
        assert p['reason'].startswith(f'at the limit of its search (x{BOUND_FACTOR:g})'), p
    text = doc['adequacy']['text']
    assert 'at the limit of its search' in text and "not the data's" in text, text


def test_the_limit_is_said_on_the_console_the_table_and_live(occupant_fit, capsys):
    said = 'at the limit of its search'
    assert said in format_causes(occupant_fit)
    for d in parameter_diagnostics(occupant_fit, 0.1)[1:]:  # the analyzer's per parameter
        assert said in d.message and '95 %' not in d.message, d.message
    assert main(['update', str(BAG), '--config', 'tractor_occupant', '--params',
                 ','.join(PARAMS)]) == 0
    rows = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith(tuple(PARAMS))]
    assert len(rows) == 2 and all(said in r and ' none ' in r for r in rows), rows
