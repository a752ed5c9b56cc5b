"""Full ``ros2msg`` schema text of a message type, read from the ament index (no ROS import).

This reproduces rosbag2's ``LocalMessageDefinitionSource::get_full_text`` for ``.msg`` definitions:
the root type's ``.msg`` file as it is (comments kept), then for each nested type, depth-first, each
once over the whole text, the dependencies of every type taken in sorted order::

    <text of pkg/msg/Root>
    \\n================================================================================\\n
    MSG: pkg/Nested\\n
    <text of pkg/msg/Nested>
    ...

A field's type is nested unless it is a builtin (``float64``, ``string``, ``string<=N``, ...). ``pkg/Type``
names a type of another package, a bare ``Type`` one of the same package, and any of them may carry an
array suffix (``[]``, ``[N]``, ``[<=N]``). The ``.msg`` files shipped with Jazzy all spell the header
``std_msgs/Header``; for older files, a bare ``Header`` that the package does not define is read as
``std_msgs/Header`` (rosbag2 itself would give up on those and fall back to ``.idl``).

Files are found like ``ament_index_python.get_package_share_directory``: the first prefix of
``AMENT_PREFIX_PATH`` holding ``share/ament_index/resource_index/packages/<pkg>``, then
``<prefix>/share/<pkg>/msg/<Type>.msg``.
"""

from __future__ import annotations

import os
import re
from collections.abc import Sequence
from pathlib import Path

__all__ = [
    "DEFINITION_SEPARATOR",
    "BUILTIN_TYPES",
    "MessageDefinitionNotFound",
    "InvalidTypeName",
    "ament_prefixes",
    "find_msg_file",
    "field_dependencies",
    "full_message_definition",
]

DEFINITION_SEPARATOR = "=" * 80
"""The line between two definitions in a ``ros2msg`` schema."""

BUILTIN_TYPES = frozenset(
    {
        "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
        "int32", "uint32", "int64", "uint64", "string", "wstring",
    }
)
"""Field types that are not nested messages (``string<=N`` / ``wstring<=N`` are bounded builtins)."""

_NAME = r"[A-Za-z][A-Za-z0-9_]*"
_ROOT_TYPE_RE = re.compile(rf"^({_NAME})/(?:({_NAME})/)?({_NAME})$")
# first token of a field or constant line: a type, possibly bounded (<=N) and/or with an array suffix
_FIELD_TYPE_RE = re.compile(r"^\s*([A-Za-z0-9_/]+)(<=\d+)?(\[[^\]]*\])?\s+\S")
_MAX_DEPTH = 50


class MessageDefinitionNotFound(LookupError):
    """No ``.msg`` file for ``type_name`` in any of the searched ``prefixes``."""

    def __init__(self, type_name: str, prefixes: Sequence[str], required_by: str | None = None):
        self.type_name = type_name
        self.prefixes = tuple(prefixes)
        self.required_by = required_by
        where = f" (a field type of {required_by})" if required_by else ""
        super().__init__(
            f"no .msg definition of {type_name}{where} in AMENT_PREFIX_PATH {list(self.prefixes)}"
        )


class InvalidTypeName(ValueError):
    """``type_name`` is not ``pkg/msg/Type`` (or ``pkg/Type``)."""

    def __init__(self, type_name: str):
        self.type_name = type_name
        super().__init__(f"invalid message type name {type_name!r}: expected 'pkg/msg/Type'")


def ament_prefixes(ament_prefix_path: str | None = None) -> list[str]:
    """The prefixes of ``AMENT_PREFIX_PATH`` (or of the given string), in search order."""
    value = os.environ.get("AMENT_PREFIX_PATH", "") if ament_prefix_path is None else ament_prefix_path
    return [p for p in value.split(os.pathsep) if p]


def _split_type(type_name: str) -> tuple[str, str, str]:
    """``pkg/msg/Type`` or ``pkg/Type`` -> (pkg, interface namespace, Type)."""
    match = _ROOT_TYPE_RE.match(type_name)
    if match is None:
        raise InvalidTypeName(type_name)
    package, namespace, name = match.groups()
    return package, namespace or "msg", name


def find_msg_file(type_name: str, prefixes: Sequence[str] | None = None) -> Path:
    """Path of the ``.msg`` file of ``type_name`` (``pkg/msg/Type`` or ``pkg/Type``).

    Raises MessageDefinitionNotFound if the package is not in the ament index or has no such file.
    """
    prefixes = ament_prefixes() if prefixes is None else list(prefixes)
    package, namespace, name = _split_type(type_name)
    for prefix in prefixes:
        if (Path(prefix) / "share" / "ament_index" / "resource_index" / "packages" / package).is_file():
            path = Path(prefix) / "share" / package / namespace / f"{name}.msg"
            if path.is_file():
                return path
            break  # the index names one share directory per package, as ament_index does
    raise MessageDefinitionNotFound(type_name, prefixes)


def field_dependencies(msg_text: str, package: str) -> list[str]:
    """Nested types (``pkg/Type``) used by the fields of a ``.msg`` text, sorted, each once.

    ``package`` is the package of the text, for bare type names.
    """
    deps: set[str] = set()
    for line in msg_text.splitlines():
        match = _FIELD_TYPE_RE.match(line)
        if match is None:
            continue
        base, bound, _array = match.groups()
        if base in BUILTIN_TYPES or bound is not None:
            continue
        deps.add(base if "/" in base else f"{package}/{base}")
    return sorted(deps)


def _resolve(dep: str, prefixes: Sequence[str], required_by: str) -> tuple[str, Path]:
    """Find a nested type's file; a bare ``Header`` of an old file falls back to std_msgs/Header."""
    try:
        return dep, find_msg_file(dep, prefixes)
    except MessageDefinitionNotFound:
        if dep.endswith("/Header") and dep != "std_msgs/Header":
            try:
                return "std_msgs/Header", find_msg_file("std_msgs/Header", prefixes)
            except MessageDefinitionNotFound:
                pass
        raise MessageDefinitionNotFound(dep, prefixes, required_by) from None


def full_message_definition(type_name: str, prefixes: Sequence[str] | None = None) -> str:
    """The ``ros2msg`` schema text of ``type_name`` (``pkg/msg/Type``) with all nested definitions.

    Byte for byte what rosbag2 (Jazzy) stores as the MCAP schema data of that type.
    Raises InvalidTypeName, or MessageDefinitionNotFound naming the missing type.
    """
    prefixes = ament_prefixes() if prefixes is None else list(prefixes)
    seen: set[str] = set()

    def append(name: str, path: Path, depth: int) -> str:
        if depth > _MAX_DEPTH:
            raise RecursionError(f"nested message types deeper than {_MAX_DEPTH} under {type_name}")
        text = path.read_text(encoding="utf-8")
        package = _split_type(name)[0]
        parts = [text]
        for dep in field_dependencies(text, package):
            if dep in seen:
                continue
            seen.add(dep)
            resolved, dep_path = _resolve(dep, prefixes, name)
            if resolved != dep:
                if resolved in seen:
                    continue
                seen.add(resolved)
            parts.append(f"\n{DEFINITION_SEPARATOR}\nMSG: {resolved}\n")
            parts.append(append(resolved, dep_path, depth + 1))
        return "".join(parts)

    return append(type_name, find_msg_file(type_name, prefixes), 0)
