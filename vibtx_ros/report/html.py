# SPDX-License-Identifier: Apache-2.0
"""
``index.html``: a report folder as one page a reader opens in a browser.

Built from the folder's own files (``report.json``, ``likely_causes.json`` when
present, the PNGs), so it says what they say: the seat comparison, the exposure and
where it stands against Directive 2002/44/EC, one row per channel with the reason
beside every missing value, the channels the bag does not excite, the warnings, the
likely causes, every plot and the 1/3-octave band tables, and links to the CSV and JSON
files.

The plots are embedded as ``data:image/png;base64`` URIs: the page is one file that
stays whole when it is mailed, attached to a ticket or copied out of the folder (about
1.35 times the PNGs' size). The CSV, JSON and bag links are relative: they are data to
open with other tools, and they work wherever the folder is. No script, no external
style sheet or font: the page loads offline.
"""

from __future__ import annotations

import base64
import json
from html import escape
from pathlib import Path

from vibtx_ros import __version__
from vibtx_ros.errors import printable
from vibtx_ros.report.text import NA, fmt, split_warnings
from vibtx_ros.report.verdict import (analysis_words, bands_text, flag_count, ratio_text,
                                      verdict)
from vibtx_ros.files.slug import channel_slug

__all__ = ['write_index']

STYLE = """
body { font-family: sans-serif; margin: 1.5em auto; max-width: 72em; color: #222;
       line-height: 1.35; padding: 0 1em; }
h1 { font-size: 1.4em; } h2 { font-size: 1.15em; margin-top: 1.6em;
     border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; margin: 0.5em 0; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.2em 0.6em; text-align: right; }
th { background: #dde5f2; } td.l, th.l { text-align: left; }
.warn { background: #fff4d6; } .error { background: #fbdada; } .ok { background: #e3f3e3; }
.note { color: #666; font-size: 0.85em; }
.verdict { font-size: 1.15em; font-weight: bold; padding: 0.5em 0.8em;
           border-left: 4px solid #1f4e9c; background: #eef2f9; }
figure { margin: 1em 0; } figure img { max-width: 100%; height: auto; }
figcaption { font-size: 0.85em; color: #444; }
"""

EXPOSURE_ROWS = (('a_w', 'a_w (weighted r.m.s.)', 'm/s²'), ('mtvv', 'MTVV (1 s)', 'm/s²'),
                 ('vdv', 'VDV', 'm/s^1.75'), ('crest_factor', 'crest factor', '-'),
                 ('a8', 'A(8)', 'm/s²'), ('vdv8', 'VDV(8)', 'm/s^1.75'))


def _e(x) -> str:
    """Escape for HTML, undecodable path bytes shown as U+FFFD (:func:`printable`)."""
    return escape(printable(x), quote=True)


def _table(head: list[str], rows: list[list[str]], left: int = 1) -> str:
    """Return a table of escaped cells, the first ``left`` columns left-aligned."""
    def cls(i: int) -> str:
        return ' class="l"' if i < left else ''
    out = ['<table><tr>' + ''.join(f'<th{cls(i)}>{h}</th>' for i, h in enumerate(head))
           + '</tr>']
    for r in rows:
        out.append('<tr>' + ''.join(f'<td{cls(i)}>{c}</td>' for i, c in enumerate(r))
                   + '</tr>')
    return '\n'.join(out) + '</table>'


def _level_class(level: str) -> str:
    return {'OK': 'ok', 'WARN': 'warn', 'ERROR': 'error'}.get(level, '')


def _image(folder: Path, name: str, caption: str) -> str:
    data = base64.b64encode((folder / name).read_bytes()).decode('ascii')
    return (f'<figure id="{_e(name)}"><img src="data:image/png;base64,{data}" '
            f'alt="{_e(caption)}"><figcaption>{_e(name)}: {_e(caption)}</figcaption>'
            '</figure>')


def _na(value: str, note: str | None) -> str:
    """Return a value, with the reason beside it when it does not exist."""
    if value != NA:
        return _e(value)
    return f'{NA} <span class="note">({_e(note or "no value")})</span>'


