"""Write a rosbag2 (Jazzy) MCAP bag without rosbag2: ``<bag>/<bag>_0.mcap`` and ``<bag>/metadata.yaml``.

The layout is the one rosbag2's MCAP storage plugin writes, so ``ros2 bag info/play``, Foxglove and
rosbags read the result:

- MCAP header profile ``ros2``; uncompressed chunks of ``chunk_size`` bytes (rosbag2's default 768 KiB).
- One schema per message type: name ``pkg/msg/Type``, encoding ``ros2msg``, data the full definition text
  (see ``msg_definitions.full_message_definition``).
- One channel per topic: message encoding ``cdr``, metadata ``offered_qos_profiles`` (a YAML list of QoS
  dicts, policy names as strings) and ``topic_type_hash`` (``RIHS01_...`` or ``""``).
- Messages: the CDR bytes as received, ``log_time`` = receive time [ns], ``publish_time`` = source time [ns],
  ``sequence`` 0.
- On close: a metadata record ``rosbag2`` whose ``serialized_metadata`` is the metadata.yaml body, the
  MCAP summary, then ``metadata.yaml`` (version 9) beside the ``.mcap`` file.

Crash behaviour: every finished chunk is handed to the OS at once (no user-space buffer), so a process
killed with SIGKILL loses at most the unfinished chunk, i.e. the messages of the last ``chunk_size``
bytes; ``bag_reader.read_bag_unfinished`` reads the rest. A machine crash can lose more (no fsync).

This module does not import rclpy.
"""

from __future__ import annotations

import io
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any, cast

import yaml
from mcap.writer import CompressionType, Writer

__all__ = [
    "DEFAULT_CHUNK_SIZE",
    "INFINITE_DURATION_NS",
    "BagOutputError",
    "Rosbag2McapWriter",
    "qos_profile_dict",
    "offered_qos_profiles_yaml",
    "bag_metadata",
    "bag_metadata_yaml",
]

DEFAULT_CHUNK_SIZE = 768 * 1024
"""rosbag2's default MCAP chunk size [bytes]."""

INFINITE_DURATION_NS = 9223372036854775807
"""RMW_DURATION_INFINITE in ns; written as {sec: 9223372036, nsec: 854775807}."""

METADATA_VERSION = 9
_LIBRARY = "flexjoint_bag rosbag2-mcap writer"


class BagOutputError(OSError):
    """The bag cannot be written at ``path``; ``reason`` says why."""

    def __init__(self, path: os.PathLike | str, reason: str):
        self.path = str(path)
        self.reason = reason
        super().__init__(f"cannot write a bag at {self.path}: {reason}")


class _WriteThrough:
    """Binary sink handing every write to the OS at once (``mcap.Writer`` would wrap a raw file in a buffer).

    The MCAP writer already assembles each chunk in memory, so this costs a few system calls per chunk
    and makes every finished chunk survive a SIGKILL of the process.
    """

    def __init__(self, raw: io.FileIO):
        self._raw = raw
        self._position = 0

    def write(self, data: bytes | bytearray | memoryview) -> int:
        view = memoryview(data).cast("B")
        done = 0
        while done < len(view):
            done += self._raw.write(view[done:])
        self._position += done
        return done

    def tell(self) -> int:
        return self._position

    def flush(self) -> None:
        pass

    def close(self) -> None:
        self._raw.close()


def _duration_dict(ns: int) -> dict[str, int]:
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def qos_profile_dict(
    *,
    history: str = "unknown",
    depth: int = 0,
    reliability: str = "reliable",
    durability: str = "volatile",
    deadline_ns: int = INFINITE_DURATION_NS,
    lifespan_ns: int = INFINITE_DURATION_NS,
    liveliness: str = "automatic",
    liveliness_lease_duration_ns: int = INFINITE_DURATION_NS,
    avoid_ros_namespace_conventions: bool = False,
) -> dict[str, Any]:
    """One offered QoS profile as rosbag2 (metadata version 9) stores it.

    Policy names are rmw's strings (``keep_last``, ``keep_all``, ``reliable``, ``best_effort``,
    ``volatile``, ``transient_local``, ``automatic``, ``manual_by_topic``, ``system_default``,
    ``best_available``, ``unknown``); durations are in ns. A publisher's offered history is ``unknown``
    with depth 0: DDS does not announce it.
    """
    return {
        "history": history,
        "depth": int(depth),
        "reliability": reliability,
        "durability": durability,
        "deadline": _duration_dict(deadline_ns),
        "lifespan": _duration_dict(lifespan_ns),
        "liveliness": liveliness,
        "liveliness_lease_duration": _duration_dict(liveliness_lease_duration_ns),
        "avoid_ros_namespace_conventions": bool(avoid_ros_namespace_conventions),
    }


