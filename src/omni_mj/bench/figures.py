"""The scorecard's and the leaderboard's figures: plain data in, PNGs out (matplotlib's Agg).

Sized like the claim map's (:mod:`omni_mj.viz.heatmap`): 17 cm wide at its DPI, text ≥ 7 pt.
The verdict matrix is the map's effect matrix (colour: the effect towards "the controller is
better", symbol: the verdict); the metric plot draws each contender's median and quartiles per
cell on a log axis; the ranking plot each row's primary metric with its 95 % interval.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from omni_mj.bench.card import Scorecard
from omni_mj.bench.compare import COMPARISONS
from omni_mj.experiment import storage
from omni_mj.viz.heatmap import DPI, FONT_PT, WIDTH_IN, effect_matrix

if TYPE_CHECKING:
    from matplotlib.figure import Figure


__all__ = ["effect_of", "ranking_figure", "scorecard_figures"]

RATIO_FULL = math.log(10)
"""A log-ratio at full colour: tenfold."""
SCALE = (
    "effect towards the controller: mean ln(other/controller) / ln 10 (tenfold is full "
    "colour); settling (first − other first) / seeds; failures (other's − its own) / seeds"
)


def effect_of(row: dict[str, Any]) -> float:
    """A comparison's effect in [−1, 1]: +1 the controller better by the full scale."""
    n = row.get("n_seeds") or row.get("n") or 0
    if row["comparison"] == "failures":
        return (row["k_other"] - row["k"]) / n if n else math.nan
    if row["comparison"] == "settling":
        return (row["first"] - row["other_first"]) / n if n else math.nan
    mean = row.get("mean")
    if not isinstance(mean, (int, float)) or not math.isfinite(mean):
        return math.nan
    return max(-1.0, min(1.0, mean / RATIO_FULL))


def _shown(verdict: str) -> str:
    """The heat map's symbol key (identical failures draw as equivalent)."""
    return "equivalent" if verdict == "no difference" else verdict


def _save(fig: Figure, path: Path) -> Path:
    with storage.atomic_path(path) as tmp, open(tmp, "wb") as fh:
        fig.savefig(fh, format="png", dpi=DPI)
    return path


def verdict_figure(card: Scorecard, path: Path) -> Path:
    """Rows: other contender × comparison; columns: trajectory × condition."""
    columns = [f"{t} / {c.name}" for t in card.suite.trajectories for c in card.suite.conditions]
    by = {(r["against"], r["comparison"], f"{r['trajectory']} / {r['condition']}"): r
          for r in card.comparisons}  # fmt: skip
    rows, effects, verdicts = [], [], []
    for other in card.against:
        for c in COMPARISONS:
            rows.append(f"{other.label}: {c.title}")
            got = [by[(other.label, c.key, col)] for col in columns]
            effects.append([effect_of(r) for r in got])
            verdicts.append([_shown(r["verdict"]) for r in got])
    title = (
        f"{card.controller.label} against each other controller, cell by cell "
        "(✓: the controller better, ✗: worse)"
    )
    return effect_matrix(path, rows, columns, effects, verdicts, title, SCALE)


def metric_figure(card: Scorecard, path: Path, key: str = "rmse", unit: str = "mm",
                  scale: float = 1e3) -> Path:  # fmt: skip
    """Each contender's median (dot) and quartiles (bar) of a metric, per cell, log axis."""
    from matplotlib.figure import Figure

    cells = [(t, c.name) for t in card.suite.trajectories for c in card.suite.conditions]
    labels = [c.label for c in card.contenders]
    fig = Figure(figsize=(WIDTH_IN, WIDTH_IN * 0.5), layout="constrained")
    ax = fig.add_subplot()
    width = 0.8 / max(len(labels), 1)
    for i, label in enumerate(labels):
        xs, ys, lo, hi = [], [], [], []
        for j, (t, cond) in enumerate(cells):
            m = card.summaries[label][t][cond]["metrics"][key]
            if m["median"] is None or m["median"] <= 0:
                continue
            xs.append(j - 0.4 + width * (i + 0.5))
            ys.append(scale * m["median"])
            lo.append(scale * (m["median"] - m["q1"]))
            hi.append(scale * (m["q3"] - m["median"]))
        ax.errorbar(xs, ys, yerr=[lo, hi], fmt="o", ms=2.5, lw=0.8, label=label)
    ax.set_yscale("log")
    ax.set_xticks(range(len(cells)), [f"{t} / {c}" for t, c in cells], rotation=60,
                  ha="right", fontsize=FONT_PT)  # fmt: skip
    ax.tick_params(labelsize=FONT_PT)
    ax.set_ylabel(f"{key} [{unit}] (median, quartiles)", fontsize=FONT_PT)
    ax.grid(alpha=0.3, which="both", axis="y")
    ax.legend(fontsize=FONT_PT, ncols=min(len(labels), 5))
    ax.set_title(f"{card.controller.label}'s scorecard: {key} per cell over "
                 f"{card.suite.seeds} seeds", fontsize=FONT_PT + 1)  # fmt: skip
    return _save(fig, path)


def scorecard_figures(card: Scorecard, folder: Path) -> list[Path]:
    """The verdict matrix and the RMSE plot of a scorecard."""
    folder.mkdir(parents=True, exist_ok=True)
    return [
        verdict_figure(card, storage.inside(folder, "verdicts.png")),
        metric_figure(card, storage.inside(folder, "rmse.png")),
    ]


def ranking_figure(path: Path, family: str, rows: Sequence[dict[str, Any]], what: str) -> Path:
    """One leaderboard table as a forest plot: each row's primary metric and 95 % interval."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(WIDTH_IN, 0.9 + 0.22 * len(rows)), layout="constrained")
    ax = fig.add_subplot()
    for i, r in enumerate(rows):
        y = len(rows) - 1 - i
        value, (lo, hi) = r["score"], r["interval"]
        if value is None:
            continue
        ax.plot([1e3 * (lo or value), 1e3 * (hi or value)], [y, y], color="#555555", lw=1.2)
        ax.plot([1e3 * value], [y], "o", color="#2166ac", ms=4)
    ax.set_yticks(range(len(rows)), [f"{r['rank']}. {r['label']}" for r in reversed(rows)],
                  fontsize=FONT_PT)  # fmt: skip
    ax.set_xscale("log")
    ax.tick_params(labelsize=FONT_PT)
    ax.set_xlabel(f"{what} [mm], 95 % interval", fontsize=FONT_PT)
    ax.grid(alpha=0.3, which="both", axis="x")
    ax.set_title(f"Leaderboard, {family}", fontsize=FONT_PT + 1)
    return _save(fig, path)
