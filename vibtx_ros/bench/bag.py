# SPDX-License-Identifier: Apache-2.0
"""
Benchmark: reading and analysing a long bag against rosbags loops.

A rosbag2 (MCAP) bag of the rear_mounted model's three inputs
(``front_wheel/accel``, ``rear_wheel/accel``: ``sensor_msgs/Imu``;
``hitch/wrench``: ``geometry_msgs/WrenchStamped``) and the measured seat
(``seat/accel``) at 500 Hz each: 1 hour (7.2 M messages) in full mode, 1
minute (120 k messages) in quick mode, in zstd-compressed MCAP chunks. It is written once with
:func:`vibtx_ros.bagio.write_topics` and cached outside the repository
(``$VIBTX_BENCH_CACHE``, else ``$XDG_CACHE_HOME/vibtx_ros/bench`` or
``~/.cache/vibtx_ros/bench``). The signals are cheap synthetic ones
(low-passed noise, the rear wheel seeing the front profile 0.4 s later, and
the seat equal to the model's own offline prediction), since the benchmark
is about reading; that seat makes the analysis checkable.

Timed, each in a fresh subprocess (so they share no memory and each peak RSS
is its own: ``VmHWM`` of ``/proc/self/status``, since Linux carries
``getrusage``'s ``ru_maxrss`` across ``execve`` from the forking parent; that
value is given beside):

* **ours**: :func:`vibtx_ros.analysis.analyze_bag` with the rear_mounted
  model (read, align, Welch/H1/MIMO, offline prediction, exposure), and
  beside it :func:`vibtx_ros.bagio.read_fields` alone (its reading part);
* **peer**: what a user would write: ``AnyReader`` + ``deserialize_cdr`` per
  message, the fields appended to lists, then numpy arrays;
* **decoding limit**: reading the file and zstd-decompressing every chunk, nothing
  else, interleaved with ``read_fields`` with chunk CRCs checked (the default) and
  without (``verify_crc=False``): one row each, from the same rounds (goal <= 3x);
* **limit**: ``AnyReader`` iterating the raw messages without decoding them
  (the floor for anything built on rosbags), and beside it Foxglove's
  ``mcap`` reader doing the same (the floor for a decoder built on it: why
  :mod:`vibtx_ros.bagio.mcap` walks the records itself).

Times are CPU seconds of the measuring process (``time.process_time``; on a
shared machine wall time measures the neighbours, given beside), best of N,
the model loaded before the clock starts. Checks: ``read_fields`` and the
peer give bit-identical stamps and values (SHA-256 of the arrays), every
reader sees every message, and the analysis reads every message, finds the
seat equal to its prediction (relative r.m.s. error below 1e-6) and flags no
band. Goal: analysis <= 1.3x the raw read.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import resource
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

__all__ = ['CONFIG', 'FS_HZ', 'bag_for', 'cache_dir', 'main', 'measure', 'run', 'run_bag',
           'write_bag']

CONFIG = 'rear_mounted.yaml'
FS_HZ = 500.0
T0_S = 1_700_000_000.0  # first stamp, s (on the 1/FS lattice)
VERSION = 3             # bump when the generated bag changes (3: zstd chunks)
GOAL = 1.3
WHICH = ('raw', 'mcap', 'peer', 'read_fields', 'analysis')
EXTRA = ('unzip', 'read_fields_nocrc')  # the decoding limit, and read_fields without CRCs
LIMIT_GOAL = 3.0  # read_fields <= 3x reading the file and zstd-decompressing every chunk


def cache_dir() -> Path:
    """Return the bag cache folder (outside the repository)."""
    env = os.environ.get('VIBTX_BENCH_CACHE')
    if env:
        return Path(env)
    base = os.environ.get('XDG_CACHE_HOME') or str(Path.home() / '.cache')
    return Path(base) / 'vibtx_ros' / 'bench'


def _requests(model) -> dict[str, list[str]]:
    req: dict[str, list[str]] = {}
    for inp in model.inputs:
        req[inp.topic] = [ch.field for ch in inp.channels]
    req[model.output.measured_topic] = [model.output.field]
    return req


def _lowpass_noise(rng, n: int, fc_hz: float, rms: float) -> np.ndarray:
    import scipy.signal  # noqa: PLC0415 -- measured: scipy.signal
    sos = scipy.signal.butter(2, fc_hz, fs=FS_HZ, output='sos')
    x = scipy.signal.sosfilt(sos, rng.standard_normal(n + 2000))[2000:]
    return x * (rms / np.std(x))


def write_bag(path: Path, duration_s: float, config: str = CONFIG) -> Path:
    """
    Write the benchmark bag (see the module docstring).

    Parameters
    ----------
    path : pathlib.Path
        New bag directory.
    duration_s : float
        Length, s (``duration_s * 500`` messages per topic).
    config : str
        Model config whose inputs (and measured seat) the bag holds.

    Returns
    -------
    pathlib.Path
        The bag.
    """
    from vibtx_ros import bagio  # noqa: PLC0415 -- measured: bagio
    from vibtx_ros.engine.predictor import (  # noqa: PLC0415 -- measured: engine.predictor
        PredictorParams, load_predictor_model, predict_series)
    model = load_predictor_model(config)
    n = int(round(duration_s * FS_HZ))
    t = (T0_S * FS_HZ + np.arange(n)) / FS_HZ
    rng = np.random.default_rng(2631)
    delay = int(round(0.4 * FS_HZ))  # wheelbase 2.84 m at ~7 m/s
    profile = _lowpass_noise(rng, n + delay, 8.0, 1.0)
    inputs = {
        'front_wheel': profile[delay:, None],
        'rear_wheel': (profile[:n] + 0.3 * _lowpass_noise(rng, n, 8.0, 1.0))[:, None],
    }
    series = {}
    columns = {}
    for inp in model.inputs:
        fields = [ch.field for ch in inp.channels]
        if inp.name not in inputs:  # forces and moments: N, N m
            inputs[inp.name] = np.column_stack([_lowpass_noise(rng, n, 5.0, 500.0)
                                                for _ in fields])
        series[inp.topic] = bagio.StampedSeries(inp.topic, inp.msg_type, fields, t,
                                                inputs[inp.name])
        for j, ch in enumerate(inp.channels):
            columns[ch.name] = inputs[inp.name][:, j]
    X = np.column_stack([columns[ch.name] for ch in model.channels])
    seat = predict_series(model, t, X, PredictorParams(fs=FS_HZ))
    out = model.output
    series[out.measured_topic] = bagio.StampedSeries(out.measured_topic, out.msg_type,
                                                     [out.field], t, seat)
    return bagio.write_topics(path, series, compression='zstd')  # as rosbag2 records


def bag_for(duration_s: float, folder: Path | None = None, config: str = CONFIG) -> Path:
    """
    Return the cached benchmark bag of ``duration_s`` seconds, writing it if needed.

    Parameters
    ----------
    duration_s : float
        Length, s.
    folder : pathlib.Path, optional
        Cache folder; :func:`cache_dir` by default.
    config : str
        Model config (its inputs are the bag's topics).

    Returns
    -------
    pathlib.Path
        The bag directory.
    """
    folder = Path(folder) if folder is not None else cache_dir()
    path = folder / f'bag_{Path(config).stem}_{duration_s:g}s_{FS_HZ:g}Hz_v{VERSION}'
    if (path / 'metadata.yaml').exists():
        return path
    # Written under a temporary folder with its final name (rosbags names the .mcap after
    # the directory), then moved: an interrupted write leaves only a .tmp_ folder.
    tmp = folder / f'.tmp_{os.getpid()}'
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    try:
        write_bag(tmp / path.name, duration_s, config)
        shutil.rmtree(path, ignore_errors=True)
        (tmp / path.name).rename(path)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return path


# -- the measurements (run in a child process each) ---------------------------------------
def _digest(stamps: np.ndarray, values: np.ndarray) -> str:
    h = hashlib.sha256(np.ascontiguousarray(stamps, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(values, dtype=np.float64).tobytes())
    return h.hexdigest()[:16]


def _rss_kb() -> int:
    """Peak resident set size of this process so far, kB."""
    # VmHWM belongs to this process image. getrusage's ru_maxrss would do on a fresh
    # interpreter, but Linux carries it across execve, so a child inherits the peak of
    # the (large) parent that forked it; it is reported beside as rusage_maxrss_kb.
    try:
        with open('/proc/self/status') as f:
            for line in f:
                if line.startswith('VmHWM:'):
                    return int(line.split()[1])
    except OSError:
        pass
    return int(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)


def _raw(path: Path, req) -> dict:
    from rosbags.highlevel import AnyReader  # noqa: PLC0415 -- measured: rosbags
    from rosbags.typesys import Stores, get_typestore  # noqa: PLC0415 -- measured: rosbags
    store = get_typestore(Stores.ROS2_JAZZY)
    rss0, c0, w0 = _rss_kb(), time.process_time(), time.perf_counter()
    n, nbytes = 0, 0
    with AnyReader([path], default_typestore=store) as reader:
        for _conn, _t, raw in reader.messages():
            n += 1
            nbytes += len(raw)
    return {'cpu_s': time.process_time() - c0, 'wall_s': time.perf_counter() - w0,
            'rss_start_kb': rss0, 'n_messages': n, 'bytes': nbytes}


def _mcap(path: Path, req) -> dict:
    from mcap.reader import make_reader  # noqa: PLC0415 -- measured: mcap
    rss0, c0, w0 = _rss_kb(), time.process_time(), time.perf_counter()
    n, nbytes = 0, 0
    for file in sorted(path.glob('*.mcap')):
        with file.open('rb') as fh:
            for _schema, _channel, msg in make_reader(fh).iter_messages(log_time_order=False):
                n += 1
                nbytes += len(msg.data)
    return {'cpu_s': time.process_time() - c0, 'wall_s': time.perf_counter() - w0,
            'rss_start_kb': rss0, 'n_messages': n, 'bytes': nbytes}


def _peer(path: Path, req) -> dict:
    from rosbags.highlevel import AnyReader  # noqa: PLC0415 -- measured: rosbags
    from rosbags.typesys import Stores, get_typestore  # noqa: PLC0415 -- measured: rosbags
    store = get_typestore(Stores.ROS2_JAZZY)
    rss0, c0, w0 = _rss_kb(), time.process_time(), time.perf_counter()
    getters = {t: [f.split('.') for f in fields] for t, fields in req.items()}
    cols: dict[str, tuple[list, list]] = {'/' + t.lstrip('/'): ([], []) for t in req}
    n = 0
    with AnyReader([path], default_typestore=store) as reader:
        conns = [c for c in reader.connections if c.topic in cols]
        paths = {c.id: getters[c.topic.lstrip('/')] for c in conns}
        for conn, _t, raw in reader.messages(connections=conns):
            msg = reader.typestore.deserialize_cdr(raw, conn.msgtype)
            stamps, rows = cols[conn.topic]
            st = msg.header.stamp
            stamps.append(st.sec + st.nanosec * 1e-9)
            row = []
            for parts in paths[conn.id]:
                v = msg
                for p in parts:
                    v = getattr(v, p)
                row.append(float(v))
            rows.append(row)
            n += 1
    arrays = {t: (np.array(s, dtype=np.float64), np.array(r, dtype=np.float64))
              for t, (s, r) in cols.items()}
    out = {'cpu_s': time.process_time() - c0, 'wall_s': time.perf_counter() - w0,
           'rss_start_kb': rss0, 'n_messages': n}
    out['digests'] = {t.lstrip('/'): _digest(s, v) for t, (s, v) in arrays.items()}
    return out


def _unzip(path: Path, req) -> dict:
    """Time the floor of any MCAP decoder: read the file, zstd-decompress every chunk."""
    import zstandard  # noqa: PLC0415 -- measured: zstandard
    rss0, c0, w0 = _rss_kb(), time.process_time(), time.perf_counter()
    dctx, nbytes = zstandard.ZstdDecompressor(), 0
    for file in sorted(path.glob('*.mcap')):
        raw = memoryview(file.read_bytes())
        pos = 8
        while pos + 9 <= len(raw):
            op, size = raw[pos], int.from_bytes(raw[pos + 1:pos + 9], 'little')
            if op == 0x06:  # Chunk: start, end, size, crc, compression, records
                body = raw[pos + 9:pos + 9 + size]
                usize = int.from_bytes(body[16:24], 'little')
                at = 32 + int.from_bytes(body[28:32], 'little')
                n = int.from_bytes(body[at:at + 8], 'little')
                nbytes += len(dctx.decompress(body[at + 8:at + 8 + n], max_output_size=usize))
            elif op in (0x0F, 0x02):
                break
            pos += 9 + size
    return {'cpu_s': time.process_time() - c0, 'wall_s': time.perf_counter() - w0,
            'rss_start_kb': rss0, 'n_messages': 0, 'bytes': nbytes}


def _read_fields(path: Path, req, verify_crc: bool = True) -> dict:
    # imported before the clock, as every row (bagio loads read_fields lazily; the CRC
    # function, ISA-L's, at the first walk that checks CRCs)
    from vibtx_ros.bagio.mcap import chunk_crc32  # noqa: PLC0415 -- measured: bagio.mcap
    from vibtx_ros.bagio.read import read_fields  # noqa: PLC0415 -- measured: bagio.read
    if verify_crc:
        chunk_crc32()
    rss0, c0, w0 = _rss_kb(), time.process_time(), time.perf_counter()
    data = read_fields(path, req, strict=True, verify_crc=verify_crc)
    out = {'cpu_s': time.process_time() - c0, 'wall_s': time.perf_counter() - w0,
           'rss_start_kb': rss0, 'n_messages': int(data.n_messages)}
    out['digests'] = {t: _digest(data[t].stamps, data[t].values) for t in req}
    out['fast_path'] = {t: bool(data[t].fast) for t in req}
    return out


def _analysis(path: Path, req, model) -> dict:
    from vibtx_ros.analysis import (  # noqa: PLC0415 -- measured: analysis
        AnalysisParams, analyze_bag)
    rss0, c0, w0 = _rss_kb(), time.process_time(), time.perf_counter()
    # DC blocker off: the bag's seat is the model's own prediction from DC-free inputs, and
    # the check is that the pipeline reproduces it exactly (the blocker's start would not)
    res = analyze_bag(path, model, params=AnalysisParams(dc_window_s=0.0))
    out = {'cpu_s': time.process_time() - c0, 'wall_s': time.perf_counter() - w0,
           'rss_start_kb': rss0, 'status': res.status, 'message': res.error}
    out['read'] = {t.lstrip('/'): int(c.read) for t, c in res.topics.items()}
    out['n_messages'] = sum(out['read'].values())
    rel = res.time.rel_rms_error if res.time else None
    out['rel_rms_error'] = float(np.nan if rel is None else rel)
    out['n_flagged'] = len(res.flagged)
    out['prediction'] = res.prediction.source if res.prediction else None
    out['grid_s'] = float(res.grid.duration_s) if res.grid else np.nan
    return out


def measure(which: str, path: str | Path, req: dict[str, list[str]],
            config: str = CONFIG) -> dict:
    """
    Run one measurement in this process (meant for a fresh child process).

    Parameters
    ----------
    which : str
        ``'raw'``, ``'mcap'``, ``'peer'``, ``'read_fields'`` or ``'analysis'``.
    path : str or pathlib.Path
        The bag.
    req : dict
        ``topic -> [field, ...]`` to read (the model's inputs and measured seat).
    config : str
        Model config of the analysis.

    Returns
    -------
    dict
        ``cpu_s``, ``wall_s`` (s), ``rss_start_kb`` (after imports, before the
        work), ``rss_peak_kb``, ``n_messages`` and what the check needs. Only
        the analysis loads the model (before its clock starts).
    """
    path = Path(path)
    if which == 'raw':
        out = _raw(path, req)
    elif which == 'mcap':
        out = _mcap(path, req)
    elif which == 'peer':
        out = _peer(path, req)
    elif which == 'read_fields':
        out = _read_fields(path, req)
    elif which == 'read_fields_nocrc':
        out = _read_fields(path, req, verify_crc=False)
    elif which == 'unzip':
        out = _unzip(path, req)
    elif which == 'analysis':
        from vibtx_ros.engine.predictor import (  # noqa: PLC0415 -- measured: engine.predictor
            load_predictor_model)
        out = _analysis(path, req, load_predictor_model(config))
    else:
        raise ValueError(f'measurement {which!r} is not one of {WHICH + EXTRA}')
    out['rss_peak_kb'] = _rss_kb()
    out['rusage_maxrss_kb'] = int(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
    return out


def _child(which: str, path: Path, req: dict, config: str) -> dict:
    root = str(Path(__file__).resolve().parents[2])
    env = dict(os.environ)
    env['PYTHONPATH'] = root + (os.pathsep + env['PYTHONPATH'] if env.get('PYTHONPATH')
                                else '')
    p = subprocess.run([sys.executable, '-m', 'vibtx_ros.bench.bag', which, str(path),
                        json.dumps(req), config], capture_output=True, text=True, env=env,
                       timeout=3600)
    lines = [ln for ln in p.stdout.splitlines() if ln.startswith('{')]
    if p.returncode or not lines:
        return {'error': f'{which} exited {p.returncode}: {p.stderr[-600:]}'}
    return json.loads(lines[-1])


def _best(which: str, path: Path, req: dict, repeat: int, config: str) -> dict:
    runs = [_child(which, path, req, config) for _ in range(repeat)]
    good = [r for r in runs if 'error' not in r]
    if not good:
        return runs[0]
    best = dict(min(good, key=lambda r: r['cpu_s']))
    best['cpu_all'] = [r['cpu_s'] for r in good]
    best['wall_all'] = [r['wall_s'] for r in good]
    best['n'] = len(good)
    return best


def _check(res: dict, n_topic: int, topics) -> str:
    problems = []
    for r in res.values():
        if 'error' in r:
            problems.append(r['error'])
    if problems:
        return 'FAIL: ' + '; '.join(problems)
    total = n_topic * len(topics)
    for k in WHICH:
        if res[k]['n_messages'] != total:
            problems.append(f'{k} saw {res[k]["n_messages"]} of {total} messages')
    if res['read_fields']['digests'] != res['peer']['digests']:
        problems.append('read_fields and the deserialize_cdr loop disagree: '
                        f'{res["read_fields"]["digests"]} vs {res["peer"]["digests"]}')
    a = res['analysis']
    if a['status'] != 'ok':
        problems.append(f'analysis status {a["status"]}: {a["message"]}')
    if any(a['read'].get(t, 0) != n_topic for t in topics):
        problems.append(f'analysis read {a["read"]}, expected {n_topic} per topic')
    if not a['rel_rms_error'] < 1e-6:
        problems.append(f'analysis: seat vs its own prediction rel. r.m.s. error '
                        f'{a["rel_rms_error"]:.2e} (expected < 1e-6)')
    if a['n_flagged']:
        problems.append(f'analysis flagged {a["n_flagged"]} bands of a seat equal to its '
                        'prediction')
    if problems:
        return 'FAIL: ' + '; '.join(problems)
    return (f'ok: {total} messages in every reader, read_fields == deserialize_cdr loop '
            f'(SHA-256 of stamps+values), analysis rel. r.m.s. error '
            f'{a["rel_rms_error"]:.1e}, 0 flagged bands')


def run_bag(duration_s: float, repeat: int, folder: Path | None = None,
            peer_repeat: int | None = None, config: str = CONFIG,
            limit_repeat: int | None = None) -> list[dict]:
    """
    Time the readers on a bag of ``duration_s`` seconds (see the module docstring).

    Parameters
    ----------
    duration_s : float
        Bag length, s.
    repeat : int
        Runs of each measurement (best of N by CPU time).
    folder : pathlib.Path, optional
        Bag cache folder.
    peer_repeat : int, optional
        Runs of the (slow) peer; ``repeat`` by default.
    config : str
        Model config (rear_mounted: 3 inputs + seat; another config for small tests).
    limit_repeat : int, optional
        Rounds of the decoding limit's interleaved runs; ``max(repeat, 3)`` by default
        (a smoke test runs one).

    Returns
    -------
    list of dict
        Records for the analysis, for ``read_fields``, and for ``read_fields``
        against Foxglove's reader.
    """
    t_gen = time.perf_counter()
    path = bag_for(duration_s, folder, config)
    t_gen = time.perf_counter() - t_gen
    from vibtx_ros.engine.predictor import (  # noqa: PLC0415 -- measured: engine.predictor
        load_predictor_model)
    req = _requests(load_predictor_model(config))
    n_topic = int(round(duration_s * FS_HZ))
    res = {w: _best(w, path, req, peer_repeat if (w == 'peer' and peer_repeat) else repeat,
                    config) for w in WHICH}
    # the decoding limit, side by side with read_fields (interleaved: one machine state)
    limit_runs: dict[str, list] = {k: [] for k in ('unzip', 'read_fields', 'read_fields_nocrc')}
    for _ in range(limit_repeat or max(repeat, 3)):
        for k in limit_runs:
            limit_runs[k].append(_child(k, path, req, config).get('cpu_s'))
    check = _check(res, n_topic, list(req))
    size = sum(f.stat().st_size for f in path.iterdir() if f.is_file())
    total = n_topic * len(req)

    def s(k):
        return res[k].get('cpu_s')

    def mem(k):
        r = res[k]
        return {'peak_rss_mb': r.get('rss_peak_kb', 0) / 1024,
                'rss_before_work_mb': r.get('rss_start_kb', 0) / 1024,
                'rusage_maxrss_mb': r.get('rusage_maxrss_kb', 0) / 1024}

    common = {
        'bag': str(path), 'bag_mb': size / 1e6, 'duration_s': duration_s, 'rate_hz': FS_HZ,
        'config': config,
        'topics': list(req), 'messages': total, 'storage': 'mcap',
        'clock': 'process_time of the child (CPU s); wall_s beside',
        'generated_s': round(t_gen, 1),
        'memory': {k: mem(k) for k in WHICH},
        'wall_s': {k: res[k].get('wall_s') for k in WHICH},
        'cpu_all': {k: res[k].get('cpu_all') for k in WHICH},
        'n_runs': {k: res[k].get('n') for k in WHICH},
        'msgs_per_s': {k: (total / s(k) if s(k) else None) for k in WHICH},
        'loadavg': os.getloadavg(), 'check': check}
    recs = []
    for k, name in (('analysis', 'analyze_bag (read + align + spectra + prediction)'),
                    ('read_fields', 'bagio.read_fields')):
        o, pr, li = s(k), s('peer'), s('raw')
        params = dict(common)
        vs = None if not (o and li) else o / li
        params.update({'ours': k, 'x_raw_read': vs, 'vs_limit': None if not vs else 1 / vs,
                       'goal': f'<= {GOAL}x the raw read', 'goal_met': None if vs is None
                       else bool(vs <= GOAL)})
        recs.append({
            'name': f'bag {duration_s / 60:g} min x {len(req)} topics, {name}',
            'ours_s': o, 'peer': 'AnyReader + deserialize_cdr loop (lists -> numpy)',
            'peer_s': pr, 'ratio': None if not (o and pr) else pr / o,
            'limit': 'AnyReader raw message iteration (no decoding)', 'limit_s': li,
            'n': res[k].get('n'), 'params': params})
    cpu = {k: [v for v in runs if v] for k, runs in limit_runs.items()}
    if all(cpu.values()):
        recs += _limit_records(duration_s, len(req), common, limit_runs, cpu)
    # Why bagio walks MCAP itself: Foxglove's reader only iterating the raw messages
    # (one Python object per message) already takes longer than read_fields' whole read.
    o, mc = s('read_fields'), s('mcap')
    params = dict(common)
    params.update({'ours': 'read_fields', 'x_mcap_raw': None if not (o and mc) else o / mc})
    recs.append({
        'name': f'bag {duration_s / 60:g} min x {len(req)} topics, bagio.read_fields vs '
                'Foxglove mcap',
        'ours_s': o, 'peer': 'mcap.reader iter_messages, raw (no decoding)', 'peer_s': mc,
        'ratio': None if not (o and mc) else mc / o,
        'limit': 'AnyReader raw message iteration (no decoding)', 'limit_s': s('raw'),
        'n': res['read_fields'].get('n'), 'params': params})
    return recs


def _limit_records(duration_s: float, n_topics: int, common: dict, limit_runs: dict,
                   cpu: dict) -> list[dict]:
    """
    Rows of ``read_fields`` against the decoding limit: CRCs checked (the default), and not.

    Both from the same interleaved rounds (one machine state); each ratio is the best
    ``read_fields`` over the best limit, with the per-round pairs beside.
    """
    lim = min(cpu['unzip'])
    recs = []
    for key, what, default in (('read_fields', 'CRC checked, the default', True),
                               ('read_fields_nocrc', 'verify_crc=False', False)):
        pairs = [a / b for a, b in zip(limit_runs[key], limit_runs['unzip'], strict=True)
                 if a and b]
        x = min(cpu[key]) / lim
        params = dict(common)
        params.update({'ours': f'read_fields ({what})', 'verify_crc': default,
                       'x_limit': x, 'x_limit_pairs': pairs, 'cpu_runs': limit_runs,
                       'goal': f'<= {LIMIT_GOAL}x read + zstd-decompress',
                       'goal_met': bool(x <= LIMIT_GOAL)})
        recs.append({
            'name': f'bag {duration_s / 60:g} min x {n_topics} topics, bagio.read_fields '
                    f'({what}) vs read + zstd-decompress',
            # peer = the limit itself, so ratio = peer_s / ours_s as in every row (< 1:
            # ours is slower than the limit; x_limit = its inverse, the goal's measure)
            'ours_s': min(cpu[key]),
            'peer': 'read the file + zstd-decompress every chunk (the limit)',
            'peer_s': lim, 'ratio': lim / min(cpu[key]),
            'limit': 'read the file + zstd-decompress every chunk', 'limit_s': lim,
            'n': len(cpu['unzip']), 'params': params})
    return recs


def run(quick: bool = False) -> list[dict]:
    """
    Time bag analysis and reading against rosbags loops (1 h bag; quick: 1 min).

    Parameters
    ----------
    quick : bool, optional
        The 1 min bag (120 k messages), best of 2.

    Returns
    -------
    list of dict
        Records for ``analyze_bag``, ``read_fields`` and ``read_fields`` vs Foxglove mcap.
    """
    if quick:
        return run_bag(60.0, repeat=2, peer_repeat=1)
    return run_bag(3600.0, repeat=2, peer_repeat=1)


def main(argv=None) -> None:
    """Child entry: ``python -m vibtx_ros.bench.bag WHICH BAG REQUESTS_JSON``; one JSON line."""
    p = argparse.ArgumentParser(prog='python -m vibtx_ros.bench.bag')
    p.add_argument('which', choices=WHICH + EXTRA)
    p.add_argument('bag')
    p.add_argument('requests', help='JSON {topic: [field, ...]}')
    p.add_argument('config', nargs='?', default=CONFIG)
    args = p.parse_args(argv)
    print(json.dumps(measure(args.which, args.bag, json.loads(args.requests), args.config)),
          flush=True)


if __name__ == '__main__':
    main()
