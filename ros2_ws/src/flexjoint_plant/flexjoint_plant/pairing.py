"""The plant's torque input, ROS side: `TorqueInput` takes the commands with their publisher's GID and asks
the core's CommandGuard (pairing) and ActuatorLimit (flexjoint_core.command_guard) what to do with each.

The facts the core needs come from here: the sender's GID (gid_subscription, per message), the node the ROS
graph names for it (`get_publishers_info_by_topic`: endpoint GID -> node; cached once known), whether the
bound publisher is still in the graph (asked only when another publisher of the controller node sends),
steady time. A refusal is logged (throttled) and published as ERROR on /diagnostics through the plant's
`report(level, message)`: at each sender's first refusal, then at most every REFUSAL_DIAGNOSTICS_PERIOD_S.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.node import Node
from rclpy.qos import QoSProfile

from flexjoint_core.command_guard import ActuatorLimit, CommandGuard, Verdict
from flexjoint_plant.gid_subscription import GidSubscription

REFUSAL_DIAGNOSTICS_PERIOD_S = 0.5
UNKNOWN_NODE = "_NODE_NAME_UNKNOWN_"  # the graph's node name of an endpoint whose node it has not learnt yet


class TorqueInput:
    """Torque commands of `topic` for `on_command(msg, publisher_id, verdict)`, refused ones filtered out.

    Args:
        node: the plant node. controller_node: pairing.controller_node. rebind_silence_s: the plant's
        watchdog time. limit_nm, n: actuator.torque_limit_nm and the joint count. report: publishes
        /diagnostics (level, message).
    """

    def __init__(self, node: Node, msg_type: type, topic: str, qos: QoSProfile, *,
                 on_command: Callable[[Any, bytes, Verdict], None], controller_node: str,
                 rebind_silence_s: float, limit_nm: list[float], n: int,
                 report: Callable[[bytes, str], None]) -> None:
        self._node, self._topic = node, topic
        self.guard = CommandGuard(controller_node, rebind_silence_s=rebind_silence_s)
        self.limit = ActuatorLimit(limit_nm, n)
        self._on_command, self._report = on_command, report
        self._senders: dict[bytes, str] = {}  # publisher GID -> its node (fully qualified) per the graph
        self._last_report_s = -math.inf
        self._in = GidSubscription(node, msg_type, topic, self._on_message, qos)
        self.subscription = self._in.subscription

    def take_pending(self, limit: int) -> None:
        """Handle up to `limit` commands already queued (a timer callback calls this)."""
        for _ in range(limit):
            taken = self._in.take()
            if taken is None:
                return
            self._on_message(*taken)

    def destroy(self) -> None:
        self._in.destroy()

    # ------------------------------------------------------------------------ per command
    def _on_message(self, msg: Any, publisher_id: bytes) -> None:
        node = self._sender_node(publisher_id)
        verdict = self.guard.check(publisher_id, node, time.monotonic(), self._bound_in_graph)
        if not verdict.refused:
            self._on_command(msg, publisher_id, verdict)
            return
        sender = self.guard.senders.get(publisher_id)
        message = (
            f"refused {self.guard.refused} torque command(s); the last from {node or 'an unknown node'} "
            f"(publisher {publisher_id.hex()}): {verdict.value}"
        )
        self._node.get_logger().error(message, throttle_duration_sec=1.0)
        now = time.monotonic()
        first = sender is not None and sender.count == 1
        if first or now - self._last_report_s >= REFUSAL_DIAGNOSTICS_PERIOD_S:
            self._last_report_s = now
            self._report(DiagnosticStatus.ERROR, message)

    def accept(self, publisher_id: bytes, verdict: Verdict, torque_nm: np.ndarray) -> np.ndarray:
        """The plant applies this command: bind / re-bind as the guard said; the torque within the actuator's
        limit (clipped, counted)."""
        node = self._senders.get(publisher_id, "?")
        logger = self._node.get_logger()
        if verdict is Verdict.BIND:  # (rclpy refuses two severities from one call site)
            logger.info(f"paired with {node} (publisher {publisher_id.hex()}): {verdict.value}")
        elif verdict is Verdict.REBIND:
            logger.warning(f"paired with {node} (publisher {publisher_id.hex()}): {verdict.value}")
        self.guard.accepted(publisher_id, node, verdict, time.monotonic())
        limited = self.limit.apply(torque_nm)
        if limited is not torque_nm:
            logger.warning(f"torque {torque_nm.tolist()} N m beyond the actuator limit "
                           f"{self.limit.limit_nm.tolist()} N m: clipped ({self.limit.limited} so far)",
                           throttle_duration_sec=1.0)
        return limited

    # ------------------------------------------------------------------------ the graph
    def _sender_node(self, publisher_id: bytes) -> str | None:
        """The fully qualified node of a publisher per the ROS graph (None: not known yet)."""
        if publisher_id not in self._senders:
            for info in self._node.get_publishers_info_by_topic(self._topic):
                if info.node_name and info.node_name != UNKNOWN_NODE:
                    namespace = info.node_namespace.rstrip("/")
                    self._senders[bytes(info.endpoint_gid)] = f"{namespace}/{info.node_name}"
        return self._senders.get(publisher_id)

    def _bound_in_graph(self) -> bool:
        bound = self.guard.bound_id
        infos = self._node.get_publishers_info_by_topic(self._topic)
        return any(bytes(info.endpoint_gid) == bound for info in infos)

    def controller_in_graph(self) -> bool:
        """Whether the graph names a publisher of the controller node (so that its first command counts)."""
        for info in self._node.get_publishers_info_by_topic(self._topic):
            self._sender_node(bytes(info.endpoint_gid))
        return self.guard.controller_node in self._senders.values()

    def diagnostic_values(self) -> dict[str, object]:
        guard = self.guard
        return {
            "paired with": f"{guard.bound_node} ({(guard.bound_id or b'').hex()})",
            "re-pairings": guard.rebinds,
            "refused commands": guard.refused,
            "refused from": guard.summary(),
            "torque-limited commands": self.limit.limited,
        }

    def done_text(self) -> str:
        """For the plant's done line."""
        guard = self.guard
        return (f"paired with {guard.bound_node or 'none'}, {guard.rebinds} re-pairings, "
                f"{self.limit.limited} torque-limited commands")
