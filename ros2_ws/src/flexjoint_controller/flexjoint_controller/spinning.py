"""Spin a node until its context shuts down (SIGINT, SIGTERM) or a future completes, waking up regularly.

`rclpy.spin` blocks in rcl_wait until an entity is ready; rclpy's signal handler shuts the context down and
wakes the wait set from its own thread. Seen here: a recorder idle after its run (no message arriving)
sometimes stayed blocked after SIGINT until it was killed (about 1 run in 3 of the reliability tests under
load). Waking every `poll_s` and checking the context (and letting Python run a pending signal handler) makes
a stop signal take effect within poll_s whatever happens to that wake-up.
"""

from __future__ import annotations

from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.task import Future

POLL_S = 0.1


def spin(node: Node, until: Future | None = None, *, stop=None, poll_s: float = POLL_S) -> None:
    """Spin `node` until its context is shut down, `until` is done, or `stop()` returns True.

    Raises ExternalShutdownException (as rclpy.spin) when the context is shut down while waiting.
    """
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    try:
        while node.context.ok() and (until is None or not until.done()) and not (stop is not None and stop()):
            try:
                executor.spin_once(timeout_sec=poll_s)
            except RuntimeError:  # RCLError: the context was shut down (a signal) while it waited
                if node.context.ok():
                    raise
    finally:
        executor.remove_node(node)
        executor.shutdown(timeout_sec=0.0)
