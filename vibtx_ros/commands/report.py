# SPDX-License-Identifier: Apache-2.0
"""
``vibtx report``: the main job, end to end, on the shipped sample data by default.

1. build the coupled model (default: tractor + rear-mounted machine, Craig-Bampton);
2. replay the sample bag through the predictor engine (``vibtx predict``: the
   same values the seat_predictor node publishes) into ``<out>/predicted``;
3. analyse measured versus predicted transmissibility (``vibtx analyze``);
4. write ``<out>`` with ``report.json``, CSVs, PNGs and ``summary.json``, and
   print where it is.

Without ``--bag`` and without the shipped sample bag (a trimmed install) it simulates
one on the spot; a ``--bag`` that does not exist is an error (exit 2). The report
folder is written aside and renamed into place when complete
(:class:`vibtx_ros.files.outputs.SafeOutput`): a failed or interrupted run leaves the
previous report as it was.

The job itself is :func:`vibtx_ros.jobs.main_job.run_main_job`; this module parses, holds
the :class:`~vibtx_ros.files.outputs.SafeOutput`, prints and chooses the exit code.
"""

from __future__ import annotations

import sys

from vibtx_ros.analysis import OPTIONS, AnalysisParams
from vibtx_ros.analysis.drops import EXIT_PARTIAL, exit_code
from vibtx_ros.commands import bag_config, help_text
from vibtx_ros.dynamics.config import load_config, model_from_config
from vibtx_ros.sensors.layout import sensor_layout
from vibtx_ros.errors import printable
from vibtx_ros.jobs.main_job import DEMO_BAG, MainJobRun, find_bag, run_main_job
from vibtx_ros.files.outputs import SafeOutput
from vibtx_ros.report.console import evidence_lines
from vibtx_ros.resources import config_path

__all__ = ['progress', 'register', 'run']


def register(sub) -> None:
    """Add the ``report`` parser."""
    p = sub.add_parser('report', help='main job: model + sample bag -> predictor -> report',
                       description=help_text(__doc__, 0))
    bag_config.add_options(p)
    p.add_argument('--bag', default=None,
                   help='bag path, or the name of a sample bag in bags/ (default: the sample '
                        f'bag {DEMO_BAG}, a drive on a machine that departs from the model '
                        '(bags/README.md), simulated on the spot when it is not installed)')
    p.add_argument('--out', default='report', metavar='DIR',
                   help='report folder: new, empty or an earlier vibtx report (replaced '
                        'only when the run succeeds)')
    p.add_argument('--no-plots', action='store_true',
                   help='skip the PNGs (the numbers, CSVs and index.html are written all '
                        'the same; the plots take about a fifth of the run)')
    # The table's default, 16 s (1/16 Hz lines): the sample bags are 120 s long.
    OPTIONS.only('segment_s').add_options(p)
    p.set_defaults(func=run)


def progress(line: str) -> None:
    """Say what the job is doing, on stderr (stdout opens with the verdict)."""
    print(f'vibtx report: {line}', file=sys.stderr, flush=True)


def run(args) -> int:
    """Run the main job."""
    bag, origin = find_bag(args.bag)
    bag_config.resolve(args, [bag] if bag is not None else [], checked=False)
    inputs = [config_path(args.config).resolve()] + ([bag] if bag is not None else [])
    with SafeOutput(args.out, inputs=inputs, command='vibtx report') as output:
        cfg = load_config(args.config)
        notes = None  # a simulated bag: the analysis checks it
        if bag is not None:  # after the output check, before any work
            notes, = bag_config.check(args, [bag], cfg)
        model = model_from_config(cfg)
        sensor_layout(model)  # its mountings checked at load, before any work
        job = run_main_job(model, bag, origin, output.path, output.target, config=args.config,
                           params=AnalysisParams(**OPTIONS.only('segment_s').from_args(args)),
                           plots=not args.no_plots, progress=progress, notes=notes)
        code = exit_code(job.analysis.result)
        written = output.commit(replace=code in (0, EXIT_PARTIAL))
    _print(job, model.config, code, written)
    return code


def _print(job: MainJobRun, config: dict, code: int, written: bool) -> None:
    """Print the verdict, the evidence and where the report is (or why it is not)."""
    doc, result, out = job.analysis.report, job.analysis.result, job.out
    print(doc.get('verdict') or '')
    print(f'model {job.model}, bag {printable(job.bag)} ({job.origin}): {doc.get("analysis")}')
    for line in evidence_lines(result, doc, job.analysis.causes, config):
        print(line)
    if result.status == 'partial':
        print(f'status partial (exit {code}): {result.error}')
    if written:
        print(f'report: {printable(out / "index.html")}  (folder {printable(out)}, '
              f'{job.elapsed_s} s)')
    else:
        print(f'report: not written; the earlier report in {printable(out)} is kept '
              f'({result.status}: '
              f'{result.error})')
