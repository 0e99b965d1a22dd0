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
(:class:`vibtx_ros.outputs.SafeOutput`): a failed or interrupted run leaves the
previous report as it was.
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path

from vibtx_ros.commands import help_text
from vibtx_ros.errors import BagError, ConfigError, printable
from vibtx_ros.jsonio import write_json

__all__ = ['register', 'run']


def register(sub) -> None:
    """Add the ``report`` parser."""
    p = sub.add_parser('report', help='main job: model + sample bag -> predictor -> report',
                       description=help_text(__doc__, 0))
    from vibtx_ros.commands import bag_config  # noqa: PLC0415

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
    from vibtx_ros.analysis import OPTIONS  # noqa: PLC0415

    # The table's default, 16 s (1/16 Hz lines): the sample bags are 120 s long.
    OPTIONS.only('segment_s').add_options(p)
    p.set_defaults(func=run)


#: The default bag: the ``rear_mounted`` drive on a tractor with a worn seat damper and
#: a soft rear tyre (bags/README.md); its simulation when the bag is not installed.
DEMO_BAG = 'rear_mounted_worn'
DEMO_DRIVE = {'profile_class': 'C', 'speed': 2.0, 'duration': 120.0, 'fs': 250.0,
              'hitch_force_rms': 500.0, 'seed': 2, 'noise_rms': 0.02,
              'perturb': {'seat_damping': 0.6, 'rear_tyre_stiffness': 0.8}}


def _find_bag(name: str | None) -> tuple[Path | None, str]:
    """
    Find the bag to replay: ``(path, origin)``; ``(None, why)`` when it must be simulated.

    An explicit ``--bag`` must exist (a path or a sample bag name); only without one
    is the default sample bag simulated when it is not installed.
    """
    from vibtx_ros.resources import bag_path, sample_bags

    if name is not None and Path(name).exists():
        return Path(name).absolute(), 'given'
    try:
        found = bag_path(name or DEMO_BAG)
    except ConfigError:
        found = None
    if found is not None and found.exists():
        return found.absolute(), 'sample'
    if name is None:
        return None, 'simulated now: the sample bag is not installed'
    raise BagError(f'--bag {name[:120]!r}: no such bag (not a path that exists, nor a '
                   f'sample bag: {", ".join(sample_bags()) or "none installed"})')


def _simulate(config: str, out: Path) -> Path:
    from vibtx_ros import bagio
    from vibtx_ros.dynamics.config import load_model
    from vibtx_ros.simulate import simulate_scenario

    sc = simulate_scenario(load_model(config, reduce=False), **DEMO_DRIVE)
    bagio.write_topics(out, sc['topics'], storage='mcap')
    return out


def _name_the_final_folder(work: Path, out: Path) -> None:
    """
    Say ``out`` where the JSON files written in the temporary folder name it.

    The predicted bag is analysed where it is written (inside the temporary folder
    that becomes ``out``), so its messages name that folder; the report names the
    folder it will be found in.
    """
    for doc in work.glob('*.json'):
        text = doc.read_text()
        for was in {str(work), printable(work)}:  # a name that is not UTF-8: as shown
            if was in text:
                text = text.replace(was, printable(out))
        doc.write_text(text)


def progress(line: str) -> None:
    """Say what the job is doing, on stderr (stdout opens with the verdict)."""
    print(f'vibtx report: {line}', file=sys.stderr, flush=True)


def run(args) -> int:
    """Run the main job."""
    from vibtx_ros.analysis import OPTIONS, AnalysisParams, analyze_bag
    from vibtx_ros.analysis.drops import EXIT_PARTIAL, exit_code
    from vibtx_ros.commands.analyze import evidence_lines
    from vibtx_ros.commands.predict import predict_bag
    from vibtx_ros.dynamics.config import load_model
    from vibtx_ros.outputs import SafeOutput
    from vibtx_ros.report import add_likely_causes, write_report
    from vibtx_ros.report.html import write_index
    from vibtx_ros.report.text import channel_notes, exposure_verdict, not_excited
    from vibtx_ros.resources import config_path

    from vibtx_ros.commands import bag_config

    t0 = time.perf_counter()
    bag, origin = _find_bag(args.bag)
    bag_config.resolve(args, [bag] if bag is not None else [], checked=False)
    inputs = [config_path(args.config).resolve()] + ([bag] if bag is not None else [])
    with SafeOutput(args.out, inputs=inputs, command='vibtx report') as output, \
            tempfile.TemporaryDirectory() as tmp:
        out, work = output.target, output.path
        if bag is not None:  # after the output check, before any work
            bag_config.check(args, [bag])
        model = load_model(args.config)
        # progress on stderr: stdout opens with the verdict
        progress(f'model {model.name}: {len(model.dof_names()[0])} coupled DoFs, inputs '
                 f'{[c.name for c in model.channels]}')
        if bag is None:
            bag = _simulate(args.config, Path(tmp) / 'simulated')
        progress(f'bag {printable(bag)} ({origin})')
        predicted = out / 'predicted'
        res = predict_bag(bag, args.config, work / 'predicted')
        progress(f"predictor: {res['predictions']} seat predictions -> {printable(predicted)}")
        result = analyze_bag(work / 'predicted', model,
                             params=AnalysisParams(**OPTIONS.only('segment_s').from_args(args)))
        result.bag = str(predicted)
        plots = not args.no_plots
        write_report(result, work, source_bag=bag, plots=plots)
        causes = add_likely_causes(result, work / 'predicted', args.config, work, plots=plots)
        doc = json.loads((work / 'report.json').read_text())
        summary = {
            'verdict': doc.get('verdict'), 'analysis': doc.get('analysis'),
            'model': model.name, 'bag': printable(bag), 'bag_origin': origin,
            'status': result.status, 'warnings': result.warnings,
            'seat_rms_error_rel': result.time.get('rel_rms_error'),
            'seat_correlation': result.time.get('correlation'),
            'compared_s': result.grid.get('compared_s'),
            'exposure': result.exposure,
            'exposure_verdict': {w: exposure_verdict(result.exposure.get(w, {}))
                                 for w in ('measured', 'predicted')},
            'flag_count': doc.get('flag_count'),
            'channels': {ch.name: {'frac': ch.frac, 'peak': ch.peak,
                                   'flagged_bands_hz': [b['fc'] for b in ch.flagged],
                                   'notes': channel_notes(result, ch)}
                         for ch in result.channels},
            'not_excited': not_excited(result),
            'dropped': result.dropped,
            'likely_causes': causes.explanation if causes is not None else [],
            'likely_causes_status': causes.status if causes is not None else None,
            'index': printable(out / 'index.html'),
            'elapsed_s': round(time.perf_counter() - t0, 2),
        }
        write_json(work / 'summary.json', summary)
        write_index(work)  # the page links summary.json, written after it first
        _name_the_final_folder(work, out)
        code = exit_code(result)
        written = output.commit(replace=code in (0, EXIT_PARTIAL))
    print(doc.get('verdict') or '')
    print(f'model {model.name}, bag {printable(bag)} ({origin}): {doc.get("analysis")}')
    for line in evidence_lines(result, doc, causes, args.config):
        print(line)
    if result.status == 'partial':
        print(f'status partial (exit {code}): {result.error}')
    if written:
        print(f'report: {printable(out / "index.html")}  (folder {printable(out)}, '
              f'{summary["elapsed_s"]} s)')
    else:
        print(f'report: not written; the earlier report in {printable(out)} is kept '
              f'({result.status}: '
              f'{result.error})')
    return code
