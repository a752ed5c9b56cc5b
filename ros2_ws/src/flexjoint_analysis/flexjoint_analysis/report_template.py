"""The report's prose: named blocks of templates/report.md.in filled with values, and the number formats.

    text("drift", items="...", ratio="...")  ->  the block "drift" with $items and $ratio substituted

A missing value raises KeyError naming it; a block name not in the file raises KeyError too.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable
from pathlib import Path
from string import Template

__all__ = ["TEMPLATE_PATH", "blocks", "deg", "g", "mm", "text"]

TEMPLATE_PATH = Path(__file__).resolve().parent / "templates" / "report.md.in"


def _paragraphs(lines: list[str]) -> str:
    """Paragraphs (blank-line separated) joined by one blank line; a paragraph's lines joined by a space,
    except lines starting with "- " (list items), which start a new line."""
    out: list[str] = []
    para: list[str] = []
    for line in [*lines, ""]:
        if not line.strip():
            if para:
                out.append("\n".join(para))
                para = []
            continue
        if para and not line.startswith("- "):
            para[-1] += " " + line
        else:
            para.append(line)
    return "\n\n".join(out)


@functools.cache
def blocks(path: Path = TEMPLATE_PATH) -> dict[str, Template]:
    """The named blocks of the template file."""
    found: dict[str, list[str]] = {}
    name = None
    for raw in path.read_text(encoding="utf-8").splitlines():
        line = raw.rstrip()
        if line.startswith("@@ "):
            name = line[3:].strip()
            if name in found:
                raise ValueError(f"{path}: block {name!r} defined twice")
            found[name] = []
        elif name is not None:
            found[name].append(line)
    return {k: Template(_paragraphs(v)) for k, v in found.items()}


def text(block: str, /, **values: object) -> str:
    """Block `block` with its $placeholders replaced by `values` (str() of each)."""
    return blocks()[block].substitute({k: str(v) for k, v in values.items()})


def g(x: float | None, digits: int = 3) -> str:
    """A number with `digits` significant digits; '–' for None, NaN or inf."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    return f"{x:.{digits}g}"


def mm(x_m: float) -> str:
    """A length [m] in mm, 3 significant digits."""
    return g(1e3 * x_m)


def deg(values: Iterable[float]) -> str:
    """Angles [deg] as (a, b, c) with a sign and 3 decimals (0.000 below 5e-4)."""
    return "(" + ", ".join(f"{v:+.3f}" if abs(v) >= 5e-4 else "0.000" for v in values) + ")"
