# SPDX-License-Identifier: Apache-2.0
"""
``vibtx predict BAG --config CONFIG --out BAG2``: add the predicted seat acceleration to a bag.

The output bag is a copy of every message of the input bag (same topics, QoS
profiles, message definitions, ``custom_data``) plus ``seat/accel_predicted``
(``sensor_msgs/msg/Imu``, ``linear_acceleration.z``, m/s^2), computed by the
same engine and in the same way the seat_predictor node does
(:func:`vibtx_ros.predictor.replay`) and serialized by the same codec, so the
messages equal the node's. It is written with zstd-compressed MCAP chunks by
default. A bag that gives no prediction, or whose orientation a ``gravity:
orientation`` input cannot use (zero or NaN quaternion, ``orientation_covariance[0]``
-1), is refused (exit 2, naming the topic and its first such stamp).
"""

from __future__ import annotations

import sys
from pathlib import Path

from vibtx_ros.commands import help_text
from vibtx_ros.errors import BagError
from vibtx_ros.jsonio import dumps

__all__ = ['PREDICTION_QOS', 'options', 'predict_bag', 'register', 'run']

_INFINITE = {'sec': 9223372036, 'nsec': 854775807}
PREDICTION_QOS = [{'history': 'keep_last', 'depth': 1000, 'reliability': 'reliable',
                   'durability': 'volatile', 'deadline': _INFINITE, 'lifespan': _INFINITE,
                   'liveliness': 'automatic', 'liveliness_lease_duration': _INFINITE,
                   'avoid_ros_namespace_conventions': False}]
"""The QoS the seat_predictor offers on its prediction (``nodes.common.RELIABLE_QOS``)."""


def register(sub) -> None:
    """Add the ``predict`` parser."""
    from vibtx_ros.bagio.write import COMPRESSIONS, STORAGES

    p = sub.add_parser('predict', help='add seat/accel_predicted to a copy of a bag',
                       description=help_text(__doc__, 1))
    p.add_argument('bag', metavar='BAG', help='input bag (folder or .mcap/.db3 file)')
    from vibtx_ros.commands import bag_config

    bag_config.add_options(p)
    p.add_argument('--out', required=True, metavar='BAG2',
                   help='output bag folder (must not exist; written aside, renamed when '
                        'complete)')
    options().add_options(p)
    p.add_argument('--storage', choices=STORAGES, default='mcap')
    p.add_argument('--compression', choices=COMPRESSIONS, default=None,
                   help='MCAP chunk compression (default zstd), or per message for sqlite3 '
                        '(default none)')
    p.set_defaults(func=run)


def options():
    """
    Return the settings ``vibtx predict`` takes: the seat_predictor's, under the same names.

    Every engine setting (:data:`vibtx_ros.predictor.SETTINGS`) but the exposure time (a
    bag of predictions has no exposure), and ``frame_id``.
    """
    from vibtx_ros.predictor import FRAME_ID, SETTINGS
    from vibtx_ros.settings import Table

    return Table('vibtx predict', [*SETTINGS.without('exposure_s'), FRAME_ID], SETTINGS.rules)


