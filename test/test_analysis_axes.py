# SPDX-License-Identifier: Apache-2.0
"""
The seat's three axes, the Directive's deciding axis and SEAT % in `vibtx analyze`.

A bag written by rosbags (not vibtx_ros.bagio) holds the tractor's wheel inputs, a seat
IMU with x, y, z and a floor IMU, band-limited noise where the fore-aft axis decides
(1.4 a_wx > a_wz); the analysis's per-axis values, A(8), VDV(8), a_v and SEAT % are checked
against the ISO 2631-1 Annex A weighting of test/helpers/iso_weighting.py on the raw
samples of the compared rows (``method='meter'``: its filters started on the 10 s compared,
as the analysis starts its own; the periodic weighting differs by the record's edges, 2 %
on the lateral here, the helper's docstring). A dead or missing floor, and a shipped-style
bag (seat x and y exactly 0, no floor), leave the axis "no measurement" with the reason, and
nothing else.
"""

import json

import numpy as np
import pytest
from analysis_support import band_noise, write_bag
from helpers.iso_weighting import a8_axes, vdv, weighted_rms
from vibtx_ros.analysis import analyze_bag
from vibtx_ros.analysis.pipeline import analyze_streams
from vibtx_ros.analysis.seat_axes import axis_sources
from vibtx_ros.bagio import StampedSeries
from vibtx_ros.dynamics.config import load_model

FS = 200.0
DURATION = 15.0
IMU = 'sensor_msgs/msg/Imu'
METER = 'meter'   # the weighting's filters started on the compared rows (module docstring)


def _band(rng, n, lo, hi, rms):
    return band_noise(n, FS, rng, hi, rms, f_lo=lo)


@pytest.fixture(scope='module')
def drive():
    """15 s at 200 Hz: wheel inputs; seat fore-aft 1-3 Hz (decides), lateral, vertical + g."""
    rng = np.random.default_rng(11)
    n = int(DURATION * FS)
    t = np.arange(n) / FS
    return {'t': t, 'front': band_noise(n, FS, rng, f_hi=20.0, rms=0.8),
            'rear': band_noise(n, FS, rng, f_hi=20.0, rms=0.8),
            'x': _band(rng, n, 1.0, 3.0, 0.6), 'y': _band(rng, n, 1.0, 4.0, 0.2),
            'z': 9.80665 + _band(rng, n, 2.0, 8.0, 0.4),
            'floor': 9.80665 + _band(rng, n, 2.0, 10.0, 0.7)}


@pytest.fixture(scope='module')
def model():
    return load_model('tractor')


@pytest.fixture(scope='module')
def analysed(tmp_path_factory, drive, model):
    d = drive
    bag = tmp_path_factory.mktemp('axes') / 'bag'
    lin = 'linear_acceleration.'
    write_bag(bag, {
        'front_wheel/accel': (IMU, d['t'], {lin + 'z': d['front']}),
        'rear_wheel/accel': (IMU, d['t'], {lin + 'z': d['rear']}),
        'seat/accel': (IMU, d['t'], {lin + 'x': d['x'], lin + 'y': d['y'], lin + 'z': d['z']}),
        'floor/accel': (IMU, d['t'], {lin + 'z': d['floor']})}, storage='mcap')
    return analyze_bag(bag, model)


def _compared(res, drive):
    """Return the raw samples of the compared rows (one run at the end of the grid)."""
    ax = res.axes
    assert ax.runs == 1
    n = int(round(ax.duration_s * FS))
    assert n > 8 * FS
    return {k: drive[k][-n:] for k in ('x', 'y', 'z', 'floor')}


def test_fore_aft_decides_and_a8_vdv8_a_v_match_the_independent_weighting(analysed, drive):
    ax = analysed.axes
    raw = _compared(analysed, drive)
    truth = a8_axes({k: raw[k] for k in 'xyz'}, FS, method=METER)
    assert truth['axis'] == 'x'                         # the bag is built so
    assert ax.measured.deciding_axis == 'x' and ax.measured.a8_axis == 'x'
    assert ax.measured.a8 == pytest.approx(truth['a8'], rel=0.01)
    assert ax.measured.vdv8 == pytest.approx(truth['vdv8'], rel=0.01)
    assert ax.measured.vdv8_axis == truth['vdv8_axis']
    assert ax.measured.a_v == pytest.approx(truth['a_v'], rel=0.01)
    for a in 'xyz':
        row = ax.axis(a)
        assert row.measured.a_w == pytest.approx(truth['aw'][a], rel=0.01), a
        assert row.measured.vdv == pytest.approx(truth['vdv'][a], rel=0.01), a
    # z, x predicted by the model; y measured only, with the reason
    assert ax.axis('x').predicted is not None and ax.axis('z').predicted is not None
    assert ax.axis('y').predicted is None and 'pitch-plane' in ax.axis('y').not_predicted
    assert ax.predicted.deciding_axis in ('x', 'z')
    # the vertical of the table is the headline exposure's, to the bit
    assert ax.axis('z').measured.a_w == analysed.exposure.measured.a_w
    assert ax.axis('z').measured.vdv8 == analysed.exposure.measured.vdv8


