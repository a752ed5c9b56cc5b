"""The plant's torque path: injected delay and loss (a test/demo aid) and the loop latency it measures.

The kernel of these machines has no netem, so link delay and loss are emulated where the plant receives
its torques:

- `TorquePathFault(delay_samples, drop_probability, seed)`: an accepted torque answer is dropped with
  `drop_probability` (seeded generator: the same run drops the same answers), else it becomes visible to the
  plant `delay_samples` sample periods after it arrived (realtime mode: at the tick `delay_samples` after the
  one it arrived in; lockstep waits for its answer, so a delay there is refused).
- `LoopLatency(steps)`: per sample k, the steady time from publishing state k to applying its answer [s]
  (the loop's round trip through the controller, plus any injected delay). Preallocated; `summary()` gives
  the count, median, 99th percentile and maximum.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from flexjoint_core.exceptions import ConfigError

__all__ = ["LoopLatency", "TorquePathFault"]


class TorquePathFault:
    """Delay (in sample periods) and loss of the torque answers, seeded."""

    def __init__(
        self, delay_samples: int, drop_probability: float, seed: int | tuple[int, ...], *, lockstep: bool
    ) -> None:
        if int(delay_samples) != delay_samples or delay_samples < 0:
            raise ConfigError("fault.torque_delay_samples", delay_samples, "an integer >= 0")
        if lockstep and delay_samples:
            raise ConfigError("fault.torque_delay_samples", delay_samples,
                              "0 in mode lockstep (the plant waits for each answer); a delay needs realtime")
        if not 0.0 <= drop_probability <= 1.0:
            raise ConfigError("fault.drop_torque_probability", drop_probability, "a probability in [0, 1]")
        self.delay_samples = int(delay_samples)
        self.drop_probability = float(drop_probability)
        self._rng = np.random.default_rng(seed) if drop_probability > 0.0 else None
        self._queue: deque[tuple[int, int, np.ndarray]] = deque()  # (due tick, step, torque)
        self.dropped = 0

    @property
    def active(self) -> bool:
        return self.delay_samples > 0 or self._rng is not None

    def drop(self) -> bool:
        """Whether to lose the answer that just arrived (counted)."""
        if self._rng is None or self._rng.random() >= self.drop_probability:
            return False
        self.dropped += 1
        return True

    def delay(self, tick: int, step: int, torque_nm: np.ndarray) -> None:
        """An answer to `step` arrived during tick `tick`: it is due at tick + delay_samples."""
        self._queue.append((tick + self.delay_samples, step, torque_nm))

    def due(self, tick: int) -> tuple[int, np.ndarray] | None:
        """The latest (step, torque) due at `tick` (the older due ones are superseded), or None."""
        latest = None
        while self._queue and self._queue[0][0] <= tick:
            _, step, torque = self._queue.popleft()
            latest = (step, torque)
        return latest


class LoopLatency:
    """Time from publishing state k to applying its answer, per sample [s]."""

    def __init__(self, steps: int) -> None:
        self._published_s = np.full(steps, math.nan)
        self._latency_s = np.full(steps, math.nan)

    def published(self, step: int, now_s: float) -> None:
        self._published_s[step] = now_s

    def applied(self, step: int, now_s: float) -> None:
        if 0 <= step < self._latency_s.size:
            self._latency_s[step] = now_s - self._published_s[step]

    def summary(self) -> dict[str, float]:
        """{"answered": count, "median_ms", "p99_ms", "max_ms"} over the samples whose answer was applied."""
        values = self._latency_s[np.isfinite(self._latency_s)]
        if values.size == 0:
            return {"answered": 0, "median_ms": math.nan, "p99_ms": math.nan, "max_ms": math.nan}
        q50, q99 = np.percentile(values, [50.0, 99.0]) * 1e3
        return {"answered": int(values.size), "median_ms": float(q50), "p99_ms": float(q99),
                "max_ms": float(values.max() * 1e3)}

    def line(self) -> str:
        s = self.summary()
        return (f"torque latency (state published -> answer applied) median {s['median_ms']:.3f} ms, "
                f"p99 {s['p99_ms']:.3f} ms, max {s['max_ms']:.3f} ms over {s['answered']} answers")
