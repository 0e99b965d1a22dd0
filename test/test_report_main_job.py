# SPDX-License-Identifier: Apache-2.0
"""
``vibtx report``, the README's main job, end to end: console, summary.json, the folder, index.html.

One run on the default demo bag, a stated departure (``rear_mounted_worn``: the drive of
``rear_mounted`` on a tractor whose seat damper ``c1`` is 0.6 times the config's and whose
rear tyre stiffness ``k2`` is 0.8 times, bags/README.md). Truths independent of the analysis code:

* the seat r.m.s. error and correlation recomputed from the output bag read with
  rosbags' own reader (the recorded node-engine prediction against the measured seat
  over the compared rows);
* the measured a_w from the ISO 2631-1 Annex A weighting written out here and applied
  in the frequency domain (the analysis filters in the time domain);
* the likely causes: the bag's own perturbations, read from its metadata;
* the page: parsed by :mod:`html.parser`, every image decoded, every link resolved;
  rendered by headless Chromium where it is installed.
"""

import base64
import html
import math
import os
import re
import shutil
import struct
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
from conftest import MAIN_JOB_BAG, REPO, loads_strict, wait_for
from helpers.iso_weighting import annex_a
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from vibtx_ros.files.outputs import MARKER

BAG = MAIN_JOB_BAG   # conftest.main_job: vibtx report --bag BAG --out DIR, once per run
# the bag's --perturb keys and the model parameters they scale
PERTURBED = {'seat_damping': 'tractor.c1', 'rear_tyre_stiffness': 'tractor.k2'}


pytestmark = pytest.mark.slow(reason='the main job on the 120 s demo bag, once (session fixture)')


def _seat(bag: Path, topic: str = 'seat/accel') -> tuple[np.ndarray, np.ndarray]:
    """Stamps and ``linear_acceleration.z`` of an Imu topic, read with rosbags' reader."""
    t, v = [], []
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        conns = [c for c in reader.connections if c.topic.lstrip('/') == topic]
        assert len(conns) == 1, [c.topic for c in reader.connections]
        for conn, _t, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            t.append(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec)
            v.append(msg.linear_acceleration.z)
    return np.array(t), np.array(v)


def test_the_weighting_used_here_is_the_standards_table():
    # ISO 2631-1:1997 Table 3, Wk x 1000 at 0.5, 1, 2, 4, 8, 16 Hz
    table = np.array([418, 482, 531, 967, 1036, 768]) / 1000
    np.testing.assert_allclose(np.abs(annex_a([0.5, 1, 2, 4, 8, 16], 'Wk')), table, rtol=0.01)


def test_console_says_level_reasons_and_page(main_job):
    code, text, out = main_job
    assert code == 0, text
    # a verdict first: the summary's sentence, naming the bag's departures in words (issue 24)
    verdict = loads_strict((out / 'summary.json').read_text())['verdict']
    assert text.splitlines()[0] == verdict
    assert verdict.startswith('The seat damper is worn (damping x0.60') and \
        'the rear tyres are soft (stiffness x0.80' in verdict, verdict
    # the Directive's verdict over the seat's axes, naming the deciding one (issue 26)
    assert 'exposure (8 h day, Directive 2002/44/EC): measured OK on z (vertical): A(8) ' \
        in text and 'below the action values' in text
    # every missing value is explained where it is printed
    for m in re.finditer(r'n/a', text):
        assert text[m.end():m.end() + 2] == ' (', text[m.start() - 80:m.end() + 40]
    assert 'not excited by this bag' in text and 'hitch:wrench.torque.y' in text
    assert 'seat damper (tractor.c1)' in text and 'likely causes (explained): ' in text
    assert text.rstrip().splitlines()[-1].startswith(f'report: {out / "index.html"}')


