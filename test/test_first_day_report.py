# SPDX-License-Identifier: Apache-2.0
"""
The report folder on the first day (issue 24): verdict first, nulls explained, no empty CSV.

One analysis of the departure bag written without plots (fast); truths: the page parsed
by :mod:`html.parser`, ``report.json`` walked independently of the product for its
``null`` values, the channel without signal read from the analysis.
"""

import json
from html.parser import HTMLParser

import pytest
from first_day_support import worn_analysis

from vibtx_ros.report import write_report


@pytest.fixture(scope='module')
def folder(tmp_path_factory):
    _, res = worn_analysis()
    return write_report(res, tmp_path_factory.mktemp('first_day') / 'rep', plots=False)


def _nulls(o, path=''):
    if isinstance(o, dict):
        for k, v in o.items():
            yield from _nulls(v, f'{path}.{k}' if path else k)
    elif isinstance(o, list):
        for i, v in enumerate(o):
            yield from _nulls(v, f'{path}[{i}]')
    elif o is None:
        yield path


def test_every_null_has_its_reason(folder):
    doc = json.loads((folder / 'report.json').read_text())
    nulls = [p for p in _nulls(doc) if not p.startswith('null_reasons')]
    assert len(nulls) > 50
    reasons = doc['null_reasons']
    missing = [p for p in nulls if p not in reasons]
    assert missing == [], missing[:10]
    vague = {p: r for p, r in reasons.items() if r in ('', 'no value')}
    assert vague == {}, list(vague.items())[:5]
    # the promised ones: bound_db and vs_model of untrusted bands
    assert any(p.endswith('.bound_db') for p in nulls)
    untrusted = [p for p in nulls if '.vs_model.' in p and 'bands' in p]
    assert untrusted and all('untrusted' in reasons[p] or 'not excited' in reasons[p]
                             for p in untrusted)


def test_no_csv_of_nan_for_a_channel_without_an_estimate(folder):
    _, res = worn_analysis()
    dead = [ch.name for ch in res.channels if ch.estimator == 'none']
    assert dead == ['hitch:wrench.torque.y']
    doc = json.loads((folder / 'report.json').read_text())
    assert 'frf_hitch_wrench_torque_y.csv' not in doc['files']
    assert not (folder / 'frf_hitch_wrench_torque_y.csv').exists()
    assert (folder / 'frf_hitch_wrench_force_z.csv').exists()


class _Text(HTMLParser):
    def __init__(self):
        super().__init__()
        self.texts: list[tuple[str, str]] = []
        self.tag = ''

    def handle_starttag(self, tag, attrs):
        self.tag = tag

    def handle_data(self, data):
        if data.strip() and self.tag not in ('style', 'title', 'script'):
            self.texts.append((self.tag, data.strip()))


def test_the_page_opens_with_the_verdict_and_no_bare_status(folder):
    doc = json.loads((folder / 'report.json').read_text())
    page = _Text()
    page.feed((folder / 'index.html').read_text())
    assert page.texts[0][0] == 'h1'
    assert page.texts[1] == ('p', doc['verdict'])
    n = sum(b['flagged'] for b in doc['seat']['bands'])
    assert n > 0 and doc['verdict'].startswith(
        f'The seat vibration departs from the model in {n} bands of the seat level')
    text = ' '.join(t for _, t in page.texts)
    assert 'status ok' not in text and 'analysis complete' in text
    # estimator caveats come after the findings
    assert text.index('Caveats of the estimates') > text.index('Transmissibility per input')
    assert text.count('MIMO H1 not trusted') == 1


def test_every_exposure_says_its_window():
    """a_w of one bag differs by command because the stretch does: each one says which."""
    from types import SimpleNamespace

    from vibtx_ros.commands.whatif import format_replay
    from vibtx_ros.report.text import exposure_lines, fmt

    _, res = worn_analysis()
    ex = res.exposure.measured
    # the exposure is over the compared rows, the same as the time-domain comparison's
    assert ex.duration_s == pytest.approx(res.time.s)
    first = exposure_lines(res)[0]
    assert f'over the {fmt(res.time.s)} s compared with the prediction' in first, first
    row = {'label': 'rear_mounted', 'a_w': 0.414, 'a8': 0.414, 'vdv': 1.7, 'vdv8': 7.0,
           'mtvv': 0.8, 'notes': []}
    text = format_replay(SimpleNamespace(bag='b', compared_s=113.1, rows=[row], measured=row,
                                         warnings=[]))
    assert text.splitlines()[0].startswith('bag b: exposure over the 113.1 s replayed')


def test_one_mimo_note_worded_for_the_channels():
    from vibtx_ros.analysis.mimo import untrusted_note

    _, res = worn_analysis()
    notes = [w for w in res.warnings if 'MIMO H1' in w and 'trusted' in w]
    assert len(notes) == 1, res.warnings
    assert 'front_wheel in 16 of 17 bands' in notes[0] and 'the wheels of one track' in notes[0]
    chans = {'pin': {'trusted': False}, 'imu': {'trusted': False}, 'ok': {'trusted': True}}
    rows = [{'fc': 1.0, 'channels': chans}]
    text = untrusted_note(rows, ['pin', 'imu', 'ok'], 0.8,
                          ['force', 'prescribed_acceleration', 'ground_acceleration'])
    assert 'pin in 1 of 1 bands, imu in 1 of 1 bands' in text and 'ok in' not in text
    assert 'load pins' in text and 'IMUs' in text and 'wheels' not in text
