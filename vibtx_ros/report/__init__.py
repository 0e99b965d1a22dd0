# SPDX-License-Identifier: Apache-2.0
"""
Reports of the measured-versus-predicted analysis: folders, plots, words and a page.

* :mod:`~vibtx_ros.report.folder` - :func:`write_report` (``report.json``, CSVs, PNGs,
  the "likely causes" section and ``index.html`` of one bag, written once from a
  finished analysis, never patched afterwards), the fleet summary;
* :mod:`~vibtx_ros.report.plots` - the PNGs;
* :mod:`~vibtx_ros.report.text` - one rounding rule (:func:`fmt`), the exposure
  verdict, why a value is missing; what the console, the plots and the page print;
* :mod:`~vibtx_ros.report.html` - ``index.html``;
* :mod:`~vibtx_ros.report.console` - the console lines under the verdict and the likely
  causes (``vibtx analyze``, ``vibtx report``).
"""

from vibtx_ros.report.folder import (
    FLEET_COLUMNS,
    fleet_rows,
    write_fleet,
    write_report,
    write_report_folder,
)
from vibtx_ros.report.html import write_index
from vibtx_ros.report.plots import write_whatif_plot

__all__ = ['FLEET_COLUMNS', 'fleet_rows', 'write_fleet', 'write_index', 'write_report',
           'write_report_folder', 'write_whatif_plot']
