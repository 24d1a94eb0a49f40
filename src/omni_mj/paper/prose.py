"""Prose helpers of the reproduction report: numbers and windows from ``claims.json`` as words.

Shared by the verdict rules (:mod:`omni_mj.paper.report.claims`) and the report
(:mod:`omni_mj.paper.report.render`), so that a number reads the same in a claim's "why" and in the
report's tables and prose. ``None`` (a NaN written to JSON) reads as "—" (or "never" for a time).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from omni_mj.paper.report.scenario import Scenario


def num(x: object) -> float:
    """``x`` as a float; NaN for None (a NaN in JSON) or anything that is not a number."""
    return float(x) if isinstance(x, (int, float)) and not isinstance(x, bool) else math.nan


def any_nan(*xs: float) -> bool:
    """True if any of ``xs`` is NaN."""
    return any(math.isnan(x) for x in xs)


def fmt(x: object, unit: str = "", digits: int = 3) -> str:
    """``"0.034 m"`` (``digits`` significant digits); NaN: ``"never"`` for seconds, else ``"—"``."""
    v = num(x)
    if math.isnan(v):
        return "never" if unit == "s" else "—"
    return f"{v:.{digits}g}{(' ' + unit) if unit else ''}"


def fmt_pm(x: object, floor: object, unit: str = "", digits: int = 3) -> str:
    """``x`` with its noise floor where the floor exceeds the printed precision: ``"0.033 ±
    0.002 m"`` (the floor to one significant digit, ``x`` to the same decimal place), else
    :func:`fmt`; ``floor`` None (a number some perturbed runs leave undefined):
    ``"17.1 s (never in some runs)"``."""
    v, text = num(x), fmt(x, unit, digits)
    if floor is None:
        return f"{text} ({'never' if unit == 's' else 'undefined'} in some runs)"
    f = num(floor)
    if math.isnan(v) or math.isnan(f) or f <= 0:
        return text
    place = math.floor(math.log10(abs(v))) - digits + 1 if v != 0 else -digits
    if f < 0.5 * 10.0**place:
        return text
    fplace = math.floor(math.log10(f))
    decimals = max(0, -fplace)
    v, f = round(v, -fplace), round(f, -fplace)
    return f"{v:.{decimals}f} ± {f:.{decimals}f}{(' ' + unit) if unit else ''}"


def pct(x: object) -> str:
    """``"84 %"``; below 1 % with two significant digits (``"0.14 %"``), so that it is not "0 %"."""
    v = num(x)
    if math.isnan(v):
        return "—"
    if 0 < abs(v) < 0.01 or 0.99 < abs(v) < 1:  # not "0 %" or "100 %" unless exact
        return f"{100 * v:.3g} %" if abs(v) > 0.5 else f"{100 * v:.2g} %"
    return f"{100 * v:.0f} %"


def pct_pm(x: object, floor: object) -> str:
    """:func:`pct` with the noise floor in percentage points where it shows: ``"84 ± 3 %"``."""
    text = pct(x)
    if floor is None:
        return f"{text} (undefined in some runs)"
    f = 100 * num(floor)
    if math.isnan(num(x)) or math.isnan(f) or f < 0.5:
        return text
    digits = max(0, -math.floor(math.log10(f)))
    return f"{round(100 * num(x), digits):.{digits}f} ± {round(f, digits):.{digits}f} %"


def times(a: float, b: float, more: str = "more", less: str = "less") -> str:
    """How ``a`` compares with ``b``: ``"3.2× more"``, ``"14× less"`` or ``"as much"``."""
    if any_nan(a, b):
        return "—"
    if a > b:
        return f"{ratio(a / b)} {more}" if b > 0 else f"{more} (the other is 0)"
    if a < b:
        return f"{ratio(b / a)} {less}" if a > 0 else f"{less} (it is 0)"
    return "as much"


def ratio(r: float) -> str:
    """``"3.2×"``, ``"156×"``, ``"1322×"``."""
    return f"{r:.0f}×" if r >= 100 else f"{r:.3g}×"


def rel_growth(d: Mapping[str, object]) -> float:
    """Growth of φ̂ over the second half of the drift run relative to φ̂ at its middle (≥ 1)."""
    return num(d["growth_last_half"]) / max(num(d["phi_hat_at_60s"]), 1.0)


def drift_times(d: Mapping[str, object]) -> tuple[float, float]:
    """Middle and end of the drift run [s]."""
    return num(d["t_half"]), num(d["t_end"])


def after_settling(scenario: Scenario) -> str:
    """``"for t ≥ 5 s"``: the window of the metrics "after settling"."""
    return f"for t ≥ {scenario.settle_time:g} s"


def last_half(scenario: Scenario) -> str:
    """``"for t ≥ 10 s"``: the window of ``position_rmse_last_half``."""
    return f"for t ≥ {scenario.duration / 2:g} s"


def clipped(scenario: Scenario, label: str) -> str:
    """``"its voltage request is clipped at ±24 V in 84 % of the wheel-steps for t ≥ 5 s"``."""
    sat = scenario.runs[label].saturation_fraction_after_settle
    return (
        f"its voltage request is clipped at ±{scenario.plant.Vs:g} V in {pct(sat)} of the "
        f"wheel-steps {after_settling(scenario)}"
    )
