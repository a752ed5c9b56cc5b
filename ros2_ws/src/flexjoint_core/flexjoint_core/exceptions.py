"""Errors raised by the flexjoint core, each carrying the data that explains it."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = ["ConfigError", "ConvergenceError"]

_MAX_VALUE_CHARS = 120


def _one_line(value: object) -> str:
    """Render ``value`` compactly on one line (arrays included), shortened if very long."""
    if isinstance(value, np.ndarray) or (
        isinstance(value, Sequence) and not isinstance(value, str | bytes) and len(value) <= 64
    ):
        try:
            text = np.array2string(np.asarray(value), separator=", ", threshold=16, max_line_width=10**6)
        except (TypeError, ValueError):
            text = repr(value)
    else:
        text = repr(value)
    text = " ".join(text.split())
    if len(text) > _MAX_VALUE_CHARS:
        text = text[: _MAX_VALUE_CHARS - 3] + "..."
    return text


class ConfigError(ValueError):
    """A configuration value was refused.

    Attributes:
        field: Dotted name of the offending setting, e.g. ``"joints.joint2.stiffness_n_m_per_rad"``.
        value: The value that was given.
        accepted: Human-readable description of what would have been accepted.
    """

    def __init__(self, field: str, value: object, accepted: str) -> None:
        self.field = field
        self.value = value
        self.accepted = accepted
        super().__init__(f"{field}: got {_one_line(value)}; accepted: {' '.join(str(accepted).split())}")

    def __reduce__(self):  # keep pickling (multiprocessing) working with the custom __init__
        return (type(self), (self.field, self.value, self.accepted))


class ConvergenceError(RuntimeError):
    """An iterative solve did not reach its tolerance.

    Attributes:
        iterations: Number of iterations performed.
        residual: Last residual (norm of the last update or of the equation error, as the caller defines).
        tolerance: Tolerance the residual had to fall below.
        step: Sample index k at which it happened, or None when not inside a sampled loop.
        what: Short name of the iteration, used in the message.
    """

    def __init__(
        self,
        iterations: int,
        residual: float,
        tolerance: float,
        step: int | None = None,
        what: str = "iteration",
    ) -> None:
        self.iterations = int(iterations)
        self.residual = float(residual)
        self.tolerance = float(tolerance)
        self.step = step
        self.what = what
        at = "" if step is None else f" at step {step}"
        relation = (
            "is not finite" if not math.isfinite(self.residual) else f"> tolerance {self.tolerance:.3g}"
        )
        super().__init__(
            f"{what} did not converge{at} after {self.iterations} iterations: "
            f"residual {self.residual:.3g} {relation}"
        )

    def __reduce__(self):
        return (type(self), (self.iterations, self.residual, self.tolerance, self.step, self.what))
