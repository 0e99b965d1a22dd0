# SPDX-License-Identifier: Apache-2.0
"""
``vibtx bench [--quick] [--only NAME ...] [--json FILE] [--readme]``: every speed claim, measured.

Each benchmark module in :mod:`vibtx_ros.bench` has ``run(quick) -> list[dict]``
returning records ``{"name", "ours_s", "peer", "peer_s", "ratio", "limit",
"limit_s", "n", "params"}`` with ``ratio = peer_s / ours_s`` (> 1: we are
faster), peers and limits timed in the same process run (best of ``n``), and
every record checked that ours and the peer agree (``params['check']``). A
peer that is not installed is reported as such, never silently skipped.

``--json`` and ``--readme`` are checked before the first benchmark and written aside,
then renamed into place (:class:`vibtx_ros.files.outputs.SafeOutput`): ``--json`` replaces
only a records file of ours, ``--readme`` only a file that holds the table markers; a
symbolic link is refused.
"""

from __future__ import annotations

import importlib
import json
import math
import os
import platform
import time
from contextlib import ExitStack
from pathlib import Path

from vibtx_ros.commands import help_text
from vibtx_ros.errors import OutputError
from vibtx_ros.files.jsonio import write_json

__all__ = ['BENCHMARKS', 'format_table', 'register', 'run']

BENCHMARKS = ('startup', 'coupling', 'reduction', 'convolver', 'node', 'bag', 'update',
              'threads')


def register(sub) -> None:
    """Add the ``bench`` parser."""
    p = sub.add_parser('bench', help='run the benchmarks (ours vs peers and limits)',
                       description=help_text(__doc__, 0))
    p.add_argument('--quick', action='store_true', help='small sizes (< 3 min on 2 cores)')
    p.add_argument('--only', nargs='+', choices=BENCHMARKS, metavar='NAME',
                   help=f'run only these: {", ".join(BENCHMARKS)}')
    p.add_argument('--json', metavar='FILE', help='write the records as JSON')
    p.add_argument('--readme', metavar='FILE',
                   help='replace the benchmark table between the markers in FILE (README.md)')
    p.set_defaults(func=run)


def _fmt(x) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return '-'
    if isinstance(x, float):
        return f'{x:.3g}'
    return str(x)


def format_table(records: list[dict]) -> str:
    """
    Format records as a Markdown table.

    Parameters
    ----------
    records : list of dict
        Benchmark records.

    Returns
    -------
    str
        The table.
    """
    head = '| benchmark | ours (s) | peer | peer (s) | ratio | limit | limit (s) | n | check |'
    rows = [head, '|' + ' --- |' * 9]
    for r in records:
        check = (r.get('params') or {}).get('check', '')
        rows.append('| ' + ' | '.join(_fmt(v) for v in (
            r.get('name'), r.get('ours_s'), r.get('peer'), r.get('peer_s'), r.get('ratio'),
            r.get('limit'), r.get('limit_s'), r.get('n'), check)) + ' |')
    return '\n'.join(rows)


def _machine() -> str:
    return (f'{platform.machine()}, {os.cpu_count()} cores, Python '
            f'{platform.python_version()}, {platform.platform(terse=True)}')


_START, _END = '<!-- bench:start -->', '<!-- bench:end -->'


def _has_markers(path: Path) -> bool:
    try:
        text = path.read_text(errors='replace')
    except OSError:
        return False
    return _START in text and _END in text


def _our_records(path: Path) -> bool:
    """Whether ``path`` holds a list of benchmark records (what ``--json`` writes)."""
    try:
        if path.stat().st_size > 16 << 20:
            return False
        doc = json.loads(path.read_text())
    except (OSError, ValueError):
        return False
    return (isinstance(doc, list)
            and all(isinstance(r, dict) and {'name', 'ours_s', 'peer'} <= set(r) for r in doc))


def run(args) -> int:
    """Run the selected benchmarks and print the table."""
    from vibtx_ros.files.outputs import SafeOutput  # noqa: PLC0415 -- start-up: files.outputs

    with ExitStack() as stack:
        outs = {}
        if args.json:
            outs['json'] = stack.enter_context(SafeOutput(
                args.json, kind='file', option='--json', command='vibtx bench',
                ours=_our_records, suffixes=('.json',)))
        if args.readme:
            readme = Path(args.readme)
            if not readme.is_symlink() and readme.is_file() and not _has_markers(readme):
                raise OutputError(f'--readme {args.readme}: markers {_START} / {_END} not '
                                  'found; nothing was run')
            if not readme.exists() and not readme.is_symlink():
                raise OutputError(f'--readme {args.readme}: no such file')
            outs['readme'] = stack.enter_context(SafeOutput(
                readme, kind='file', option='--readme', command='vibtx bench',
                ours=_has_markers, inputs=[o.target for o in outs.values()]))
        return _run(args, outs)


def _run(args, outs: dict) -> int:
    names = args.only or BENCHMARKS
    records: list[dict] = []
    failed = False
    t0 = time.perf_counter()
    for name in names:
        try:
            mod = importlib.import_module(f'vibtx_ros.bench.{name}')
        except ModuleNotFoundError as exc:
            records.append({'name': name, 'ours_s': None, 'peer': None, 'peer_s': None,
                            'ratio': None, 'limit': None, 'limit_s': None, 'n': 0,
                            'params': {'check': f'not available: {exc.name}'}})
            continue
        t = time.perf_counter()
        recs = mod.run(quick=args.quick)
        for r in recs:
            if (r.get('params') or {}).get('check', '').startswith('FAIL'):
                failed = True
        records.extend(recs)
        print(f'[{name}] {len(recs)} records in {time.perf_counter() - t:.1f} s', flush=True)
    table = format_table(records)
    print(table)
    print(f'machine: {_machine()}; total {time.perf_counter() - t0:.1f} s')
    if 'json' in outs:
        write_json(outs['json'].path, records)
        outs['json'].commit()
    if 'readme' in outs:
        _update_readme(outs['readme'].target, outs['readme'].path, table, args.quick)
        outs['readme'].commit()
    return 1 if failed else 0


def _update_readme(path: Path, tmp: Path, table: str, quick: bool) -> None:
    start, end = _START, _END
    text = path.read_text()
    stamp = time.strftime('%Y-%m-%d')
    body = (f'{start}\n_`vibtx bench{" --quick" if quick else ""}` on {stamp}, '
            f'{_machine()}:_\n\n{table}\n{end}')
    head, rest = text.split(start, 1)
    tmp.write_text(head + body + rest.split(end, 1)[1])
    os.chmod(tmp, path.stat().st_mode & 0o7777)
