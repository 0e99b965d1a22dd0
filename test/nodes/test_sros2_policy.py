# SPDX-License-Identifier: Apache-2.0
"""
The SROS2 policy is well formed and names every topic and service the nodes create.

Truths: the rules of ros2/sros2's policy schema (``sros2/policy/schemas/policy.xsd``,
checked here element by element: that file is not vendored; where ``sros2`` and ``lxml``
are installed, as on an apt ROS, the schema itself validates the file too), the model
configs' declared topics, and the ROS graph of the real node processes (their
publishers, subscriptions and services as DDS discovery reports them). This machine's
Fast DDS (PyPI wheels) is built without the security plugins, so the policy is not
enforced here: README "Security (SROS2)" gives the apt steps. The endpoints of the running
nodes are checked in test_node_settings.py, on the processes that module starts anyway.
"""

import fnmatch
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros

REPO = Path(__file__).resolve().parents[2]
POLICY = REPO / 'config' / 'security' / 'vibtx_policy.xml'
RULES = {'topics': ('topic', {'publish', 'subscribe'}),
         'services': ('service', {'reply', 'request'}),
         'actions': ('action', {'call', 'execute'})}


def _profiles():
    root = ET.parse(POLICY).getroot()
    return {p.get('node'): p for p in root.iter('profile')}


def _allowed(profile, kind, qualifier):
    return [e.text.strip() for lst in profile.findall(kind) if lst.get(qualifier) == 'ALLOW'
            for e in lst]


def test_policy_follows_the_sros2_schema_rules():
    root = ET.parse(POLICY).getroot()
    assert root.tag == 'policy' and root.get('version')
    assert [c.tag for c in root] == ['contexts']
    contexts = list(root[0])
    assert contexts and all(c.tag == 'context' and c.get('path', '').startswith('/')
                            for c in contexts)
    for c in contexts:
        assert [x.tag for x in c] == ['profiles'] * len(c) and len(c) >= 1
        for profiles in c:
            items = [p.tag for p in profiles]
            assert items and set(items) <= {'profile', 'metadata'}
            for prof in profiles.findall('profile'):
                assert prof.get('ns') and prof.get('node'), prof.attrib
                for lst in prof:
                    child, quals = RULES[lst.tag]
                    assert set(lst.attrib) <= quals and lst.attrib, (lst.tag, lst.attrib)
                    assert set(lst.attrib.values()) <= {'ALLOW', 'DENY'}
                    assert len(lst) >= 1 and all(e.tag == child and e.text.strip()
                                                 for e in lst)


def test_policy_validates_against_the_installed_sros2_schema():
    etree = pytest.importorskip('lxml.etree')
    policy = pytest.importorskip('sros2.policy')
    schema = etree.XMLSchema(etree.parse(policy.get_policy_schema('policy.xsd')))
    schema.assertValid(etree.parse(str(POLICY)))


def test_policy_names_every_configured_topic():
    from vibtx_ros.analysis.live import frf_topic
    from vibtx_ros.dynamics.config import load_model
    prof = _profiles()
    sub_p = _allowed(prof['seat_predictor'], 'topics', 'subscribe')
    pub_p = _allowed(prof['seat_predictor'], 'topics', 'publish')
    sub_a = _allowed(prof['transmissibility_analyzer'], 'topics', 'subscribe')
    pub_a = _allowed(prof['transmissibility_analyzer'], 'topics', 'publish')
    models = [p.name for p in (REPO / 'config').glob('*.yaml')
              if 'ros__parameters' not in p.read_text() and p.name != 'common.yaml']
    assert len(models) >= 8
    for name in models:
        m = load_model(name)
        for inp in m.inputs:
            assert inp.topic in sub_p and inp.topic in sub_a, (name, inp.topic)
        assert m.output.measured_topic in sub_a and m.output.topic in sub_a
        for out in m.outputs:   # every prediction topic (issue 26: the floor's too)
            assert out.topic in pub_p, (name, out.name, out.topic)
        for ch in m.channels:
            assert any(fnmatch.fnmatchcase(frf_topic(ch.name), e) for e in pub_a)


def _relative(name: str, ns: str, node: str) -> str:
    private = f'{ns.rstrip("/")}/{node}/'
    if name.startswith(private):
        return '~/' + name[len(private):]
    prefix = ns.rstrip('/') + '/'
    return name[len(prefix):] if name.startswith(prefix) else name.lstrip('/')
