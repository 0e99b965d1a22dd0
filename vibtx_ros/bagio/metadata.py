# SPDX-License-Identifier: Apache-2.0
"""
rosbag2's ``metadata.yaml`` and QoS profiles, read and written.

``metadata.yaml`` (key ``rosbag2_bagfile_information``) is what ``ros2 bag
info`` and ``ros2 bag play`` parse first. Its required keys depend on its
``version`` (rosbag2_storage ``yaml.hpp``): ``version``,
``storage_identifier``, ``duration.nanoseconds``,
``starting_time.nanoseconds_since_epoch``, ``message_count``,
``topics_with_message_count`` (each ``topic_metadata.{name, type,
serialization_format}`` and ``message_count``; ``offered_qos_profiles`` from
v4, ``type_description_hash`` from v7), ``relative_file_paths``,
``compression_format`` and ``compression_mode`` (v3), ``files`` (v5),
``custom_data`` (v6) and ``ros_distro`` (v8). We write version 9, whose
``offered_qos_profiles`` is a list of profiles with policy names
(``reliable``, ``transient_local``); up to v8 it is a YAML string of the same
list with enum numbers. Profiles are kept as v9 dicts here
(:func:`qos_profiles` normalizes either form, with :mod:`rosbags`' parser).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from rosbags.rosbag2.metadata import dump_qos_v9, parse_qos

from vibtx_ros.errors import BagError

#: libyaml's safe loader where PyYAML has it (the same values, about 10x faster: a split
#: bag's metadata.yaml is most of a short read without it), else the Python one.
_SAFE_LOADER = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)

__all__ = ['FileInfo', 'TopicInfo', 'qos_profiles', 'qos_yaml', 'read_metadata', 'topics_of',
           'write_metadata']

VERSION = 9


@dataclass(frozen=True)
class TopicInfo:
    """
    One topic as ``metadata.yaml`` lists it.

    Parameters
    ----------
    name : str
        Topic name.
    msgtype : str
        Message type.
    message_count : int
        Messages on the topic.
    qos : list of dict
        Offered QoS profiles (v9 form).
    type_hash : str
        ``type_description_hash`` (RIHS01), ``''`` if unknown.
    serialization_format : str
        ``'cdr'``.
    """

    name: str
    msgtype: str
    message_count: int = 0
    qos: list = field(default_factory=list)
    type_hash: str = ''
    serialization_format: str = 'cdr'


@dataclass(frozen=True)
class FileInfo:
    """One storage file: its name, first log time and duration (ns) and message count."""

    path: str
    start_ns: int
    duration_ns: int
    message_count: int


def qos_profiles(value) -> list[dict]:
    """
    Normalize offered QoS profiles to the v9 list of dicts.

    Parameters
    ----------
    value : str or list or None
        A v4..v8 YAML string (enum numbers), a v9 list, or empty.

    Returns
    -------
    list of dict
        One dict a profile, policy names as rosbag2 v9 writes them; ``[]`` when
        none or unparsable (a recorder falls back to its defaults).
    """
    if not value:
        return []
    try:
        return dump_qos_v9(parse_qos(value))
    except Exception:  # noqa: BLE001 - malformed QoS text: same as none given
        return []


def qos_yaml(profiles: Sequence[dict]) -> str:
    """Return QoS profiles as the YAML text rosbag2 stores in MCAP channels and sqlite3."""
    if not profiles:
        return ''
    return yaml.safe_dump(list(profiles), default_flow_style=False, sort_keys=False).strip()


def _load(text: str):
    """Parse YAML with libyaml, or with PyYAML's own parser where libyaml refuses it."""
    try:
        return yaml.load(text, Loader=_SAFE_LOADER)
    except yaml.YAMLError:
        if _SAFE_LOADER is yaml.SafeLoader:
            raise
        # libyaml refuses escapes PyYAML writes and reads: a surrogate ("\udce9") of a
        # file name that is not UTF-8
        return yaml.safe_load(text)


