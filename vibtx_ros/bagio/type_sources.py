# SPDX-License-Identifier: Apache-2.0
"""
Where a read's message definitions come from: the caller's typestore, the bag, Jazzy.

:class:`_Types` registers each connection's type as it comes: from a caller's typestore
first, else from the definition the bag stores; without a caller's store, from Jazzy's
for a type the bag does not define (:func:`_jazzy`, built once per process and only
then).
"""

from __future__ import annotations

import functools

from rosbags.typesys import Stores, get_typestore

from vibtx_ros.bagio.lean_store import empty_store
from vibtx_ros.bagio.msgdef import add_definition
from vibtx_ros.bagio.storage import Connection

__all__: list[str] = []  # _Types is read_fields' (bagio.read)


class _Types:
    """
    The message definitions to decode with, registered per connection as they come.

    Without a caller's typestore, each type is taken from the bag's own definition (the one
    its bytes were written with; a rosbag2 >= Iron or Foxglove MCAP carries it) and from
    Jazzy's only for a type the bag does not define or whose schema does not parse, so that
    a read does not import every ROS 2 distribution's message classes (about 0.35 s per
    process, most of a one-minute bag's read). A caller's typestore wins; it is copied (once)
    when the bag brings types it lacks.
    """

    def __init__(self, typestore):
        self.given = typestore
        self.store = typestore if typestore is not None else empty_store()
        self.copied = typestore is None   # our own store: register into it

    def usable(self, conn: Connection) -> str:
        """Return ``''`` if ``conn``'s type can be decoded (registering it), else why not."""
        if not conn.msgtype:
            return 'the channel has no schema and metadata.yaml names no type'
        if conn.msgtype in self.store.fielddefs:
            return ''
        why = f'{conn.msgtype} is not in the typestore and the bag holds no definition'
        if conn.definition:
            if not self.copied:
                store = empty_store()
                store.register(self.store.fielddefs)
                self.store, self.copied = store, True
            why = add_definition(self.store, conn.msgtype, conn.encoding, conn.definition)
            if not why and conn.msgtype not in self.store.fielddefs:
                why = f'its definition does not define {conn.msgtype}'
            if not why:
                return ''
            why = f'cannot parse its schema ({why})'
        if self.given is None and conn.msgtype in _jazzy().fielddefs:
            jazzy = _jazzy().fielddefs
            self.store.register({k: v for k, v in jazzy.items() if k not in self.store.fielddefs})
            return ''
        return why


@functools.cache
def _jazzy():
    """Jazzy's typestore, built once per process and only when a bag lacks a definition."""
    return get_typestore(Stores.ROS2_JAZZY)
