"""The entry point of every flexjoint node, written once: init, build, spin, exit status, clean shutdown.

`main(node_name, build, args)` is the Jazzy pattern of ros2/examples (`rclpy.init(args=args)`, spin,
`except (KeyboardInterrupt, ExternalShutdownException)`, `destroy_node`, `rclpy.try_shutdown`) with the
project's two additions: a refused parameter (the core's `ConfigError`, raised while the node is built) prints
one line `<node>: <error>` to stderr and exits with status 2; and the spin loop wakes up every POLL_S.

Why the wake-up: `rclpy.spin` blocks in rcl_wait until an entity is ready; rclpy's signal handler shuts the
context down and wakes the wait set from its own thread. Seen here: a recorder idle after its run (no message
arriving) sometimes stayed blocked after SIGINT until it was killed (about 1 run in 3 of the reliability tests
under load). Waking every `poll_s` and checking the context (and letting Python run a pending signal handler)
makes a stop signal take effect within poll_s whatever happens to that wake-up.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import TypeVar

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.task import Future

from flexjoint_core.exceptions import ConfigError

POLL_S = 0.1
CONFIG_ERROR_EXIT_STATUS = 2

N = TypeVar("N", bound=Node)


def spin(
    node: Node, until: Future | None = None, *, stop: Callable[[], bool] | None = None, poll_s: float = POLL_S
) -> None:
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


def exit_on_config_error(node_name: str, exc: ConfigError) -> None:
    """Print `<node>: <error>` (one line) to stderr and exit with status 2."""
    print(f"{node_name}: {exc}", file=sys.stderr, flush=True)
    raise SystemExit(CONFIG_ERROR_EXIT_STATUS)


def main(
    node_name: str,
    build: Callable[[], N],
    args: list[str] | None = None,
    *,
    until: Callable[[N], Future] | None = None,
    exit_status: Callable[[N], int] | None = None,
) -> None:
    """Run one node as a process: build it, spin it (until `until(node)` is done, if given), exit.

    build: constructs the node (raises ConfigError on a refused parameter: one stderr line, exit 2).
    exit_status: the process's status once spinning ended normally (default 0), e.g. 1 for a failed run.
    """
    rclpy.init(args=args)
    node: N | None = None
    status = 0
    try:
        node = build()
        spin(node, until(node) if until is not None else None)
        status = exit_status(node) if exit_status is not None else 0
    except ConfigError as exc:
        exit_on_config_error(node_name, exc)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    if status:
        raise SystemExit(status)
