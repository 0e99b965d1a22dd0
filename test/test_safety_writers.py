# SPDX-License-Identifier: Apache-2.0
"""
Every file the product writes goes through SafeOutput (issue 22: data loss, small writers).

The generic test is driven from the argparse parser: every option of every subcommand
that names a file or folder is found there (an option added later is covered, or the
test names it as unclassified), pointed at an input of the same run, a symbolic link
and a foreign file, and all three must be left byte-identical, with one line on stderr.
"""

import hashlib
import json
import os
import shutil
from pathlib import Path

import pytest

from vibtx_ros.cli import build_parser, main
from vibtx_ros.errors import OutputError
from vibtx_ros.files.outputs import MARKER, SafeOutput

REPO = Path(__file__).resolve().parents[1]
BAG = REPO / 'bags' / 'tractor'

#: Options that name something the command reads (never written; not driven here).
INPUT_OPTIONS = {('whatif', '--compare'), ('report', '--bag'), ('report', '--config'),
                 ('analyze', '--config'), ('update', '--config'), ('whatif', '--config'),
                 ('predict', '--config'), ('analyze', '--scheduler')}
#: Where a metavar or destination says "a path".
PATHISH = ('FILE', 'DIR', 'BAG', '.png', '.csv', '.uff', '.yaml', '.json')
OUTPUT_DESTS = {'out', 'report', 'csv', 'plot', 'json', 'readme'}


def _argv(command: str, cfg: Path, bag: Path) -> list[str]:
    """Return the rest of a valid command line (the inputs of the run) of ``command``."""
    return {
        'frf': [str(cfg), '--input', 'front_wheel', '--output', 'tractor.z1', '--n', '20'],
        'export-uff': [str(cfg), '--substructure', 'tractor', '--n', '20'],
        'figures': [],
        'simulate': [str(cfg), '--duration', '1'],
        'predict': [str(bag), '--config', str(cfg)],
        'analyze': [str(bag), '--config', str(cfg)],
        'update': [str(bag), '--config', str(cfg)],
        'whatif': [str(bag), '--config', str(cfg)],
        'bench': ['--quick', '--only', 'convolver'],
        'report': ['--bag', str(bag), '--config', str(cfg)],
    }[command]


def _output_options() -> list[tuple[str, str, str]]:
    """``(command, option, suffix)`` of every file or folder option the parser declares."""
    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == '_SubParsersAction')
    found, unclassified = [], []
    for name, p in sub.choices.items():
        for a in p._actions:
            if not a.option_strings or a.nargs == 0:
                continue
            opt = max(a.option_strings, key=len)
            meta = str(a.metavar or '')
            pathish = a.dest in OUTPUT_DESTS or any(k in meta for k in PATHISH)
            if not pathish or (name, opt) in INPUT_OPTIONS:
                continue
            if a.dest not in OUTPUT_DESTS:
                unclassified.append((name, opt))
                continue
            suffix = Path(meta).suffix if '.' in meta else {
                'json': '.json', 'readme': '.md'}.get(a.dest, '')
            found.append((name, opt, suffix))
    assert not unclassified, f'classify these options (input or output): {unclassified}'
    return found


OUTPUTS = _output_options()


def _digest(path: Path) -> str:
    """Hash of a file, a link (its target text) or a folder tree, as found."""
    if path.is_symlink():
        return 'link:' + os.readlink(path)
    if path.is_file():
        return hashlib.sha256(path.read_bytes()).hexdigest()
    h = hashlib.sha256()
    for p in sorted(path.rglob('*')):
        h.update(p.relative_to(path).as_posix().encode())
        if p.is_file():
            h.update(p.read_bytes())
    return h.hexdigest()


@pytest.fixture(scope='module')
def inputs(tmp_path_factory):
    d = tmp_path_factory.mktemp('inputs')
    cfg = d / 'tractor.yaml'
    shutil.copy(REPO / 'config' / 'tractor.yaml', cfg)
    shutil.copy(REPO / 'config' / 'common.yaml', d / 'common.yaml')  # its include: it loads
    return cfg, BAG


def test_the_parser_declares_the_writers_we_know():
    opts = {(c, o) for c, o, _ in OUTPUTS}
    assert {('frf', '--csv'), ('frf', '--plot'), ('whatif', '--plot'), ('export-uff', '--out'),
            ('bench', '--json'), ('bench', '--readme'), ('report', '--out'),
            ('analyze', '--report'), ('update', '--out')} <= opts