def test_seat_pct_is_seat_a_w_over_floor_a_w(analysed, drive):
    raw = _compared(analysed, drive)
    seat, floor = ((weighted_rms(raw[k], FS, 'Wk', METER), vdv(raw[k], FS, 'Wk', METER))
                   for k in ('z', 'floor'))
    pct = analysed.axes.seat_pct
    assert pct.measured.seat_pct == pytest.approx(100 * seat[0] / floor[0], rel=0.01)
    assert pct.measured.seat_vdv_pct == pytest.approx(100 * seat[1] / floor[1], rel=0.01)
    assert pct.predicted is not None and pct.predicted.seat_pct > 0
    assert pct.no_measurement is None


def test_report_json_and_console_name_the_deciding_axis_and_seat_pct(analysed):
    from vibtx_ros.report.text import axes_lines

    doc = json.loads(json.dumps(analysed.to_dict()))
    axes = doc['axes']
    assert list(axes)[:2] == ['deciding_axis', 'deciding_metric']
    assert axes['deciding_axis'] == 'x' and axes['a8_axis'] == 'x'
    assert set(axes['axes']) == {'x', 'y', 'z'}
    assert axes['seat_pct']['measured']['seat_pct'] == analysed.axes.seat_pct.measured.seat_pct
    lines = axes_lines(analysed)
    assert 'deciding axis x' in lines[0]
    assert any(line.startswith('SEAT %') and 'measured' in line for line in lines)


def _series(drive, floor):
    lin = 'linear_acceleration.'
    out = {'front_wheel/accel': StampedSeries('front_wheel/accel', IMU, (lin + 'z',), drive['t'],
                                              drive['front'][:, None]),
           'rear_wheel/accel': StampedSeries('rear_wheel/accel', IMU, (lin + 'z',), drive['t'],
                                             drive['rear'][:, None]),
           'seat/accel': StampedSeries('seat/accel', IMU, tuple(lin + a for a in 'xyz'),
                                       drive['t'], np.column_stack([drive[a] for a in 'xyz']))}
    if floor is not None:
        out['floor/accel'] = StampedSeries('floor/accel', IMU, (lin + 'z',), drive['t'],
                                           floor[:, None])
    return out


@pytest.mark.parametrize('floor, why', [(None, 'not in the record'), ('dead', 'is dead')])
def test_a_missing_or_dead_floor_is_no_measurement_for_seat_pct(drive, model, floor, why):
    f = None if floor is None else np.zeros_like(drive['floor'])
    res = analyze_streams(_series(drive, f), model)
    pct = res.axes.seat_pct
    assert pct.measured is None and why in pct.no_measurement
    assert pct.predicted is not None              # the model's floor still predicted
    assert res.axes.measured.deciding_axis == 'x'  # everything else goes on
    assert res.exposure.measured.a_w > 0 and res.status == 'ok'


def test_a_dead_seat_axis_is_no_measurement_and_the_others_decide(drive, model):
    d = dict(drive, x=np.zeros_like(drive['x']))
    res = analyze_streams(_series(d, drive['floor']), model)
    row = res.axes.axis('x')
    assert row.measured is None and 'is dead' in row.no_measurement
    assert row.predicted is not None
    assert res.axes.measured.deciding_axis in ('y', 'z') and res.axes.measured.missing == ('x',)


def test_the_layout_reads_x_from_the_fore_aft_output_and_y_beside_the_vertical(model):
    src = {s.key: s for s in axis_sources(model)}
    assert src['seat.x'].output.name == 'seat_fore_aft'
    assert src['seat.x'].mount.field == 'linear_acceleration.x'
    assert src['seat.y'].output is None and src['seat.y'].mount.field == 'linear_acceleration.y'
    assert src['seat.y'].topic == src['seat.z'].topic == 'seat/accel'
    assert src['floor.z'].topic == 'floor/accel' and src['floor.z'].output.name == 'floor'