def offered_qos_profiles_yaml(profiles: Sequence[Mapping[str, Any]]) -> str:
    """The channel metadata string ``offered_qos_profiles``: a YAML block list (``[]`` when empty)."""
    if not profiles:
        return "[]"
    return yaml.safe_dump([dict(p) for p in profiles], sort_keys=False, default_flow_style=False)


def _parse_qos_yaml(topic: str, text: str) -> list[dict[str, Any]]:
    try:
        value = yaml.safe_load(text) if text.strip() else []
    except yaml.YAMLError as err:
        raise ValueError(f"offered_qos_profiles of {topic} is not YAML: {err}") from None
    if not isinstance(value, list) or not all(isinstance(p, dict) for p in value):
        raise ValueError(f"offered_qos_profiles of {topic} must be a YAML list of dicts, got {text!r}")
    return value


@dataclass
class _Topic:
    name: str
    type_name: str
    channel_id: int
    qos_profiles: list[dict[str, Any]]
    type_hash: str
    message_count: int = 0


def _flow(value: Any) -> str:
    """``value`` as one line of flow-style YAML."""
    text = yaml.safe_dump(value, default_flow_style=True, width=float("inf"), sort_keys=False)
    if text.endswith("\n...\n"):
        text = text[: -len("\n...\n")]
    return text.strip()


def bag_metadata(
    *,
    file_name: str,
    topics: Sequence[Mapping[str, Any]],
    starting_time_ns: int,
    duration_ns: int,
    custom_data: Mapping[str, str] | None = None,
) -> dict[str, Any]:
    """The metadata.yaml content (version 9) as a dict.

    ``topics``: dicts with ``name``, ``type``, ``offered_qos_profiles`` (list), ``type_description_hash``
    and ``message_count``. ``custom_data``: rosbag2's free string map (None: ``~``).
    """
    message_count = sum(int(t["message_count"]) for t in topics)
    return {
        "rosbag2_bagfile_information": {
            "version": METADATA_VERSION,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": int(duration_ns)},
            "starting_time": {"nanoseconds_since_epoch": int(starting_time_ns)},
            "message_count": message_count,
            "topics_with_message_count": [
                {
                    "topic_metadata": {
                        "name": t["name"],
                        "type": t["type"],
                        "serialization_format": "cdr",
                        "offered_qos_profiles": list(t["offered_qos_profiles"]),
                        "type_description_hash": t["type_description_hash"],
                    },
                    "message_count": int(t["message_count"]),
                }
                for t in topics
            ],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [file_name],
            "files": [
                {
                    "path": file_name,
                    "starting_time": {"nanoseconds_since_epoch": int(starting_time_ns)},
                    "duration": {"nanoseconds": int(duration_ns)},
                    "message_count": message_count,
                }
            ],
            "custom_data": None if not custom_data else {str(k): str(v) for k, v in custom_data.items()},
            "ros_distro": "jazzy",
        }
    }


def bag_metadata_yaml(metadata: Mapping[str, Any]) -> str:
    """metadata.yaml text in rosbag2's layout (flow style for the small maps)."""
    info = metadata["rosbag2_bagfile_information"]
    lines = [
        "rosbag2_bagfile_information:",
        f"  version: {info['version']}",
        f"  storage_identifier: {_flow(info['storage_identifier'])}",
        f"  duration: {_flow(info['duration'])}",
        f"  starting_time: {_flow(info['starting_time'])}",
        f"  message_count: {info['message_count']}",
    ]
    if info["topics_with_message_count"]:
        lines.append("  topics_with_message_count:")
        for entry in info["topics_with_message_count"]:
            meta = entry["topic_metadata"]
            lines += [
                "    - topic_metadata:",
                f"        name: {_flow(meta['name'])}",
                f"        type: {_flow(meta['type'])}",
                f"        serialization_format: {_flow(meta['serialization_format'])}",
                f"        offered_qos_profiles: {_flow(meta['offered_qos_profiles'])}",
                f"        type_description_hash: {_flow(meta['type_description_hash'])}",
                f"      message_count: {entry['message_count']}",
            ]
    else:
        lines.append("  topics_with_message_count: []")
    lines += [
        f"  compression_format: {_flow(info['compression_format'])}",
        f"  compression_mode: {_flow(info['compression_mode'])}",
        f"  relative_file_paths: {_flow(info['relative_file_paths'])}",
        "  files:",
    ]
    lines += [f"    - {_flow(f)}" for f in info["files"]]
    lines += [
        f"  custom_data: {'~' if info['custom_data'] is None else _flow(info['custom_data'])}",
        f"  ros_distro: {_flow(info['ros_distro'])}",
    ]
    return "\n".join(lines) + "\n"


