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

Executor: `single` (rclpy's SingleThreadedExecutor) or `events` (rclpy.experimental.EventsExecutor, its
callbacks dispatched from C++). Each node's `main` names its default (the controller: single, as the plant:
single, because EventsExecutor aborts on its GidSubscription waitable; docs/performance.md);
FLEXJOINT_EXECUTOR=single|events overrides it for every node; any other value is refused (exit 2).
EventsExecutor's own blocking `spin()` never returns after SIGINT (rclpy's handler shuts the context down,
but the C++ loop neither stops nor gives the interpreter a chance to raise KeyboardInterrupt: reproduced 6
of 6, a second SIGINT does not help); the `spin_once(timeout_sec=poll_s)` loop here does not have that
problem (exit within ~0.2 s, 6 of 6).
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from typing import Any, TypeVar

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.task import Future

from flexjoint_core.exceptions import ConfigError

POLL_S = 0.1
CONFIG_ERROR_EXIT_STATUS = 2
EXECUTOR_ENV = "FLEXJOINT_EXECUTOR"
EXECUTORS = ("single", "events")

N = TypeVar("N", bound=Node)


def spin(
    node: Node,
    until: Future | None = None,
    *,
    stop: Callable[[], bool] | None = None,
    poll_s: float = POLL_S,
    executor: str = "single",
) -> None:
    """Spin `node` until its context is shut down, `until` is done, or `stop()` returns True.

    executor: the default kind (FLEXJOINT_EXECUTOR overrides it). Never the executor's blocking spin(): a
    spin_once loop (see the module docstring for EventsExecutor and SIGINT).

    Raises ExternalShutdownException (as rclpy.spin) when the context is shut down while waiting, and
    ConfigError for an unknown FLEXJOINT_EXECUTOR.
    """
    runner = make_executor(node.context, executor)
    runner.add_node(node)
    try:
        while node.context.ok() and (until is None or not until.done()) and not (stop is not None and stop()):
            try:
                runner.spin_once(timeout_sec=poll_s)
            except RuntimeError:  # RCLError: the context was shut down (a signal) while it waited
                if node.context.ok():
                    raise
    finally:
        runner.remove_node(node)
        runner.shutdown(timeout_sec=0.0)


def executor_kind(default: str = "single") -> str:
    """FLEXJOINT_EXECUTOR (single | events), else `default`."""
    kind = os.environ.get(EXECUTOR_ENV, "") or default
    if kind not in EXECUTORS:
        raise ConfigError(EXECUTOR_ENV, kind, " | ".join(EXECUTORS))
    return kind


def make_executor(context: Any, default: str = "single") -> Any:
    """The executor FLEXJOINT_EXECUTOR names (else `default`), on `context`."""
    if executor_kind(default) == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor(context=context)
    return SingleThreadedExecutor(context=context)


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
    executor: str = "single",
) -> None:
    """Run one node as a process: build it, spin it (until `until(node)` is done, if given), exit.

    build: constructs the node (raises ConfigError on a refused parameter: one stderr line, exit 2).
    exit_status: the process's status once spinning ended normally (default 0), e.g. 1 for a failed run.
    executor: the node's default executor kind (single | events; FLEXJOINT_EXECUTOR overrides it).
    """
    rclpy.init(args=args)
    node: N | None = None
    status = 0
    try:
        executor_kind(executor)  # refuse a bad FLEXJOINT_EXECUTOR before building anything
        node = build()
        spin(node, until(node) if until is not None else None, executor=executor)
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