def test_the_page_has_the_axis_table_with_the_deciding_axis_first(analysed, tmp_path):
    import re

    from vibtx_ros.report.folder import write_report

    page = (write_report(analysed, tmp_path / 'r', plots=False) / 'index.html').read_text()
    section = page[page.index('id="axes"'):page.index('id="exposure"')]
    rows = re.findall(r'<tr><td class="l">([^<]+)</td>', section)
    assert rows == ['x (deciding)', 'y', 'z']
    assert 'deciding axis x' in section and 'SEAT %' in section
    # the headline: the Directive's verdict over the axes, x named with its A(8)
    head = re.search(r'id="verdict">([^<]*)<', page).group(1)
    a8 = analysed.axes.measured.a8
    assert f'Exposure {analysed.axes.measured.level} on x (fore-aft): A(8) {a8:.3g} m/s^2 on x' \
        in head, head


def test_with_only_z_measured_the_verdict_is_the_vertical_and_says_so(drive, model, tmp_path):
    from vibtx_ros.report.folder import write_report
    from vibtx_ros.report.text import exposure_verdict

    dead = np.zeros_like(drive['x'])
    res = analyze_streams(_series(dict(drive, x=dead, y=dead), drive['floor']), model)
    assert res.axes.measured.missing == ('x', 'y')
    doc = json.loads((write_report(res, tmp_path / 'r', plots=False) / 'report.json')
                     .read_text())
    vertical = exposure_verdict(res.exposure.measured)       # today's words, the vertical's
    assert vertical.startswith(res.exposure.measured.level)
    assert doc['exposure_verdict_wk']['measured'] == vertical
    assert doc['exposure_verdict']['measured'] == vertical + ' (z only: x, y not measured)'
    assert doc['verdict'].endswith(' (z only: x, y not measured).'), doc['verdict']
    assert ' on z ' not in doc['verdict'] and 'fore-aft' not in doc['verdict']


def test_a_seat_only_model_measures_x_y_beside_z_and_says_why_no_floor():
    from dataclasses import replace

    from analysis_support import sdof_model
    from vibtx_ros.sensors.layout import OutputSensor, SensorLayout
    from vibtx_ros.signal.mounting import Mount

    def read_as(m, mount):  # the seat's layout in code: its measured value read via mount
        o = m.output
        return SensorLayout(outputs={o.name: OutputSensor(o.name, o.measured_topic, o.msg_type,
                                                         o.field, o.axis, mount)})

    m = sdof_model()
    src = {s.key: s for s in axis_sources(m)}
    assert src['seat.x'].mount == Mount('linear_acceleration.x')      # beside the vertical
    assert src['seat.x'].output is None and 'measured only' in src['seat.x'].not_predicted
    assert src['floor.z'].mount is None and "no output 'floor'" in src['floor.z'].no_source
    # a seat IMU on its side (its y is the vertical): which field is x is not known
    m.output = replace(m.output, field='linear_acceleration.y')
    src = {s.key: s for s in axis_sources(m, read_as(m, Mount('linear_acceleration.y', -1.0)))}
    assert src['seat.x'].mount is None and 'is not known' in src['seat.x'].no_source
    # an upside-down IMU: the same scale on its other axes, gravity handling kept
    m.output = replace(m.output, field='linear_acceleration.z')
    turned = read_as(m, Mount('linear_acceleration.z', -1.0, None, 'orientation'))
    y = {s.key: s for s in axis_sources(m, turned)}['seat.y'].mount
    assert (y.field, y.scale, y.gravity) == ('linear_acceleration.y', -1.0, 'orientation')


def test_whatif_gives_each_configuration_its_predicted_axes_and_seat_pct(drive, model):
    from vibtx_ros.analysis import aligned_streams, every_output
    from vibtx_ros.updating.whatif import Configuration, replay

    rec = aligned_streams(_series(drive, drive['floor']), model)
    res = replay(rec, model, [Configuration('tractor', model)])
    row = res.rows[0]
    a = row['axes']
    assert a['a_w']['z'] == row['a_w']                    # the seat's vertical, to the bit
    assert set(a['a_w']) == {'x', 'z'} and 'pitch-plane' in a['not_predicted']['y']
    # the engine's predictions weighted by the independent Annex A filters
    n = int(round(res.compared_s * FS))
    X = np.where(rec.inputs_valid[:, None], rec.X[:, :-1], 0.0)   # the inputs, the seat last
    Y = {k: v[-n:] for k, v in every_output(model, rec.t, X, FS).items()}
    x = weighted_rms(Y['seat_fore_aft'], FS, 'Wd', METER)
    seat, floor = (weighted_rms(Y[k], FS, 'Wk', METER) for k in ('seat', 'floor'))
    assert a['a_w']['x'] == pytest.approx(x, rel=0.01)
    assert a['seat_pct'] == pytest.approx(100 * seat / floor, rel=0.01)
    assert a['deciding_axis'] == ('x' if 1.4 * x > seat else 'z')