def predict_bag(bag, config: str, out, params=None, storage: str = 'mcap',
                compression: str | None = None, frame_id: str = 'seat') -> dict:
    """
    Replay ``bag`` through the predictor and write a copy with the prediction.

    Parameters
    ----------
    bag : path-like
        Input bag.
    config : str
        Model config.
    out : path-like
        Output bag folder (new; not the input).
    params : PredictorParams, optional
        Predictor settings.
    storage : {'mcap', 'sqlite3'}
        Output storage.
    compression : {None, 'none', 'lz4', 'zstd'}
        Output compression (:class:`vibtx_ros.bagio.BagWriter`).
    frame_id : str
        ``header.frame_id`` of the predictions.

    Returns
    -------
    dict
        Counts: messages copied, predictions written, resets, replaced.

    Raises
    ------
    BagError
        The output path is the input or exists; the bag lacks an input topic,
        has one of another type or without messages; an orientation is refused
        (:meth:`~vibtx_ros.signal.mounting.Reading.series`); no prediction results.
    """
    from vibtx_ros import bagio
    from vibtx_ros.dynamics.config import load_model
    from vibtx_ros.predictor import replay

    src, dst = Path(bag), Path(out)
    if dst.exists():
        raise BagError(f'output bag {str(dst)!r} exists; choose a new --out'
                       + (' (it is the input bag)' if dst.resolve() == src.resolve() else ''))
    model = load_model(config)
    requests: dict[str, list[str]] = {}
    for inp in model.inputs:
        requests.setdefault(inp.topic, []).extend(inp.reading.fields)
    types = {i.topic: i.msg_type for i in model.inputs}
    seat = model.output.measured_topic  # read for the stamp clocks only (signal/skew.py)
    extra = {seat: list(model.output.reading.fields)} if seat and seat not in requests else {}
    data = bagio.read_fields(src, {**requests, **extra},
                             types={**types, **({seat: model.output.msg_type} if extra else {})})
    missing = [t for t in requests if t not in data]
    if missing:
        raise BagError(f'bag {str(src)!r} lacks input topics {missing} that {config} needs; '
                       f'it has {data.describe()}')
    empty = [t for t in requests if len(data[t]) == 0]
    if empty:
        raise BagError(f'bag {str(src)!r}: input topics {empty} have no decodable messages; '
                       f'the bag has {data.describe()}')
    from vibtx_ros.predictor import PredictorParams
    from vibtx_ros.signal.skew import correct_skew

    params = params or PredictorParams()
    sensors = [t for t in [*requests, *extra] if t in data]
    streams, skew = correct_skew({t: data[t] for t in sensors}, sensors,
                                 0.5 * params.max_latency_s)
    too_long = _block_too_long({t: streams[t] for t in requests}, params)
    if too_long:
        raise BagError(f'bag {str(src)!r}: {too_long}; nothing written')
    t, y, pred = replay(model, {topic: streams[topic] for topic in requests}, params)
    if len(y) == 0:
        raise BagError(f'bag {str(src)!r} gives 0 predictions: '
                       f'{_no_prediction(streams, list(requests), pred)}; nothing written')
    meta = bagio.bag_summary(src)
    custom = dict(meta.custom)
    custom['vibtx.predict'] = dumps({'input': str(src), 'config': str(config),
                                     'model': model.name, 'frame_id': frame_id,
                                     'predictions': int(len(y))}, indent=None)
    copied, replaced = _copy_with(src, dst, model, t, y, storage, compression,
                                  custom, frame_id)
    return {'copied': copied, 'predictions': int(len(y)), 'replaced': replaced,
            'resets': int(pred.aligner.stats.resets), 'model': model.name,
            'warnings': skew + ([pred.weighting_note] if pred.weighting_note else [])}


def _block_too_long(streams: dict, p) -> str:
    """Say why ``p.block`` cannot fill from these inputs ('' when it can)."""
    import math

    import numpy as np

    rates = []
    for s in streams.values():
        st = np.asarray(s.stamps, dtype=float)
        st = st[np.isfinite(st)]
        if st.size > 1 and st.max() > st.min():
            rates.append((st.size - 1) / (st.max() - st.min()))
    if not rates:
        return ''
    cap = math.ceil(2.0 * p.max_latency_s * p.max_input_rate_hz) + 8
    rate = max(rates)
    held = (cap - 8) / rate  # a little under what the aligner buffers per input
    if p.block / p.fs <= held:
        return ''
    return (f'--block {p.block} ({p.block / p.fs:.3g} s at {p.fs:g} Hz) cannot fill: the '
            f'aligner holds {cap} samples per input (2 x max_latency_s x max_input_rate_hz + 8),'
            f' {held:.3g} s at the {rate:.4g} Hz of the fastest input; use --block '
            f'{max(1, int(held * p.fs))} or less')


