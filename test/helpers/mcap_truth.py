# SPDX-License-Identifier: Apache-2.0
"""The independent truth of an MCAP file's messages: Foxglove's own stream reader."""

from mcap.records import Message as McapMessage
from mcap.stream_reader import StreamReader

__all__ = ['foxglove_messages']


def foxglove_messages(path) -> list[tuple]:
    """Return ``(channel_id, sequence, log_time, publish_time, data)`` of every Message record."""
    with path.open('rb') as fh:
        return [(r.channel_id, r.sequence, r.log_time, r.publish_time, bytes(r.data))
                for r in StreamReader(fh, validate_crcs=True).records
                if isinstance(r, McapMessage)]
