"""The claim map's effect maps: colour = effect (RdBu), symbol = verdict, sized for print."""

from __future__ import annotations

import math

import matplotlib as mpl
import numpy as np
import pytest
from matplotlib import image as mpimg

from omni_mj.paper.map.figures import effect, grid_axes
from omni_mj.viz.heatmap import CMAP, DPI, WIDTH_IN, effect_matrix, effect_small_multiples


def _area(img: np.ndarray, rgb: tuple[float, ...]) -> int:
    return int(np.count_nonzero(np.all(np.abs(img - np.array(rgb[:3])) < 2 / 255, axis=-1)))


def test_a_matrix_colours_each_cell_by_its_effect_and_fits_a_printed_page(tmp_path):
    effects = [[1.0, -1.0], [1.0, math.nan]]
    verdicts = [["confirmed", "refuted"], ["confirmed", "not available"]]
    path = effect_matrix(tmp_path / "m.png", ["claim 1", "claim 2"], ["op", "5 ms"], effects,
                         verdicts, "title", "scale")  # fmt: skip
    img = mpimg.imread(path)[..., :3]
    h, w = img.shape[:2]
    assert abs(w - WIDTH_IN * DPI) <= 1 and w <= 2400 and w / h <= 3  # 17 cm at 300 dpi
    cmap = mpl.colormaps[CMAP]
    blue, red = _area(img, cmap(1.0)), _area(img, cmap(0.0))
    # two cells at +1, one at -1 (the colour bar's ends add the same small area to each)
    assert (blue - red) == pytest.approx(red, rel=0.35)


def test_small_multiples_draw_one_panel_per_measure(tmp_path):
    x, y = ("period", ["1", "2"]), ("supply", ["12", "24", "36"])
    effects = [[[0.5, -0.5] for _ in y[1]] for _ in range(5)]
    verdicts = [[["confirmed", "undecided"] for _ in y[1]] for _ in range(5)]
    path = effect_small_multiples(tmp_path / "g.png", [f"m{i}" for i in range(5)], x, y,
                                  effects, verdicts, "title", "scale")  # fmt: skip
    h, w = mpimg.imread(path).shape[:2]
    assert w <= 2400 and 1 / 3 <= w / h <= 3


def test_effect_is_scaled_towards_the_claim():
    frac = {"kind": "fraction", "threshold": 0.9}
    assert effect(frac, {"k": 16, "n": 16, "threshold": 0.9}) == 1.0
    assert effect(frac, {"k": 0, "n": 16, "threshold": 0.9}) == -1.0
    assert effect(frac, {"k": 8, "n": 16, "threshold": 0.5}) == 0.0
    ratio = {"kind": "paired", "compare": "log_ratio"}
    assert effect(ratio, {"mean": math.log(10)}) == pytest.approx(1.0)
    assert effect(ratio, {"mean": -math.log(100)}) == -1.0  # clipped
    times = {"kind": "paired", "compare": "difference"}
    assert effect(times, {"mean": -2.5}) == -0.5
    settle = {"first": 12, "other_first": 3, "ties": 1, "neither": 0}
    assert effect(times, settle) == pytest.approx(9 / 16)
    assert math.isnan(effect(times, {"verdict": "not available"}))


def test_grid_axes_read_the_two_conditions_from_the_ids():
    group = "control period [ms] × supply [V]"
    ids = [f"control period [ms] = {a}, supply [V] = {b}" for a in ("1", "2") for b in ("12", "24")]
    assert grid_axes(group, ids) == (("control period [ms]", ["1", "2"]),
                                     ("supply [V]", ["12", "24"]))  # fmt: skip
    with pytest.raises(ValueError, match="is not a condition of the grid"):
        grid_axes(group, ["operating point"])