def _peak(pk: dict | None) -> str:
    pk = pk or {}
    f = fmt(pk.get('f_hz'))
    return f if f == NA else f'{f} Hz, zeta {fmt(pk.get("zeta"))}'


def _seat(doc: dict) -> str:
    t = doc.get('time', {})
    if 'rms_measured' not in t:   # a dead seat or prediction says which (report.json exposure)
        ex = doc.get('exposure') or {}
        why = '; '.join(e['no_measurement'] for e in (ex.get('measured') or {},
                                                      ex.get('predicted') or {})
                        if e.get('no_measurement'))
        return (f'<p>No time-domain comparison ({_e(why or "no valid stretch of 1 s or more")})'
                '.</p>')
    rel = t.get('rel_rms_error')
    rows = [['r.m.s. measured', f'{fmt(t["rms_measured"])} m/s²'],
            ['r.m.s. predicted', f'{fmt(t["rms_predicted"])} m/s²'],
            ['r.m.s. error', f'{fmt(None if rel is None else 100 * rel)} % of the measured'],
            ['correlation', fmt(t['correlation'], 'unit')],
            ['compared', f'{fmt(t.get("s"))} s in {t.get("runs", 1)} run(s)']]
    return _table(['seat', 'value'], rows)


def _exposure(doc: dict, folder: Path) -> str:
    ex = doc.get('exposure') or {}
    if not ex:
        return '<p>No exposure (no time-domain comparison).</p>'
    m, p, err = ex.get('measured', {}), ex.get('predicted', {}), ex.get('error_db', {})
    rows = [[_e(label), _e(unit), fmt(m.get(k)), fmt(p.get(k)),
             fmt(err.get(k), 'db') if k in err else ''] for k, label, unit in EXPOSURE_ROWS]
    verdict = doc.get('exposure_verdict_wk') or doc.get('exposure_verdict', {})
    out = [_table(['ISO 2631-1 (Wk, k = 1)', 'unit', 'measured', 'predicted',
                   'predicted / measured (dB)'], rows, left=2)]
    hours = doc.get('params', {}).get('exposure_s', 28800) / 3600
    for w, e in (('measured', m), ('predicted', p)):
        out.append(f'<p class="{_level_class(e.get("level", ""))}">{w} ({hours:g} h day): '
                   f'{_e(verdict.get(w, ""))}</p>')
    if (folder / 'exposure.png').is_file():
        out.append(_image(folder, 'exposure.png', 'daily exposure against the action and '
                          'limit values of Directive 2002/44/EC'))
    return '\n'.join(out)


