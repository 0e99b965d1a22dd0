# SPDX-License-Identifier: Apache-2.0
"""
Predict a bag: replay it through the predictor engine and write a copy with the prediction.

The output bag is a copy of every message of the input bag (same topics, QoS
profiles, message definitions, ``custom_data``) plus the model's prediction topics
(:func:`vibtx_ros.engine.rep145.prediction_topics`: ``seat/accel_predicted``,
``sensor_msgs/msg/Imu``, the seat's vertical on ``linear_acceleration.z`` and its fore-aft
on ``.x``, m/s^2; ``floor/accel_predicted`` for the floor under the seat, as the config
declares), every output computed by the same engine and in the same way the seat_predictor
node does (:func:`vibtx_ros.engine.predictor.replay_outputs`), gravity added to z alike
(``include_gravity``, :func:`vibtx_ros.engine.rep145.with_gravity`), and serialized by the
same codec, so the messages equal the node's. The copy's ``custom_data`` ``vibtx.predict``
records ``include_gravity``: what the analysis reads back
(:mod:`vibtx_ros.analysis.recorded_gravity`). Used by ``vibtx predict`` (REP 145's default:
gravity included) and the main job (the dynamic acceleration its analysis reads).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from rosbags.typesys import Stores, get_typestore

from vibtx_ros import bagio
from vibtx_ros.bagio import BagWriter, Connection, records
from vibtx_ros.bagio.codec import split_stamps
from vibtx_ros.errors import BagError
from vibtx_ros.files.jsonio import dumps
from vibtx_ros.sensors.layout import sensor_layout
from vibtx_ros.engine.bulk_replay import replay_outputs_bulk
from vibtx_ros.engine.predictor import PredictorParams, replay_outputs
from vibtx_ros.engine.rep145 import prediction_template, prediction_topics, with_gravity
from vibtx_ros.signal.skew import correct_skew

__all__ = ['PREDICTION_QOS', 'PredictionRun', 'predict_bag']

_INFINITE = {'sec': 9223372036, 'nsec': 854775807}
PREDICTION_QOS = [{'history': 'keep_last', 'depth': 1000, 'reliability': 'reliable',
                   'durability': 'volatile', 'deadline': _INFINITE, 'lifespan': _INFINITE,
                   'liveliness': 'automatic', 'liveliness_lease_duration': _INFINITE,
                   'avoid_ros_namespace_conventions': False}]
"""The QoS the seat_predictor offers on its prediction (``nodes.rclpy_helpers.RELIABLE_QOS``)."""


@dataclass(frozen=True)
class PredictionRun:
    """
    What :func:`predict_bag` wrote.

    Parameters
    ----------
    copied : int
        Messages of the input bag copied.
    predictions : int
        Predictions written.
    replaced : int
        Earlier predictions (on the prediction topic) left out of the copy.
    resets : int
        Aligner resets during the replay.
    model : str
        The model's name.
    warnings : tuple of str
        Stamp-clock corrections and the exposure weighting note, for the reader.
    outputs : tuple of str
        Per prediction topic, which outputs it carries
        (``'seat (z), seat_fore_aft (x) on seat/accel_predicted'``).
    """

    copied: int
    predictions: int
    replaced: int
    resets: int
    model: str
    warnings: tuple[str, ...] = ()
    outputs: tuple[str, ...] = ()


def predict_bag(bag, model, out, *, config: str, params: PredictorParams | None = None,
                storage: str = 'mcap', compression: str | None = None,
                frame_id: str = 'seat', include_gravity: bool = True,
                exact: bool = True) -> PredictionRun:
    """
    Replay ``bag`` through the predictor and write a copy with the prediction.

    Parameters
    ----------
    bag : path-like
        Input bag.
    model : Model
        The loaded model (:func:`vibtx_ros.dynamics.config.load_model`).
    out : path-like
        Output bag folder (new; not the input).
    config : str
        The model config as the user named it (messages and the copy's
        ``custom_data``).
    params : PredictorParams, optional
        Predictor settings.
    storage : {'mcap', 'sqlite3'}
        Output storage.
    compression : {None, 'none', 'lz4', 'zstd'}
        Output compression (:class:`vibtx_ros.bagio.BagWriter`).
    frame_id : str
        ``header.frame_id`` of the predictions.
    include_gravity : bool
        Add standard gravity to the predicted z fields (REP 145, the node's default);
        recorded in ``custom_data`` ``vibtx.predict``.
    exact : bool
        Convolve row by row as the node does, its values bit for bit (``vibtx predict``);
        ``False`` convolves each stream segment in bulk
        (:func:`~vibtx_ros.engine.bulk_replay.replay_outputs_bulk`: the same rows, settling
        and exposure blocks, the values to rounding, ~1e-15 relative), for a job that reads
        the prediction back and does not compare it with the node's messages (the main job).
        Recorded in ``custom_data`` ``vibtx.predict`` as ``convolution``.

    Returns
    -------
    PredictionRun
        Counts: messages copied, predictions written, resets, replaced.

    Raises
    ------
    BagError
        The output path is the input or exists; the bag lacks an input topic,
        has one of another type or without messages; an orientation is refused
        (:meth:`~vibtx_ros.signal.mounting.Reading.series`); no prediction results.
    """
    src, dst = Path(bag), Path(out)
    if dst.exists():
        raise BagError(f'output bag {str(dst)!r} exists; choose a new --out'
                       + (' (it is the input bag)' if dst.resolve() == src.resolve() else ''))
    params = params or PredictorParams()
    streams, requests, skew = _read_inputs(src, model, config, params)
    replay = replay_outputs if exact else replay_outputs_bulk
    t, y, pred = replay(model, {topic: streams[topic] for topic in requests}, params)
    if len(y) == 0:
        raise BagError(f'bag {str(src)!r} gives 0 predictions: '
                       f'{_no_prediction(streams, list(requests), pred)}; nothing written')
    custom = dict(bagio.bag_summary(src).custom)
    custom['vibtx.predict'] = dumps({'input': str(src), 'config': str(config),
                                     'model': model.name, 'frame_id': frame_id,
                                     'include_gravity': bool(include_gravity),
                                     'convolution': 'row by row (the node)' if exact
                                     else 'bulk (to rounding)',
                                     'predictions': int(len(y))}, indent=None)
    copied, replaced = _copy_with(src, dst, model, t, y, storage, compression,
                                  custom, (frame_id, bool(include_gravity)))
    carried = tuple(', '.join(f'{model.outputs[k].name} ({model.outputs[k].axis})'
                              for k in pt.columns) + f' on {pt.topic}'
                    for pt in prediction_topics(model))
    return PredictionRun(copied=copied, predictions=int(len(y)), replaced=replaced,
                         resets=int(pred.aligner.stats.resets), model=model.name,
                         warnings=tuple(skew + ([pred.weighting_note]
                                                if pred.weighting_note else [])),
                         outputs=carried)


def _read_inputs(src: Path, model, config: str, params: PredictorParams):
    """
    Read the model's input topics (and the measured seat's stamps) with the skew corrected.

    Returns the streams by topic, the requested input fields by topic and the skew notes;
    raises BagError for a missing or empty input topic or a block the inputs cannot fill.
    """
    layout = sensor_layout(model)
    requests: dict[str, list[str]] = {}
    for inp in model.inputs:
        requests.setdefault(inp.topic, []).extend(layout.reading(inp).fields)
    types = {i.topic: i.msg_type for i in model.inputs}
    seat = model.output.measured_topic  # read for the stamp clocks only (signal/skew.py)
    seat_fields = list(layout.output(model.output).reading.fields)
    extra = {seat: seat_fields} if seat and seat not in requests else {}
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
    sensors = [t for t in [*requests, *extra] if t in data]
    streams, skew = correct_skew({t: data[t] for t in sensors}, sensors,
                                 0.5 * params.max_latency_s)
    too_long = _block_too_long({t: streams[t] for t in requests}, params)
    if too_long:
        raise BagError(f'bag {str(src)!r}: {too_long}; nothing written')
    return streams, requests, skew


def _block_too_long(streams: dict, p) -> str:
    """Say why ``p.block`` cannot fill from these inputs ('' when it can)."""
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


def _serialized(template, t: np.ndarray, Y: np.ndarray, chunk: int = 4096):
    """
    Yield the CDR bytes of each prediction message, a chunk of rows serialized at a time.

    :meth:`~vibtx_ros.bagio.codec.Template.rows` gives the bytes of
    :meth:`~vibtx_ros.bagio.codec.Template.messages` (the node's path: the same stamps
    and float64 fields) at a quarter of its cost; in chunks, so a long bag is never held
    serialized whole.
    """
    for a in range(0, len(t), chunk):
        yield from map(bytes, template.rows(t[a:a + chunk], Y[a:a + chunk]))


def _copy_with(src: Path, dst: Path, model, t, Y, storage: str, compression,
               custom: dict, header: tuple[str, bool]) -> tuple[int, int]:
    """
    Copy ``src`` to the new bag ``dst``, the predictions merged in by receive time.

    ``header``: the predictions' ``frame_id`` and whether g is added to z.
    """
    frame_id, include_gravity = header
    store = get_typestore(Stores.ROS2_JAZZY)
    topics = prediction_topics(model)
    names = [pt.topic if pt.topic.startswith('/') else '/' + pt.topic for pt in topics]
    sec, nsec = split_stamps(t, names[0])
    pred_ns = (sec * 1_000_000_000 + nsec).tolist()
    templates = [prediction_template(model, store, frame_id, topic=pt.topic) for pt in topics]
    pred_raw = [_serialized(tp, t, with_gravity(pt, Y[:, list(pt.columns)], include_gravity))
                for tp, pt in zip(templates, topics, strict=True)]
    n = replaced = k = 0
    with BagWriter(dst, storage=storage, compression=compression, custom_data=custom) as w:
        outs = [w.add_connection(nm, tp.msgtype, typestore=store, qos=PREDICTION_QOS)
                for nm, tp in zip(names, templates, strict=True)]
        # the messages in writing order, written a batch at a time (BagWriter.write_many:
        # the bytes of a write each); a connection is declared before its messages go out
        conns, times, datas = [], [], []

        def flush():
            w.write_many(conns, times, datas)
            conns.clear(), times.clear(), datas.clear()

        def write_row():   # one stamp: a message on every prediction topic, in topic order
            for out, raws in zip(outs, pred_raw, strict=True):
                conns.append(out), times.append(pred_ns[k]), datas.append(next(raws))

        ids = {}
        for rec in records(src):  # one pass: connections as declared, messages in file order
            if isinstance(rec, Connection):
                if rec.topic not in names and rec not in ids:  # earlier predictions: replaced
                    flush()
                    ids[rec] = w.add_connection(rec.topic, rec.msgtype, typestore=store,
                                                qos=rec.qos,
                                                definition=(rec.encoding, rec.definition),
                                                type_hash=rec.type_hash)
                continue
            conn, log_ns, raw = rec
            while k < len(pred_ns) and pred_ns[k] <= log_ns:
                write_row()
                k += 1
            if conn.topic in names:
                replaced += 1
                continue
            conns.append(ids[conn]), times.append(log_ns), datas.append(raw)
            n += 1
            if len(conns) >= _BATCH:
                flush()
        while k < len(pred_ns):
            write_row()
            k += 1
        flush()
    return n, replaced


#: messages :func:`_copy_with` holds before writing them
_BATCH = 8192
