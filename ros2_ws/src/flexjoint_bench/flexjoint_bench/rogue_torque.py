"""A rogue torque publisher (a test/demo aid): answers every /flexjoint/state with a large constant torque.

    python -m flexjoint_bench.rogue_torque [--ros-args -p torque_nm:=900.0 -r __node:=fj_rogue]

It does what any participant of the ROS domain can do (project issue 12): it publishes a TorqueCommand of the
state's step and stamp, `torque_nm` on every joint, as fast as the states come, so that it races the real
controller. Without pairing, the plant applied whichever answer came first. The paired plant refuses, counts
and reports it (docs/reliability.md, "Only the paired controller drives the plant"). On exit (SIGINT,
SIGTERM) it prints `rogue: sent N torque commands`.
"""

from __future__ import annotations

import atexit

import numpy as np
from rclpy.node import Node

from flexjoint_msgs.msg import FlexJointState, TorqueCommand
from flexjoint_ros import conversions, node_main, topics

NODE_NAME = "fj_rogue"
DEFAULT_TORQUE_NM = 900.0


class RogueTorqueNode(Node):
    """Publishes TorqueCommand(step k, torque_nm on every joint) for every state k it receives."""

    def __init__(self, *, torque_nm: float | None = None, **kwargs) -> None:
        super().__init__(NODE_NAME, **kwargs)
        value = self.declare_parameter("torque_nm", DEFAULT_TORQUE_NM).value
        self.torque_nm = float(value if torque_nm is None else torque_nm)
        self.sent = 0
        self._msg = TorqueCommand()
        self._pub = self.create_publisher(TorqueCommand, topics.TORQUE, topics.LOOP_QOS)
        self.create_subscription(FlexJointState, topics.STATE, self._on_state, topics.LOOP_QOS)

    def _on_state(self, msg: FlexJointState) -> None:
        torque = np.full(len(msg.theta), self.torque_nm)
        self._pub.publish(conversions.torque_command_msg(msg.step, msg.header.stamp, torque, self._msg))
        self.sent += 1


def _build() -> RogueTorqueNode:
    node = RogueTorqueNode()
    atexit.register(lambda: print(f"rogue: sent {node.sent} torque commands", flush=True))
    return node


def main(args=None) -> None:
    node_main.main(NODE_NAME, _build, args, executor="events")  # keeps pace with the loop it races


if __name__ == "__main__":
    main()
