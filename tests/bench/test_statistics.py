"""The benchmark's judgements on hand-made per-seed runs: the truths they must tell.

No simulation here: a run is its metrics document (what a cell records), so each verdict can be
derived by hand from the numbers given.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from omni_mj.bench import compare, ranking
from omni_mj.bench.contenders import Contender
from omni_mj.bench.suite import CONDITIONS, Suite
from omni_mj.bench.summary import LOST_PATH, failed, summarize_cell

SEEDS = 16


def run(rmse: float, *, settle: float | None = 1.0, status: str = "completed", **extra) -> dict:
    """A run's metrics document with the fields the benchmark reads."""
    doc = {
        "status": status,
        "reason": "" if status == "completed" else "controller 'x' raised ValueError",
        "t_end": 20.0,
        "position_rmse_after_settle": rmse,
        "position_max_error_after_settle": 2 * rmse,
        "iae": 3 * rmse,
        "convergence_time": settle,
        "chattering_v_hp_rms": 10 * rmse,
        "chattering_T_hp_rms": [rmse, rmse, 0.0],
        "saturation_fraction_after_settle": 0.1,
        "wheel_off_floor_fraction_after_settle": 0.0,
        "slip_fraction_after_settle": 0.01,
    }
    return doc | extra


def scattered(scale: float, seed: int = 0) -> list[dict]:
    """16 seeds of runs whose RMSE is ``scale`` × a seed's own factor in [0.9, 1.1]."""
    rng = np.random.default_rng(seed)
    return [run(scale * f, settle=1.0 + 0.1 * f) for f in rng.uniform(0.9, 1.1, SEEDS)]


def judged(mine: list[dict], other: list[dict]) -> dict[str, dict]:
    rows = {c.key: compare.compare_cell(c, mine, other) for c in compare.COMPARISONS}
    compare.adjust(rows)
    return rows


def test_a_controller_against_itself_is_equivalent_in_everything():
    """Every paired difference is 0: each metric's interval is [0, 0], inside every margin
    (equivalent, p = 2/2¹⁶ for 16 seeds), settling ties in every seed (equivalent by the exact
    binomial test), and the failures are the same seeds' (no difference)."""
    mine = scattered(0.01)
    rows = judged(mine, mine)
    for key in ("rmse", "max_error", "iae", "chatter_v"):
        assert rows[key]["verdict"] == "equivalent", rows[key]
        assert rows[key]["interval"] == [0.0, 0.0]
    assert rows["settling"]["verdict"] == "equivalent"
    assert rows["settling"]["ties"] == SEEDS
    assert rows["failures"]["verdict"] == compare.NO_DIFFERENCE
    assert {compare.word(r["verdict"]) for r in rows.values()} == {"equivalent", "no difference"}


def test_half_the_error_in_every_seed_is_better_and_the_reverse_worse():
    """The other's RMSE is 2× (within the scatter ±10 %, paired): ln 2 ± 0.2 ≫ ln 1.1."""
    mine, other = scattered(0.01, 1), scattered(0.02, 1)
    assert compare.word(judged(mine, other)["rmse"]["verdict"]) == "better"
    assert compare.word(judged(other, mine)["rmse"]["verdict"]) == "worse"
    ratio = math.exp(judged(mine, other)["rmse"]["mean"])
    assert ratio == pytest.approx(2.0, rel=1e-12)  # the same factors: exactly 2 per seed


def test_five_percent_apart_is_neither_better_nor_worse():
    """A ratio of 1.05 in every seed lies inside the 10 % margin: equivalent."""
    mine = scattered(0.01, 2)
    other = [run(1.05 * r["position_rmse_after_settle"]) for r in mine]
    assert judged(mine, other)["rmse"]["verdict"] == "equivalent"


def test_failures_by_mcnemar_and_out_of_the_metric_comparisons():
    """Ten seeds fail for the controller alone: McNemar's exact p = 2·0.5¹⁰ = 0.00195; the
    failed seeds drop out of the RMSE pairs (6 remain)."""
    other = scattered(0.01, 3)
    mine = [run(0.01, status="failed") if i < 10 else r for i, r in enumerate(other)]
    rows = judged(mine, other)
    assert rows["failures"]["p"] == pytest.approx(2 * 0.5**10)
    assert compare.word(rows["failures"]["verdict"]) == "worse"
    assert rows["failures"]["k"] == 10 and rows["failures"]["k_other"] == 0
    assert rows["rmse"]["n"] == 6


def test_neither_settles_is_a_verdict_of_its_own():
    never = [run(0.2, settle=None) for _ in range(SEEDS)]
    assert judged(never, never)["settling"]["verdict"] == "neither settles"


def test_lost_path_and_incomplete_runs_fail():
    assert not failed(run(0.01))
    assert failed(run(0.01, status="diverged"))
    assert failed(run(0.01, position_max_error_after_settle=LOST_PATH))
    assert failed({"status": "rejected", "reason": "infeasible"})


def test_summary_counts_censored_settling_and_exact_failure_intervals():
    """4 of 16 never settle: the median of the 16 (never as the longest) is the 8th time;
    12 never settle: the median is never. 2 failures of 16: Clopper–Pearson [0.0155, 0.383]."""
    runs = [run(0.01, settle=float(i)) for i in range(12)] + [run(0.01, settle=None)] * 4
    s = summarize_cell(runs)["settling"]
    assert s == {"settled": 12, "n": 16, "median_s": 7.0}
    s = summarize_cell([run(0.01, settle=1.0)] * 4 + [run(0.01, settle=None)] * 12)["settling"]
    assert s["median_s"] is None
    f = summarize_cell([run(0.01, status="diverged")] * 2 + [run(0.01)] * 14)["failures"]
    assert f["k"] == 2
    assert f["interval"] == pytest.approx([0.0155, 0.3835], abs=1e-4)


def _board(scales: dict[str, float]) -> list[dict]:
    suite = Suite("fast", ("circle",), CONDITIONS[:1], SEEDS, 3.0, 1.0)
    runs = {}
    for label, scale in scales.items():
        for s, r in enumerate(scattered(scale, 4)):
            runs[(label, "circle", CONDITIONS[0].name, s)] = r
    contenders = [Contender(label, label, {}, "bundled") for label in scales]
    return ranking.rank_families(suite, contenders, runs)


def test_the_ranking_orders_by_the_geometric_mean_with_paired_neighbours():
    """b (2 mm) before a (5 mm) before c (5.1 mm): b is ahead of a (×2.5 in every seed), a is
    equivalent to c (2 %, inside the 10 % margin); each interval holds its score."""
    (table,) = _board({"a": 0.005, "b": 0.002, "c": 0.0051})
    rows = table["rows"]
    assert [r["label"] for r in rows] == ["b", "a", "c"]
    assert [r["rank"] for r in rows] == [1, 2, 3]
    for r in rows:
        assert r["interval"][0] <= r["score"] <= r["interval"][1]
    assert rows[0]["vs_next"]["verdict"] == "confirmed"
    assert rows[0]["vs_next"]["ratio"] == pytest.approx(2.5)
    assert rows[1]["vs_next"]["verdict"] == "equivalent"
    assert rows[2]["vs_next"] is None


def test_a_failed_seed_counts_as_one_metre():
    runs = {("x", "circle", CONDITIONS[0].name, s): run(0.001, status="failed") for s in range(6)}
    suite = Suite("fast", ("circle",), CONDITIONS[:1], 6, 3.0, 1.0)
    score = ranking.seed_scores(runs, "x", suite, [CONDITIONS[0].name])
    np.testing.assert_allclose(np.exp(score), ranking.FAILED_RMSE)
