"""Read rosbag2 MCAP bags without ROS: messages are decoded from the ``ros2msg`` schemas in the file.

``read_bag`` needs a finished file (with its summary); ``read_bag_unfinished`` reads a file cut short by
a crash, returning the messages of every complete chunk (the unfinished chunk is lost).

No rclpy import at module level: decoded messages are ``mcap_ros2`` dynamic objects with the fields of
the message type (``msg.header.stamp.sec``, ``msg.theta``, ...); arrays decode to lists.
"""

from __future__ import annotations

import os
import struct
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from mcap.exceptions import McapError
from mcap.reader import NonSeekingReader, make_reader
from mcap_ros2.decoder import DecoderFactory

__all__ = ["bag_files", "read_bag", "topic_counts", "read_bag_unfinished", "iter_raw_messages"]

BagMessages = dict[str, list[tuple[int, Any]]]

# What the stream reader raises where a file cut short ends: EndOfFile (a McapError) at a record
# boundary, struct.error inside a record header, CRCValidationError (a ValueError) for a chunk whose data
# is incomplete. CRCs are validated so that a truncated chunk yields no half message.
_TRUNCATED = (McapError, ValueError, struct.error)


def bag_files(bag_dir: os.PathLike | str) -> list[Path]:
    """The ``.mcap`` files of a bag folder, in split order (``<bag>_0.mcap``, ``<bag>_1.mcap``, ...).

    A path to a single ``.mcap`` file is accepted too.
    """
    path = Path(bag_dir)
    if path.is_file():
        return [path]
    files = list(path.glob("*.mcap"))
    if not files:
        raise FileNotFoundError(f"no .mcap file in {path}")

    def split_index(p: Path) -> tuple[int, str]:
        tail = p.stem.rsplit("_", 1)[-1]
        return (int(tail) if tail.isdigit() else 0, p.name)

    return sorted(files, key=split_index)


def read_bag(bag_dir: os.PathLike | str) -> BagMessages:
    """All messages of a finished bag: ``{topic: [(log_time_ns, decoded_msg), ...]}`` in log-time order.

    Every topic of the bag is a key, also one without messages.
    """
    out: BagMessages = {}
    for path in bag_files(bag_dir):
        with open(path, "rb") as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            summary = reader.get_summary()
            if summary is not None:
                for channel in summary.channels.values():
                    out.setdefault(channel.topic, [])
            for _schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True):
                out.setdefault(channel.topic, []).append((message.log_time, decoded))
    return out


def topic_counts(bag_dir: os.PathLike | str) -> dict[str, int]:
    """Messages per topic from the MCAP summary statistics of a finished bag (no message is decoded)."""
    counts: dict[str, int] = {}
    for path in bag_files(bag_dir):
        with open(path, "rb") as stream:
            summary = make_reader(stream).get_summary()
            if summary is None or summary.statistics is None:
                raise McapError(f"{path} has no summary statistics (unfinished? use read_bag_unfinished)")
            per_channel = summary.statistics.channel_message_counts
            for channel_id, channel in summary.channels.items():
                counts[channel.topic] = counts.get(channel.topic, 0) + per_channel.get(channel_id, 0)
    return counts


def iter_raw_messages(path: os.PathLike | str) -> Iterator[tuple[str, int, int, bytes]]:
    """``(topic, log_time_ns, publish_time_ns, cdr_bytes)`` of one file in file order, finished or not.

    Stops quietly at the first incomplete record of a file cut short.
    """
    with open(path, "rb") as stream:
        reader = NonSeekingReader(stream, validate_crcs=True)
        try:
            for _schema, channel, message in reader.iter_messages(log_time_order=False):
                yield channel.topic, message.log_time, message.publish_time, message.data
        except _TRUNCATED:
            return


def read_bag_unfinished(bag_dir: os.PathLike | str) -> BagMessages:
    """Messages of a bag whose writer died (no summary, maybe a truncated last chunk), in file order.

    Returns the messages of every complete chunk; those of the chunk being filled at the crash are lost,
    so at most ``chunk_size`` bytes of messages per topic set. Works on finished bags too.
    """
    out: BagMessages = {}
    for path in bag_files(bag_dir):
        with open(path, "rb") as stream:
            reader = NonSeekingReader(stream, validate_crcs=True, decoder_factories=[DecoderFactory()])
            try:
                for _schema, channel, message, decoded in reader.iter_decoded_messages(
                    log_time_order=False
                ):
                    out.setdefault(channel.topic, []).append((message.log_time, decoded))
            except _TRUNCATED:
                pass  # the file ends inside a record: everything before it has been returned
    return out