def test_every_json_file_is_strict(main_job):
    _, _, out = main_job
    docs = sorted(out.rglob('*.json')) + [out / MARKER]
    names = {p.name for p in docs}
    assert {'report.json', 'summary.json', 'likely_causes.json', MARKER} <= names
    for p in docs:
        loads_strict(p.read_text())


def test_every_file_names_the_final_folder_not_the_work_folder(main_job):
    """
    The folder is written aside (``.<name>.vibtx-tmp-<random>``) and renamed into place.

    The predicted bag is analysed where it is written, inside that work folder; every file
    (JSON, page, CSV, the predicted bag's metadata) names the folder it is found in.
    """
    _, _, out = main_job
    texts = [p for p in sorted(out.rglob('*'))
             if p.suffix in ('.json', '.html', '.csv', '.yaml')]
    assert {'report.json', 'summary.json', 'likely_causes.json', 'index.html',
            'metadata.yaml'} <= {p.name for p in texts}
    for p in texts:
        assert '.vibtx-tmp-' not in p.read_text(), p
    predicted = str(out / 'predicted')
    causes = loads_strict((out / 'likely_causes.json').read_text())
    assert causes['records'] == [predicted]
    named = [w for w in causes['warnings'] if 'carry no signal' in w]
    assert named and all(w.startswith(f'{predicted}: ') for w in named)
    rep = loads_strict((out / 'report.json').read_text())
    assert rep['bag'] == predicted and rep['likely_causes']['warnings'] == causes['warnings']


def test_summary_numbers_against_an_independent_computation(main_job):
    _, _, out = main_job
    s = loads_strict((out / 'summary.json').read_text())
    rep = loads_strict((out / 'report.json').read_text())
    fs = rep['grid']['fs']
    # The recorded prediction (the node engine's, in report/predicted at the predictor's
    # rate) against the measured seat, over the compared rows (the settled end), read with
    # rosbags' reader: the r.m.s. error and correlation recomputed.
    tm, ym = _seat(out / 'predicted')
    tp, yp = _seat(out / 'predicted', 'seat/accel_predicted')
    n = int(round(s['compared_s'] * fs))
    t_end = rep['grid']['t_end']
    keep = (tm > t_end - n / fs + 0.5 / fs) & (tm <= t_end + 0.5 / fs)
    assert keep.sum() == n
    at = {round(t * 1e9): y for t, y in zip(tp, yp, strict=True)}
    m = ym[keep] - ym[keep].mean()
    p = np.array([at[round(t * 1e9)] for t in tm[keep]])
    p -= p.mean()
    rel = np.sqrt(np.mean((p - m) ** 2) / np.mean(m ** 2))
    corr = np.corrcoef(m, p)[0, 1]
    print(f'main job: r.m.s. error {100 * rel:.2f} % (summary '
          f'{100 * s["seat_rms_error_rel"]:.2f} %), correlation {corr:.4f} '
          f'({s["seat_correlation"]:.4f}), r.m.s. measured {np.std(m):.4f} '
          f'({rep["time"]["rms_measured"]:.4f}), predicted {np.std(p):.4f} '
          f'({rep["time"]["rms_predicted"]:.4f}) m/s^2')
    assert rep['time']['rms_measured'] == pytest.approx(np.std(m), rel=0.005)
    assert rep['time']['rms_predicted'] == pytest.approx(np.std(p), rel=0.01)
    assert s['seat_rms_error_rel'] == pytest.approx(rel, rel=0.02)
    assert s['seat_correlation'] == pytest.approx(corr, abs=3e-3)
    # a_w: the Annex A weighting applied to the spectrum of the compared rows
    X = np.fft.rfft(m)
    f = np.fft.rfftfreq(n, 1 / fs)
    w2 = np.full(f.size, 2.0)
    w2[0] = 1.0
    w2[-1] = 1.0 if n % 2 == 0 else 2.0
    a_w = math.sqrt(np.sum(w2 * (np.abs(annex_a(f, 'Wk')) * np.abs(X)) ** 2) / n ** 2)
    ex = s['exposure']['measured']
    print(f'main job: a_w {a_w:.4f} m/s^2 (summary {ex["a_w"]:.4f})')
    assert ex['a_w'] == pytest.approx(a_w, rel=0.02)
    assert ex['a8'] == pytest.approx(ex['a_w'], rel=1e-12)     # an 8 h day
    assert ex['vdv8'] == pytest.approx(ex['vdv'] * (28800 / ex['duration_s']) ** 0.25,
                                       rel=1e-9)
    assert ex['level'] == ('OK' if a_w < 0.5 * 0.98 and ex['vdv8'] < 9.1 else ex['level'])
    assert s['exposure_verdict']['measured'].startswith(ex['level'])
    # the departure: the bag's own perturbations are the likely causes, at their values
    meta = (REPO / 'bags' / BAG / 'metadata.yaml').read_text()
    factors = {PERTURBED[k]: float(v) for k, v in
               re.findall(r'(seat_damping|rear_tyre_stiffness)=([0-9.]+)', meta)}
    assert sorted(factors) == sorted(PERTURBED.values()), meta
    assert sorted(s['likely_causes']) == sorted(factors)
    causes = loads_strict((out / 'likely_causes.json').read_text())
    for name, factor in factors.items():
        q = next(q for q in causes['parameters'] if q['name'] == name)
        assert q['ci95'][0] / q['model'] < factor * 1.01 and \
            q['ci95'][1] / q['model'] > factor * 0.99, (name, q)
        assert q['ratio'] == pytest.approx(factor, rel=0.02), (name, q)
    # the summary says what report.json says, and why each missing value is missing
    for ch in rep['channels']:
        sc = s['channels'][ch['name']]
        assert sc['flagged_bands_hz'] == ch['flagged_bands_hz']
        assert sc['frac'] == ch['frac']
        assert (sc['frac'] is None) == ('frac' in sc['notes'])
        for key in ('measured', 'model'):
            assert (sc['peak'][key]['f_hz'] is None) == (f'peak_{key}' in sc['notes'])
    assert any(sc['flagged_bands_hz'] for sc in s['channels'].values())
    assert s['not_excited'] == ['hitch:wrench.torque.y']
    assert not (out / 'frf_hitch_wrench_torque_y.png').exists()
    assert not (out / 'frf_hitch_wrench_torque_y.csv').exists()  # no CSV of NaN (issue 24)
    assert s['index'] == str(out / 'index.html')


