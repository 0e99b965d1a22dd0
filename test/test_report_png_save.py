# SPDX-License-Identifier: Apache-2.0
"""
The report's PNG writer (one drawing, cut to the tight box) against matplotlib's own.

Truth: ``savefig(bbox_inches='tight', pad_inches=0.15)`` gives the size, and ``savefig``
of the same box with its corner on a whole pixel gives the picture (up to marks that
round to the next pixel).
"""

import io
import math

import numpy as np
from matplotlib.image import imread
from matplotlib.transforms import Bbox

from vibtx_ros.report import plots


def _figure():
    fig = plots._figure(4.0, 2.0)
    ax = fig.subplots()
    f = np.logspace(-0.5, 1.5, 50)
    ax.loglog(f, 1 / (1 + f ** 2), label='a curve with a long name that leaves the figure')
    ax.plot(2.0, 0.2, 'o', mfc='none', label='a marker')
    ax.set_title('a title\nof two lines', fontsize=10)
    ax.set_xlabel('frequency (Hz)')
    ax.legend(**plots.LEGEND)
    return fig


def _png(fig, **kw) -> np.ndarray:
    buf = io.BytesIO()
    fig.savefig(buf, format='png', **kw)
    buf.seek(0)
    return imread(buf)


def test_the_png_is_the_tight_box_savefig_draws(tmp_path):
    fig = _figure()
    plots._save(fig, tmp_path / 'a.png')
    ours = imread(tmp_path / 'a.png')
    tight = _png(fig, bbox_inches='tight', pad_inches=0.15)
    assert ours.shape == tight.shape
    assert ours.shape[1] > 4.0 * fig.dpi  # the legend outside the figure is in the PNG
    box = fig.get_tightbbox(fig.canvas.get_renderer()).padded(0.15)
    d = fig.dpi
    snapped = Bbox.from_bounds(math.floor(box.x0 * d) / d, math.floor(box.y0 * d) / d,
                               box.width, box.height)
    ref = _png(fig, bbox_inches=snapped)
    # the same picture, but for marks whose position rounds to the next pixel (2.4 % of
    # the pixels differ here: a text or line moved by one pixel)
    assert ours.shape == ref.shape
    assert (np.abs(ours - ref).max(axis=-1) > 0.02).mean() < 0.05
    # drawn again on the same canvas (the FRF plots' reuse): the same picture
    plots._save(fig, tmp_path / 'b.png')
    assert (tmp_path / 'b.png').read_bytes() == (tmp_path / 'a.png').read_bytes()
