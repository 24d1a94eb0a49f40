"""Heat maps of verdicts: rows (claims) × columns (conditions), colour = verdict, text = interval.

Plain data in, a PNG out (matplotlib's Agg canvas, no display): the claim map
(:mod:`omni_mj.paper.map_report`) draws one per group of conditions.
"""

from __future__ import annotations

from pathlib import Path

from omni_mj.experiment import storage

__all__ = ["VERDICT_COLOURS", "verdict_heatmap"]

VERDICT_COLOURS = {
    "confirmed": "#4daf4a",
    "refuted": "#e41a1c",
    "undecided": "#ffd92f",
    "not measured": "#dddddd",
    "not available": "#ffffff",
}
"""Fill colour of each verdict (colour-blind-safe enough with the text in the cell)."""


def verdict_heatmap(
    path: Path,
    rows: list[str],
    columns: list[str],
    verdicts: list[list[str]],
    texts: list[list[str]],
    title: str,
) -> Path:
    """Draw a verdict grid and save it as PNG.

    Args:
        path: Output file.
        rows: Row labels (claim — window), top to bottom.
        columns: Column labels (conditions), left to right.
        verdicts: ``verdicts[i][j]`` of row i, column j: a key of :data:`VERDICT_COLOURS`.
        texts: The text in each cell (the interval), same shape.
        title: Figure title (state what the colour and the text mean).
    """
    import matplotlib.patches as mpatches
    from matplotlib.figure import Figure

    n_r, n_c = len(rows), len(columns)
    fig = Figure(figsize=(5.4 + 1.05 * n_c, 1.8 + 0.55 * n_r), dpi=110, layout="constrained")
    ax = fig.add_subplot()
    for i in range(n_r):
        for j in range(n_c):
            v = verdicts[i][j]
            ax.add_patch(
                mpatches.Rectangle(
                    (j, n_r - 1 - i), 1, 1, facecolor=VERDICT_COLOURS.get(v, "#ffffff"),
                    edgecolor="#888888", hatch="//" if v == "not available" else None,
                )
            )  # fmt: skip
            ax.text(j + 0.5, n_r - 0.5 - i, texts[i][j], ha="center", va="center", fontsize=6)
    ax.set(xlim=(0, n_c), ylim=(0, n_r))
    ax.set_xticks([j + 0.5 for j in range(n_c)], columns, rotation=40, ha="right", fontsize=7)
    ax.set_yticks([n_r - 0.5 - i for i in range(n_r)], rows, fontsize=7)
    ax.tick_params(length=0)
    handles = [mpatches.Patch(facecolor=c, edgecolor="#888888", label=v)
               for v, c in VERDICT_COLOURS.items()]  # fmt: skip
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7)
    ax.set_title(title, fontsize=8)
    path.parent.mkdir(parents=True, exist_ok=True)
    with storage.atomic_path(path) as tmp, open(tmp, "wb") as fh:
        fig.savefig(fh, format="png")
    return path
