# SPDX-License-Identifier: Apache-2.0
"""
Shared, cached runs for the test_first_day_* files (issue 24): one analysis, one report.

Cached per process (``functools.cache``), so the files that need them (xdist may run them
in one worker) pay for each once.
"""

import contextlib
import functools
import io
import tempfile
from pathlib import Path

BAG = 'rear_mounted_worn'
CONFIG = 'rear_mounted'


@functools.cache
def worn_analysis():
    """``analyze_bag`` of the departure bag with its config (offline prediction)."""
    from vibtx_ros.analysis import analyze_bag
    from vibtx_ros.dynamics.config import load_model
    from vibtx_ros.resources import bag_path

    model = load_model(CONFIG)
    return model, analyze_bag(bag_path(BAG), model)


@functools.cache
def worn_report():
    """``vibtx report --bag rear_mounted_worn --out DIR``: (exit code, console, folder)."""
    from vibtx_ros.cli import main

    out = Path(tempfile.mkdtemp(prefix='vibtx_first_day_')) / 'report'
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(['report', '--bag', BAG, '--out', str(out)])
    return code, buf.getvalue(), out
