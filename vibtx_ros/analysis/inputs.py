# SPDX-License-Identifier: Apache-2.0
"""
The topics an analysis reads, from a bag or from memory, cleaned once.

A model declares its input topics and fields, the measured seat topic and (optionally)
the recorded prediction; :func:`read_bag` and :func:`from_memory` collect those topics
and pass each through :func:`vibtx_ros.signal.cleaning.clean_samples`, the one place
the rules for bad samples live (non-finite or absurd values, reversed stamps,
backwards jumps, reordering, duplicates). Each topic becomes a
:class:`~vibtx_ros.signal.cleaning.Stream`: its kept samples, their
:class:`~vibtx_ros.signal.cleaning.ChannelStats` counters and the topic they came from.
A recorded prediction is read as the seat's dynamic acceleration: gravity removed where
the bag's record or its data says it is there (:mod:`vibtx_ros.analysis.recorded_gravity`).

Stamps are in s; values in the fields' SI units.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import NamedTuple

from vibtx_ros import bagio
from vibtx_ros.analysis.params import AnalysisParams
from vibtx_ros.analysis.recorded_gravity import recorded_gravity, without_gravity
from vibtx_ros.bagio.series import StampedSeries
from vibtx_ros.dynamics.model import Model
from vibtx_ros.errors import BagError, ConfigError, SignalError
from vibtx_ros.sensors.axes import axis_sources
from vibtx_ros.sensors.layout import sensor_layout
from vibtx_ros.signal.alignment import MAX_LATENCY_S
from vibtx_ros.signal.cleaning import Stream, clean_samples
from vibtx_ros.signal.mounting import Mount, Reading
from vibtx_ros.signal.skew import correct_skew

__all__ = ['Inputs', 'Requests', 'from_memory', 'read_bag', 'requests', 'topics_read']


class Requests(NamedTuple):
    """What a model reads: per topic its fields, message type, role and reading."""

    fields: dict[str, list[str]]
    types: dict[str, str]
    roles: dict[str, str]          # 'input', 'measured' or 'recorded_prediction'
    readings: dict[str, Reading]   # message fields -> the topic's channel columns


@dataclass
class Inputs:
    """
    The cleaned topics of one bag (or of buffers in memory).

    Parameters
    ----------
    streams : dict of str to Stream
        Per topic read (the model's topic name), its cleaned samples; the recorded
        prediction only when usable.
    partial : bagio.PartialBagError or None
        The read failure of a truncated or corrupt bag.
    missing : list of str
        Required topics not found (only with ``partial``; otherwise raised).
    warnings : list of str
        Things the report must say.
    axes : dict of str to Stream or str
        The seat's axes and the floor (:func:`vibtx_ros.sensors.axes.axis_sources`:
        ``'seat.x'`` ... ``'floor.z'``), each cleaned on its own, or why it was not read;
        the seat's vertical is its stream in :attr:`streams`.
    """

    streams: dict[str, Stream]
    partial: bagio.PartialBagError | None = None
    missing: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    axes: dict[str, Stream | str] = field(default_factory=dict)


def requests(model: Model, prediction: str) -> Requests:
    """
    Return the topics, fields, types and roles ``model`` needs.

    Parameters
    ----------
    model : Model
        Declares the input topics, the measured seat and the recorded prediction.
    prediction : str
        ``AnalysisParams.prediction``: the recorded prediction is read unless
        ``'offline'``.

    Raises
    ------
    ConfigError
        The model declares no inputs.
    BagError
        Two inputs declare the same topic.
    """
    req: dict[str, list[str]] = {}
    types: dict[str, str] = {}
    roles: dict[str, str] = {}
    readings: dict[str, Reading] = {}
    layout = sensor_layout(model)
    if not model.inputs:
        raise ConfigError(f'model {model.name!r} declares no inputs (inputs: []): there is '
                          'no transmissibility to measure; declare its input topics')
    for inp in model.inputs:
        if inp.topic in readings:
            raise BagError(f'model {model.name!r}: topic {inp.topic!r} is declared by two '
                           'inputs')
        readings[inp.topic] = layout.reading(inp)
        types[inp.topic] = inp.msg_type
        roles[inp.topic] = 'input'
    out, seat = model.output, layout.output(model.output)
    readings[out.measured_topic] = seat.reading
    types[out.measured_topic] = out.msg_type
    roles[out.measured_topic] = 'measured'
    if prediction != 'offline' and out.topic and out.topic not in readings:
        readings[out.topic] = Reading([Mount(seat.prediction_field)])  # as it is published
        types[out.topic] = out.msg_type
        roles[out.topic] = 'recorded_prediction'
    for topic, reading in readings.items():
        req[topic] = list(reading.fields)
    return Requests(req, types, roles, readings)


def clean_stream(series: StampedSeries, role: str, max_gap_s: float,
                 reading: Reading | None = None) -> Stream:
    """
    Clean one topic's samples once (a message with any bad field is dropped whole).

    ``reading`` (the topic's :class:`~vibtx_ros.signal.mounting.Reading`) turns the
    message fields into channel columns first (mounting, gravity).

    Raises
    ------
    BagError
        The topic's stamps run in reverse, or a message's orientation is refused.
    """
    if reading is not None:
        series = reading.series(series)
    topic = series.topic.lstrip('/')
    try:
        clean = clean_samples(series.stamps, series.values, max_gap_s=max_gap_s,
                              name=f'topic {topic!r}')
    except SignalError as exc:
        raise BagError(str(exc)) from exc
    return replace(clean, topic=topic, role=role, msg_type=series.msg_type,
                   fields=series.fields, read=series.n_read, undecodable=series.n_bad)


def _other_types(data: bagio.BagData, req: Requests) -> list[str]:
    """Warnings naming messages of another type on a topic the model reads (not used)."""
    out = []
    for key in req.fields:
        if key in data.missing:
            continue
        series = data[key]
        typ, n = data.available.get(series.topic, ('', 0))
        others = [x for x in typ.split(', ') if x and x != req.types[key]]
        if others:
            out.append(f'topic {key.lstrip("/")!r} also carries {n - series.n_read} messages '
                       f'of type {", ".join(others)}; only {req.types[key]} is read, those are '
                       'ignored')
    return out


def read_bag(path: Path, model: Model, params: AnalysisParams) -> Inputs:
    """
    Read and clean the topics ``model`` needs from one bag.

    Parameters
    ----------
    path : pathlib.Path
        rosbag2 bag (directory or file).
    model : Model
        Declares the topics.
    params : AnalysisParams
        ``prediction`` and ``max_gap_s`` matter.

    Returns
    -------
    Inputs
        The cleaned topics; ``partial`` set when the bag could be read only in part.

    Raises
    ------
    BagError
        A required topic is missing or has fewer than 2 usable messages (the bag
        read whole), or a topic's stamps run in reverse.
    """
    req = requests(model, params.prediction)
    roles, types = req.roles, req.types
    partial = None
    sources = _axis_sources(model)
    fields, types_read = _with_axes(req, sources)
    try:
        data = bagio.read_fields(path, fields, types=types_read)
    except bagio.PartialBagError as exc:
        data, partial = exc.partial, exc
    missing = [t for t in req.fields
               if t in data.missing and roles[t] != 'recorded_prediction']
    if params.prediction == 'recorded' and model.output.topic in data.missing:
        missing.append(model.output.topic)
    if missing and partial is None:
        what = ', '.join(f'{t!r} ({roles[t]}, {types[t]})' for t in missing)
        raise BagError(f'{path}: missing topic(s) {what} that model {model.name!r} needs; '
                       f'the bag has {data.describe()}')
    warnings = _other_types(data, req) + _skew(data, req)
    streams = {}
    for topic in req.fields:
        if topic in data.missing:
            continue
        st = clean_stream(data[topic], roles[topic], params.max_gap_s, req.readings[topic])
        if len(st) < 2 and roles[topic] == 'recorded_prediction':
            if params.prediction == 'auto':
                warnings.append(f'recorded prediction {topic!r} has {len(st)} usable '
                                'messages; predicting offline instead')
                continue
        if roles[topic] == 'recorded_prediction':
            said = _custom_gravity(path)
            st, notes = without_gravity(st, req.fields[topic][0], said,
                                        _settle_s(model, params, st) if said is None else 0.0)
            warnings += notes
        streams[topic] = st
    if partial is None:
        for topic, st in streams.items():
            if len(st) < 2:
                raise BagError(f'{path}: topic {topic!r} ({roles[topic]}, {types[topic]}) has '
                               f'{len(st)} usable messages (read {st.read}, dropped '
                               f'{_dropped(st)}); the bag has {data.describe()}')
    axes = _axis_streams({t: data[t] for t in data.topics if t not in data.missing},
                         sources, params.max_gap_s)
    return Inputs(streams, partial, missing, warnings, axes)


def _custom_gravity(path: Path) -> bool | None:
    """Return what the bag's ``custom_data`` says of its prediction's gravity (None: none)."""
    from vibtx_ros.bagio.metadata import read_metadata  # noqa: PLC0415 -- start-up: rosbags

    try:
        meta = read_metadata(Path(path)) or {}
    except BagError:   # the reader has said what is wrong with it
        return None
    custom = meta.get('custom_data') or {}
    return recorded_gravity({str(k): str(v) for k, v in custom.items()}
                            if isinstance(custom, Mapping) else None)


def _settle_s(model: Model, params: AnalysisParams, st: Stream) -> float:
    """Return the start of a recorded prediction not compared, s (analysis/prediction.py)."""
    if params.settle_s is not None:
        return params.settle_s
    from vibtx_ros.engine.predictor import (  # noqa: PLC0415 -- start-up: engine.predictor
        model_settling_s)

    a, b = st.span()
    rate = (len(st) - 1) / (b - a) if b > a else 1.0
    return model_settling_s(model, rate) + 2.0 * params.dc_window_s


def topics_read(model: Model, prediction: str) -> tuple[dict[str, list[str]], dict[str, str]]:
    """
    Return every topic's fields and type the analysis reads: the model's and each axis'.

    The live analyzer subscribes to these, so its window holds what a bag would: the
    seat's x and y beside its vertical and the floor (:func:`~vibtx_ros.sensors.axes.axis_sources`)
    as well as :func:`requests`.

    Parameters
    ----------
    model : Model
        The model.
    prediction : str
        ``AnalysisParams.prediction``.

    Returns
    -------
    fields, types : dict
        Topic -> message fields (the model's first), topic -> message type.
    """
    return _with_axes(requests(model, prediction), _axis_sources(model))


def _axis_sources(model: Model):

    return [s for s in axis_sources(model) if s.key != 'seat.z']


def _with_axes(req: Requests, sources) -> tuple[dict, dict]:
    """Return the fields and types to read: the model's, and every axis' beside them."""
    fields = {t: list(f) for t, f in req.fields.items()}
    types = dict(req.types)
    for src in sources:
        if src.mount is None:
            continue
        have = fields.setdefault(src.topic, [])
        have += [f for f in Reading([src.mount]).fields if f not in have]
        types.setdefault(src.topic, src.msg_type)
    return fields, types


def _axis_streams(series: Mapping[str, StampedSeries], sources,
                  max_gap_s: float) -> dict[str, Stream | str]:
    """Each axis cleaned on its own from its topic's series, or why not (never raises)."""
    out: dict[str, Stream | str] = {}
    for src in sources:
        if src.mount is None:
            out[src.key] = src.no_source
            continue
        item = next((series[k] for k in (src.topic, '/' + src.topic, src.topic.lstrip('/'))
                     if k in series), None)
        reading = Reading([src.mount])
        if item is None or len(item) == 0:
            out[src.key] = f'topic {src.topic!r} ({src.msg_type}) is not in the record'
            continue
        lost = [f for f in reading.fields if f not in item.fields]
        if lost:
            out[src.key] = f'topic {src.topic!r} lacks fields {lost}'
            continue
        try:
            st = clean_stream(item, 'axis', max_gap_s, reading)
        except BagError as exc:
            out[src.key] = str(exc)
            continue
        out[src.key] = st if len(st) >= 2 else (f'topic {src.topic!r} has {len(st)} usable '
                                                f'messages of {src.mount.label}')
    return out


def _skew(data, req: Requests) -> list[str]:
    """Correct a constant stamp offset of an input or the seat in place (signal/skew.py)."""

    sensors = [t for t in req.fields if req.roles[t] in ('input', 'measured')
               and t in data.topics]
    fixed, warnings = correct_skew({t: data.topics[t] for t in sensors}, sensors,
                                   0.5 * MAX_LATENCY_S.default)
    data.topics.update(fixed)
    return warnings


def _dropped(st: Stream) -> dict:
    """Return the messages dropped while cleaning, by reason."""
    return {'undecodable': st.undecodable, 'nonfinite': st.stats.nonfinite,
            'backwards': st.stats.backwards_dropped}


def from_memory(streams: Mapping[str, StampedSeries], model: Model, params: AnalysisParams,
                name: str) -> Inputs:
    """
    Clean in-memory samples (``topic -> StampedSeries``, leading ``/`` optional).

    Raises
    ------
    BagError
        A required topic or field is missing or has fewer than 2 usable samples.
    """
    req = requests(model, params.prediction)
    roles, types = req.roles, req.types
    got, warnings = {}, []
    for topic, fields in req.fields.items():
        item = next((streams[k] for k in (topic, '/' + topic, topic.lstrip('/'))
                     if k in streams), None)
        if item is None:
            if roles[topic] == 'recorded_prediction' and params.prediction == 'auto':
                continue
            raise BagError(f'{name}: no samples of topic {topic!r} ({roles[topic]}, '
                           f'{types[topic]}); have {sorted(streams)}')
        lost = [f for f in fields if f not in item.fields]
        if lost:
            raise BagError(f'{name}: topic {topic!r} lacks fields {lost}; has '
                           f'{list(item.fields)}')
        st = clean_stream(item, roles[topic], params.max_gap_s, req.readings[topic])
        if len(st) < 2:
            if roles[topic] == 'recorded_prediction' and params.prediction == 'auto':
                continue
            raise BagError(f'{name}: topic {topic!r} has {len(st)} usable samples '
                           f'(given {st.read}, dropped {_dropped(st)})')
        if roles[topic] == 'recorded_prediction':  # live topics: no record, the data says
            st, notes = without_gravity(st, fields[0], None, _settle_s(model, params, st))
            warnings += notes
        got[topic] = st
    return Inputs(got, warnings=warnings,
                  axes=_axis_streams(streams, _axis_sources(model), params.max_gap_s))
