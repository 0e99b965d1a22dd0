"""
``vibtx analyze BAG [BAG...] --config CONFIG --report DIR``: measured vs predicted seat vibration.

One bag: its report folder is ``DIR`` (``report.json``, ``frf_<channel>.csv``,
``seat_psd.csv`` and PNGs, see :mod:`vibtx_ros.report`). Several bags, or folders of
bags: one folder per bag under ``DIR`` (named after the bag) plus the fleet summary
``fleet.json`` and ``fleet.csv``; the bags are analysed in parallel on local
processes (``--workers``) or, with ``--scheduler ADDRESS``, as one task per bag on a
dask.distributed cluster (optional dependency ``dask[distributed]``; the workers must
read the bags at the same paths). Exit code 0 when every bag was analysed completely,
2 otherwise.
"""

from __future__ import annotations

import json
import sys
from functools import partial
from pathlib import Path

from vibtx_ros.commands import help_text
from vibtx_ros.errors import printable
from vibtx_ros.jsonio import dumps

__all__ = ['register', 'run']


def register(sub) -> None:
    """Add the ``analyze`` parser."""
    p = sub.add_parser('analyze', help='measured vs predicted seat vibration of bags',
                       description=help_text(__doc__, 1))
    p.add_argument('bag', nargs='+', metavar='BAG',
                   help='bags (folders or .mcap/.db3 files) or folders of bags')
    from vibtx_ros.commands import bag_config  # noqa: PLC0415

    bag_config.add_options(p)
    p.add_argument('--report', required=True, metavar='DIR', help='report folder')
    p.add_argument('--json', action='store_true',
                   help='print the report (one bag) or fleet summary as JSON')
    p.add_argument('--workers', type=int, default=None,
                   help='local worker processes (default: all cores)')
    p.add_argument('--scheduler', default=None, metavar='ADDRESS',
                   help='dask.distributed scheduler address, e.g. tcp://host:8786')
    from vibtx_ros.analysis import OPTIONS  # noqa: PLC0415

    OPTIONS.add_options(p)
    p.add_argument('--no-plots', action='store_true', help='skip the PNGs')
    p.add_argument('--no-causes', action='store_true',
                   help='one bag with flagged bands: skip the "likely causes" (vibtx update)')
    p.set_defaults(func=run)


def _params(args):
    from vibtx_ros.analysis import OPTIONS, AnalysisParams  # noqa: PLC0415

    return AnalysisParams(**OPTIONS.from_args(args))


def _print_one(result, out: Path) -> None:
    from vibtx_ros.report.text import channel_line, exposure_lines, fmt  # noqa: PLC0415

    print(f'bag {result.bag}: {result.status}' + (f' ({result.error})' if result.error
                                                  else ''))
    for topic, c in result.topics.items():
        dropped = {k: v for k, v in c.get('dropped', {}).items() if v}
        print(f'  {topic:<24} read {c.get("read", 0):>7}  used {c.get("used", 0):>7}  '
              f'dropped {dropped or 0}  gaps {c.get("gaps", 0)}/{c.get("long_gaps", 0)} long')
    if 'rms_measured' in result.time:
        t = result.time
        print(f'  prediction {result.prediction.get("source")}: seat r.m.s. measured '
              f'{fmt(t["rms_measured"])} predicted {fmt(t["rms_predicted"])} m/s^2, error '
              f'{fmt(100 * t["rel_rms_error"])} %, correlation '
              f'{fmt(t["correlation"], "unit")}, {fmt(t["s"])} s compared')
    if result.exposure:
        for line in exposure_lines(result):
            print(line if line.startswith('  ') else f'  {line}')
    for ch in result.channels:
        if ch.estimator == 'none':
            continue
        c = ch.peak.get('comparison', {})
        print(f'  {channel_line(result, ch)}; {ch.estimator}, peak height measured / '
              f'predicted {fmt(c.get("height_error_db"), "db")} dB')
    dead = [ch.name for ch in result.channels if ch.estimator == 'none']
    if dead:
        print(f'  not excited by this bag (input constant; no estimate, no plot): '
              f'{", ".join(dead)}')
    for w in result.warnings:
        print(f'  WARN: {w}')
    print(f'report: {printable(out / "index.html")}' if (out / 'index.html').exists() else
          f'report: {printable(out)}')


def format_causes(causes) -> str:
    """
    Format the likely causes in a few lines.

    Parameters
    ----------
    causes : UpdateResult
        The estimates.

    Returns
    -------
    str
        One line for the explanation, one per changed parameter.
    """
    lines = ['  likely causes: ' + (', '.join(causes.explanation) or 'none found among '
                                    'the candidate parameters')]
    for n in causes.changed:
        p = causes.parameter(n)
        lines.append(f'    {n}: x{p.ratio:.2f} ({p.ci95[0] / p.model:.2f}..'
                     f'{p.ci95[1] / p.model:.2f}, 95 %)')
    return '\n'.join(lines)


