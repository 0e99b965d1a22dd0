# SPDX-License-Identifier: Apache-2.0
"""
The bag checked against the config (issues 22 and 24: wrong config, the bag's own config).

The truth is the bag's own ``metadata.yaml``, read here with PyYAML (not our reader): the
config its ``custom_data`` records and the topics it lists.
"""

import dataclasses
import json

import pytest
import yaml

from conftest import REPO, bag_excerpt, executable
from vibtx_ros import bagio
from vibtx_ros.analysis import analyze_bag
from vibtx_ros.analysis import provenance as provenance_module
from vibtx_ros.analysis.provenance import (
    BagConfigError,
    bag_notes,
    check_bag_config,
    choose_config,
    provenance,
)
from vibtx_ros.cli import main
from vibtx_ros.dynamics.config import load_config, model_from_config
from vibtx_ros.updating.export import updated_config_text

BAGS = REPO / 'bags'
SHIPPED = sorted(p.name for p in BAGS.iterdir() if (p / 'metadata.yaml').is_file())


def _recorded(bag):
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    return json.loads(info['custom_data']['vibtx.simulate'])['config']


def _one_line(err: str) -> str:
    lines = [x for x in err.splitlines() if x.strip()]
    assert len(lines) == 1 and 'Traceback' not in err, err
    return lines[0]


@pytest.mark.parametrize('name', SHIPPED)
def test_every_shipped_bag_chooses_its_own_config_and_matches_it(name):
    config, note = choose_config(BAGS / name, None)
    assert config.endswith(f'/{_recorded(BAGS / name)}.yaml'), config
    assert 'the one the bag records' in note
    assert check_bag_config(BAGS / name, config) == []


def test_report_trailed_with_tractor_is_refused_naming_trailed(capsys, tmp_path):
    assert main(['report', '--bag', str(BAGS / 'trailed'), '--config', 'tractor',
                 '--out', str(tmp_path / 'r')]) == 2
    line = _one_line(capsys.readouterr().err)
    assert '--config trailed' in line and '--accept-mismatch' in line
    assert "'/trailer_wheel/accel'" in line
    assert not (tmp_path / 'r').exists()


@pytest.mark.parametrize('command', ['update', 'whatif', 'analyze', 'predict'])
def test_every_command_refuses_rear_mounted_with_tractor(capsys, tmp_path, command):
    extra = {'analyze': ['--report', str(tmp_path / 'r')],
             'predict': ['--out', str(tmp_path / 'p')]}.get(command, [])
    assert main([command, str(BAGS / 'rear_mounted'), '--config', 'tractor', *extra]) == 2
    line = _one_line(capsys.readouterr().err)
    assert '--config rear_mounted' in line and "'/hitch/wrench'" in line
    assert list(tmp_path.iterdir()) == []


def test_accept_mismatch_is_a_warning_naming_the_mismatch():
    warnings = check_bag_config(BAGS / 'trailed', 'tractor', accept_mismatch=True)
    assert len(warnings) == 1 and 'trailed' in warnings[0] and 'accepted' in warnings[0]


def _includes(path):
    """Return the config a config file includes, read with PyYAML (the lineage's truth)."""
    return yaml.safe_load(path.read_text()).get('include')


def test_a_base_of_the_config_is_read_with_a_note_an_updated_original_silently(tmp_path):
    """Issue 26: a tractor bag read with tractor_occupant (which builds on it) is said."""
    occupant = REPO / 'config' / 'tractor_occupant.yaml'
    assert _includes(occupant) == 'tractor.yaml' and _recorded(BAGS / 'tractor') == 'tractor'
    notes = check_bag_config(BAGS / 'tractor', occupant)
    assert len(notes) == 1 and "recorded with config 'tractor'" in notes[0], notes
    assert 'builds on it' in notes[0] and '--config tractor' in notes[0]
    # a config of one's own that includes tractor and changes it: the same note
    own = tmp_path / 'my_tractor.yaml'
    own.write_text('include: ' + str(REPO / 'config' / 'tractor.yaml') + '\nname: my_tractor\n'
                   'substructures:\n  tractor:\n    c1: 1000.0\n')
    assert _includes(own).endswith('tractor.yaml')
    assert len(check_bag_config(BAGS / 'tractor', own)) == 1
    # vibtx update's config of tractor is the same machine with estimated values: silent
    for base, n in (('tractor', 0), ('tractor_occupant', 1)):  # ... of tractor_occupant: said
        upd = tmp_path / f'{base}_updated.yaml'
        upd.write_text(updated_config_text(load_config(base), {'c1': 1000.0}, bags=['x'],
                                           folder=tmp_path))
        assert _includes(upd) == f'{base}.yaml' or _includes(upd).endswith(f'/{base}.yaml')
        assert len(check_bag_config(BAGS / 'tractor', upd)) == n, base


def test_a_bag_without_provenance_is_judged_by_its_topics():
    summary = dataclasses.replace(bagio.bag_summary(BAGS / 'trailed'), custom={})
    assert provenance(summary.custom) is None
    with pytest.raises(BagConfigError, match=r"sensor topics \['/trailer_wheel/accel'\]") as e:
        check_bag_config(BAGS / 'trailed', 'tractor', summary=summary)
    assert e.value.suggested == 'trailed'  # the one shipped config with exactly these topics
    assert check_bag_config(BAGS / 'trailed', 'trailed', summary=summary) == []


