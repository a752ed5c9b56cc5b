"""The entry point of every flexjoint node, written once: init, build, spin, exit status, clean shutdown.

`main(node_name, build, args)` is the Jazzy pattern of ros2/examples (`rclpy.init(args=args)`, spin,
`destroy_node`, `rclpy.try_shutdown`) with the project's additions:

- a refused parameter (the core's `ConfigError`, raised while the node is built) prints one line
  `<node>: <error>` to stderr and exits with status 2;
- stop signals are the process's own (`StopSignals`), not rclpy's. rclpy's handlers (installed by a plain
  `rclpy.init`) act on another thread: its deferred signal thread triggers every executor's SIGINT guard
  condition and shuts the context down while the main thread, woken by either, tears the executor down.
  Seen here: 5 of 140 controller processes died of SIGSEGV on SIGINT (a core dump shows that thread in
  `rcl_trigger_guard_condition` on the executor's guard condition, already destroyed by
  `Executor.shutdown` on the main thread), and 1 of 140 was killed by the SIGINT itself. So `main`
  initialises rclpy with `SignalHandlerOptions.NO`; SIGINT / SIGTERM only set a flag, the spin loop sees it
  within `POLL_S` and returns, and the executor, the node and the context are shut down in that order on
  the main thread (after the change: 0 of 140 failed, 100 of them with a third process busy on the CPU).
  A second signal raises KeyboardInterrupt, for a node stuck in a callback;
- the spin loop is `spin_once(timeout_sec=POLL_S)`, never an executor's blocking `spin()`, so the flag (and
  a context shut down by someone else) is seen within POLL_S.

Executor: `single` (rclpy's SingleThreadedExecutor) or `events` (rclpy.experimental.EventsExecutor, its
callbacks dispatched from C++). Each node's `main` names its default (the controller: single, as the plant:
single, because EventsExecutor aborts on its GidSubscription waitable; docs/performance.md);
FLEXJOINT_EXECUTOR=single|events overrides it for every node; any other value is refused (exit 2).
EventsExecutor's own blocking `spin()` never returns after SIGINT (reproduced 6 of 6 with rclpy's handlers);
the `spin_once` loop here does not have that problem.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from collections.abc import Callable
from types import FrameType, TracebackType
from typing import Any, NoReturn, TypeVar

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from flexjoint_core.exceptions import ConfigError

POLL_S = 0.1
CONFIG_ERROR_EXIT_STATUS = 2
EXECUTOR_ENV = "FLEXJOINT_EXECUTOR"
EXECUTORS = ("single", "events")

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)

N = TypeVar("N", bound=Node)


class StopSignals:
    """SIGINT and SIGTERM noted by the main thread while the block runs; the previous handlers restored after.

    with StopSignals() as stop:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        while not stop(): executor.spin_once(timeout_sec=POLL_S)

    The handler only records the signal (Python runs it on the main thread between bytecodes, so nothing is
    torn down under a running callback). escalate: a second signal raises KeyboardInterrupt (a node stuck in
    a callback still stops); False for a loop that must not be interrupted (the recorder's bag writes).
    """

    def __init__(self, *, escalate: bool = True) -> None:
        self.escalate = escalate
        self.received: list[int] = []
        self._previous: dict[int, Any] = {}

    def __enter__(self) -> StopSignals:
        self._previous = {signum: signal.signal(signum, self._note) for signum in STOP_SIGNALS}
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        for signum, handler in self._previous.items():
            if handler is not None:  # None: installed outside Python (e.g. by rclpy.init), not restorable
                signal.signal(signum, handler)
        self._previous = {}

    def __call__(self) -> bool:
        """True once a stop signal arrived."""
        return bool(self.received)

    @property
    def name(self) -> str:
        """The first signal's name (SIGINT, SIGTERM), or "" before any."""
        return signal.Signals(self.received[0]).name if self.received else ""

    def _note(self, signum: int, _frame: FrameType | None) -> None:
        self.received.append(signum)
        if self.escalate and len(self.received) > 1:
            raise KeyboardInterrupt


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


EXIT_DEADLINE_S = 5.0  # a refused process ends by then even if shutting ROS down hangs


def exit_on_config_error(node_name: str, exc: ConfigError) -> NoReturn:
    """Print `<node>: <error>` (one line) to stderr and end the process with status 2.

    The node is gone already (its constructor destroyed it); ROS is shut down and the process ends with
    os._exit, not through the interpreter's teardown: a soak run saw a refused controller print its line and
    still be there 30 s later (1 of several hundred refused starts; not reproduced in 104 more). A daemon
    timer ends the process after EXIT_DEADLINE_S should the shutdown itself hang."""
    print(f"{node_name}: {exc}", file=sys.stderr, flush=True)
    sys.stdout.flush()
    deadline = threading.Timer(EXIT_DEADLINE_S, os._exit, args=(CONFIG_ERROR_EXIT_STATUS,))
    deadline.daemon = True
    deadline.start()
    try:
        rclpy.try_shutdown()
    finally:
        os._exit(CONFIG_ERROR_EXIT_STATUS)


def main(
    node_name: str,
    build: Callable[[], N],
    args: list[str] | None = None,
    *,
    until: Callable[[N], Future] | None = None,
    exit_status: Callable[[N], int] | None = None,
    close: Callable[[N], None] | None = None,
    executor: str = "single",
) -> None:
    """Run one node as a process: build it, spin it until a stop signal (or `until(node)` is done), exit.

    build: constructs the node (raises ConfigError on a refused parameter: one stderr line, exit 2).
    exit_status: the process's status once spinning ended normally (default 0), e.g. 1 for a failed run;
    a stop signal ends the process with status 0.
    close: called with the node once spinning ended, before it is destroyed (the context may be shut down).
    executor: the node's default executor kind (single | events; FLEXJOINT_EXECUTOR overrides it).
    """
    node: N | None = None
    status = 0
    with StopSignals() as stopped:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        try:
            executor_kind(executor)  # refuse a bad FLEXJOINT_EXECUTOR before building anything
            node = build()
            spin(node, until(node) if until is not None else None, stop=stopped, executor=executor)
            if not stopped() and exit_status is not None:
                status = exit_status(node)
        except ConfigError as exc:
            exit_on_config_error(node_name, exc)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        finally:
            if node is not None:
                if close is not None:
                    close(node)
                node.destroy_node()
            rclpy.try_shutdown()
    if status:
        raise SystemExit(status)
