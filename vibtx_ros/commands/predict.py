# SPDX-License-Identifier: Apache-2.0
"""
``vibtx predict BAG --config CONFIG --out BAG2``: add the predicted seat acceleration to a bag.

The output bag is a copy of every message of the input bag (same topics, QoS
profiles, message definitions, ``custom_data``) plus the model's prediction topics
(``seat/accel_predicted``, ``sensor_msgs/msg/Imu``, ``linear_acceleration.z`` vertical and
``.x`` fore-aft, m/s^2, standard gravity on z unless ``--no-include-gravity`` (REP 145, the
node's ``include_gravity``); ``floor/accel_predicted``: every output), computed by the
same engine and in the same way the seat_predictor node does
(:func:`vibtx_ros.engine.predictor.replay_outputs`) and serialized by the same codec, so the
messages equal the node's. It is written with zstd-compressed MCAP chunks by
default. A bag that gives no prediction, or whose orientation a ``gravity:
orientation`` input cannot use (zero or NaN quaternion, ``orientation_covariance[0]``
-1), is refused (exit 2, naming the topic and its first such stamp).

The job itself is :func:`vibtx_ros.jobs.bag_prediction.predict_bag`; this module parses,
calls it inside the command's :class:`~vibtx_ros.files.outputs.SafeOutput` and prints.
"""

from __future__ import annotations

import sys

from vibtx_ros.bagio.write import COMPRESSIONS, STORAGES
from vibtx_ros.commands import bag_config, help_text
from vibtx_ros.dynamics.config import load_model
from vibtx_ros.jobs.bag_prediction import PredictionRun, predict_bag
from vibtx_ros.files.outputs import SafeOutput
from vibtx_ros.engine.predictor import FRAME_ID, SETTINGS, PredictorParams
from vibtx_ros.engine.predictor_settings import INCLUDE_GRAVITY
from vibtx_ros.resources import config_path
from vibtx_ros.settings import Table

__all__ = ['options', 'register', 'run']


def register(sub) -> None:
    """Add the ``predict`` parser."""
    p = sub.add_parser('predict', help='add seat/accel_predicted to a copy of a bag',
                       description=help_text(__doc__, 1))
    p.add_argument('bag', metavar='BAG', help='input bag (folder or .mcap/.db3 file)')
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


def options() -> Table:
    """
    Return the settings ``vibtx predict`` takes: the seat_predictor's, under the same names.

    Every engine setting (:data:`vibtx_ros.engine.predictor.SETTINGS`) but the exposure time (a
    bag of predictions has no exposure), ``frame_id`` and ``include_gravity``
    (``--include-gravity`` / ``--no-include-gravity``, REP 145's default as the node's).
    """
    return Table('vibtx predict', [*SETTINGS.without('exposure_s'), FRAME_ID, INCLUDE_GRAVITY],
                 SETTINGS.rules)


def run(args) -> int:
    """Run ``vibtx predict``."""
    values = options().from_args(args)
    frame_id, gravity = values.pop('frame_id'), values.pop('include_gravity')
    params = PredictorParams(**values)
    bag_config.resolve(args, [args.bag], checked=False)
    inputs = [args.bag, config_path(args.config).resolve()]
    with SafeOutput(args.out, kind='bag', inputs=inputs, command='vibtx predict') as output:
        bag_config.check(args, [args.bag])
        res = predict_bag(args.bag, load_model(args.config), output.path, config=args.config,
                          params=params, storage=args.storage, compression=args.compression,
                          frame_id=frame_id, include_gravity=gravity)
        output.commit()
    _print(args.out, res)
    return 0


def _print(out, res: PredictionRun) -> None:
    extra = f', {res.replaced} earlier predictions replaced' if res.replaced else ''
    print(f'wrote {out}: {res.copied} messages copied, {res.predictions} '
          f'predictions on seat/accel_predicted ({res.resets} resets, model '
          f'{res.model}{extra})')
    if len(res.outputs) > 1 or any(',' in o for o in res.outputs):
        print('outputs: ' + '; '.join(res.outputs))
    for w in res.warnings:
        print(f'warning: {w}', file=sys.stderr)