class _Page(HTMLParser):
    def __init__(self):
        super().__init__()
        self.images, self.links, self.stack, self.text = [], [], [], []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == 'img':
            self.images.append(a)
        elif tag == 'a':
            self.links.append(a.get('href'))
        if tag not in ('img', 'meta', 'br'):
            self.stack.append(tag)

    def handle_endtag(self, tag):
        assert self.stack and self.stack[-1] == tag, (tag, self.stack[-5:])
        self.stack.pop()

    def handle_data(self, data):
        self.text.append(data)


def _png_size(data: bytes) -> tuple[int, int]:
    assert data[:8] == b'\x89PNG\r\n\x1a\n' and data[12:16] == b'IHDR'
    return struct.unpack('>II', data[16:24])


def test_index_html_parses_and_names_only_what_exists(main_job):
    _, _, out = main_job
    page = _Page()
    page.feed((out / 'index.html').read_text())
    page.close()
    assert page.stack == [], page.stack
    rep = loads_strict((out / 'report.json').read_text())
    pngs = [f for f in rep['files'] if f.endswith('.png')]
    assert len(page.images) == len(pngs) >= 6
    for img in page.images:
        src = img['src']
        assert src.startswith('data:image/png;base64,'), src[:60]
        w, h = _png_size(base64.b64decode(src.split(',', 1)[1]))
        assert w > 300 and h > 100 and img.get('alt')
    csvs = [f for f in rep['files'] if f.endswith('.csv')]
    assert set(csvs) <= set(page.links)
    assert 'summary.json' in page.links  # written last, linked all the same (issue 24)
    for href in page.links:
        assert not re.match(r'[a-z]+:', href), href      # relative: the folder moves whole
        assert (out / href).exists(), href
    text = ' '.join(page.text)
    for w in rep['warnings']:
        assert w in text
    assert 'Likely causes' in text and 'tractor.c1' in text
    assert 'Not excited by this bag' in text
    assert 'Directive 2002/44/EC' in text or 'action values' in text


