# SPDX-License-Identifier: Apache-2.0
"""
Test support for the analysis tests: hand-built models, scipy truth, bags written by rosbags.

Nothing here uses the code under test. Bags are written with :mod:`rosbags` directly
(not :mod:`vibtx_ros.bagio`), seat signals come from :func:`scipy.signal.lsim` of the
analytic transfer functions (not :meth:`MatrixModel.frf_to_output`), so the tests
compare the analysis against an independent truth.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy import signal

from vibtx_ros.bagio import StampedSeries
from vibtx_ros.dynamics.model import Channel, MatrixModel, InputSpec, OutputSpec
from vibtx_ros.dynamics.system import Substructure

__all__ = ['SEAT_K', 'SEAT_M', 'band_noise', 'imu', 'lsim', 'sdof_model', 'sdof_peak',
           'sdof_tf', 'simulate', 'two_input_model', 'two_input_tf', 'write_bag']

SEAT_M = 88.0        # kg, paper m1
SEAT_K = 16e3        # N/m, paper k1
T0_NS = 1_700_000_000_000_000_000


def _imu_input(name: str, dof: str) -> InputSpec:
    ch = Channel(name=name, input=name, field='linear_acceleration.z', dof=dof,
                 quantity='ground_acceleration')
    return InputSpec(name=name, topic=f'{name}/accel', msg_type='sensor_msgs/msg/Imu',
                     quantity='ground_acceleration', channels=(ch,))


def _output() -> OutputSpec:
    return OutputSpec(name='seat', dof='tractor.z1', topic='seat/accel_predicted',
                      measured_topic='seat/accel')


def sdof_model(zeta: float = 0.3, m: float = SEAT_M, k: float = SEAT_K) -> MatrixModel:
    """Seat mass on a spring-damper over one grounded base DoF (rear wheel)."""
    c = 2 * zeta * np.sqrt(k * m)
    M = np.diag([m, 0.0])
    C = np.array([[c, -c], [-c, c]])
    K = np.array([[k, -k], [-k, k]])
    s = Substructure('tractor', ('tractor.z1', 'tractor.zR'), M, C, K)
    return MatrixModel(s, ('tractor.zR',), (_imu_input('rear_wheel', 'tractor.zR'),),
                        _output(), name=f'sdof_zeta{zeta:g}')


def sdof_tf(zeta: float = 0.3, m: float = SEAT_M, k: float = SEAT_K):
    """Analytic base -> mass acceleration transfer function ``(cs + k)/(ms^2 + cs + k)``."""
    c = 2 * zeta * np.sqrt(k * m)
    return signal.lti([c, k], [m, c, k])


def sdof_peak(zeta: float) -> tuple[float, float]:
    """
    Analytic peak of the SDOF transmissibility: (frequency ratio r, |T|max).

    ``|T|^2 = (1 + (2 z r)^2) / ((1 - r^2)^2 + (2 z r)^2)`` is maximal at
    ``r^2 = (sqrt(1 + 8 z^2) - 1) / (4 z^2)``.
    """
    r2 = (np.sqrt(1 + 8 * zeta ** 2) - 1) / (4 * zeta ** 2)
    r = np.sqrt(r2)
    t2 = (1 + (2 * zeta * r) ** 2) / ((1 - r2) ** 2 + (2 * zeta * r) ** 2)
    return float(r), float(np.sqrt(t2))


# Two grounded inputs (front, rear) holding the seat mass through two spring-dampers.
KF, CF, KR, CR = 6e3, 300.0, 10e3, 500.0


def two_input_model(m: float = SEAT_M) -> MatrixModel:
    """Seat mass tied to two grounded DoFs (front and rear wheel) by spring-dampers."""
    M = np.diag([m, 0.0, 0.0])
    C = np.array([[CF + CR, -CF, -CR], [-CF, CF, 0], [-CR, 0, CR]], dtype=float)
    K = np.array([[KF + KR, -KF, -KR], [-KF, KF, 0], [-KR, 0, KR]], dtype=float)
    s = Substructure('tractor', ('tractor.z1', 'tractor.zF', 'tractor.zR'), M, C, K)
    return MatrixModel(s, ('tractor.zF', 'tractor.zR'),
                        (_imu_input('front_wheel', 'tractor.zF'),
                         _imu_input('rear_wheel', 'tractor.zR')),
                        _output(), name='two_input')


def two_input_tf(m: float = SEAT_M):
    """Analytic transfer functions front -> seat and rear -> seat (accelerations)."""
    den = [m, CF + CR, KF + KR]
    return signal.lti([CF, KF], den), signal.lti([CR, KR], den)


def band_noise(n: int, fs: float, rng, f_hi: float = 40.0, rms: float = 1.0, *,
               f_lo: float | None = None, discard: int = 2000) -> np.ndarray:
    """
    Gaussian noise low-passed at ``f_hi`` Hz (band-passed from ``f_lo`` when given).

    4th-order Butterworth, the first ``discard`` samples (the filter's start) dropped,
    scaled to ``rms``.
    """
    sos = (signal.butter(4, f_hi, fs=fs, output='sos') if f_lo is None else
           signal.butter(4, [f_lo, f_hi], btype='bandpass', fs=fs, output='sos'))
    x = signal.sosfilt(sos, rng.standard_normal(n + discard))[discard:]
    return x * rms / np.std(x)


def lsim(tf, t: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Response of the continuous ``tf`` to ``u`` (piecewise linear), from rest."""
    _, y, _ = signal.lsim(tf, u, t - t[0])
    return np.asarray(y)


def simulate(tfs, duration: float, fs: float, *, seed: int, noise: float = 0.05,
             over: int = 5, rms: float = 1.0):
    """
    Simulate inputs and the seat response of continuous systems, sampled at ``fs``.

    Each input is Gaussian noise low-passed at 40 Hz, generated and fed to
    :func:`scipy.signal.lsim` at ``over * fs`` (so the piecewise-linear input of lsim
    is the band-limited signal), then every ``over``-th sample is kept. The seat
    response is the sum over the inputs; ``noise`` (m/s^2 r.m.s.) white noise is added
    to the measured seat.

    Returns
    -------
    t, X, y0, y : numpy.ndarray
        Stamps (s, from 0), inputs ``(n, n_in)``, noise-free and measured seat.
    """
    rng = np.random.default_rng(seed)
    n_hi = int(round(duration * fs)) * over
    t_hi = np.arange(n_hi) / (fs * over)
    X_hi = np.column_stack([band_noise(n_hi, fs * over, rng, rms=rms) for _ in tfs])
    y_hi = sum(lsim(tf, t_hi, X_hi[:, i]) for i, tf in enumerate(tfs))
    t, X, y0 = t_hi[::over], X_hi[::over], y_hi[::over]
    return t, X, y0, y0 + noise * rng.standard_normal(t.size)


def imu(t, z) -> StampedSeries:
    """Return an Imu series for :func:`vibtx_ros.bagio.write_topics` (topic: the mapping key)."""
    return StampedSeries('', 'sensor_msgs/msg/Imu', ('linear_acceleration.z',), t, z)


def _message(ts, msg_type: str, t_ns: int, values: dict[str, float], frame: str):
    Header = ts.types['std_msgs/msg/Header']
    Time = ts.types['builtin_interfaces/msg/Time']
    V3 = ts.types['geometry_msgs/msg/Vector3']
    header = Header(stamp=Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000),
                    frame_id=frame)

    def vec(prefix):
        return V3(x=float(values.get(prefix + '.x', 0.0)),
                  y=float(values.get(prefix + '.y', 0.0)),
                  z=float(values.get(prefix + '.z', 0.0)))

    if msg_type == 'sensor_msgs/msg/Imu':
        Q = ts.types['geometry_msgs/msg/Quaternion']
        cov = np.zeros(9)
        return ts.types[msg_type](
            header=header, orientation=Q(x=0.0, y=0.0, z=0.0, w=1.0),
            orientation_covariance=cov, angular_velocity=vec('angular_velocity'),
            angular_velocity_covariance=cov, linear_acceleration=vec('linear_acceleration'),
            linear_acceleration_covariance=cov)
    if msg_type == 'geometry_msgs/msg/WrenchStamped':
        W = ts.types['geometry_msgs/msg/Wrench']
        return ts.types[msg_type](header=header,
                                  wrench=W(force=vec('wrench.force'),
                                           torque=vec('wrench.torque')))
    raise ValueError(msg_type)


