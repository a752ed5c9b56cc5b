"""Which torque commands the plant applies: the paired controller's only, within the actuator's limit.

ROS-free decisions of the plant's torque input (the ROS shell supplies the facts: the sending publisher's id,
the node the ROS graph names for it, whether the bound publisher is still in the graph, steady time).

Pairing (`CommandGuard`):
- Unbound at start. The first command the plant accepts from a publisher of the controller node
  (`controller_node`, a fully qualified node name, e.g. "/flexjoint_controller") binds the plant to that
  publisher (its id: the DDS publisher GID). Commands from publishers of any other node, or from a publisher
  the graph does not (yet) show, are refused, whatever their content.
- Bound: only the bound publisher's commands are applied. A command from another publisher of the controller
  node is refused too, unless the documented restart condition holds:
  the bound publisher has left the graph, or it has been silent (no accepted command) for `rebind_silence_s`
  (the plant's watchdog time). Then the first command the plant accepts from that publisher re-binds it
  (counted). So a controller crash and restart re-pairs after at most rebind_silence_s, and a second
  controller started beside a running one never takes over.
- Refusals are counted per sender (node and id) for /diagnostics and the plant's done line.

What this does not protect against (docs/reliability.md, "What DDS does not protect"): without DDS Security
any participant can name itself like the controller node and send first; the id and the node name are
claims, not authenticated identities.

Actuator limit (`ActuatorLimit`): a real drive saturates its current (torque) command at its peak-current
limit and flags it; it does not refuse the set point. So a command beyond the limit is clipped to it, per
joint, and counted.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from flexjoint_core.exceptions import ConfigError

__all__ = ["ActuatorLimit", "CommandGuard", "RefusedSender", "Verdict"]

MAX_SENDERS_TRACKED = 16  # refused senders listed individually; further ones are counted as "others"


class Verdict(enum.Enum):
    """What the guard says about one command."""

    ACCEPT = "from the bound publisher"
    BIND = "binds the plant to this publisher (first accepted command)"
    REBIND = "re-binds the plant to this publisher (the bound one left the graph or fell silent)"
    REFUSE_OTHER_NODE = "not from the controller node"
    REFUSE_UNKNOWN = "from a publisher the ROS graph does not show"
    REFUSE_NOT_BOUND = "from another publisher of the controller node while the bound one is alive"

    @property
    def refused(self) -> bool:
        return self in (Verdict.REFUSE_OTHER_NODE, Verdict.REFUSE_UNKNOWN, Verdict.REFUSE_NOT_BOUND)


@dataclass
class RefusedSender:
    """A publisher whose commands were refused."""

    node: str  # fully qualified node name per the graph ("?" if the graph did not show it)
    publisher_id: bytes
    verdict: Verdict
    count: int = 0


class CommandGuard:
    """Pairing of the plant with one torque publisher (see the module docstring).

    Args:
        controller_node: fully qualified name of the node whose publisher may drive the plant.
        rebind_silence_s: a bound publisher silent this long [s] may be replaced (> 0).
    """

    def __init__(self, controller_node: str, rebind_silence_s: float) -> None:
        if not controller_node.startswith("/") or controller_node.endswith("/") or " " in controller_node:
            raise ConfigError("pairing.controller_node", controller_node,
                              "a fully qualified node name, e.g. /flexjoint_controller")
        if not (rebind_silence_s > 0.0 and math.isfinite(rebind_silence_s)):
            raise ConfigError("rebind_silence_s", rebind_silence_s, "a finite time > 0 [s]")
        self.controller_node = controller_node
        self.rebind_silence_s = float(rebind_silence_s)
        self.bound_id: bytes | None = None
        self.bound_node = ""
        self.rebinds = 0
        self.refused = 0
        self.senders: dict[bytes, RefusedSender] = {}  # refused senders, at most MAX_SENDERS_TRACKED
        self.refused_others = 0  # refused commands of senders beyond MAX_SENDERS_TRACKED
        self._last_accepted_s = -math.inf

    def check(
        self, publisher_id: bytes, publisher_node: str | None, now_s: float, bound_present: Callable[[], bool]
    ) -> Verdict:
        """The verdict on a command from `publisher_id`, whose node the graph names `publisher_node` (None:
        not in the graph). `bound_present()` (asked only when needed) says whether the bound publisher is
        still in the graph. A refusal is counted here; BIND / REBIND take effect at `accepted`."""
        if self.bound_id is not None and publisher_id == self.bound_id:
            return Verdict.ACCEPT
        if publisher_node is None:
            verdict = Verdict.REFUSE_UNKNOWN
        elif publisher_node != self.controller_node:
            verdict = Verdict.REFUSE_OTHER_NODE
        elif self.bound_id is None:
            return Verdict.BIND
        elif now_s - self._last_accepted_s >= self.rebind_silence_s or not bound_present():
            return Verdict.REBIND
        else:
            verdict = Verdict.REFUSE_NOT_BOUND
        self._count_refusal(publisher_id, publisher_node, verdict)
        return verdict

    def accepted(self, publisher_id: bytes, publisher_node: str, verdict: Verdict, now_s: float) -> None:
        """The plant applied a command `check` allowed: bind (BIND, REBIND) and note the time."""
        if verdict.refused:
            raise ValueError(f"accepted() of a refused command ({verdict.name})")
        if verdict is not Verdict.ACCEPT:
            self.rebinds += verdict is Verdict.REBIND
            self.bound_id, self.bound_node = publisher_id, publisher_node
        self._last_accepted_s = now_s

    def _count_refusal(self, publisher_id: bytes, node: str | None, verdict: Verdict) -> None:
        self.refused += 1
        sender = self.senders.get(publisher_id)
        if sender is None:
            if len(self.senders) >= MAX_SENDERS_TRACKED:
                self.refused_others += 1
                return
            sender = self.senders[publisher_id] = RefusedSender(node or "?", publisher_id, verdict)
        sender.count += 1
        sender.verdict = verdict

    def summary(self) -> str:
        """The refused senders, one line: `node (id) xN: reason; ...`."""
        parts = [
            f"{s.node} ({s.publisher_id.hex()}) x{s.count}: {s.verdict.value}" for s in self.senders.values()
        ]
        if self.refused_others:
            parts.append(f"others x{self.refused_others}")
        return "; ".join(parts) if parts else "none"


class ActuatorLimit:
    """Symmetric torque limit per joint [N m]; `apply` clips a command to it, as a drive's current limit does.

    Args:
        limit_nm: 1 value (every joint) or n values, each > 0 (inf: no limit).
        n: number of joints.
    """

    def __init__(self, limit_nm: Sequence[float], n: int, *, field: str = "actuator.torque_limit_nm") -> None:
        values = [float(v) for v in limit_nm]
        if len(values) not in (1, n):
            raise ConfigError(field, list(limit_nm), f"1 or {n} values [N m]")
        if not all(v > 0.0 for v in values):  # NaN fails too
            raise ConfigError(field, list(limit_nm), "values > 0 [N m] (inf: no limit)")
        self.limit_nm = np.full(n, values[0]) if len(values) == 1 else np.array(values)
        self.limited = 0  # commands clipped
        self.peak_request_nm = 0.0  # the largest |command| seen beyond the limit

    def apply(self, torque_nm: np.ndarray) -> np.ndarray:
        """`torque_nm` itself if within the limit (no copy: bitwise unchanged), else a clipped copy
        (counted)."""
        excess = np.abs(torque_nm) > self.limit_nm
        if not excess.any():
            return torque_nm
        self.limited += 1
        self.peak_request_nm = max(self.peak_request_nm, float(np.max(np.abs(torque_nm[excess]))))
        return np.clip(torque_nm, -self.limit_nm, self.limit_nm)