def _axes(doc: dict) -> str:
    """Return the seat's axes, the deciding axis first, then SEAT % (report.json ``axes``)."""
    ax = doc.get('axes') or {}
    if not ax:
        return ''
    rows, table = [], ax.get('axes', {})
    order = sorted(table, key=lambda a: (a != ax.get('deciding_axis'), a))
    for a in order:
        r = table[a]
        m, p = r.get('measured', {}), r.get('predicted', {})
        why = r.get('no_measurement')
        decides = ' (deciding)' if a == ax.get('deciding_axis') else ''
        rows.append([_e(f'{a}{decides}'), _e(f'{r["weighting"]}, k {r["k"]:g}'),
                     _e(r.get('source') or 'none'), fmt(m.get('a_w')), fmt(m.get('mtvv')),
                     fmt(m.get('vdv')), fmt(m.get('crest_factor')), fmt(m.get('a8')),
                     fmt(m.get('vdv8')), fmt(p.get('a_w')),
                     _e(why or r.get('not_predicted') or '')])
    out = [_table(['axis', 'weighting', 'measured at', 'a_w (m/s²)', 'MTVV (m/s²)',
                   'VDV (m/s^1.75)', 'crest factor', 'k a_w A(8) (m/s²)',
                   'k VDV(8) (m/s^1.75)', 'predicted a_w (m/s²)', 'note'], rows, left=3)]
    if ax.get('deciding_axis'):
        out.append(f'<p class="{_level_class(ax.get("level", ""))}">Directive 2002/44/EC over '
                   f'the axes: deciding axis {_e(ax["deciding_axis"])} '
                   f'({_e(ax.get("deciding_metric", ""))}); A(8) {fmt(ax.get("a8"))} m/s² '
                   f'({_e(ax.get("a8_axis", ""))}), VDV(8) {fmt(ax.get("vdv8"))} m/s^1.75 '
                   f'({_e(ax.get("vdv8_axis", ""))}), a_v {fmt(ax.get("a_v"))} m/s²: '
                   f'{_e(ax.get("level", ""))}</p>')
    else:
        out.append(f'<p>No measured axis: {_e(ax.get("no_measurement", ""))}</p>')
    pct = ax.get('seat_pct') or {}
    cells = []
    for w in ('measured', 'predicted'):
        v = pct.get(w)
        why = pct.get('no_measurement' if w == 'measured' else 'not_predicted', '')
        cells.append(f'{w} {fmt(v["seat_pct"], "percent")} % (VDV '
                     f'{fmt(v["seat_vdv_pct"], "percent")} %)' if v else f'{w}: {why}')
    if pct:
        out.append(f'<p>SEAT % (ISO 10326-1, vertical, Wk, seat a_w / floor a_w; floor '
                   f'{_e(pct.get("floor", ""))}): {_e("; ".join(cells))}</p>')
    return '\n'.join(out)


def _channels(doc: dict) -> str:
    notes = doc.get('notes', {})
    rows = []
    for ch in doc.get('channels', []):
        n = notes.get(ch['name'], {})
        pk = ch.get('peak', {})
        flagged = ', '.join(fmt(x) for x in ch.get('flagged_bands_hz', [])) or 'none'
        siso = pk.get('comparison', {}).get('basis') == 'predicted_siso'
        est = ('SISO H1 (the MIMO H1 is untrusted)' if siso else
               ch['estimator'].replace('_', ' ').upper().replace('NONE', 'none'))
        rows.append([_e(ch['name']), _e(f'{ch.get("topic", "")} {ch.get("message_field", "")}'),
                     _e(est), _na(fmt(ch.get('frac'), 'unit'), n.get('frac')),
                     _na(_peak(pk.get('measured')), n.get('peak_measured')),
                     _na(_peak(pk.get('model')), n.get('peak_model')),
                     _na(_peak(pk.get('model_siso')), n.get('peak_model')) if siso else '',
                     _e(flagged)])
    out = [_table(['channel', 'signal', 'judged estimate', 'FRAC', 'measured peak',
                   'model FRF peak', 'model peak as the SISO H1 sees it',
                   'flagged bands (Hz)'], rows, left=3)]
    dead = doc.get('not_excited', [])
    if dead:
        out.append(f'<p>Not excited by this bag (the input is constant; no estimate, no '
                   f'plot): {_e(", ".join(dead))}.</p>')
    return '\n'.join(out)


def _bands(doc: dict) -> str:
    out = []
    coh_min = (doc.get('params') or {}).get('coherence_min')
    for ch in doc.get('channels', []):
        if ch['estimator'] == 'none':
            continue
        rows = []
        for b in ch.get('bands', []):
            cls = ' (flagged)' if b.get('flagged') else ''
            if coh_min is not None and b.get('coherence') is not None and \
                    b['coherence'] <= coh_min:  # noise: left out of every verdict
                cls = ' (not judged: coherence)'
            rows.append([fmt(b['fc']), str(b.get('n_bins', 0)), fmt(b.get('coherence'), 'unit'),
                         fmt(b.get('mag_error_db'), 'db'), fmt(b.get('bound_db')),
                         fmt(b.get('phase_error_deg')),
                         _e(('yes' if b.get('trusted') else 'no (SISO)') + cls)])
        out.append(f'<details><summary>{_e(ch["name"])}: 1/3-octave bands</summary>'
                   + _table(['fc (Hz)', 'lines', 'coherence', 'error (dB)', 'bound (dB)',
                             'phase error (deg)', 'MIMO trusted'], rows, left=0)
                   + '</details>')
    return '\n'.join(out)