def write_bag(path: Path, streams: dict, storage: str = 'sqlite3') -> dict[str, int]:
    """
    Write a ROS 2 bag with rosbags.

    Parameters
    ----------
    path : Path
        Bag folder to create.
    streams : dict
        ``topic -> (msg_type, stamps_s, {field: values})``; optional 4th item: log
        times (s) when they must differ from the header stamps.
    storage : str
        ``'sqlite3'`` or ``'mcap'``.

    Returns
    -------
    dict
        Messages written per topic.
    """
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    plugin = StoragePlugin.MCAP if storage == 'mcap' else StoragePlugin.SQLITE3
    counts = {}
    events = []
    with Writer(path, version=9, storage_plugin=plugin) as w:
        for topic, spec in streams.items():
            msg_type, stamps, fields = spec[:3]
            logt = spec[3] if len(spec) > 3 else stamps
            conn = w.add_connection('/' + topic.lstrip('/'), msg_type, typestore=ts)
            counts[topic] = len(stamps)
            frame = topic.split('/')[0]
            for i, t in enumerate(stamps):
                vals = {f: v[i] for f, v in fields.items()}
                t_ns = T0_NS + round(float(t) * 1e9)
                log_ns = T0_NS + round(float(logt[i]) * 1e9)
                events.append((log_ns, len(events), conn,
                               ts.serialize_cdr(_message(ts, msg_type, t_ns, vals, frame),
                                                msg_type)))
        events.sort(key=lambda e: (e[0], e[1]))
        for log_ns, _, conn, raw in events:
            w.write(conn, log_ns, raw)
    return counts
