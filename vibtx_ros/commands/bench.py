"""
``vibtx bench [--quick] [--only NAME ...] [--json FILE] [--readme]``: every speed claim, measured.

Each benchmark module in :mod:`vibtx_ros.bench` has ``run(quick) -> list[dict]``
returning records ``{"name", "ours_s", "peer", "peer_s", "ratio", "limit",
"limit_s", "n", "params"}`` with ``ratio = peer_s / ours_s`` (> 1: we are
faster), peers and limits timed in the same process run (best of ``n``), and
every record checked that ours and the peer agree (``params['check']``). A
peer that is not installed is reported as such, never silently skipped.
"""

from __future__ import annotations

import importlib
import math
import platform
import time
from pathlib import Path

from vibtx_ros.commands import help_text
from vibtx_ros.jsonio import write_json

__all__ = ['BENCHMARKS', 'format_table', 'register', 'run']

BENCHMARKS = ('startup', 'coupling', 'reduction', 'convolver', 'node', 'bag', 'update')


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
    import os
    return (f'{platform.machine()}, {os.cpu_count()} cores, Python '
            f'{platform.python_version()}, {platform.platform(terse=True)}')


def run(args) -> int:
    """Run the selected benchmarks and print the table."""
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
    if args.json:
        write_json(args.json, records)
    if args.readme:
        _update_readme(Path(args.readme), table, args.quick)
    return 1 if failed else 0


def _update_readme(path: Path, table: str, quick: bool) -> None:
    start, end = '<!-- bench:start -->', '<!-- bench:end -->'
    text = path.read_text()
    if start not in text or end not in text:
        raise SystemExit(f'{path}: markers {start} / {end} not found')
    stamp = time.strftime('%Y-%m-%d')
    body = (f'{start}\n_`vibtx bench{" --quick" if quick else ""}` on {stamp}, '
            f'{_machine()}:_\n\n{table}\n{end}')
    head, rest = text.split(start, 1)
    path.write_text(head + body + rest.split(end, 1)[1])