def test_a_missing_input_names_the_config_the_bag_needs():
    with pytest.raises(BagConfigError, match='lacks input topics .*use --config tractor'):
        check_bag_config(BAGS / 'tractor', 'rear_mounted')


def test_without_provenance_the_default_is_used_with_a_note(monkeypatch):
    import vibtx_ros.analysis.provenance as prov

    bare = dataclasses.replace(bagio.bag_summary(BAGS / 'tractor'), custom={})
    monkeypatch.setattr(prov, '_summary', lambda bag: bare)
    config, note = choose_config(BAGS / 'tractor', None)
    assert config == 'rear_mounted.yaml' and 'records no config' in note
    assert choose_config(BAGS / 'tractor', 'trailed') == ('trailed', '')  # given: as given


def test_a_recorded_path_outside_the_config_folders_is_never_read(tmp_path, monkeypatch):
    import vibtx_ros.analysis.provenance as prov

    src = bag_excerpt(BAGS / 'tractor', tmp_path / 'src', 1.0)
    custom = {'vibtx.simulate': json.dumps({'config': str(tmp_path / 'evil.yaml')})}
    monkeypatch.setattr(prov, '_summary', lambda bag: dataclasses.replace(
        bagio.bag_summary(src), custom=custom))
    (tmp_path / 'evil.yaml').write_text('name: evil\n')
    config, note = choose_config(src, None)
    assert config == 'rear_mounted.yaml' and 'not found here' in note


def test_predict_without_config_uses_the_bags_own(tmp_path, capsys):
    src = bag_excerpt(BAGS / 'tractor', tmp_path / 'src', 3.0)
    assert main(['predict', str(src), '--out', str(tmp_path / 'p')]) == 0
    assert 'config tractor: the one the bag records' in capsys.readouterr().err
    custom = bagio.bag_summary(tmp_path / 'p').custom
    assert json.loads(custom['vibtx.predict'])['model'] == 'tractor'


@pytest.mark.ros
def test_the_analyzer_node_refuses_the_wrong_config(procs, tmp_path):
    p = procs.start([executable('transmissibility_analyzer'), '--ros-args',
                     '-p', f'bag_path:={BAGS / "trailed"}', '-p', 'model_config:=tractor.yaml',
                     '-p', f'output_dir:={tmp_path / "rep"}', '-p', 'linger:=0.0'],
                    cwd=tmp_path)
    text = p.communicate(timeout=120)[0]
    assert p.returncode == 2, text
    assert 'model_config:=trailed' in text and 'Traceback' not in text, text


def test_the_report_records_with_what_model_the_bag_was_read():
    """The note of a config that builds on the bag's is in the analysis' warnings too."""
    occupant = load_config(REPO / 'config' / 'tractor_occupant.yaml')
    res = analyze_bag(BAGS / 'tractor', model_from_config(occupant))
    said = [w for w in res.warnings if "recorded with config 'tractor'" in w]
    assert said == check_bag_config(BAGS / 'tractor', occupant) and len(said) == 1
    assert bag_notes(BAGS / 'tractor', {'name': 'in memory'}) == []  # no file: nothing to check


@pytest.fixture
def checks(monkeypatch):
    """List the bags :func:`check_bag_config` is called with (by the commands and the analysis)."""
    seen, real = [], provenance_module.check_bag_config

    def counted(bag, *args, **kwargs):
        seen.append(str(bag))
        return real(bag, *args, **kwargs)

    monkeypatch.setattr(provenance_module, 'check_bag_config', counted)
    return seen


@pytest.mark.parametrize('command', ['analyze', 'report'])
def test_a_command_checks_the_bag_once_and_its_report_records_the_note(command, checks,
                                                                       tmp_path):
    # issue 25: the command's check, not a second one in the analysis, gives report.json
    # its note of a config that builds on the bag's (tractor_occupant on a tractor bag)
    bag = bag_excerpt(BAGS / 'tractor', tmp_path / 'head', 10.0)
    occupant = REPO / 'config' / 'tractor_occupant.yaml'
    truth = check_bag_config(bag, occupant)  # the check itself, called before counting
    assert len(truth) == 1 and 'builds on it' in truth[0]
    checks.clear()
    out = tmp_path / 'out'
    argv = {'analyze': ['analyze', str(bag), '--report', str(out), '--no-causes'],
            'report': ['report', '--bag', str(bag), '--out', str(out)]}[command]
    assert main([*argv, '--config', str(occupant), '--no-plots']) == 0
    assert checks == [str(bag)]
    warnings = json.loads((out / 'report.json').read_text())['warnings']
    assert [w for w in warnings if 'builds on it' in w] == truth


def test_analyze_bag_records_the_notes_it_is_given_and_checks_only_without(checks):
    occupant = load_config(REPO / 'config' / 'tractor_occupant.yaml')
    model = model_from_config(occupant)
    res = analyze_bag(BAGS / 'tractor', model, notes=['checked by the caller'])
    assert checks == [] and res.warnings[0] == 'checked by the caller'
    assert not [w for w in res.warnings if 'builds on it' in w]
