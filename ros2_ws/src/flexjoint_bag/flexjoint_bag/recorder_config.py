"""The recorder's configuration: its parameters, the topic list, the files it announces itself with, and the
checks a start makes (free space, importable message types). ROS types only (no node).
"""

from __future__ import annotations

import importlib
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rcl_interfaces.msg import IntegerRange, ParameterDescriptor, ParameterType
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile

from flexjoint_bag.bag_writer import qos_profile_dict

__all__ = [
    "DEFAULT_CHUNK_SIZE_BYTES",
    "MIN_FREE_CHUNKS",
    "RecorderConfigError",
    "TopicSpec",
    "check_free_space",
    "custom_data",
    "import_message",
    "matched_file_path",
    "parameter_schema",
    "parse_topic_specs",
    "qos_to_rosbag2",
    "ready_file_path",
]

DEFAULT_CHUNK_SIZE_BYTES = 768 * 1024
MIN_FREE_CHUNKS = 2  # refuse to start with less free space than this many chunks


class RecorderConfigError(ValueError):
    """Parameter ``parameter`` has the rejected ``value``; ``reason`` says why."""

    def __init__(self, parameter: str, value: Any, reason: str):
        self.parameter = parameter
        self.value = value
        self.reason = reason
        shown = "" if value is None else f" {value!r}"
        super().__init__(f"{parameter}{shown} rejected: {reason}")


@dataclass(frozen=True)
class TopicSpec:
    name: str          # fully qualified topic name
    type_name: str     # pkg/msg/Type
    transient_local: bool = False


def parse_topic_specs(topics: Sequence[str], transient_local_topics: Sequence[str] = ()) -> list[TopicSpec]:
    """``["/a:pkg/msg/T", ...]`` -> TopicSpecs; raises RecorderConfigError on a malformed entry."""
    specs: list[TopicSpec] = []
    names: set[str] = set()
    latched = set(transient_local_topics)
    for item in topics:
        name, sep, type_name = (part.strip() for part in item.partition(":"))
        if not sep or not name or not type_name:
            raise RecorderConfigError("topics", item, "each entry must be 'name:pkg/msg/Type'")
        if not name.startswith("/"):
            raise RecorderConfigError("topics", item, "topic names must be fully qualified (start with '/')")
        if type_name.count("/") != 2 or type_name.split("/")[1] != "msg":
            raise RecorderConfigError("topics", item, "the type must be 'pkg/msg/Type'")
        if name in names:
            raise RecorderConfigError("topics", item, f"{name} is listed twice")
        names.add(name)
        specs.append(TopicSpec(name, type_name, name in latched))
    if not specs:
        raise RecorderConfigError("topics", list(topics), "no topic to record")
    unknown = sorted(latched - names)
    if unknown:
        raise RecorderConfigError("transient_local_topics", unknown, "not listed in 'topics'")
    return specs


def qos_to_rosbag2(qos: QoSProfile) -> dict[str, Any]:
    """An rclpy QoSProfile (e.g. a publisher's offered QoS from the graph) as rosbag2 stores it."""
    return qos_profile_dict(
        history=qos.history.name.lower(),
        depth=qos.depth,
        reliability=qos.reliability.name.lower(),
        durability=qos.durability.name.lower(),
        deadline_ns=qos.deadline.nanoseconds,
        lifespan_ns=qos.lifespan.nanoseconds,
        liveliness=qos.liveliness.name.lower(),
        liveliness_lease_duration_ns=qos.liveliness_lease_duration.nanoseconds,
        avoid_ros_namespace_conventions=qos.avoid_ros_namespace_conventions,
    )


def ready_file_path(output_dir: os.PathLike | str) -> Path:
    """``<output_dir>/../<bag name>.ready``, written once the recorder's subscriptions exist."""
    bag = Path(output_dir).resolve()
    return bag.parent / f"{bag.name}.ready"


def matched_file_path(output_dir: os.PathLike | str) -> Path:
    """``<output_dir>/../<bag name>.matched``: ``<topic> <matched publishers>`` per line, kept current."""
    bag = Path(output_dir).resolve()
    return bag.parent / f"{bag.name}.matched"


def custom_data(params_file: str, scenario: str) -> dict[str, str]:
    """metadata.yaml custom_data of a run; RecorderConfigError if the parameter file cannot be read."""
    data: dict[str, str] = {}
    if params_file:
        try:
            data["parameters"] = Path(params_file).read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as err:
            raise RecorderConfigError("params_file", params_file, f"cannot read it ({err})") from None
        data["params_file"] = str(Path(params_file).resolve())
    if scenario:
        data["scenario"] = scenario
    return data


def parameter_schema() -> list[tuple[str, Any, ParameterDescriptor]]:
    """(name, default or type, descriptor) of every parameter; all read-only."""
    def descriptor(text: str, type_: int, **extra: Any) -> ParameterDescriptor:
        return ParameterDescriptor(description=text, type=type_, read_only=True, **extra)

    return [
        ("output_dir", "", descriptor(
            "Bag folder to create; refused if it exists and is not empty.",
            ParameterType.PARAMETER_STRING)),
        # string arrays are declared by type: a [] default would make rclpy type them BYTE_ARRAY
        ("topics", Parameter.Type.STRING_ARRAY, descriptor(
            "Topics to record, each 'name:pkg/msg/Type', e.g. "
            "'/flexjoint/state:flexjoint_msgs/msg/FlexJointState'.",
            ParameterType.PARAMETER_STRING_ARRAY)),
        ("chunk_size_bytes", DEFAULT_CHUNK_SIZE_BYTES, descriptor(
            "MCAP chunk size [bytes]; a crash of the recorder loses at most the unfinished chunk.",
            ParameterType.PARAMETER_INTEGER,
            integer_range=[IntegerRange(from_value=1024, to_value=1 << 30, step=1)])),
        ("transient_local_topics", Parameter.Type.STRING_ARRAY, descriptor(
            "Topics of 'topics' subscribed with TRANSIENT_LOCAL durability (latched publishers).",
            ParameterType.PARAMETER_STRING_ARRAY)),
        ("params_file", "", descriptor(
            "ROS 2 parameter file of the run: its path and text go into metadata.yaml custom_data "
            "(params_file, parameters); empty: none.", ParameterType.PARAMETER_STRING)),
        ("scenario", "", descriptor(
            "Name of the run's scenario, stored as custom_data scenario; empty: none.",
            ParameterType.PARAMETER_STRING)),
    ]


def check_free_space(output_dir: Path, chunk_size: int) -> None:
    """Refuse a file system (of output_dir or its nearest existing parent) with less than MIN_FREE_CHUNKS
    chunks of free space: the recording would fail at its first chunk."""
    probe = output_dir
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    try:
        stat = os.statvfs(probe)
    except OSError:
        return  # the writer reports what is wrong with the path
    free = stat.f_bavail * stat.f_frsize
    if free < MIN_FREE_CHUNKS * chunk_size:
        raise RecorderConfigError(
            "output_dir", str(output_dir),
            f"only {free} bytes free on its file system; need at least {MIN_FREE_CHUNKS} chunks "
            f"({MIN_FREE_CHUNKS * chunk_size} bytes, chunk_size_bytes {chunk_size})",
        )


def import_message(spec: TopicSpec) -> type:
    package, _, name = spec.type_name.split("/")
    try:
        return getattr(importlib.import_module(f"{package}.msg"), name)
    except (ImportError, AttributeError) as err:
        raise RecorderConfigError("topics", f"{spec.name}:{spec.type_name}",
                                  f"cannot import the message type ({err})") from None
