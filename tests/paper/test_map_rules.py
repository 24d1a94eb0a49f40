"""The claim map's exact rules: margins and thresholds in the map file, the exact verdicts,
Benjamini–Hochberg per family, contrasts, and MAP.md's section on them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from omni_mj.errors import ConfigError
from omni_mj.paper.map import rules as map_rules
from omni_mj.paper.map.contrasts import judge_contrasts
from omni_mj.paper.map.judge import settle_times_of
from omni_mj.paper.map.margins import d_margin
from omni_mj.paper.map.render import cell_text, contrasts_section
from omni_mj.paper.map.spec import OPERATING_POINT, Measure, Predicate, _measure, load_map
from omni_mj.paper.stats.exact import FRAGILE
from omni_mj.paper.stats.settling import NEITHER

SPEC = load_map()
CTRLS = ("spac", "tsmc")
PAIRED = {"scenario": "A", "kind": "paired", "metric": "position_rmse_after_settle",
          "compare": "log_ratio", "lower": "spac", "than": "tsmc", "window": "w"}  # fmt: skip
FRACTION = {"scenario": "B", "kind": "fraction", "window": "w",
            "holds": [{"controller": "tsmc", "metric": "position_max_error_after_settle",
                       "at_least": 0.5}]}  # fmt: skip


def test_every_paired_measure_states_a_margin_and_every_fraction_a_threshold():
    for claim in SPEC.claims:
        for m in claim.measures:
            if m.kind == "paired":
                assert m.margin > 0
                if m.compare == "log_ratio":
                    assert d_margin(m.margin, m.compare) == pytest.approx(math.log(1.1))
            else:
                assert m.threshold in (0.5, 0.9)
    assert SPEC.borderline_seeds == 64


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"margin": None}, "margin is required for a paired measure"),
        ({"margin": 2.0}, "at most 1"),
        ({"margin": -0.1}, "margin"),
        ({"threshold": 0.5}, "only used with kind = 'fraction'"),
    ],
)
def test_a_paired_measure_s_margin_is_checked(change, message):
    doc = {**PAIRED, "margin": 0.1, **change}
    doc = {k: v for k, v in doc.items() if v is not None}
    with pytest.raises(ConfigError, match=message):
        _measure(doc, "claims[0].measures[0]", SPEC.scenarios, CTRLS)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({}, "threshold is required for a fraction measure"),
        ({"threshold": 1.0}, "strictly between 0 and 1"),
        ({"threshold": 0.5, "margin": 0.1}, "only used with kind = 'paired'"),
    ],
)
def test_a_fraction_measure_s_threshold_is_checked(change, message):
    with pytest.raises(ConfigError, match=message):
        _measure({**FRACTION, **change}, "claims[3].measures[0]", SPEC.scenarios, CTRLS)


TSMC_LOSES = (Predicate("tsmc", "position_max_error_after_settle", 0.5, None),)
LOSES = Measure("B", "fraction", "w", threshold=0.5, holds=TSMC_LOSES)
RATIO = Measure("A", "paired", "w", metric="position_rmse_after_settle", compare="log_ratio",
                lower="spac", than="tsmc", margin=0.1)  # fmt: skip
FASTER = Measure("A", "paired", "w", metric="convergence_time", never_as_end=True,
                 lower="spac", than="tsmc", margin=0.5)  # fmt: skip


def test_judge_values_for_each_kind():
    f = map_rules.judge_values(LOSES, np.array([1.0] * 13 + [0.0] * 3))
    assert f["verdict"] == FRAGILE and f["seeds_needed"] == 32 and f["test"] == "exact binomial"
    ratio = np.log(np.linspace(1.3, 1.5, 16))  # TSMC/SPAC ×1.3 – ×1.5: beyond the 10 %
    r = map_rules.judge_values(RATIO, ratio)
    assert r["verdict"] == "confirmed" and r["interval"][0] > math.log(1.1)
    near = map_rules.judge_values(RATIO, np.log(np.linspace(0.97, 1.04, 16)))
    assert near["verdict"] == "equivalent"
    # 16 seeds where neither settles: stored d = 0 (20 s − 20 s), or the times themselves
    assert map_rules.judge_values(FASTER, np.zeros(16))["verdict"] == NEITHER
    t_spac, t_tsmc = np.full(16, 2.0), np.full(16, math.nan)  # only SPAC settles
    s = map_rules.judge_values(FASTER, np.full(16, 18.0), t_lower=t_spac, t_than=t_tsmc)
    assert (s["verdict"], s["first"], s["only_one"]) == ("confirmed", 16, 16)


def test_bh_within_a_family_counts_one_experiment_once():
    cells = {
        "a": {"verdict": "confirmed", "p": 0.01},
        "b": {"verdict": "confirmed", "p": 0.04},
        "b again": {"verdict": "confirmed", "p": 0.04},  # the same experiment as b
        "c": {"verdict": "refuted", "p": 0.06 / 1.0},
        "d": {"verdict": NEITHER, "p": math.nan},  # no test
    }
    keys = {"a": 1, "b": 2, "b again": 2, "c": 3, "d": 4}
    got = map_rules.adjust_families(cells, keys)
    # m = 3: 0.01, 0.04, 0.06 → 0.03, 0.06, 0.06 after the step-up
    assert got["a"]["p_adjusted"] == pytest.approx(0.03) and got["a"]["m"] == 3
    assert got["b"]["p_adjusted"] == got["b again"]["p_adjusted"] == pytest.approx(0.06)
    assert got["a"]["adjusted"] == "confirmed"
    assert got["b"]["adjusted"] == got["c"]["adjusted"] == map_rules.FDR_UNDECIDED
    assert got["d"]["adjusted"] == NEITHER


def test_contrasts_are_paired_over_the_seeds():
    k15 = np.array([1.0] * 14 + [0.0] * 2)  # §IV.B: TSMC loses the path at k = 1.5 ...
    k1 = np.array([1.0] * 5 + [0.0] * 11)  # ... and at k = 1, each k = 1 loss also a 1.5 one
    c = map_rules.contrast(LOSES, k15, k1)
    assert (c["b"], c["c"]) == (9, 0) and c["p"] == pytest.approx(2 / 512)
    assert c["p_fisher"] == pytest.approx(0.0032, abs=1e-4)
    # settling: TSMC first in every seed at the base, a tie in every seed at the other
    s = map_rules.contrast(FASTER, np.full(16, -10.0), np.full(16, 0.2))
    assert s["up"] == 16 and s["p"] == pytest.approx(2 / 65536)
    values = {"op": k15, "same": k15, "k1": k1}
    keys = {"op": "x", "same": "x", "k1": "y"}
    rows = map_rules.contrasts(LOSES, values, [("op", "same"), ("op", "k1")], keys)
    assert [r["other"] for r in rows] == ["k1"] and rows[0]["significant"]


def test_settle_times_of_censor_never_and_stopped_runs():
    runs = [
        {"spac": {"status": "completed", "convergence_time": 2.0},
         "tsmc": {"status": "completed", "convergence_time": None}},
        {"spac": {"status": "diverged", "convergence_time": 1.0},
         "tsmc": {"status": "completed", "convergence_time": 3.0}},
    ]  # fmt: skip
    lower, than = settle_times_of(FASTER, runs)
    assert lower[0] == 2.0 and math.isnan(lower[1]) and math.isnan(than[0]) and than[1] == 3.0


def _result() -> dict:
    """A two-condition map of §IV.B's 'TSMC loses' (the spec's second 'uncertain' measure)."""
    k15 = [1.0] * 14 + [0.0] * 2
    k1 = [1.0] * 5 + [0.0] * 11
    cond = "plant mass scale k (F → kF) = 1"
    row = {"claim_id": "uncertain", "measure": 1, "scenario": "B", "kind": "fraction",
           "compare": "", "short": "TSMC loses", "claim": "c", "window": "w",
           "cells": {OPERATING_POINT: {"verdict": "confirmed", "k": 14, "n": 16, "values": k15},
                     cond: {"verdict": "undecided", "k": 5, "n": 16, "values": k1}}}  # fmt: skip
    conditions = [{"id": OPERATING_POINT, "group": OPERATING_POINT}, {"id": cond, "group": "k"}]
    keys = {(OPERATING_POINT, "B"): ("x",), (cond, "B"): ("y",)}
    return {"rows": [row], "conditions": conditions,
            "contrasts": judge_contrasts(SPEC, [row], keys, conditions)}  # fmt: skip


def test_the_iv_b_contrast_is_stated_tested_and_in_map_md():
    """k = 1.5 against k = 1: 9 seeds lose the path only at k = 1.5, none only at k = 1, so
    McNemar's exact p = 2 · 2⁻⁹ = 2/512; a stated contrast that is also a flip."""
    (c,) = _result()["contrasts"]
    assert (c["b"], c["c"]) == (9, 0) and c["p"] == pytest.approx(2 / 512) and c["significant"]
    assert c["kind"] == "flip+stated" and "§IV.B" in c["why"]
    text = "\n".join(contrasts_section(_result()))
    assert "## Contrasts" in text and "McNemar exact p = 0.0039" in text
    assert "1 of 1 significant" in text
    assert contrasts_section({"rows": []}) == []