def _causes(doc: dict, causes: dict | None, folder: Path) -> str:
    lc = doc.get('likely_causes')
    if not lc:
        return ''
    out = ['<h2 id="likely-causes">Likely causes</h2>']
    if 'error' in lc:
        out.append(f'<p>Not estimated: {_e(lc["error"])}</p>')
        return '\n'.join(out)
    if lc.get('status'):  # the diagnosis first, in words
        out.append(f'<p>Status: <b>{_e(lc["status"])}</b>: {_e(lc.get("verdict", ""))}</p>')
    words = {p['name']: p.get('label') for p in lc.get('parameters', [])}
    expl = ', '.join(f'{words[n]} ({n})' if words.get(n) else n
                     for n in lc.get('explanation', [])) or \
        'none found among the candidate parameters'
    out.append(f'<p>Explanation: <b>{_e(expl)}</b></p>')
    judged = [b for b in lc.get('bands', []) if b.get('before') is not None]
    if judged:
        def cell(b, key, rem):
            v = fmt(b.get(key))
            return f'({v})' if not b.get('judged') else v + (' *' if b.get(rem) else '')
        out.append(_table(['fc (Hz)', 'before (dB)', 'after (dB)'],
                          [[fmt(b['fc']), cell(b, 'before', 'remaining_before'),
                            cell(b, 'after', 'remaining_after')] for b in judged])
                   + '<p class="note">Seat level error, measured / model; ( ): not judged '
                     '(coherence too low: noise); *: not explained within the noise of the '
                     'measurement.</p>')
    rows = []
    for p in (causes or lc).get('parameters', []):
        ci = p.get('ci95')
        ratio = fmt(p.get('ratio'))
        label = p.get('label') or words.get(p['name'])
        limit = p.get('identifiable') and p.get('reason')  # at the limit of its search
        rows.append([_e(f'{label} ({p["name"]})' if label else p['name']), fmt(p.get('model')),
                     fmt(p.get('estimate')), ratio,
                     ratio_text(p['ratio'], ci[0] / p['model'], ci[1] / p['model']).split(
                         ', 95 % ')[-1] if ci and p.get('model') and not limit else NA,
                     _e(p.get('unit', '')), ' '.join(
                         (['CHANGED'] if p.get('changed') else [])
                         + ([_e(p['reason'])] if p.get('reason') and (limit or not p.get(
                             'changed')) else []))])
    out.append(_table(['parameter', 'model', 'estimate', 'ratio', '95 % interval (ratio)',
                       'unit', ''], rows))
    if (folder / 'likely_causes.png').is_file():
        out.append(_image(folder, 'likely_causes.png', 'where each parameter acts on the '
                          'seat, and the estimates'))
    return '\n'.join(out)


def _seat_flags(doc: dict) -> str:
    flags = doc.get('flag_count') or flag_count(doc)
    n_bands = len((doc.get('seat') or {}).get('bands', []))
    chans = '; '.join(f'{_e(n)} {len(v)} ({_e(bands_text(v))})' if v else f'{_e(n)} none'
                      for n, v in flags['channels'].items())
    return (f'<p>Flagged 1/3-octave bands of the seat level: <b>{len(flags["seat"])} of '
            f'{n_bands}</b> ({_e(bands_text(flags["seat"]))}). Per input channel: '
            f'{chans or "none"}.</p>')


def _links(folder: Path, files: list[str]) -> str:
    items = []
    for name in files + ['summary.json']:
        path = folder / name
        if name.endswith(('.csv', '.json')) and path.is_file() and name not in \
                [i[0] for i in items]:
            items.append((name, f'{path.stat().st_size / 1024:.0f} KiB'))
    if (folder / 'predicted' / 'metadata.yaml').is_file():
        items.append(('predicted/', 'the bag with seat/accel_predicted added'))
    lis = ''.join(f'<li><a href="{_e(n)}">{_e(n)}</a> <span class="note">{_e(d)}</span></li>'
                  for n, d in items)
    return f'<ul>{lis}</ul>'