class Rosbag2McapWriter:
    """Writes one rosbag2 MCAP bag folder ``bag_dir`` (see the module docstring for the layout).

    Raises BagOutputError at construction if ``bag_dir`` cannot be created or written, is a file, or
    already holds a bag (a ``metadata.yaml`` or an ``.mcap`` file). Not thread-safe.

    Args:
        bag_dir: bag folder; created with its parents. Its name is the bag name.
        chunk_size: uncompressed MCAP chunk size [bytes], > 0. Bounds what a crash of the process loses.
    """

    def __init__(self, bag_dir: os.PathLike | str, *, chunk_size: int = DEFAULT_CHUNK_SIZE):
        if isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size <= 0:
            raise ValueError(f"chunk_size must be a positive int [bytes], got {chunk_size!r}")
        self.bag_dir = Path(bag_dir)
        self.bag_name = self.bag_dir.resolve().name
        if not self.bag_name:
            raise BagOutputError(bag_dir, "the bag folder needs a name")
        self.mcap_path = self.bag_dir / f"{self.bag_name}_0.mcap"
        self.metadata_path = self.bag_dir / "metadata.yaml"
        self.chunk_size = chunk_size
        self._topics: dict[str, _Topic] = {}
        self._schema_ids: dict[str, tuple[int, str]] = {}
        self._start_ns: int | None = None
        self._end_ns = 0
        self._closed = False
        self.custom_data: dict[str, str] = {}  # metadata.yaml custom_data, e.g. the run's parameters

        if self.bag_dir.exists() and not self.bag_dir.is_dir():
            raise BagOutputError(bag_dir, "it exists and is not a directory")
        if self.bag_dir.is_dir():
            try:
                existing = [p.name for p in self.bag_dir.iterdir()
                            if p.name == "metadata.yaml" or p.suffix == ".mcap"]
            except OSError as err:
                raise BagOutputError(bag_dir, err.strerror or str(err)) from None
            if existing:
                raise BagOutputError(bag_dir, f"it already holds a bag ({', '.join(sorted(existing))})")
        try:
            self.bag_dir.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise BagOutputError(bag_dir, f"cannot create the directory ({err.strerror or err})") from None
        try:
            raw = open(self.mcap_path, "xb", buffering=0)  # noqa: SIM115 - closed in close()
        except OSError as err:
            reason = f"cannot create {self.mcap_path.name} ({err.strerror or err})"
            raise BagOutputError(bag_dir, reason) from None
        self._sink = _WriteThrough(raw)
        sink = cast(IO[bytes], self._sink)  # a binary sink with write/tell/flush, as Writer needs
        self._writer = Writer(sink, chunk_size=chunk_size, compression=CompressionType.NONE)
        self._writer.start(profile="ros2", library=_LIBRARY)

    # -- topics ----------------------------------------------------------------------------------------
    def add_topic(
        self,
        name: str,
        type_name: str,
        msg_definition_text: str,
        qos_profiles_yaml: str = "",
        type_hash: str = "",
    ) -> None:
        """Register a topic: its schema (once per type) and its channel, written at once.

        Args:
            name: fully qualified topic name, e.g. ``/flexjoint/state``.
            type_name: ``pkg/msg/Type``.
            msg_definition_text: the full ``ros2msg`` text of the type (``full_message_definition``).
            qos_profiles_yaml: the publishers' offered QoS as a YAML list (``offered_qos_profiles_yaml``);
                ``""`` when unknown (stored as ``[]``).
            type_hash: ``RIHS01_<64 hex>`` of the type, or ``""`` when unknown.
        """
        self._check_open()
        if name in self._topics:
            raise ValueError(f"topic {name} was already added")
        if type_name.count("/") != 2:
            raise ValueError(f"type_name must be 'pkg/msg/Type', got {type_name!r}")
        if type_hash and not type_hash.startswith("RIHS01_"):
            raise ValueError(f"type_hash of {name} must be 'RIHS01_<hex>' or '', got {type_hash!r}")
        qos_profiles = _parse_qos_yaml(name, qos_profiles_yaml)
        channel_qos = qos_profiles_yaml if qos_profiles_yaml.strip() else "[]"

        known = self._schema_ids.get(type_name)
        if known is None:
            schema_id = self._writer.register_schema(
                name=type_name, encoding="ros2msg", data=msg_definition_text.encode("utf-8")
            )
            self._schema_ids[type_name] = (schema_id, msg_definition_text)
        else:
            schema_id, text = known
            if text != msg_definition_text:
                raise ValueError(f"topic {name}: a different definition of {type_name} was already written")
        channel_id = self._writer.register_channel(
            topic=name,
            message_encoding="cdr",
            schema_id=schema_id,
            metadata={"offered_qos_profiles": channel_qos, "topic_type_hash": type_hash},
        )
        self._topics[name] = _Topic(name, type_name, channel_id, qos_profiles, type_hash)

    def has_topic(self, name: str) -> bool:
        return name in self._topics

    # -- messages --------------------------------------------------------------------------------------
    def write(self, topic: str, cdr_bytes: bytes, log_time_ns: int, publish_time_ns: int) -> None:
        """Append one message: its CDR bytes, receive time and source time [ns since the epoch]."""
        self._check_open()
        entry = self._topics.get(topic)
        if entry is None:
            raise KeyError(f"topic {topic} was not added (add_topic) before write")
        self._writer.add_message(
            channel_id=entry.channel_id,
            log_time=log_time_ns,
            data=cdr_bytes,
            publish_time=publish_time_ns,
            sequence=0,
        )
        entry.message_count += 1
        if self._start_ns is None or log_time_ns < self._start_ns:
            self._start_ns = log_time_ns
        if log_time_ns > self._end_ns:
            self._end_ns = log_time_ns

    @property
    def message_counts(self) -> dict[str, int]:
        """Messages written per topic (0 for a topic added without messages)."""
        return {name: t.message_count for name, t in self._topics.items()}

    @property
    def closed(self) -> bool:
        return self._closed

    # -- closing ---------------------------------------------------------------------------------------
    def metadata(self) -> dict[str, Any]:
        """The metadata.yaml content of what has been written so far."""
        start = self._start_ns or 0
        duration = self._end_ns - start if self._start_ns is not None else 0
        return bag_metadata(
            file_name=self.mcap_path.name,
            topics=[
                {
                    "name": t.name,
                    "type": t.type_name,
                    "offered_qos_profiles": t.qos_profiles,
                    "type_description_hash": t.type_hash,
                    "message_count": t.message_count,
                }
                for t in self._topics.values()
            ],
            custom_data=self.custom_data,
            starting_time_ns=start,
            duration_ns=duration,
        )

    def close(self) -> None:
        """Finish the MCAP file (metadata record, summary) and write metadata.yaml. Idempotent."""
        if self._closed:
            return
        self._closed = True
        try:
            body = bag_metadata_yaml(self.metadata())
            self._writer.add_metadata("rosbag2", {"serialized_metadata": body})
            self._writer.finish()
        finally:
            self._sink.close()
        tmp = self.metadata_path.with_name(self.metadata_path.name + ".tmp")
        tmp.write_text(body, encoding="utf-8")
        os.replace(tmp, self.metadata_path)

    def abort(self) -> None:
        """Close the file without finishing it, e.g. after a failed write (a full disk): the bag stays as a
        crash leaves it (no summary, no metadata.yaml), readable with ``bag_reader.read_bag_unfinished`` up to
        its last complete chunk. Idempotent; a no-op after ``close``."""
        if self._closed:
            return
        self._closed = True
        try:
            self._sink.close()
        except OSError:
            pass

    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError(f"the bag {self.bag_dir} is closed")

    def __enter__(self) -> Rosbag2McapWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
