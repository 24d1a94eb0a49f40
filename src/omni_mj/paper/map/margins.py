"""The claim map file's margins and thresholds (the exact rules' keys), read and checked.

A paired measure states its ``margin``, the claim's minimum important difference (seconds for
``compare = "difference"``, a relative difference for ``"log_ratio"``: 0.1 = 10 %); a fraction
measure its ``threshold``, the fraction of seeds the claim states. Both are required: a map
that does not say what difference matters, or in how many seeds, cannot be judged by
:mod:`omni_mj.paper.map.rules`.
"""

from __future__ import annotations

import math

from omni_mj.errors import ConfigError
from omni_mj.experiment.tables import Table

__all__ = ["MAX_RELATIVE_MARGIN", "d_margin", "margin_of", "threshold_of"]

MAX_RELATIVE_MARGIN = 1.0
"""The largest margin of a log-ratio measure (×2: beyond it no longer a minimum difference)."""


def margin_of(t: Table, where: str, compare: str) -> float:
    """A paired measure's ``margin``: required, finite, ≥ 0 (≤ 1 for log-ratios)."""
    unit = "s" if compare == "difference" else "a relative difference, 0.1 = 10 %"
    if not t.has("margin"):
        raise ConfigError(
            f"{where}.margin is required for a paired measure: the claim's minimum important "
            f"difference ({unit})"
        )
    margin = t.positive("margin", None, allow_zero=True)
    if compare == "log_ratio" and margin > MAX_RELATIVE_MARGIN:
        raise ConfigError(
            f"{where}.margin is relative for compare = 'log_ratio' (0.1 = 10 %) and at most "
            f"{MAX_RELATIVE_MARGIN:g}, got {margin!r}"
        )
    return margin


def threshold_of(t: Table, where: str) -> float:
    """A fraction measure's ``threshold``: required, strictly between 0 and 1."""
    if not t.has("threshold"):
        raise ConfigError(
            f"{where}.threshold is required for a fraction measure: the fraction of seeds its "
            "claim states (e.g. 0.5: in most seeds, 0.9: in nearly every seed)"
        )
    threshold = t.number("threshold", None)
    if not 0 < threshold < 1:
        raise ConfigError(f"{where}.threshold must lie strictly between 0 and 1, got {threshold}")
    return threshold


def d_margin(margin: float, compare: str) -> float:
    """A margin on the scale of d: ln(1 + margin) for log-ratios (0.1 → ln 1.1), else itself."""
    return math.log1p(margin) if compare == "log_ratio" else margin