def test_the_analyzer_summary_names_the_deciding_axis_and_seat_pct(analysed):
    from vibtx_ros.analysis.live import summary

    v = summary(analysed)[0].values
    assert v['axes.measured.deciding_axis'] == 'x'
    assert v['axes.measured.a8'] == analysed.axes.measured.a8
    assert v['axes.x.a_w'] == analysed.axes.axis('x').measured.a_w
    assert 'pitch-plane' in v['axes.y.predicted_a_w']
    assert v['seat_pct.measured'] == analysed.axes.seat_pct.measured.seat_pct


def test_the_live_analyzer_buffers_every_axis_and_the_floor(analysed, drive, model):
    """The node's live path: rings of topics_read's fields -> analyze_streams -> summary."""
    from vibtx_ros.analysis.inputs import topics_read
    from vibtx_ros.analysis.live import RingBuffer, summary

    fields, types = topics_read(model, 'auto')
    lin = 'linear_acceleration.'
    assert fields['seat/accel'] == [lin + 'z', lin + 'x', lin + 'y']   # the model's first
    assert fields['floor/accel'] == [lin + 'z'] and types['floor/accel'] == IMU
    cols = {'front_wheel/accel': ['front'], 'rear_wheel/accel': ['rear'],
            'seat/accel': ['z', 'x', 'y'], 'floor/accel': ['floor']}
    streams = {}
    for topic, names in cols.items():
        ring = RingBuffer(drive['t'].size + 1, len(fields[topic]))
        for i, t in enumerate(drive['t']):
            ring.append(t, [drive[k][i] for k in names])
        s, v = ring.snapshot(60.0)
        streams[topic] = StampedSeries(topic, types[topic], tuple(fields[topic]), s, v)
    res = analyze_streams(streams, model, name='live')
    v = summary(res)[0].values
    ax = analysed.axes   # the same samples written to a bag by rosbags and analysed
    assert v['axes.measured.deciding_axis'] == 'x'
    assert v['axes.measured.a8'] == pytest.approx(ax.measured.a8, rel=1e-12)
    assert v['seat_pct.measured'] == pytest.approx(ax.seat_pct.measured.seat_pct, rel=1e-12)
    assert v['axes.y.a_w'] == pytest.approx(ax.axis('y').measured.a_w, rel=1e-12)


