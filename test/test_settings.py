# SPDX-License-Identifier: Apache-2.0
"""
One definition per setting: the dataclasses, ``vibtx`` options and params files follow the tables.

Every component's table (:mod:`vibtx_ros.settings`) is compared with what is generated
from it: the settings dataclass (fields, defaults, checks), the keyword settings of
``simulate_scenario``, each command's argparse options (name, default, type, choices,
hidden aliases), and the ROS params files. The ROS declarations of both nodes are
compared with their tables in ``test/nodes/test_node_settings.py`` (real processes).
"""

import argparse
import ast
import dataclasses
import inspect
import math
import re
import subprocess

import pytest
import yaml

from conftest import REPO
from helpers.source import walk
from vibtx_ros import analysis
from vibtx_ros.analysis import live as analyzer
from vibtx_ros.bagio import playback
from vibtx_ros.engine import predictor
from vibtx_ros.sim import simulator as simulate
from vibtx_ros.analysis.provenance import DEFAULT_CONFIG, choose_config
from vibtx_ros.cli import build_parser
from vibtx_ros.resources import MODEL_CONFIG
from vibtx_ros.settings import Setting, SettingError, Table, option
from vibtx_ros.signal.stream_aligner import StreamAligner
from vibtx_ros.updating import fit_spectra as spectra, whatif

DATACLASSES = [(predictor.SETTINGS, predictor.PredictorParams),
               (analysis.SETTINGS, analysis.AnalysisParams),
               (spectra.SETTINGS, spectra.FitSettings)]


def _subparser(name: str) -> argparse.ArgumentParser:
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices[name]


def _options(parser: argparse.ArgumentParser) -> dict[str, list[argparse.Action]]:
    out: dict[str, list[argparse.Action]] = {}
    for a in parser._actions:
        out.setdefault(a.dest, []).append(a)
    return out


# What each command takes from which table, and the defaults it sets apart (with why).
COMMANDS = {
    'predict': (predictor.SETTINGS.without('exposure_s') + Table('', [predictor.FRAME_ID]), {}),
    'analyze': (analysis.OPTIONS, {}),
    'report': (analysis.OPTIONS.only('segment_s'), {}),  # the table's 16 s: 120 s sample bags
    'update': (spectra.SETTINGS.only('segment_s'), {}),
    'whatif': (Table('', [analysis.SETTINGS['exposure_s']]), {}),
    'play': (playback.SETTINGS, {}),   # --clock by hand: a bare --clock is 40 Hz
    # --sensors supplies what these leave unset
    'simulate': (simulate.SCENARIO, {k: None for k in ('fs', 'noise_rms', 'input_noise_rms',
                                                       'force_noise_rms', 'gravity',
                                                       'accel_bias')}),
}


@pytest.mark.parametrize('table, cls', DATACLASSES, ids=lambda x: getattr(x, '__name__', ''))
def test_dataclass_fields_are_the_table(table, cls):
    import dataclasses

    fields = dataclasses.fields(cls)
    assert [f.name for f in fields] == table.names
    assert {f.name: f.default for f in fields} == table.defaults()
    assert cls() == cls(**table.defaults())
    for s in table:
        assert f'{s.name} : ' in cls.__doc__ and s.help in cls.__doc__
        if s.lo is not None and s.kind is not bool:  # just below the range: named error
            bad = s.lo - (1 if s.kind is int else 1e-9 * max(1.0, abs(s.lo)))
            with pytest.raises(SettingError, match=rf'^{s.name}=.*: is outside'):
                cls(**{s.name: s.kind(bad) if s.kind is int else bad})
        if s.choices:
            with pytest.raises(SettingError, match=rf"^{s.name}='nope': must be one of"):
                cls(**{s.name: 'nope'})


def test_simulate_scenario_keywords_are_the_table():
    import inspect

    sig = inspect.signature(simulate.simulate_scenario)
    for s in simulate.SCENARIO:
        assert sig.parameters[s.name].default == s.default
        assert s.help in simulate.simulate_scenario.__doc__
    with pytest.raises(TypeError, match='keyword fs=1.0 of the t settings'):
        Table('t', [Setting('fs', 1.0, 'rate', 'Hz')]).keywords(lambda *, fs=2.0: fs)


