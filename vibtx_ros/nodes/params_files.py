# SPDX-License-Identifier: Apache-2.0
"""
Params files that do not reach the node: entries keyed for another name or namespace.

A ``seat_predictor:`` entry applies to ``/seat_predictor`` only; under a namespace its
parameters are silently ignored. The nodes say so in a WARN (``/**/<name>`` follows the
node into any namespace).
"""

from __future__ import annotations

import re

import yaml
from rclpy.node import Node

from vibtx_ros.nodes.rclpy_helpers import launch_args

__all__ = ['foreign_params_entries', 'warn_params_files']


def _key_pattern(key: str):
    """Compile a params-file node key (``/**/seat_predictor``, ``seat_predictor``)."""
    key = key if key.startswith('/') else '/' + key
    parts = []
    for token in key.strip('/').split('/'):
        if token == '**':
            parts.append('(?:/[^/]+)*')
        elif token == '*':
            parts.append('/[^/]+')
        else:
            parts.append('/' + re.escape(token))
    return re.compile(''.join(parts) or '/')


def _params_file_keys(path: str) -> list[str]:
    """Return the node keys of a params file (none when it does not read as a YAML mapping)."""
    try:
        with open(path, encoding='utf-8') as fh:
            doc = yaml.safe_load(fh)
    except (OSError, UnicodeDecodeError, yaml.YAMLError):
        return []            # rcl read it (or refused it) already
    return [str(k) for k in doc] if isinstance(doc, dict) else []


def foreign_params_entries(argv: list[str], fqn: str) -> list[tuple[str, str]]:
    """
    Find the params-file entries that do not apply to the node ``fqn``, when it matters.

    An entry matters when it is for a node of our name in another namespace
    (``seat_predictor:`` applies to ``/seat_predictor`` only, not to
    ``/veh4/seat_predictor``), or when no entry of the file applies to us at all
    (a misspelled node name): its parameters would be silently ignored.

    Parameters
    ----------
    argv : list of str
        The command line (``--ros-args ... --params-file FILE``).
    fqn : str
        The node's fully qualified name.

    Returns
    -------
    list of (str, str)
        ``(file, key)`` of each such entry.
    """
    files = [argv[i + 1] for i, a in enumerate(argv[:-1]) if a == '--params-file']
    name = fqn.rsplit('/', 1)[-1]
    out = []
    for f in files:
        keys = _params_file_keys(f)
        ours = [k for k in keys if _key_pattern(k).fullmatch(fqn)]
        for k in keys:
            if k in ours:
                continue
            if k.rstrip('/').rsplit('/', 1)[-1] == name or not ours:
                out.append((f, k))
    return out


def warn_params_files(node: Node) -> list[str]:
    """
    Log a WARN for every params-file entry that does not reach this node (and return them).

    See :func:`foreign_params_entries`; the fix is a key that follows the node into any
    namespace: ``/**/<node name>``.
    """
    fqn = node.get_fully_qualified_name()
    found = foreign_params_entries(launch_args(), fqn)
    name = fqn.rsplit('/', 1)[-1]
    for f, key in found:
        node.get_logger().warning(
            f'params file {f}: the entry {key!r} is not for this node ({fqn}): its '
            f'parameters are not applied here (key it /**/{name} to follow the node into '
            'any namespace)')
    return [k for _, k in found]
