"""The verdict heat map: one cell per row × column, filled with the verdict's colour."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib import colors
from matplotlib import image as mpimg

from omni_mj.viz.heatmap import VERDICT_COLOURS, verdict_heatmap


def test_heatmap_cells_carry_the_verdict_colours(tmp_path):
    verdicts = [["confirmed", "refuted"], ["undecided", "confirmed"]]
    path = verdict_heatmap(tmp_path / "h.png", ["claim 1", "claim 2"], ["op", "5 ms"],
                           verdicts, [["", ""], ["", ""]], "title")  # fmt: skip
    img = mpimg.imread(path)[..., :3]
    area = {
        v: np.count_nonzero(np.all(np.abs(img - colors.to_rgb(c)) < 2 / 255, axis=-1))
        for v, c in VERDICT_COLOURS.items()
        if v != "not available"  # white, like the background
    }
    # two confirmed cells, one refuted, one undecided (plus a small legend patch each)
    assert area["confirmed"] / area["refuted"] == pytest.approx(2.0, rel=0.1)
    assert area["undecided"] / area["refuted"] == pytest.approx(1.0, rel=0.1)
    assert area["not measured"] < 0.1 * area["refuted"]  # only its legend patch
