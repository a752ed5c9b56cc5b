"""/diagnostics messages of the flexjoint nodes: one DiagnosticStatus per message, hardware id `flexjoint`.

Levels: a node passes either a DiagnosticStatus level (bytes, b"\\x00" .. b"\\x02") or the core's
`flexjoint_core.supervision.Level` (an int 0 OK, 1 WARN, 2 ERROR, the same numbers); key-values are written
as strings in the order given.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

HARDWARE_ID = "flexjoint"
LEVEL_NAMES = {DiagnosticStatus.OK: "OK", DiagnosticStatus.WARN: "WARN", DiagnosticStatus.ERROR: "ERROR"}


def level_bytes(level: bytes | int) -> bytes:
    """A DiagnosticStatus level from the core's int level (0 OK, 1 WARN, 2 ERROR) or a level already."""
    return level if isinstance(level, bytes) else bytes([int(level)])


def diagnostics_msg(
    stamp: Time,
    name: str,
    level: bytes | int,
    message: str,
    values: Mapping[str, Any],
    hardware_id: str = HARDWARE_ID,
) -> DiagnosticArray:
    """A DiagnosticArray with one DiagnosticStatus; values become string key-values."""
    status = DiagnosticStatus(
        level=level_bytes(level),
        name=name,
        message=message,
        hardware_id=hardware_id,
        values=[KeyValue(key=str(k), value=str(v)) for k, v in values.items()],
    )
    out = DiagnosticArray(status=[status])
    out.header.stamp = stamp
    return out