@pytest.mark.parametrize('command', sorted(COMMANDS))
def test_command_options_are_the_table(command):
    table, defaults = COMMANDS[command]
    opts = _options(_subparser(command))
    for s in table:
        shown = [a for a in opts[s.name] if a.help != argparse.SUPPRESS]
        assert len(shown) == 1, (s.name, opts[s.name])
        a = shown[0]
        assert a.option_strings[0] == option(s.name)
        assert a.default == defaults.get(s.name, s.default)
        if s.kind is bool:
            assert isinstance(a, argparse.BooleanOptionalAction)
        else:
            assert a.type is s.kind
            assert tuple(a.choices or ()) == s.choices
        assert s.description.replace('%', '%%') in a.help
        hidden = sorted(o for a in opts[s.name] if a.help == argparse.SUPPRESS
                        for o in a.option_strings)
        assert hidden == sorted(option(x) for x in s.aliases)


@pytest.mark.parametrize('command, old, new, value', [
    ('predict', '--sample-rate', 'fs', 250.0), ('predict', '--dc-window', 'dc_window_s', 0.0),
    ('analyze', '--segment', 'segment_s', 4.0), ('analyze', '--exposure-time', 'exposure_s',
                                                 3600.0),
    ('analyze', '--max-gap', 'max_gap_s', 0.1), ('report', '--segment', 'segment_s', 2.0),
    ('update', '--segment', 'segment_s', 4.0), ('whatif', '--exposure-time', 'exposure_s',
                                                60.0),
    ('simulate', '--rate', 'fs', 200.0), ('simulate', '--noise', 'noise_rms', 0.02),
    ('simulate', '--bias', 'accel_bias', 0.05), ('simulate', '--profile', 'profile_class', 'D'),
])
def test_earlier_spellings_are_hidden_aliases(command, old, new, value):
    p = _subparser(command)
    assert not re.search(re.escape(old) + r'\b(?!-)', p.format_help())
    req = {'predict': ['b', '--out', 'o'], 'analyze': ['b', '--report', 'r'], 'report': [],
           'update': ['b', '--config', 'c'], 'whatif': ['b', '--config', 'c'],
           'simulate': ['c', '--out', 'o']}[command]
    assert getattr(p.parse_args(req + [old, str(value)]), new) == value
    assert getattr(p.parse_args(req + [option(new), str(value)]), new) == value


def test_option_errors_name_the_option(capsys):
    from vibtx_ros.cli import main

    assert main(['predict', 'nothere', '--out', 'x', '--fs', '5']) == 2
    assert '--fs=5.0: is outside 100..10000 Hz' in capsys.readouterr().err
    assert main(['predict', 'nothere', '--out', 'x', '--max-gap-s', '1']) == 2
    assert '--max-gap-s=1.0: exceeds max_latency_s=0.25 s' in capsys.readouterr().err
    assert main(['simulate', 'tractor', '--out', 'x', '--speed', '0']) == 2
    assert '--speed=0.0: is outside 0.01..100 m/s' in capsys.readouterr().err


@pytest.mark.parametrize('node, table', [('seat_predictor', predictor.NODE_SETTINGS),
                                         ('transmissibility_analyzer',
                                          analyzer.NODE_SETTINGS)])
def test_params_files_use_the_table_names_and_values(node, table):
    doc = yaml.safe_load((REPO / 'config' / f'{node}.yaml').read_text())
    given = doc[f'/**/{node}']['ros__parameters']   # any namespace (issue 28)
    assert set(given) <= set(table.names), set(given) - set(table.names)
    assert table.problem({n: table[n].normalize(v) for n, v in given.items()}) is None
    for name, value in given.items():
        assert type(value) is type(table[name].ros_default), name  # ROS types are strict


