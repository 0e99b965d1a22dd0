# SPDX-License-Identifier: Apache-2.0
"""
Reports of the measured-versus-predicted analysis: folders, plots, words and a page.

* :mod:`~vibtx_ros.report.folder` - :func:`write_report` (``report.json``, CSVs, PNGs,
  ``index.html`` of one bag), the "likely causes" section, the fleet summary;
* :mod:`~vibtx_ros.report.plots` - the PNGs;
* :mod:`~vibtx_ros.report.text` - one rounding rule (:func:`fmt`), the exposure
  verdict, why a value is missing; what the console, the plots and the page print;
* :mod:`~vibtx_ros.report.html` - ``index.html``.
"""

from vibtx_ros.report.folder import (
    FLEET_COLUMNS,
    add_likely_causes,
    fleet_rows,
    write_fleet,
    write_likely_causes,
    write_report,
)
from vibtx_ros.report.html import write_index
from vibtx_ros.report.plots import write_whatif_plot

__all__ = ['FLEET_COLUMNS', 'add_likely_causes', 'fleet_rows', 'write_fleet', 'write_index',
           'write_likely_causes', 'write_report', 'write_whatif_plot']