def _no_prediction(streams: dict, topics: list[str], pred) -> str:
    """Say why a replay gave no prediction: no overlap, too short, or a block too long."""
    import numpy as np

    p = pred.params
    spans = {t: (float(np.nanmin(streams[t].stamps)), float(np.nanmax(streams[t].stamps)))
             for t in topics if len(streams[t].stamps)}
    lo = max(a for a, _ in spans.values()) if spans else 0.0
    hi = min(b for _, b in spans.values()) if spans else 0.0
    if not spans or hi <= lo:
        return 'the input stamps never overlap (' + ', '.join(
            f'{t} {a:.3f}..{b:.3f} s' for t, (a, b) in spans.items()) + ')'
    too_long = _block_too_long({t: streams[t] for t in topics}, p)
    if too_long:
        return too_long
    need = (pred.ir.n_taps + p.block) / p.fs
    if hi - lo < need:
        return (f'the inputs overlap for {hi - lo:.3f} s, less than the impulse response '
                f'({pred.ir.n_taps} samples) plus one block ({p.block}) at {p.fs:g} Hz '
                f'({need:.3f} s)')
    st = pred.aligner.stats
    return (f'the inputs overlap for {hi - lo:.3f} s but no grid row was completed '
            f'({st.resets} resets; last: {pred.last_reset or "none"})')


def _copy_with(src: Path, dst: Path, model, t, y, storage: str, compression,
               custom: dict, frame_id: str) -> tuple[int, int]:
    """Copy ``src`` to the new bag ``dst``, the predictions merged in by receive time."""
    from rosbags.typesys import Stores, get_typestore

    from vibtx_ros.bagio import BagWriter, Connection, records
    from vibtx_ros.bagio.codec import split_stamps
    from vibtx_ros.predictor import prediction_template

    store = get_typestore(Stores.ROS2_JAZZY)
    topic = model.output.topic
    name = topic if topic.startswith('/') else '/' + topic
    sec, nsec = split_stamps(t, name)
    pred_ns = (sec * 1_000_000_000 + nsec).tolist()
    template = prediction_template(model, store, frame_id)
    pred_raw = template.messages(t.tolist(), y.tolist())
    n = replaced = k = 0
    with BagWriter(dst, storage=storage, compression=compression, custom_data=custom) as w:
        out = w.add_connection(name, template.msgtype, typestore=store, qos=PREDICTION_QOS)
        ids = {}
        for rec in records(src):  # one pass: connections as declared, messages in file order
            if isinstance(rec, Connection):
                if rec.topic != name and rec not in ids:  # an earlier prediction: replaced
                    ids[rec] = w.add_connection(rec.topic, rec.msgtype, typestore=store,
                                                qos=rec.qos,
                                                definition=(rec.encoding, rec.definition),
                                                type_hash=rec.type_hash)
                continue
            conn, log_ns, raw = rec
            while k < len(pred_ns) and pred_ns[k] <= log_ns:
                w.write(out, pred_ns[k], next(pred_raw))
                k += 1
            if conn.topic == name:
                replaced += 1
                continue
            w.write(ids[conn], log_ns, raw)
            n += 1
        for ns in pred_ns[k:]:
            w.write(out, ns, next(pred_raw))
    return n, replaced


def run(args) -> int:
    """Run ``vibtx predict``."""
    from vibtx_ros.predictor import PredictorParams
    values = options().from_args(args)
    frame_id = values.pop('frame_id')
    params = PredictorParams(**values)
    from vibtx_ros.commands import bag_config
    from vibtx_ros.outputs import SafeOutput
    from vibtx_ros.resources import config_path

    bag_config.resolve(args, [args.bag], checked=False)
    inputs = [args.bag, config_path(args.config).resolve()]
    with SafeOutput(args.out, kind='bag', inputs=inputs, command='vibtx predict') as output:
        bag_config.check(args, [args.bag])
        res = predict_bag(args.bag, args.config, output.path, params, args.storage,
                          args.compression, frame_id)
        output.commit()
    extra = f", {res['replaced']} earlier predictions replaced" if res['replaced'] else ''
    print(f"wrote {args.out}: {res['copied']} messages copied, {res['predictions']} "
          f"predictions on seat/accel_predicted ({res['resets']} resets, model "
          f"{res['model']}{extra})")
    for w in res['warnings']:
        print(f'warning: {w}', file=sys.stderr)
    return 0