def test_a_contrast_uses_the_seeds_both_conditions_ran():
    """A condition given 64 seeds against one with 16: the contrast pairs seeds 0–15."""
    base = np.array([1.0] * 14 + [0.0] * 2 + [1.0] * 48)
    other = np.array([1.0] * 5 + [0.0] * 11)
    (row,) = map_rules.contrasts(LOSES, {"a": base, "b": other}, [("a", "b")], {"a": 1, "b": 2})
    assert row["n"] == 16 and (row["b"], row["c"]) == (9, 0)


def test_cell_text_shows_the_adjusted_verdict_and_the_unadjusted_beside_it():
    frac = {"kind": "fraction", "threshold": 0.9}
    cell = {"verdict": "undecided", "unadjusted": "undecided", "k": 16, "n": 16,
            "interval": [0.794, 1.0], "n_seeds": 16}  # fmt: skip
    assert cell_text(frac, cell) == "**undecided** 16/16 [0.79, 1] of 0.9"
    cell = {**cell, "k": 64, "n": 64, "n_seeds": 64, "interval": [0.944, 1.0],
            "verdict": "confirmed", "unadjusted": "confirmed"}  # fmt: skip
    assert cell_text(frac, cell) == "**confirmed** 64/64 [0.94, 1] of 0.9 (64 seeds)"
    paired = {"kind": "paired", "compare": "log_ratio"}
    cell = {"verdict": "undecided (FDR)", "unadjusted": "confirmed",
            "interval": [0.0, math.log(2)], "scatter_limited": True}  # fmt: skip
    assert cell_text(paired, cell) == "**undecided (FDR)** ×[1, 2] ‡ (unadjusted: confirmed)"
    settle = {"kind": "paired", "compare": "difference"}
    cell = {"verdict": "confirmed", "first": 12, "other_first": 3, "ties": 1, "neither": 0}
    assert cell_text(settle, cell) == "**confirmed** 12:3, 1 tie"
    assert cell_text(frac, {"verdict": "not available"}) == "**not available**"