def read_metadata(bag: Path) -> dict | None:
    """
    Return ``rosbag2_bagfile_information`` of a bag folder (None if it has no metadata.yaml).

    Raises
    ------
    BagError
        The file exists but is not rosbag2 metadata.
    """
    path = bag / 'metadata.yaml'
    if not bag.is_dir() or not path.exists():
        return None
    try:
        info = _load(path.read_text())['rosbag2_bagfile_information']
        if not isinstance(info, dict):
            raise TypeError('rosbag2_bagfile_information is not a mapping')
    except Exception as exc:  # noqa: BLE001 - YAML, key and type errors alike
        raise BagError(f'{path}: not rosbag2 metadata ({type(exc).__name__}: {exc})') from None
    return info


def topics_of(info: Mapping) -> list[TopicInfo]:
    """Return the topics a ``rosbag2_bagfile_information`` mapping lists."""
    out = []
    for item in info.get('topics_with_message_count') or []:
        meta = item.get('topic_metadata') or {}
        out.append(TopicInfo(str(meta.get('name', '')), str(meta.get('type', '')),
                             int(item.get('message_count') or 0),
                             qos_profiles(meta.get('offered_qos_profiles')),
                             str(meta.get('type_description_hash') or ''),
                             str(meta.get('serialization_format') or 'cdr')))
    return out


def write_metadata(bag: Path, *, storage: str, files: Sequence[FileInfo],
                   topics: Sequence[TopicInfo], compression_mode: str = '',
                   compression_format: str = '',
                   custom_data: Mapping[str, str] | None = None) -> Path:
    """
    Write ``metadata.yaml`` (version 9, every key rosbag2 requires) into a bag folder.

    Parameters
    ----------
    bag : pathlib.Path
        Bag folder.
    storage : {'mcap', 'sqlite3'}
        ``storage_identifier``.
    files : sequence of FileInfo
        The storage files, in order.
    topics : sequence of TopicInfo
        Every topic, with its message count, QoS and type hash.
    compression_mode, compression_format : str
        ``''`` for none or MCAP chunk compression (the storage's own business,
        as rosbag2 records it); ``'message'``/``'zstd'`` for per-message.
    custom_data : mapping of str to str, optional
        Provenance, kept by rosbag2 tools.

    Returns
    -------
    pathlib.Path
        The metadata file.
    """
    start = min((f.start_ns for f in files if f.message_count), default=0)
    end = max((f.start_ns + f.duration_ns for f in files if f.message_count), default=0)
    info = {
        'version': VERSION,
        'storage_identifier': storage,
        'duration': {'nanoseconds': int(end - start)},
        'starting_time': {'nanoseconds_since_epoch': int(start)},
        'message_count': int(sum(f.message_count for f in files)),
        'topics_with_message_count': [
            {'topic_metadata': {'name': t.name, 'type': t.msgtype,
                                'serialization_format': t.serialization_format,
                                'offered_qos_profiles': list(t.qos),
                                'type_description_hash': t.type_hash},
             'message_count': int(t.message_count)} for t in topics],
        'compression_format': compression_format,
        'compression_mode': compression_mode,
        'relative_file_paths': [f.path for f in files],
        'files': [{'path': f.path, 'starting_time': {'nanoseconds_since_epoch': int(f.start_ns)},
                   'duration': {'nanoseconds': int(f.duration_ns)},
                   'message_count': int(f.message_count)} for f in files],
        'custom_data': {str(k): str(v) for k, v in (custom_data or {}).items()},
        'ros_distro': os.environ.get('ROS_DISTRO') or 'jazzy',
    }
    path = bag / 'metadata.yaml'
    tmp = path.with_suffix('.yaml.tmp')
    tmp.write_text(yaml.safe_dump({'rosbag2_bagfile_information': info}, sort_keys=False))
    tmp.replace(path)
    return path