def test_table_rules_and_messages():
    t = Table('t', [Setting('a_s', 1.0, 'first', 's', 0.0, 2.0, runtime=True),
                    Setting('n', 3, 'count', '', 1, 10),
                    Setting('mode', 'x', 'mode', choices=('x', 'y')),
                    Setting('fs', None, 'rate', 'Hz', 1.0, 10.0, kind=float, none='auto')],
              rules=[lambda v: ('a_s', 'too big for n') if v.get('a_s', 0) > v.get('n', 9)
                     else None])
    assert t.problem({'a_s': 1.5, 'n': 1}) == ('a_s', 'too big for n')
    assert t.problem({'n': 2.5}) == ('n', 'must be a whole number')
    assert t.problem({'fs': None}) is None and t['fs'].normalize(0.0) is None
    assert t['fs'].ros_default == 0.0 and t['fs'].optional
    with pytest.raises(SettingError, match=r"^--mode='z': must be one of 'x', 'y'$"):
        t.check({'mode': 'z'}, label=option)
    for bad in (math.nan, math.inf, True, '1'):
        assert t.problem({'a_s': bad})[0] == 'a_s'
    assert [s.runtime for s in t.fixed()] == [False] * 4
    with pytest.raises(TypeError, match='defined twice'):
        Table('t', [Setting('a', 1, 'a'), Setting('a', 2, 'b')])
    with pytest.raises(TypeError, match='default 5'):
        Setting('a', 5, 'a', lo=0, hi=1)


def test_on_silent_is_defined_once():
    from vibtx_ros.signal.alignment import ON_SILENT

    assert predictor.SETTINGS['on_silent'].choices == ON_SILENT
    out = subprocess.run(['grep', '-rn', r"('stop', 'hold', 'zero')", 'vibtx_ros'], cwd=REPO,
                         capture_output=True, text=True).stdout.splitlines()
    # defined beside the other shared signal settings (numpy-free), alignment re-exports it
    assert len(out) == 1 and 'signal/shared_settings.py' in out[0], out


def test_earlier_names_appear_only_as_aliases():
    """``grep sample_rate|segment_length|exposure_time`` finds only the aliases."""
    out = subprocess.run(['grep', '-rnE', 'sample_rate|segment_length|exposure_time',
                          'vibtx_ros', 'config', 'README.md'], cwd=REPO,
                         capture_output=True, text=True).stdout.splitlines()
    other = [line for line in out if not re.search(r'aliases|before issue 12', line)]
    assert other == []


# ------------------------------------------------------------------ one default per setting
TABLES = [predictor.NODE_SETTINGS, analyzer.NODE_SETTINGS, analysis.SETTINGS, spectra.SETTINGS,
          playback.SETTINGS, simulate.SCENARIO]

#: Names two tables give to settings of different meaning (separate entries, on purpose).
DISTINCT = {
    'fs': 'the predictor grid, the analysis grid (unset: the data rate), a simulated topic rate',
    'segment_s': 'the transmissibility segment of the analysis, the fit segment of vibtx update',
    'min_averages': 'Welch averages the analysis accepts (from 1), the fit needs (from 2)',
    'band_lo_hz': 'the band the analysis compares, the band vibtx update fits',
    'band_hi_hz': 'the band the analysis compares, the band vibtx update fits',
}


def _entry(s: Setting) -> Setting:
    return dataclasses.replace(s, runtime=False)  # a node's table may only fix it


def test_a_name_in_two_tables_is_one_setting_unless_listed_distinct():
    """One definition: equal entries, or a listed pair whose descriptions tell them apart."""
    by_name: dict[str, set] = {}
    for table in TABLES:
        for s in table:
            by_name.setdefault(s.name, set()).add(_entry(s))
    shared = {n for n, entries in by_name.items() if len(entries) > 1}
    assert shared == set(DISTINCT), shared ^ set(DISTINCT)
    for name in DISTINCT:
        assert len({s.description for s in by_name[name]}) == len(by_name[name]), name
    assert spectra.SETTINGS['overlap'] is analysis.SETTINGS['overlap']  # one Welch overlap


