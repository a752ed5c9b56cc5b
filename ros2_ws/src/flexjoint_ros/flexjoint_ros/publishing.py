"""Publishers of recorded topics that never drop a message: KEEP_ALL history and back-pressure.

Every per-sample topic (and /diagnostics) is published RELIABLE with KEEP_ALL history (topics.RECORDED_QOS).
DDS then keeps each message until every reliable reader has acknowledged it. A KEEP_LAST reader (the
controller, the trajectory node, a `ros2 topic echo`) acknowledges as it receives, so it never holds the
writer up; a KEEP_ALL reader (the recorder) acknowledges only what its queue has room for. When the recorder
falls behind by more than the writer's resource limits (about 5,000-10,000 messages here), Fast DDS blocks
`publish` for its max_blocking_time (100 ms) and then refuses the message ("cannot publish data"), leaving
it unsent. `BackPressurePublisher.publish` retries until the message is taken: the publishing loop slows to
the recorder's pace instead of losing data (measured: 30,000 messages to a reader that takes one per 0.2 ms,
no gap and no duplicate). After `stall_timeout_s` without progress it raises BackPressureTimeout naming the
topic: a reader that stays stuck that long is broken (a killed reader is dropped by DDS after its
participant's lease, 20 s by default).
"""

from __future__ import annotations

import time
from typing import Any

from rclpy.node import Node

from flexjoint_ros import topics

__all__ = ["STALL_TIMEOUT_S", "BackPressurePublisher", "BackPressureTimeout"]

STALL_TIMEOUT_S = 60.0  # > the 20 s participant lease after which DDS forgets a killed reader


class BackPressureTimeout(RuntimeError):
    """`topic` refused messages for `waited_s`: a KEEP_ALL reader has not taken any for that long."""

    def __init__(self, topic: str, waited_s: float) -> None:
        self.topic = topic
        self.waited_s = waited_s
        super().__init__(
            f"{topic}: publishing blocked for {waited_s:.1f} s: a KEEP_ALL subscriber (the recorder?) "
            "takes no messages; stopping rather than dropping any"
        )


class BackPressurePublisher:
    """A publisher with topics.RECORDED_QOS whose `publish` waits while a KEEP_ALL reader is behind.

    Other attributes are the wrapped rclpy Publisher's (get_subscription_count, topic_name,
    wait_for_all_acked). `stalls` counts the messages that had to wait, `stalled_s` the time spent waiting
    [s].
    """

    def __init__(
        self, node: Node, msg_type: Any, topic: str, *, stall_timeout_s: float = STALL_TIMEOUT_S
    ) -> None:
        self.publisher = node.create_publisher(msg_type, topic, topics.RECORDED_QOS)
        self.stall_timeout_s = float(stall_timeout_s)
        self.stalls = 0
        self.stalled_s = 0.0

    def publish(self, msg: Any) -> None:
        try:
            self.publisher.publish(msg)
            return
        except RuntimeError:  # RCLError "cannot publish data": the history is full, the message was not sent
            pass
        self.stalls += 1
        start = time.monotonic()
        while True:
            try:
                self.publisher.publish(msg)  # each refused attempt blocked for DDS's max_blocking_time
                break
            except RuntimeError:
                waited = time.monotonic() - start
                if waited >= self.stall_timeout_s:
                    self.stalled_s += waited
                    raise BackPressureTimeout(self.publisher.topic_name, waited) from None
        self.stalled_s += time.monotonic() - start

    def __getattr__(self, name: str) -> Any:
        return getattr(self.publisher, name)
