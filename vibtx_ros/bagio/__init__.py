# SPDX-License-Identifier: Apache-2.0
"""
rosbag2 <-> numpy: bags read into stamped series, stamped series written as bags.

ROS-free (built on :mod:`rosbags` typestores, Foxglove's ``mcap`` and
:mod:`sqlite3`, never rclpy), one job per module:

* :mod:`~vibtx_ros.bagio.series` -- :class:`StampedSeries`, the samples of one topic;
* :mod:`~vibtx_ros.bagio.fields` -- field paths (``'linear_acceleration.z'``);
* :mod:`~vibtx_ros.bagio.codec` -- decode some fields of a type, template encode (also the
  node's raw path and ``vibtx predict``), on :mod:`~vibtx_ros.bagio.fast_cdr` (the
  header + float64 layout, vectorised decode), :mod:`~vibtx_ros.bagio.buffers` (padded
  buffers, zero-copy views), :mod:`~vibtx_ros.bagio.stamps` and
  :mod:`~vibtx_ros.bagio.msgdef` (a bag's stored definitions);
* :mod:`~vibtx_ros.bagio.mcap` -- the MCAP record walker (:func:`mcap.iter_messages`), on
  :mod:`~vibtx_ros.bagio.mcap_records`, :mod:`~vibtx_ros.bagio.mcap_chunks`
  (decompression, CRC) and :mod:`~vibtx_ros.bagio.mcap_runs` (where a chunk's messages lie);
* :mod:`~vibtx_ros.bagio.storage` -- a bag's storage files as connections and message blocks;
* :mod:`~vibtx_ros.bagio.read` -- :func:`read_fields` (into
  :mod:`~vibtx_ros.bagio.topic_arrays`, types from :mod:`~vibtx_ros.bagio.type_sources`),
  raw messages; :mod:`~vibtx_ros.bagio.summary` -- :func:`bag_summary`;
* :mod:`~vibtx_ros.bagio.write` -- :class:`BagWriter`, :func:`write_topics`;
* :mod:`~vibtx_ros.bagio.metadata` -- ``metadata.yaml`` and QoS profiles;
* :mod:`~vibtx_ros.bagio.recover` -- rows of truncated SQLite files.

Times are float64 seconds ``sec + nanosec * 1e-9``, for the header stamps and
for the receive (bag log) times alike. Topic names may be given with or
without the leading ``/``; bags store absolute names.
"""

import importlib

# Name -> the module that defines it, imported on first use (PEP 562): the node imports
# only the codec, not the readers and writers (rosbags' rosbag2, mcap, sqlite: 0.3 s).
_HOME = {
    'Decoder': 'codec', 'Template': 'codec', 'float64_layout': 'fast_cdr',
    'Bag': 'storage', 'BagData': 'read', 'BagSummary': 'summary', 'Connection': 'storage',
    'PartialBagError': 'read', 'bag_summary': 'summary', 'connections': 'read',
    'messages': 'read', 'read_fields': 'read', 'records': 'read',
    'StampedSeries': 'series', 'BagWriter': 'write', 'write_topics': 'write',
}


def __getattr__(name: str):
    home = _HOME.get(name)
    if home is None:
        raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
    value = getattr(importlib.import_module(f'{__name__}.{home}'), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *_HOME])

__all__ = [
    'Bag',
    'BagData',
    'BagSummary',
    'BagWriter',
    'Connection',
    'Decoder',
    'PartialBagError',
    'StampedSeries',
    'Template',
    'bag_summary',
    'connections',
    'float64_layout',
    'messages',
    'read_fields',
    'records',
    'write_topics',
]
