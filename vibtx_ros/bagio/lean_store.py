# SPDX-License-Identifier: Apache-2.0
"""
A rosbags typestore that generates only the CDR deserializers a bag read needs.

:meth:`rosbags.typesys.store.Typestore.get_msgdef` generates thirteen functions per message
type (CDR size, serialize and deserialize in both byte orders, the ROS 1 codecs and
converters), each compiled from source: about 6 ms per type, 0.056 s for ``sensor_msgs/Imu``
and ``geometry_msgs/WrenchStamped`` with the five types they use, 40 % of a one-minute
bag's read. A read only deserializes (the first message of each type, against which the
fast path is checked, and the types decoded message by message), so :class:`LeanStore`
generates rosbags' own little-endian deserializer when a type is first used and the
big-endian one only when a big-endian message comes; the other slots raise. The
deserializer is rosbags' (the same generated code), so what it decodes is unchanged.

It is the store :func:`vibtx_ros.bagio.read.read_fields` builds for itself when the caller
passes none; a caller's typestore is used as it is.
"""

from __future__ import annotations

from importlib import import_module

from rosbags.interfaces import Msgdef
from rosbags.serde.cdr import generate_deserialize_cdr
from rosbags.typesys.base import TypesysError, normalize_fieldname
from rosbags.typesys.store import Typestore

__all__ = ['LeanStore', 'empty_store']


def _read_only(*_args, **_kwargs):
    raise TypesysError('this typestore (vibtx_ros.bagio.lean_store) only deserializes CDR')


class _Later:
    """A deserializer generated at its first call."""

    def __init__(self, entries, store: Typestore, endianness: str):
        self._make = (entries, store, endianness)
        self._fn = None

    def __call__(self, rawdata, pos, cls, typestore):
        if self._fn is None:
            self._fn = generate_deserialize_cdr(*self._make)
        return self._fn(rawdata, pos, cls, typestore)


class LeanStore(Typestore):
    """
    An empty typestore (as ``get_typestore(Stores.EMPTY)``) whose types only deserialize.

    Notes
    -----
    :attr:`fielddefs`, :attr:`types` and :meth:`deserialize_cdr` are rosbags' own,
    :meth:`register` skips the types present (after checking them); ``serialize_cdr`` and
    the ROS 1 functions raise ``TypesysError``.
    """

    def register(self, typs) -> None:
        """
        Register types, generating classes only for those not present yet.

        A bag's definitions each carry the types they use (``std_msgs/Header`` in every
        stamped type): rosbags' ``register`` generates a class for each again before it
        checks them against those present. Here a type already present is checked the same
        way (its fields, names compared in lower case) and not generated again.

        Raises
        ------
        rosbags.typesys.TypesysError
            A type already present with a different definition (as rosbags).
        """
        new = {}
        for name, typ in typs.items():
            have = self.fielddefs.get(name)
            if have is None:
                new[name] = typ
            elif ([(x[0].lower(), x[1]) for x in have[1]]
                  != [(x[0].lower(), x[1]) for x in typ[1]]):
                raise TypesysError(f'Type {name!r} is already present with different '
                                   'definition.')
        if new:
            super().register(new)

    def get_msgdef(self, typename: str) -> Msgdef[object]:
        """Return the message definition of ``typename`` with its deserializers only."""
        if typename not in self.cache:
            entries = [(normalize_fieldname(name), desc)
                       for name, desc in self.fielddefs[typename][1]]
            self.cache[typename] = Msgdef(
                typename, entries, self.types[typename], 0, _read_only, _read_only,
                _read_only, _Later(entries, self, 'le'), _Later(entries, self, 'be'), 0,
                _read_only, _read_only, _read_only, _read_only, _read_only, _read_only,
                _read_only)
        return self.cache[typename]


def empty_store() -> LeanStore:
    """Return a new :class:`LeanStore` without types (as ``get_typestore(Stores.EMPTY)``)."""
    return LeanStore(import_module('rosbags.typesys.stores.empty'))
