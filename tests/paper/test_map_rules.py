"""The claim map's exact rules: margins and thresholds in the map file, the exact verdicts,
Benjamini–Hochberg per family, contrasts, and MAP.md's section on them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from omni_mj.errors import ConfigError
from omni_mj.paper import map_rules
from omni_mj.paper.exact import FRAGILE
from omni_mj.paper.map_exact import judge_exact, settle_times_of
from omni_mj.paper.map_margins import d_margin
from omni_mj.paper.map_report import exact_section
from omni_mj.paper.map_spec import OPERATING_POINT, Measure, Predicate, _measure, load_map
from omni_mj.paper.settling import NEITHER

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
            "exact": judge_exact(SPEC, [row], keys, conditions)}  # fmt: skip


def test_judge_exact_and_its_section_in_map_md():
    result = _result()
    cells = result["exact"]["rows"][0]["cells"]
    assert cells[OPERATING_POINT]["adjusted"] == "confirmed"
    (flip,) = result["exact"]["contrasts"]
    assert flip["p"] == pytest.approx(2 / 512) and flip["significant"]
    text = "\n".join(exact_section(result))
    assert "The exact rules beside the present verdicts" in text
    assert "1 of 1 significant" in text
    assert exact_section({"rows": []}) == []


def test_present_p_inverts_the_present_intervals():
    from omni_mj.paper.map_rejudge import present_p

    frac = {"kind": "fraction"}
    # 12/16: z = (0.75 − 0.5) / √(0.25/16) = 2 → p = 0.0455 (Wilson lower bound 0.505 > 0.5)
    assert present_p(frac, {"k": 12, "n": 16, "values": []}) == pytest.approx(0.0455, abs=1e-4)
    paired = {"kind": "paired"}
    assert present_p(paired, {"values": [1.0] * 16}) == 0.0  # every resample above 0
    assert math.isnan(present_p(paired, {"verdict": "not available"}))


def test_rejudge_reports_the_iv_b_contrast():
    from omni_mj.paper.map_rejudge import rejudge

    conds = ["plant mass scale k (F → kF) = 1", "plant mass scale k (F → kF) = 1.5",
             "floor friction μ = 1", "floor friction μ = 0.3"]  # fmt: skip
    values = {conds[0]: [1.0] * 5 + [0.0] * 11, conds[1]: [1.0] * 14 + [0.0] * 2,
              conds[2]: [1.0] * 14 + [0.0] * 2, conds[3]: [1.0] * 16}  # fmt: skip
    values[OPERATING_POINT] = values[conds[1]]
    cells = {c: {"verdict": "confirmed" if sum(v) > 12 else "undecided", "k": int(sum(v)),
                 "n": 16, "values": v} for c, v in values.items()}  # fmt: skip
    row = {"claim_id": "uncertain", "measure": 1, "scenario": "B", "kind": "fraction",
           "compare": "", "short": "TSMC loses", "cells": cells}  # fmt: skip
    conditions = [{"id": c, "group": "axis"} for c in [OPERATING_POINT, *conds]]
    text = "\n".join(rejudge({"rows": [row], "conditions": conditions}, SPEC))
    assert "k = 1.5 against k = 1: 14/16 against 5/16 seeds" in text
    assert "McNemar exact p = 0.003906 (Fisher, as if independent: p = 0.003189)" in text


def test_the_measures_the_next_run_adds_parse(tmp_path):
    """The map file's "#~ " lines (settle bands, IAE, high-passed amplitudes) are valid
    measures once uncommented, on metrics every run now records."""
    from omni_mj.paper.map_spec import MAP_FILE

    text = MAP_FILE.read_text(encoding="utf-8")
    for key, path in SPEC.scenarios.items():  # the scenario paths, absolute
        text = text.replace(f'{key} = "../{path.name}"', f'{key} = "{path.as_posix()}"')
    text = "\n".join(line.removeprefix("#~ ") for line in text.splitlines())
    (tmp_path / "map.toml").write_text(text, encoding="utf-8")
    spec = load_map(tmp_path / "map.toml")
    shorts = {m.short for c in spec.claims for m in c.measures}
    assert {"2 cm", "3 cm", "7 cm", "10 cm", "IAE", "T RMS > 5 Hz", "V RMS > 5 Hz"} <= shorts
    faster = next(c for c in spec.claims if c.id == "faster")
    assert [m.components for m in faster.measures[1:]] == [(0,), (1,), (3,), (4,)]