@pytest.mark.parametrize('case', ['input', 'symlink', 'foreign'])
@pytest.mark.parametrize('command, opt, suffix', OUTPUTS, ids=[f'{c}{o}' for c, o, _ in OUTPUTS])
def test_every_output_option_leaves_inputs_links_and_foreign_files_alone(
        tmp_path, capsys, inputs, command, opt, suffix, case):
    cfg, bag = inputs
    foreign = tmp_path / f'precious{suffix or ".txt"}'
    foreign.write_text('years of work\n')
    if case == 'input':
        targets = [cfg]
    elif case == 'symlink':
        link = tmp_path / f'link{suffix}'
        link.symlink_to(foreign)
        targets = [link]
    else:
        targets = [foreign]
    watched = [cfg, foreign, *targets]
    before = {p: _digest(p) for p in watched}
    listing = sorted(p.name for p in tmp_path.iterdir())
    for target in targets:
        code = main([command, *_argv(command, cfg, bag), opt, str(target)])
        err = capsys.readouterr().err
        assert code == 2, (command, opt, case, err)
        lines = [x for x in err.splitlines() if x.strip() and not x.startswith(('note', 'config'))]
        assert len(lines) == 1 and ': error: ' in lines[0] and 'Traceback' not in err, err
        assert f'{opt} ' in lines[0], err  # refused for its output, not for another reason
    assert {p: _digest(p) for p in watched} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == listing  # nothing left beside


def test_frf_csv_onto_its_config_is_refused(tmp_path, capsys):
    """Issue 22: ``vibtx frf my.yaml ... --csv my.yaml`` replaced the config by the CSV."""
    cfg = tmp_path / 'my.yaml'
    shutil.copy(REPO / 'config' / 'tractor.yaml', cfg)
    text = cfg.read_text()
    assert main(['frf', str(cfg), '--input', 'front_wheel', '--output', 'tractor.z1',
                 '--csv', str(cfg)]) == 2
    assert 'is the input' in capsys.readouterr().err
    assert cfg.read_text() == text


def test_frf_replaces_its_own_csv_and_png(tmp_path, capsys, monkeypatch):
    import numpy as np

    import vibtx_ros.commands.frf as frf

    f = np.logspace(-1, 1, 20)  # the writers are tested here, not the model
    monkeypatch.setattr(frf, 'compute', lambda *a: (f, 1 / (1 + 1j * f), '1', 'x'))
    csv, png = tmp_path / 'a.csv', tmp_path / 'a.png'
    for _ in range(2):
        assert main(['frf', 'tractor', '--input', 'front_wheel', '--output', 'tractor.z1',
                     '--n', '20', '--csv', str(csv), '--plot', str(png)]) == 0
    assert csv.read_text().splitlines()[0] == 'f_hz,re,im,mag,phase_deg'
    assert len(csv.read_text().splitlines()) == 21
    assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert sorted(p.name for p in tmp_path.iterdir()) == ['a.csv', 'a.png']


def test_export_uff_keeps_the_old_file_when_the_write_fails(tmp_path, capsys, monkeypatch):
    """Issue 22: the old file was removed before a non-atomic write (disk full: both lost)."""
    import pyuff

    out = tmp_path / 'rear.uff'
    args = ['export-uff', 'tractor', '--substructure', 'tractor', '--n', '20', '--out', str(out)]
    assert main(args) == 0
    old = out.read_bytes()

    def full_disk(self, *a, **k):
        with open(self._filename, 'ab') as fh:
            fh.write(b'    -1\n    58b truncated')
        raise OSError(28, 'No space left on device')

    monkeypatch.setattr(pyuff.UFF, 'write_sets', full_disk)
    capsys.readouterr()
    assert main(args) == 2
    err = capsys.readouterr().err
    assert 'No space left on device' in err and 'Traceback' not in err
    assert out.read_bytes() == old
    assert sorted(p.name for p in tmp_path.iterdir()) == ['rear.uff']


def test_bench_outputs_are_checked_before_any_benchmark(tmp_path, capsys, monkeypatch):
    import vibtx_ros.bench.convolver as conv

    monkeypatch.setattr(conv, 'run', lambda quick: pytest.fail('ran before the check'))
    (tmp_path / 'notes.json').write_text('{"mine": 1}')
    (tmp_path / 'README.md').write_text('no table here\n')
    for opt, name in (('--json', 'notes.json'), ('--readme', 'README.md')):
        assert main(['bench', '--only', 'convolver', opt, str(tmp_path / name)]) == 2
        assert capsys.readouterr().err.count('\n') == 1
    assert (tmp_path / 'notes.json').read_text() == '{"mine": 1}'