def write_index(directory: str | Path) -> Path:
    """
    Write ``index.html`` of a report folder from its ``report.json`` and files.

    Parameters
    ----------
    directory : str or pathlib.Path
        The report folder (holding ``report.json``).

    Returns
    -------
    pathlib.Path
        The page written.
    """
    folder = Path(directory)
    doc = json.loads((folder / 'report.json').read_text())
    causes = None
    if (folder / 'likely_causes.json').is_file():
        causes = json.loads((folder / 'likely_causes.json').read_text())
    files = doc.get('files', [])
    bag = doc.get('source_bag') or doc.get('bag', '')
    title = f'{Path(bag).name}: measured vs predicted seat vibration'
    sp, grid = doc.get('spectral', {}), doc.get('grid', {})
    words = doc.get('analysis') or analysis_words(doc.get('status'))
    head = (f'model {_e(doc.get("model", ""))}, bag <code>{_e(bag)}</code>'
            + (f' (analysed with its predictions added: <code>{_e(doc.get("bag"))}</code>)'
               if doc.get('source_bag') else '')
            + f'; {_e(words)}'
            + (f': {_e(doc.get("error"))}' if doc.get('error') else '')
            + f'; prediction {_e(doc.get("prediction", {}).get("source", NA))}'
            + f'; {fmt(grid.get("compared_s"))} s of {fmt(grid.get("duration_s"))} s compared'
            + (f'; Welch {sp.get("n_avg")} averages, df = {fmt(sp.get("df"))} Hz'
               if sp.get('n_avg') else ''))
    sentence = doc.get('verdict') or verdict(doc)
    parts = [f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
             f'<title>{_e(title)}</title><style>{STYLE}</style></head><body>',
             f'<h1>{_e(title)}</h1>', f'<p class="verdict" id="verdict">{_e(sentence)}</p>',
             f'<p class="note">{head}</p>']
    parts.append(_causes(doc, causes, folder))
    parts += ['<h2 id="seat">Seat acceleration</h2>', _seat_flags(doc), _seat(doc)]
    if (folder / 'seat_psd.png').is_file():
        parts.append(_image(folder, 'seat_psd.png', 'measured and predicted seat PSD, '
                            '1/3-octave level error'))
    if (folder / 'timeseries.png').is_file():
        parts.append(_image(folder, 'timeseries.png', 'an excerpt of the seat acceleration'))
    parts += ['<h2 id="axes">Exposure per axis and SEAT %</h2>', _axes(doc),
              '<h2 id="exposure">Exposure</h2>', _exposure(doc, folder),
              '<h2 id="channels">Transmissibility per input channel</h2>', _channels(doc)]
    for ch in doc.get('channels', []):
        name = f'frf_{channel_slug(ch["name"])}.png'
        if (folder / name).is_file():
            parts.append(_image(folder, name, f'{ch["name"]} -> seat: measured vs model'))
    data, caveats = split_warnings(doc.get('warnings', []))
    if data:
        parts.append('<h2 id="warnings">Notes on the data</h2><ul class="warnings">'
                     + ''.join(f'<li>{_e(w)}</li>' for w in data) + '</ul>')
    if caveats:
        parts.append('<h2 id="caveats">Caveats of the estimates</h2><ul class="caveats">'
                     + ''.join(f'<li>{_e(w)}</li>' for w in caveats) + '</ul>')
    parts += ['<h2 id="bands">Band tables</h2>', _bands(doc),
              '<h2 id="files">Files</h2>', _links(folder, files),
              f'<p class="note">written by vibtx {_e(__version__)}</p></body></html>\n']
    page = folder / 'index.html'
    page.write_text('\n'.join(p for p in parts if p))
    return page
