"""
``vibtx simulate CONFIG --out BAGDIR``: record a simulated field test as a rosbag2 bag.

The unreduced model of CONFIG (``--reduced`` for the Craig-Bampton one) drives
over an ISO 8608 track at constant speed (:func:`vibtx_ros.simulate.simulate_scenario`),
optionally with random hitch forces, perturbed parameters and sensor noise. The
bag holds every input topic the config declares (``sensor_msgs/msg/Imu``
``linear_acceleration.z`` of the ground under each wheel or of an IMU on the
axle or frame, m/s^2; ``geometry_msgs/msg/WrenchStamped`` of the hitch wrench or
of a hitch load pin, N and N m) and the measured seat acceleration
(``seat/accel``), all stamped on one uniform clock. ``--sensors realistic``
records what real sensors give: gravity on every accelerometer (REP 145), a
bias, noise, 200 Hz, the implement's weight on the load pins. The scenario
settings are stored in the bag's ``custom_data`` (``vibtx.simulate``).
"""

from __future__ import annotations

import shlex
import sys

from vibtx_ros.commands import help_text
from vibtx_ros.jsonio import dumps

__all__ = ['SENSORS', 'parse_perturb', 'register', 'run', 'sensor_settings']


def register(sub) -> None:
    """Add the ``simulate`` parser."""
    from vibtx_ros.bagio.write import COMPRESSIONS, STORAGES  # noqa: PLC0415

    p = sub.add_parser('simulate', help='simulate a field test and write it as a rosbag2 bag',
                       description=help_text(__doc__, 1))
    p.add_argument('config', metavar='CONFIG', help="model config name or path ('rear_mounted')")
    p.add_argument('--out', required=True, metavar='BAGDIR', help='new bag directory')
    p.add_argument('--profile', default='C', help='ISO 8608 class A..H (default C)')
    p.add_argument('--speed', type=float, default=2.0, help='travel speed, m/s')
    p.add_argument('--duration', type=float, default=60.0, help='recorded time, s')
    p.add_argument('--rate', type=float, default=None,
                   help='sample rate of every topic, Hz (500; realistic sensors: 200)')
    p.add_argument('--hitch-force', type=float, default=0.0, metavar='RMS',
                   help='RMS of each hitch force channel, N (0.5-30 Hz noise)')
    p.add_argument('--hitch-torque', type=float, default=0.0, metavar='RMS',
                   help='RMS of each hitch moment channel, N m')
    p.add_argument('--perturb', default='', metavar='KEY=FACTOR[,...]',
                   help='multiply config values, e.g. seat_damping=1.5,tractor.k2=0.9')
    p.add_argument('--sensors', choices=tuple(SENSORS), default='ideal',
                   help='ideal: the dynamic quantities exactly; realistic: what real sensors '
                        'record (gravity, bias, noise; 200 Hz): the defaults of the five '
                        'options below')
    p.add_argument('--noise', type=float, default=None, metavar='RMS',
                   help='white noise on the measured seat acceleration, m/s^2')
    p.add_argument('--input-noise', type=float, default=None, metavar='RMS',
                   help='white noise on the input accelerometers, m/s^2')
    p.add_argument('--force-noise', type=float, default=None, metavar='RMS',
                   help='white noise on the hitch load pins, N')
    p.add_argument('--gravity', type=float, default=None,
                   help='added to reported vertical accelerations, m/s^2 (9.80665 = raw '
                        'accelerometers, REP 145); load pins then carry the weight too')
    p.add_argument('--bias', type=float, default=None,
                   help='constant offset of every accelerometer, m/s^2')
    p.add_argument('--seed', type=int, default=0, help='random seed (track, forces, noise)')
    p.add_argument('--start-time', type=float, default=0.0, help='first header stamp, s')
    p.add_argument('--substeps', type=int, default=4, help='integration steps per sample')
    p.add_argument('--reduced', action='store_true',
                   help='simulate the reduced (Craig-Bampton) model instead of the full one')
    p.add_argument('--storage', choices=STORAGES, default='mcap', help='rosbag2 storage plugin')
    p.add_argument('--compression', choices=COMPRESSIONS, default=None,
                   help='MCAP chunk compression (default zstd), or per message for sqlite3 '
                        '(zstd; default none)')
    p.set_defaults(func=run)