def test_bench_readme_is_replaced_whole_between_its_markers(tmp_path, capsys, monkeypatch):
    import vibtx_ros.bench.convolver as conv

    rec = {'name': 'x', 'ours_s': 1.0, 'peer': 'p', 'peer_s': 2.0, 'ratio': 2.0,
           'limit': None, 'limit_s': None, 'n': 1, 'params': {'check': 'ok'}}
    monkeypatch.setattr(conv, 'run', lambda quick: [rec])
    readme = tmp_path / 'README.md'
    readme.write_text('head\n<!-- bench:start -->\nold\n<!-- bench:end -->\ntail\n')
    js = tmp_path / 'b.json'
    for _ in range(2):  # the second run replaces its own JSON
        assert main(['bench', '--only', 'convolver', '--readme', str(readme),
                     '--json', str(js)]) == 0
    text = readme.read_text()
    assert text.startswith('head\n') and text.endswith('tail\n') and 'old' not in text
    assert '| x | 1 | p | 2 | 2 |' in text
    assert json.loads(js.read_text())[0]['name'] == 'x'
    assert sorted(p.name for p in tmp_path.iterdir()) == ['README.md', 'b.json']


def test_whatif_plot_with_another_suffix_is_one_line(capsys):
    assert main(['whatif', str(BAG), '--config', 'tractor', '--plot', 'x.mcap']) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and 'must end in .png' in err


# -- the report marker: a content hash per file ----------------------------------------------
def _write(out: SafeOutput, files: dict) -> None:
    for name, text in files.items():
        p = out.path / name
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text)


def test_a_file_edited_in_an_earlier_report_is_kept_and_named(tmp_path, capsys):
    target = tmp_path / 'rep'
    with SafeOutput(target) as out:
        _write(out, {'report.json': 'one', 'notes/frf.csv': 'ours'})
        out.commit()
    marker = json.loads((target / MARKER).read_text())
    assert marker['files']['report.json'] == hashlib.sha256(b'one').hexdigest()
    (target / 'notes' / 'frf.csv').write_text('the user edited this')
    with SafeOutput(target) as out:
        _write(out, {'report.json': 'two'})
        out.commit()
    err = capsys.readouterr().err
    assert len(out.kept) == 1 and out.kept[0].read_text() == 'the user edited this'
    assert out.kept[0].relative_to(tmp_path).parts[1:] == ('notes', 'frf.csv')
    assert str(out.kept[0].parents[1]) in err and 'notes/frf.csv' in err
    assert (target / 'report.json').read_text() == 'two'


def test_a_copied_marker_never_authorises_deleting_foreign_files(tmp_path, capsys):
    """Issue 22: a marker copied beside a user's file got that file deleted."""
    src = tmp_path / 'rep'
    with SafeOutput(src) as out:
        _write(out, {'thesis.tex': 'ours'})
        out.commit()
    victim = tmp_path / 'victim'
    victim.mkdir()
    (victim / 'thesis.tex').write_text('years of work')
    shutil.copy(src / MARKER, victim / MARKER)  # lists thesis.tex, with another hash
    with SafeOutput(victim) as out:
        _write(out, {'report.json': 'new'})
        out.commit()
    kept = [p for p in tmp_path.iterdir() if p.name.startswith('victim.kept-')]
    assert len(kept) == 1 and (kept[0] / 'thesis.tex').read_text() == 'years of work'


def test_a_marker_of_an_older_version_keeps_every_file(tmp_path, capsys):
    target = tmp_path / 'rep'
    target.mkdir()
    (target / 'a.csv').write_text('1')
    (target / MARKER).write_text(json.dumps({'tool': 'vibtx', 'complete': True,
                                             'files': ['a.csv']}))
    with SafeOutput(target) as out:
        _write(out, {'a.csv': '2'})
        out.commit()
    assert [p.read_text() for p in out.kept] == ['1']


def test_png_refused_unless_ours(tmp_path):
    (tmp_path / 'photo.png').write_bytes(b'\x89PNG\r\n\x1a\n' + b'\0' * 100)
    with pytest.raises(OutputError, match='was not written by'):
        SafeOutput(tmp_path / 'photo.png', kind='file', signature=b'Software\x00vibtx_ros')