def test_library_defaults_read_the_tables():
    replay = inspect.signature(whatif.replay).parameters
    assert replay['segment_s'].default == spectra.SETTINGS['segment_s'].default
    assert replay['exposure_s'].default == analysis.SETTINGS['exposure_s'].default
    aligner = inspect.signature(StreamAligner).parameters
    assert aligner['max_input_rate_hz'].default == predictor.SETTINGS['max_input_rate_hz'].default
    # the analyzer's live window rate is its own setting; its earlier name is an alias
    assert 'max_input_rate_hz' in analyzer.NODE_SETTINGS['window_rate_hz'].aliases


# ------------------------------------------------------------------ the model config
MODEL_COMMANDS = {'modes': [], 'dofs': [], 'frf': ['--input', 'i', '--output', 'o'],
                  'export-uff': ['--substructure', 's', '--out', 'o.uff'],
                  'simulate': ['--out', 'o']}
BAG_COMMANDS = ('predict', 'analyze', 'report', 'update', 'whatif')


def test_model_config_is_one_setting_for_nodes_and_commands():
    assert predictor.NODE_SETTINGS['model_config'] is MODEL_CONFIG
    assert analyzer.NODE_SETTINGS['model_config'] == _entry(MODEL_CONFIG)
    assert DEFAULT_CONFIG == MODEL_CONFIG.default
    assert inspect.signature(choose_config).parameters['default'].default == MODEL_CONFIG.default
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    with_config = {name for name, p in sub.choices.items() if 'config' in _options(p)}
    assert with_config - {'bench'} == set(MODEL_COMMANDS) | set(BAG_COMMANDS)
    for command in [*MODEL_COMMANDS, *BAG_COMMANDS]:
        actions = _options(_subparser(command))['config']
        flags = [a for a in actions if a.option_strings]
        assert [a.option_strings for a in flags] == [[MODEL_CONFIG.option]], command
        # a bag command's default is the config the bag records, else the setting's
        assert flags[0].default == (MODEL_CONFIG.default if command in MODEL_COMMANDS
                                    else None), command
        assert MODEL_CONFIG.default in ' '.join(a.help for a in actions), command


@pytest.mark.parametrize('command', sorted(MODEL_COMMANDS))
def test_model_commands_take_config_positional_or_as_option(command):
    p, rest = _subparser(command), MODEL_COMMANDS[command]
    assert p.parse_args(rest).config == MODEL_CONFIG.default
    assert p.parse_args(['tractor', *rest]).config == 'tractor'
    assert p.parse_args([*rest, MODEL_CONFIG.option, 'tractor']).config == 'tractor'
    assert '[CONFIG]' in p.format_usage() and MODEL_CONFIG.option in p.format_usage()


@pytest.mark.parametrize('node', ['seat_predictor', 'transmissibility_analyzer'])
def test_params_files_state_the_model_config_default(node):
    doc = yaml.safe_load((REPO / 'config' / f'{node}.yaml').read_text())
    assert doc[f'/**/{node}']['ros__parameters']['model_config'] == MODEL_CONFIG.default


def test_model_config_default_is_written_once():
    """No string constant (docstrings aside) repeats the default outside its setting."""
    default = MODEL_CONFIG.default
    names = {default, default.removesuffix('.yaml')}
    found = []
    for path in sorted((REPO / 'vibtx_ros').rglob('*.py')):
        rel = path.relative_to(REPO).as_posix()
        if '/bench/' in rel or rel.endswith('figures.py'):
            continue  # benchmarks and figures name the config they are about
        docs = {id(n.body[0].value) for n in walk(path)
                if isinstance(n, (ast.Module, ast.ClassDef, ast.FunctionDef))
                and n.body and isinstance(n.body[0], ast.Expr)}
        found += [f'{rel}:{n.lineno}' for n in walk(path)
                  if isinstance(n, ast.Constant) and n.value in names and id(n) not in docs]
    assert len(found) == 1 and found[0].startswith('vibtx_ros/resources.py:'), found