def _print_fleet(rows, out: Path) -> None:
    from vibtx_ros.report.text import fmt  # noqa: PLC0415

    head = (f'{"bag":<28} {"status":<8} {"dur s":>7} {"rms meas":>9} {"rms pred":>9} '
            f'{"err %":>6} {"corr":>6} {"a_w meas":>9} {"a_w pred":>9} {"flags":>5}')
    print(head)
    print('-' * len(head))
    for r in rows:
        rel = r['rel_rms_error']
        print(f'{Path(r["bag"]).name[:28]:<28} {r["status"]:<8} {fmt(r["duration_s"]):>7} '
              f'{fmt(r["rms_measured"]):>9} {fmt(r["rms_predicted"]):>9} '
              f'{fmt(None if rel is None else 100 * rel):>6} '
              f'{fmt(r["correlation"], "unit"):>6} {fmt(r["a_w_measured"]):>9} '
              f'{fmt(r["a_w_predicted"]):>9} {r["n_flagged"]:>5}')
        if r['error']:
            print(f'    {r["error"]}')
    print(f'fleet summary: {printable(out / "fleet.csv")}')


def _folders(bags: list[Path], out: Path) -> list[Path]:
    """One report folder per bag, named after it (made unique)."""
    seen: dict[str, int] = {}
    dirs = []
    for b in bags:
        name = b.stem if b.is_file() else b.name
        k = seen.get(name, 0)
        seen[name] = k + 1
        dirs.append(out / (name if k == 0 else f'{name}-{k}'))
    return dirs


def run(args) -> int:
    """Analyse the bags and write the report(s)."""
    from vibtx_ros.analysis import (PartialAnalysisError, analyze_bag,  # noqa: PLC0415
                                    analyze_bags, find_bags)
    from vibtx_ros.dynamics.config import load_model  # noqa: PLC0415
    from vibtx_ros.outputs import SafeOutput  # noqa: PLC0415
    from vibtx_ros.report import (  # noqa: PLC0415
        add_likely_causes,
        fleet_rows,
        write_fleet,
        write_report,
    )
    from vibtx_ros.resources import config_path  # noqa: PLC0415

    from vibtx_ros.analysis.drops import EXIT_PARTIAL, exit_code  # noqa: PLC0415
    from vibtx_ros.commands import bag_config  # noqa: PLC0415

    bags = find_bags(args.bag)
    params = _params(args)
    bag_config.resolve(args, bags, checked=False)
    inputs = [Path(b) for b in args.bag] + [config_path(args.config).resolve()]
    plots = not args.no_plots
    folders = any(find_bags([a]) != [Path(a)] for a in args.bag)
    with SafeOutput(args.report, inputs=inputs, option='--report',
                    command='vibtx analyze') as output:
        out, work = output.target, output.path
        bag_config.check(args, bags)
        model = load_model(args.config)
        if len(bags) == 1 and args.scheduler is None and not folders:
            try:
                result = analyze_bag(bags[0], model, params=params)
            except PartialAnalysisError as exc:
                result = exc.result
                print(f'vibtx analyze: error: {exc}', file=sys.stderr)
            write_report(result, work, plots=plots)
            causes = None if args.no_causes else add_likely_causes(result, bags[0],
                                                                   args.config, work,
                                                                   plots=plots)
            code = exit_code(result)
            doc = json.loads((work / 'report.json').read_text())
            written = output.commit(replace=code in (0, EXIT_PARTIAL))
            if args.json and written:
                print(dumps(doc))
            elif not args.json:
                _print_one(result, out)
                if causes is not None:
                    print(format_causes(causes))
            _kept(written, out)
            return code
        dirs = _folders(bags, work)
        if args.scheduler is None:
            results = analyze_bags(bags, model, params=params, workers=args.workers,
                                   report_dirs=dirs, write=partial(write_report, plots=plots))
        else:
            results = analyze_bags(bags, model, params=params, scheduler=args.scheduler)
            for r, d in zip(results, dirs, strict=True):
                write_report(r, d, plots=plots)
        write_fleet(results, work)
        code = exit_code(results)
        fleet = (work / 'fleet.json').read_text()
        written = output.commit(replace=code in (0, EXIT_PARTIAL))
    if args.json:
        print(fleet)
    else:
        _print_fleet(fleet_rows(results), out)
    _kept(written, out)
    return code


def _kept(written: bool, out: Path) -> None:
    if not written:
        print(f'vibtx analyze: the earlier report in {printable(out)} is kept: this run did not '
              'complete, its report was not written', file=sys.stderr)