#: Sensor presets: option -> value, for what the options do not set.
SENSORS = {
    'ideal': {'rate': 500.0, 'noise': 0.0, 'input_noise': 0.0, 'force_noise': 0.0,
              'gravity': 0.0, 'bias': 0.0},
    # MEMS IMUs at 200 Hz (REP 145: gravity included), 0.05 m/s^2 bias, 0.02 m/s^2 noise;
    # load pins with 20 N noise (0.1 % of a 20 kN range)
    'realistic': {'rate': 200.0, 'noise': 0.02, 'input_noise': 0.02, 'force_noise': 20.0,
                  'gravity': 9.80665, 'bias': 0.05},
}


def sensor_settings(args) -> dict[str, float]:
    """Return the ``--sensors`` preset with the options given on the command line over it."""
    out = dict(SENSORS[args.sensors])
    for key in out:
        value = getattr(args, key)
        if value is not None:
            out[key] = float(value)
    return out


def parse_perturb(text: str) -> dict[str, float]:
    """
    Parse ``'seat_damping=1.5,tractor.k2=0.9'`` into ``{key: factor}``.

    Parameters
    ----------
    text : str
        Comma-separated ``KEY=FACTOR`` items (may be empty).

    Returns
    -------
    dict of str to float
        The factors.

    Raises
    ------
    ConfigError
        An item that is not ``KEY=FACTOR`` with a numeric factor.
    """
    from vibtx_ros.errors import ConfigError  # noqa: PLC0415

    out: dict[str, float] = {}
    for item in filter(None, (x.strip() for x in text.split(','))):
        key, sep, val = item.partition('=')
        try:
            if not sep or not key.strip():
                raise ValueError
            out[key.strip()] = float(val)
        except ValueError:
            raise ConfigError(f'--perturb: {item!r} is not KEY=FACTOR (e.g. '
                              f'seat_damping=1.5)') from None
    return out


def run(args) -> int:
    """Simulate, write the bag, print its summary; return the exit code."""
    from vibtx_ros.outputs import SafeOutput  # noqa: PLC0415
    from vibtx_ros.resources import config_path  # noqa: PLC0415

    perturb = parse_perturb(args.perturb)
    output = SafeOutput(args.out, kind='bag', command='vibtx simulate',
                        inputs=[config_path(args.config).resolve()])
    with output:
        return _run(args, perturb, output)


def _run(args, perturb, output) -> int:
    import numpy as np  # noqa: PLC0415

    from vibtx_ros import bagio  # noqa: PLC0415
    from vibtx_ros.dynamics.config import load_model  # noqa: PLC0415
    from vibtx_ros.simulate import simulate_scenario  # noqa: PLC0415

    out = output.target
    model = load_model(args.config, reduce=args.reduced)
    sens = sensor_settings(args)
    res = simulate_scenario(
        model, profile_class=args.profile, speed=args.speed, duration=args.duration,
        rate=sens['rate'], hitch_force_rms=args.hitch_force,
        hitch_torque_rms=args.hitch_torque, seed=args.seed, noise_rms=sens['noise'],
        input_noise_rms=sens['input_noise'], force_noise_rms=sens['force_noise'],
        accel_bias=sens['bias'], perturb=perturb or None, start_time=args.start_time,
        substeps=args.substeps, gravity=sens['gravity'])
    params = dict(res['params'], config=str(args.config), sensors=args.sensors)
    command = 'vibtx simulate ' + ' '.join(shlex.quote(a) for a in sys.argv[2:]) \
        if len(sys.argv) > 2 and sys.argv[1] == 'simulate' else ''
    custom = {'vibtx.simulate': dumps(params, indent=None, sort_keys=True)}
    if command:
        custom['vibtx.command'] = command
    bagio.write_topics(output.path, res['topics'], storage=args.storage,
                       compression=args.compression,
                       custom_data=custom)
    output.commit()
    print(bagio.bag_summary(out).format())
    seat = res['seat_true']
    print(f'model {res["model"].name} ({"reduced" if params["reduced"] else "full"}, '
          f'{params["method"]}), warm-up {params["warmup"]:.1f} s, seat r.m.s. '
          f'{np.sqrt(np.mean(seat ** 2)):.3f} m/s^2')
    return 0
