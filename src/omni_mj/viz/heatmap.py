"""Effect maps of verdicts: colour = effect size towards or against a claim, symbol = verdict.

Plain data in, a PNG out (matplotlib's Agg canvas, no display). The claim map
(:mod:`omni_mj.paper.map.figures`) draws one per group of conditions: a matrix (rows = claim
measures, columns = conditions) for the ladder and each axis, and small multiples (one panel
per claim measure, the two conditions on its axes) for each grid.

Both are sized for print: 17 cm wide at :data:`DPI` (≤ 2400 px), text ≥ 7 pt at that width,
aspect ≤ 3:1. The palette is the diverging, colour-blind-safe ``RdBu`` (blue: the effect the
claim states; red: against it; white: none), on an effect already scaled to [−1, 1] by the
caller; the verdict is a symbol (:data:`VERDICT_SYMBOLS`), so colour alone never carries it.
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from omni_mj.experiment import storage

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.colors import Colormap
    from matplotlib.figure import Figure

__all__ = ["DPI", "VERDICT_SYMBOLS", "WIDTH_IN", "effect_matrix", "effect_small_multiples"]

WIDTH_IN = 17 / 2.54
"""Figure width [in]: 17 cm, a printed page's text width."""
DPI = 300
"""Resolution: 17 cm at 300 dpi is 2008 px."""
FONT_PT = 7.0
"""The smallest text [pt] at :data:`WIDTH_IN`."""
CMAP = "RdBu"
VERDICT_SYMBOLS = {
    "confirmed": "✓",
    "refuted": "✗",
    "equivalent": "=",
    "undecided": "",
    "undecided (one seed)": "1",
    "undecided (FDR)": "F",
    "neither settles": "∅",
    "not measured": "·",
    "not available": "",
}
"""The symbol drawn in a cell for its verdict (undecided: none)."""
LEGEND = (
    "✓ confirmed   ✗ refuted   = equivalent   (none) undecided\n"
    "1 one seed decides   F undone by FDR   ∅ neither settles   hatched: not available"
)
WRAP = 100
"""Characters per line of a caption at :data:`FONT_PT` across :data:`WIDTH_IN`."""


