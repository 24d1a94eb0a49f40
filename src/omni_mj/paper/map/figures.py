"""The claim map's figures: one effect map per group of conditions, from ``map.json``'s cells.

A cell's colour is its effect towards the claim, scaled to [−1, 1] by :func:`effect` so that
every measure shares one colour bar; its symbol is its (adjusted) verdict
(:mod:`omni_mj.viz.heatmap`). The ladder and the axes are matrices (measures × conditions); the
grids are small multiples, one panel per measure, the grid's two conditions on its axes.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

from omni_mj.paper.map.spec import OPERATING_POINT
from omni_mj.viz.heatmap import effect_matrix, effect_small_multiples

__all__ = ["EFFECT_SCALE", "effect", "figure_names", "grid_axes", "groups", "write_figures"]

RATIO_FULL = math.log(10)
"""A log-ratio measure's full colour: a tenfold ratio (TSMC/SPAC ×10 or ×0.1)."""
SECONDS_FULL = 5.0
"""A difference in seconds at full colour [s]: the 5 s the paper's plots take to settle."""
EFFECT_SCALE = (
    "effect towards the claim, scaled: mean ln(TSMC/SPAC) / ln 10 (a tenfold ratio is full "
    "colour); mean time difference / 5 s; settling (SPAC first − TSMC first) / seeds; "
    "fraction of seeds − threshold, over the distance to 0 or 1"
)


def _clip(x: float) -> float:
    return max(-1.0, min(1.0, x))


def effect(row: dict[str, Any], cell: dict[str, Any]) -> float:
    """The cell's effect in [−1, 1]: +1 the full effect the claim states, −1 its opposite,
    0 none (NaN: not measured)."""
    if "k" in cell and cell.get("n"):
        f, t = cell["k"] / cell["n"], float(cell.get("threshold", row.get("threshold") or 0.5))
        return _clip((f - t) / (1 - t) if f >= t else (f - t) / t)
    if "first" in cell:
        n = cell["first"] + cell["other_first"] + cell["ties"] + cell["neither"]
        return (cell["first"] - cell["other_first"]) / n if n else math.nan
    mean = cell.get("mean")
    if not isinstance(mean, (int, float)) or not math.isfinite(mean):
        return math.nan
    full = RATIO_FULL if row.get("compare") == "log_ratio" else SECONDS_FULL
    return _clip(mean / full)


def _label(row: dict[str, Any]) -> str:
    short = f", {row['short']}" if row.get("short") else ""
    return f"{row['claim_id']} ({row['scenario']}{short})"


def groups(result: dict[str, Any]) -> dict[str, list[str]]:
    """Condition ids by group, in map order (the operating point opens the ladder's group)."""
    out: dict[str, list[str]] = {}
    for c in result["conditions"]:
        group = "ladder" if c["group"] in ("ladder", OPERATING_POINT) else c["group"]
        out.setdefault(group, []).append(c["id"])
    return out


def grid_axes(group: str, ids: list[str]) -> tuple[tuple[str, list[str]], tuple[str, list[str]]]:
    """A grid's two axes ``"n1 × n2"`` and their values, in order of appearance, from its
    condition ids ``"n1 = a, n2 = b"``."""
    n1, n2 = group.split(" × ")
    pattern = re.compile(rf"{re.escape(n1)} = (.+), {re.escape(n2)} = (.+)")
    xs: list[str] = []
    ys: list[str] = []
    for cid in ids:
        m = pattern.fullmatch(cid)
        if m is None:
            raise ValueError(f"{cid!r} is not a condition of the grid {group!r}")
        xs += [m.group(1)] if m.group(1) not in xs else []
        ys += [m.group(2)] if m.group(2) not in ys else []
    return (n1, xs), (n2, ys)


def figure_names(result: dict[str, Any], folder: str = "map_figures") -> dict[str, str]:
    """Group → its figure's file name relative to MAP.md (``map_figures/<slug>.png``)."""
    return {
        group: f"{folder}/{re.sub(r'[^A-Za-z0-9]+', '_', group).strip('_').lower()}.png"
        for group in groups(result)
    }


def write_figures(result: dict[str, Any], folder: Path) -> dict[str, str]:
    """One figure per group of conditions; returns group → file name (relative to MAP.md)."""
    made = figure_names(result, folder.name)
    rows = result["rows"]
    labels = [_label(r) for r in rows]
    for group, ids in groups(result).items():
        path = folder.parent / made[group]
        if " × " in group:
            (xn, xs), (yn, ys) = grid_axes(group, ids)
            cid = {(a, b): f"{xn} = {a}, {yn} = {b}" for a in xs for b in ys}
            effects = [[[effect(r, r["cells"][cid[(a, b)]]) for a in xs] for b in ys] for r in rows]
            verdicts = [[[r["cells"][cid[(a, b)]]["verdict"] for a in xs] for b in ys]
                        for r in rows]  # fmt: skip
            title = f"{group}: one panel per claim measure"
            effect_small_multiples(path, labels, (xn, xs), (yn, ys), effects, verdicts, title,
                                   EFFECT_SCALE)  # fmt: skip
        else:
            effect_matrix(
                path,
                labels,
                ids,
                [[effect(r, r["cells"][c]) for c in ids] for r in rows],
                [[r["cells"][c]["verdict"] for c in ids] for r in rows],
                f"{group}: every claim measure per condition",
                EFFECT_SCALE,
            )
    return made