CHECK = """<script>
window.__errors = [];
window.addEventListener('error', function (e) {
  window.__errors.push(String(e.message || (e.target && (e.target.src || e.target.href)))
                       .slice(0, 200));
}, true);
window.addEventListener('load', function () {
  var imgs = Array.prototype.slice.call(document.images);
  var out = document.createElement('pre');
  out.id = 'vibtx-check';
  out.textContent = JSON.stringify({
    widths: imgs.map(function (i) { return i.complete ? i.naturalWidth : 0; }),
    errors: window.__errors,
    lines: document.body.innerText.split('\\n').filter(function (l) { return l.trim(); })
                                    .slice(0, 2)});
  document.body.appendChild(out);
});
</script>"""


def test_index_html_renders_in_headless_chromium(main_job, tmp_path):
    """
    Every image loads (natural width > 0) and the page logs no error.

    Chromium is looked for when the test runs, not when it is collected (.ci/run installs
    it beside the suite: ``VIBTX_CHROMIUM=wait:FILE``, the install's outcome); where
    .ci/run installed or found it its absence is a failure, elsewhere a skip.
    """
    mode = os.environ.get('VIBTX_CHROMIUM', '')
    if mode.startswith('wait:'):   # .ci/run installs it beside the suite: its outcome
        status = Path(mode[5:])
        assert wait_for(status.exists, 330, interval=0.5), f'no chromium install outcome {status}'
        mode = 'required' if status.read_text().strip() == 'installed' else ''
    if shutil.which('chromium') is None:
        why = 'headless Chromium not installed (Debian: apt-get install -y chromium)'
        if mode == 'required':
            pytest.fail(f'{why}, but .ci/run installed it (VIBTX_CHROMIUM=required)')
        pytest.skip(why)
    _, _, out = main_job
    # the page as shipped plus a probe that writes what the browser saw into the DOM
    check = out / '.check.html'
    check.write_text((out / 'index.html').read_text().replace('<head>', '<head>' + CHECK, 1))
    try:
        run = subprocess.run(
            ['chromium', '--headless', '--no-sandbox', '--disable-gpu', '--disable-quic',
             '--no-first-run', '--disable-background-networking',
             '--disable-component-update', '--disable-sync',
             f'--user-data-dir={tmp_path / "profile"}', '--enable-logging=stderr', '--v=0',
             '--virtual-time-budget=10000', '--dump-dom', check.as_uri()],
            capture_output=True, text=True, timeout=120)
    finally:
        check.unlink()
    assert run.returncode == 0, run.stderr[-2000:]
    found = re.search(r'<pre id="vibtx-check">(.*?)</pre>', run.stdout, re.S)
    assert found, run.stdout[-2000:]
    seen = loads_strict(html.unescape(found.group(1)))
    rep = loads_strict((out / 'report.json').read_text())
    # the verdict is the first text after the title (issue 24)
    assert seen['lines'][0].endswith('measured vs predicted seat vibration'), seen['lines']
    assert seen['lines'][1] == rep['verdict'], seen['lines']
    n_png = sum(f.endswith('.png') for f in rep['files'])
    assert len(seen['widths']) == n_png and min(seen['widths']) > 0, seen
    assert seen['errors'] == [], seen
    console = [ln for ln in run.stderr.splitlines() if ':CONSOLE(' in ln]
    assert console == [], console