def test_every_topic_read_is_accounted_for_the_floor_as_an_axis(drive, model, tmp_path,
                                                               capsys):
    """The floor (read for SEAT % only) has its own entry; the seat's x, y count once."""
    from rosbags.highlevel import AnyReader
    from vibtx_ros.analysis.live import summary
    from vibtx_ros.cli import main
    from vibtx_ros.report.folder import fleet_rows

    d, lin = drive, 'linear_acceleration.'
    n, extra = d['t'].size, 400                       # the floor runs 2 s past the others
    t_floor = np.arange(n + extra) / FS
    floor = 9.80665 + np.resize(d['floor'], n + extra)
    floor[[500, 900, 901, 1500, 2200]] = np.nan       # 5 messages dropped from the floor
    x = d['x'].copy()
    x[700] = np.nan                                   # the seat's x loses one, not its z
    bag = tmp_path / 'bag'
    write_bag(bag, {
        'front_wheel/accel': (IMU, d['t'], {lin + 'z': d['front']}),
        'rear_wheel/accel': (IMU, d['t'], {lin + 'z': d['rear']}),
        'seat/accel': (IMU, d['t'], {lin + 'x': x, lin + 'y': d['y'], lin + 'z': d['z']}),
        'floor/accel': (IMU, t_floor, {lin + 'z': floor})}, storage='mcap')
    with AnyReader([bag]) as r:                       # the truth: the bag's own counts
        truth = {c.topic.lstrip('/'): c.msgcount for c in r.connections}
    assert truth['floor/accel'] == n + extra
    res = analyze_bag(bag, model)
    doc = json.loads(json.dumps(res.to_dict()))['topics']
    assert set(doc) == set(truth)                     # every topic read, once
    for topic, c in doc.items():
        assert c['read'] == truth[topic], topic
        assert c['read'] == c['used'] + sum(c['dropped'].values()) == (
            c['used'] + c['dropped_total']), topic
    fl, seat = doc['floor/accel'], doc['seat/accel']
    assert fl['role'] == 'axis' and fl['fields'] == [lin + 'z'] and fl['msg_type'] == IMU
    assert fl['dropped']['nonfinite'] == 5
    # used: the floor's samples over the grid's rows (stamps on the grid's lattice here)
    t0 = doc['front_wheel/accel']['t_start']          # the bag's stamp of t = 0
    ok = np.isfinite(floor)
    in_grid = ((t_floor >= res.grid.t_start - t0 - 1e-6)
               & (t_floor <= res.grid.t_end - t0 + 1e-6))
    assert fl['used'] == int((ok & in_grid).sum())
    assert fl['dropped']['outside_overlap'] == int((ok & ~in_grid).sum()) >= extra
    assert seat['role'] == 'measured' and seat['dropped_total'] == 0
    assert seat['fields'] == [lin + 'z', lin + 'x', lin + 'y']
    assert res.axes.seat_pct.measured is not None      # the floor the entry counts is used
    v = summary(res)[0].values                          # the analyzer's summary lists it
    assert v['floor/accel.read'] == n + extra and v['floor/accel.used'] == fl['used']
    assert main(['analyze', str(bag), '--config', 'tractor', '--report',
                 str(tmp_path / 'r'), '--no-plots']) == 0
    line = next(s for s in capsys.readouterr().out.splitlines() if 'floor/accel' in s)
    assert f'read {n + extra:>7}  used {fl["used"]:>7}' in line
    assert fleet_rows([res])[0]['messages_read'] == sum(truth.values())   # fleet.json's


@pytest.mark.parametrize('runs', [1, 2])
@pytest.mark.parametrize('dead', ['seat', 'seat_fore_aft', 'floor'])
@pytest.mark.parametrize('how, state', [('zero', 'dead'), ('rounding', 'constant')])
def test_a_dead_predicted_output_is_not_predicted_rather_than_a_level_of_zero(
        model, dead, runs, how, state):
    # A prediction of nothing (a recorded topic of zeros; inputs without signal leave 1e-15
    # of rounding) has no level: before, SEAT % read 0 % (1e-13 %), the axis a_w 0 and its
    # error -300 dB, and two runs of zeros raised ZeroDivisionError.
    from vibtx_ros.analysis.seat_axes import predicted_axes

    rng = np.random.default_rng(5)
    n = int(10 * FS)
    pred = {k: band_noise(n, FS, rng, f_hi=10.0, rms=0.5)
            for k in ('seat', 'seat_fore_aft', 'floor')}
    pred[dead] = np.zeros(n) if how == 'zero' else 1e-15 * rng.standard_normal(n)
    ok = np.ones(n, bool)
    ok[900:1000] = runs == 1
    ax = predicted_axes(model, pred, ok, FS, 8 * 3600.0)
    assert ax.runs == runs
    why = f'the prediction of output {dead!r} is {state}'
    axis = {'seat': 'z', 'seat_fore_aft': 'x', 'floor': None}[dead]
    if axis is not None:
        row = ax.axis(axis)
        assert row.predicted is None and row.not_predicted.startswith(why), row
        assert [e.axis for e in ax.predicted.axes] == [a for a in 'xz' if a != axis]
        assert ax.predicted.silent == ()
    pct = ax.seat_pct
    if dead == 'seat_fore_aft':
        assert pct.predicted.seat_pct > 10.0            # the seat and floor stand
    else:
        assert pct.predicted is None and pct.not_predicted.startswith(why), pct


def test_runs_of_zeros_combine_as_the_vertical_does_without_dividing_by_zero():
    # exposure_over (the vertical's) gives a flat record NaN ratios to its a_w of 0
    from vibtx_ros.analysis.exposure import exposure_over
    from vibtx_ros.analysis.seat_axes import combined_exposure

    runs = [(0, 400), (500, 1000)]
    e = combined_exposure(np.zeros(1000), runs, FS, 'Wk', 1.0, 8 * 3600.0)
    v = exposure_over(np.zeros(1000), runs, FS, 8 * 3600.0)
    assert e.a_w == v.a_w == 0.0 and e.vdv == v.vdv == 0.0
    assert np.isnan(e.crest_factor) and np.isnan(v.crest_factor)
    assert np.isnan(e.mtvv_ratio) and np.isnan(e.vdv_ratio)