def _save(fig: Figure, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    with storage.atomic_path(path) as tmp, open(tmp, "wb") as fh:
        fig.savefig(fh, format="png", dpi=DPI)
    return path


def _cell(ax: Axes, x: float, y: float, effect: float, verdict: str, cmap: Colormap) -> None:
    """One cell at (x, y) of unit size: its colour, hatching and symbol."""
    import matplotlib.patches as mpatches

    missing = verdict == "not available" or not math.isfinite(effect)
    face = "#ffffff" if missing else cmap((effect + 1) / 2)
    ax.add_patch(
        mpatches.Rectangle((x, y), 1, 1, facecolor=face, edgecolor="#888888", linewidth=0.4,
                           hatch="////" if verdict == "not available" else None)
    )  # fmt: skip
    symbol = VERDICT_SYMBOLS.get(verdict, "?")
    if symbol:
        dark = not missing and abs(effect) > 0.6
        ax.text(x + 0.5, y + 0.5, symbol, ha="center", va="center",
                fontsize=FONT_PT + 1, color="white" if dark else "black")  # fmt: skip


def _colorbar(fig: Figure, where: Axes | list[Axes], label: str) -> None:
    import matplotlib as mpl

    norm = mpl.colors.Normalize(-1, 1)
    bar = fig.colorbar(
        mpl.cm.ScalarMappable(norm=norm, cmap=CMAP), ax=where, orientation="horizontal",
        fraction=0.04, pad=0.02, aspect=50,
    )  # fmt: skip
    bar.set_ticks([-1, 0, 1], labels=["against the claim", "no effect", "as claimed"])
    bar.ax.tick_params(labelsize=FONT_PT)
    bar.set_label(textwrap.fill(label, WRAP), fontsize=FONT_PT)


def effect_matrix(
    path: Path,
    rows: Sequence[str],
    columns: Sequence[str],
    effects: Sequence[Sequence[float]],
    verdicts: Sequence[Sequence[str]],
    title: str,
    scale: str,
) -> Path:
    """Rows (claim measures) × columns (conditions): colour = effect, symbol = verdict.

    Args:
        path: Output PNG.
        rows: Row labels, top to bottom.
        columns: Column labels (conditions), left to right.
        effects: ``effects[i][j]`` in [−1, 1] (NaN: none), +1 the full effect the claim states.
        verdicts: ``verdicts[i][j]``: a key of :data:`VERDICT_SYMBOLS`.
        title: What the figure shows.
        scale: How the effect was scaled to [−1, 1] (the colour bar's label).
    """
    import matplotlib as mpl
    from matplotlib.figure import Figure

    n_r, n_c = len(rows), len(columns)
    height = min(WIDTH_IN * 1.2, 1.9 + 0.2 * n_r + 0.09 * max(len(c) for c in columns))
    fig = Figure(figsize=(WIDTH_IN, height), layout="constrained")
    ax = fig.add_subplot()
    cmap = mpl.colormaps[CMAP]
    for i in range(n_r):
        for j in range(n_c):
            _cell(ax, j, n_r - 1 - i, effects[i][j], verdicts[i][j], cmap)
    ax.set(xlim=(0, n_c), ylim=(0, n_r))
    ax.set_xticks([j + 0.5 for j in range(n_c)], columns, rotation=35, ha="right",
                  fontsize=FONT_PT)  # fmt: skip
    ax.set_yticks([n_r - 0.5 - i for i in range(n_r)], rows, fontsize=FONT_PT)
    ax.tick_params(length=0)
    ax.set_title(f"{title}\n{LEGEND}", fontsize=FONT_PT)
    _colorbar(fig, ax, scale)
    return _save(fig, path)


def effect_small_multiples(
    path: Path,
    panels: Sequence[str],
    x: tuple[str, Sequence[str]],
    y: tuple[str, Sequence[str]],
    effects: Sequence[Sequence[Sequence[float]]],
    verdicts: Sequence[Sequence[Sequence[str]]],
    title: str,
    scale: str,
) -> Path:
    """One panel per claim measure over a grid of two conditions.

    Args:
        path: Output PNG.
        panels: Panel titles (claim measures).
        x, y: Each axis's name and its values' labels.
        effects: ``effects[p][iy][ix]`` in [−1, 1] (NaN: none).
        verdicts: ``verdicts[p][iy][ix]``: a key of :data:`VERDICT_SYMBOLS`.
        title: What the figure shows.
        scale: How the effect was scaled to [−1, 1] (the colour bar's label).
    """
    import matplotlib as mpl
    from matplotlib.figure import Figure

    cols = 4
    n_rows = math.ceil(len(panels) / cols)
    nx, ny = len(x[1]), len(y[1])
    height = min(WIDTH_IN * 1.35, 1.2 + n_rows * (0.45 + 0.24 * ny))
    fig = Figure(figsize=(WIDTH_IN, height), layout="constrained")
    axes = fig.subplots(n_rows, cols, squeeze=False)
    cmap = mpl.colormaps[CMAP]
    for p, ax in enumerate(axes.flat):
        if p >= len(panels):
            ax.set_axis_off()
            continue
        for iy in range(ny):
            for ix in range(nx):
                _cell(ax, ix, iy, effects[p][iy][ix], verdicts[p][iy][ix], cmap)
        ax.set(xlim=(0, nx), ylim=(0, ny), aspect="equal")
        ax.set_title(panels[p], fontsize=FONT_PT)
        ax.set_xticks([i + 0.5 for i in range(nx)], x[1], fontsize=FONT_PT)
        ax.set_yticks([i + 0.5 for i in range(ny)], y[1], fontsize=FONT_PT)
        ax.tick_params(length=0, pad=1)
        if p % cols == 0:
            ax.set_ylabel(y[0], fontsize=FONT_PT)
        if p >= len(panels) - cols:
            ax.set_xlabel(x[0], fontsize=FONT_PT)
    fig.suptitle(f"{title}\n{LEGEND}", fontsize=FONT_PT)
    _colorbar(fig, list(axes.flat), scale)
    return _save(fig, path)