def test_the_map_file_states_its_contrasts_and_rejects_a_bad_one(tmp_path):
    from omni_mj.paper.map.spec import MAP_FILE

    assert (SPEC.contrasts[0].claim_id, SPEC.contrasts[0].measure) == ("uncertain", 1)
    text = MAP_FILE.read_text(encoding="utf-8")
    for key, path in SPEC.scenarios.items():  # the scenario paths, absolute
        text = text.replace(f'{key} = "../{path.name}"', f'{key} = "{path.as_posix()}"')
    bad = text.replace('other = "floor friction μ = 0.3"', 'other = "floor friction μ = 0.4"')
    (tmp_path / "map.toml").write_text(bad, encoding="utf-8")
    with pytest.raises(ConfigError, match=r"contrasts\[1\]\.other must be one of"):
        load_map(tmp_path / "map.toml")


def test_a_borderline_cell_and_its_twins_get_more_seeds_run_once():
    """The operating point's B cells, given 64 seeds, add 48 experiments (the sweep runs each
    once): every condition that is the same experiment (supply 24 V, k = 1.5, …) is judged on
    the same 64 seeds."""
    from omni_mj.paper.map.cells import experiment_keys, map_cells, with_more_seeds
    from omni_mj.paper.map.run import borderline

    cells = map_cells(SPEC)
    row = {"kind": "fraction", "scenario": "B", "cells": {
        OPERATING_POINT: {"unadjusted": "undecided", "seeds_needed": 64},
        "supply [V] = 36": {"unadjusted": "undecided", "seeds_needed": 32},  # an axis: not here
        "ladder 4: + the MuJoCo contact plant": {"unadjusted": "confirmed", "seeds_needed": None},
    }}  # fmt: skip
    more = borderline(SPEC, cells, [row])
    assert more == {(OPERATING_POINT, "B"): 64}
    added, union = with_more_seeds(SPEC, cells, more)
    assert {c.seed for c in added.cells} == set(range(16, 64))
    assert len(set(experiment_keys(added).values())) == 1  # every twin: the same 48 experiments
    assert union.seeds_of(OPERATING_POINT, "B") == tuple(range(64))
    assert union.seeds_of("supply [V] = 24", "B") == tuple(range(64))  # the same experiment
    assert union.seeds_of("supply [V] = 36", "B") == tuple(range(16))
    assert union.seeds_of(OPERATING_POINT, "A") == tuple(range(16))
