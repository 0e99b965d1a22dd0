# SPDX-License-Identifier: Apache-2.0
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

The jobs: :func:`vibtx_ros.jobs.bag_analysis.analyze_to_folder` (one bag, with its likely
causes) and :func:`vibtx_ros.jobs.fleet_analysis.analyze_fleet`; this module parses,
holds the :class:`~vibtx_ros.files.outputs.SafeOutput`, prints and chooses the exit code.
"""

from __future__ import annotations

import sys
from pathlib import Path

from vibtx_ros.analysis import OPTIONS, AnalysisParams, find_bags
from vibtx_ros.analysis.drops import EXIT_PARTIAL, exit_code
from vibtx_ros.commands import bag_config, help_text
from vibtx_ros.dynamics.config import load_config, model_from_config
from vibtx_ros.sensors.layout import sensor_layout
from vibtx_ros.errors import printable
from vibtx_ros.jobs.bag_analysis import AnalysisRun, analyze_to_folder
from vibtx_ros.jobs.fleet_analysis import FleetRun, analyze_fleet
from vibtx_ros.files.jsonio import dumps
from vibtx_ros.files.outputs import SafeOutput
from vibtx_ros.report import fleet_rows
from vibtx_ros.report.console import evidence_lines
from vibtx_ros.report.text import fmt
from vibtx_ros.report.verdict import analysis_words, verdict
from vibtx_ros.resources import config_path

__all__ = ['register', 'run']


def register(sub) -> None:
    """Add the ``analyze`` parser."""
    p = sub.add_parser('analyze', help='measured vs predicted seat vibration of bags',
                       description=help_text(__doc__, 1))
    p.add_argument('bag', nargs='+', metavar='BAG',
                   help='bags (folders or .mcap/.db3 files) or folders of bags')
    bag_config.add_options(p)
    p.add_argument('--report', required=True, metavar='DIR', help='report folder')
    p.add_argument('--json', action='store_true',
                   help='print the report (one bag) or fleet summary as JSON')
    p.add_argument('--workers', type=int, default=None,
                   help='local worker processes (default: all cores)')
    p.add_argument('--scheduler', default=None, metavar='ADDRESS',
                   help='dask.distributed scheduler address, e.g. tcp://host:8786')
    OPTIONS.add_options(p)
    p.add_argument('--no-plots', action='store_true', help='skip the PNGs')
    p.add_argument('--no-causes', action='store_true',
                   help='one bag with flagged bands: skip the "likely causes" (vibtx update)')
    p.set_defaults(func=run)


def run(args) -> int:
    """Analyse the bags and write the report(s)."""
    bags = find_bags(args.bag)
    params = AnalysisParams(**OPTIONS.from_args(args))
    bag_config.resolve(args, bags, checked=False)
    inputs = [Path(b) for b in args.bag] + [config_path(args.config).resolve()]
    folders = any(find_bags([a]) != [Path(a)] for a in args.bag)
    with SafeOutput(args.report, inputs=inputs, option='--report',
                    command='vibtx analyze') as output:
        cfg = load_config(args.config)
        notes = bag_config.check(args, bags, cfg)  # once: the analyses record these notes
        model = model_from_config(cfg)
        sensor_layout(model)  # its mountings checked at load, before any bag is read
        if len(bags) == 1 and args.scheduler is None and not folders:
            return _one_bag(args, bags[0], model, params, output, notes[0])
        fleet = analyze_fleet(bags, model, output.path, params, plots=not args.no_plots,
                              workers=args.workers, scheduler=args.scheduler, notes=notes)
        code = exit_code(list(fleet.results))
        written = output.commit(replace=code in (0, EXIT_PARTIAL))
    _print_fleet(fleet, output.target, args.json)
    _kept(written, output.target)
    return code


def _one_bag(args, bag: Path, model, params: AnalysisParams, output: SafeOutput,
             notes: list[str]) -> int:
    """Analyse one bag into the report folder (with its likely causes), print, exit code."""
    run = analyze_to_folder(bag, model, output.path, params, causes=not args.no_causes,
                            plots=not args.no_plots, notes=notes)
    if run.problem:
        print(f'vibtx analyze: error: {printable(run.problem)}', file=sys.stderr)
    code = exit_code(run.result)
    written = output.commit(replace=code in (0, EXIT_PARTIAL))
    if args.json and written:
        print(dumps(run.report))
    elif not args.json:
        _print_one(run, output.target, model.config)
    _kept(written, output.target)
    return code


def _print_one(run: AnalysisRun, out: Path, config: dict) -> None:
    result, doc = run.result, run.report
    print(doc.get('verdict') or verdict(doc))
    print(f'bag {printable(result.bag)}: {doc.get("analysis") or result.status}'
          + (f' ({result.error})' if result.error else ''))
    for topic, c in result.topics.items():
        dropped = {k: v for k, v in c.dropped.items() if v}
        print(f'  {topic:<24} read {c.read:>7}  used {c.used:>7}  '
              f'dropped {dropped or 0}  gaps {c.gaps or 0}/{c.long_gaps or 0} long')
    t = result.time
    if t is not None and t.rms_measured is not None:
        print(f'prediction {result.prediction.source if result.prediction else None}: seat '
              'r.m.s. measured '
              f'{fmt(t.rms_measured)} predicted {fmt(t.rms_predicted)} m/s^2')
    for line in evidence_lines(result, doc, run.causes, config):
        print(line)
    print(f'report: {printable(out / "index.html")}' if (out / 'index.html').exists()
          else f'report: {printable(out)}')


def _print_fleet(fleet: FleetRun, out: Path, as_json: bool) -> None:
    if as_json:
        print(dumps(fleet.summary), end='\n\n')  # fleet.json's text, then a blank line
        return
    head = (f'{"bag":<28} {"analysis":<8} {"dur s":>7} {"rms meas":>9} {"rms pred":>9} '
            f'{"err %":>6} {"corr":>6} {"a_w meas":>9} {"a_w pred":>9} {"flags":>5}')
    print(head)
    print('-' * len(head))
    for r in fleet_rows(fleet.results):
        rel = r['rel_rms_error']
        done = analysis_words(r['status']).removeprefix('analysis ')
        print(f'{Path(r["bag"]).name[:28]:<28} {done:<8} {fmt(r["duration_s"]):>7} '
              f'{fmt(r["rms_measured"]):>9} {fmt(r["rms_predicted"]):>9} '
              f'{fmt(None if rel is None else 100 * rel):>6} '
              f'{fmt(r["correlation"], "unit"):>6} {fmt(r["a_w_measured"]):>9} '
              f'{fmt(r["a_w_predicted"]):>9} {r["n_flagged"]:>5}')
        if r['error']:
            print(f'    {r["error"]}')
    print(f'fleet summary: {printable(out / "fleet.csv")}')


def _kept(written: bool, out: Path) -> None:
    if not written:
        print(f'vibtx analyze: the earlier report in {printable(out)} is kept: this run did not '
              'complete, its report was not written', file=sys.stderr)
