"""The committed reproduction report is checkable: a fast recomputation agrees with it."""

from __future__ import annotations

import copy
import math

import pytest

from omni_mj import cli
from omni_mj.experiment import config, storage
from omni_mj.paper.report import reproduce
from omni_mj.paper.report.claims import verdicts
from omni_mj.paper.report.render import render
from omni_mj.robot.params import Params


def test_committed_report_exists_and_names_every_claim():
    claims = storage.read_json(reproduce.report_dir() / "claims.json")["claims"]
    text = (reproduce.report_dir() / "REPORT.md").read_text(encoding="utf-8")
    assert len(claims) >= 6
    for row in claims:
        assert row["verdict"] in ("confirmed", "refuted", "partly")
        assert row["claim"] in text
    for key in ("A", "B"):
        assert (reproduce.report_dir() / f"figures_{key}" / "paths.png").is_file()
        for name in ("paths", "generalized_forces"):  # the paper's figures in its own world
            assert (reproduce.report_dir() / f"figures_{key}_rung0" / f"{name}.png").is_file()
            assert f"](figures_{key}_rung0/{name}.png)" in text
    assert "## The paper's own world beside the MuJoCo plant" in text


def test_the_papers_world_is_the_maps_rung_0():
    """Rung 0 of the claim map's ladder: the ode plant, no voltage limit, 0.2 ms control and
    physics, no noise, SPAC and TSMC, from the scenario's own start pose (no scatter)."""
    for key in ("A", "B"):
        cfg = reproduce.paper_world_config(key)
        scenario = config.load(cli.EXPERIMENTS_DIR / reproduce.SCENARIOS[key])
        assert (cfg.plant.backend, cfg.plant.supply_voltage) == ("ode", math.inf)
        assert cfg.timing.control_period == cfg.timing.physics_step == 0.0002
        assert cfg.timing.duration == scenario.timing.duration
        assert cfg.disturbances.noise_std().tolist() == [0.0] * 10
        assert [c.label for c in cfg.controllers] == ["spac", "tsmc"]
        assert (cfg.initial, cfg.metrics, cfg.nominal) == (
            scenario.initial, scenario.metrics, scenario.nominal)  # fmt: skip
        mass = (cfg.plant.base_mass_scale, scenario.plant.base_mass_scale)
        assert mass == ((1.0, 1.0) if key == "A" else (1.5, 1.5))


def test_the_report_sets_the_papers_world_beside_the_contact_plant():
    numbers = _all_confirmed()
    committed = storage.read_json(reproduce.report_dir() / "claims.json")
    numbers["validation"] = committed["validation"]
    numbers["scenarios"]["A"]["_setup"]["plant"] = {"supply_voltage": 24.0, "ode_model": "derived"}
    numbers["paper_world"] = copy.deepcopy(numbers["scenarios"])
    world = numbers["paper_world"]["A"]
    world["_setup"] = {**world["_setup"], "timing": {"control_period": 0.0002, "duration": 20.0}}
    world["spac"] = {**world["spac"], "position_rmse_after_settle": 0.0042,
                     "chattering_T_per_s": [10.0, 20.0, 30.0]}  # fmt: skip
    numbers["claims"] = verdicts(numbers)
    text = render(numbers)
    assert "rung 0 (MAP.md): the derived model integrated by RK4 as the plant" in text
    assert "a 0.2 ms control period, no noise" in text
    assert "the scenarios above (rollers and contact, 1 ms, 24 V)." in text
    row = next(line for line in text.splitlines() if line.startswith("| A | spac |"))
    assert row.startswith("| A | spac | 0.0042 / 0.01 |") and row.endswith("| 30 / 3 |")
    assert (
        "![B paths, rung 0](figures_B_rung0/paths.png) | ![B paths, MuJoCo](figures_B/paths.png)"
        in text
    )


@pytest.mark.slow  # two 20 s runs
def test_fast_check_reproduces_the_committed_numbers():
    """Scenario A's SPAC and TSMC recomputed now agree with claims.json within the tolerances."""
    assert reproduce.check(fast=True) == []


def test_check_detects_a_disagreement():
    old = {"A": {"spac": {"position_rmse_after_settle": 0.034, "status": "completed"}}}
    same = {"A": {"spac": {"position_rmse_after_settle": 0.0345, "status": "completed"}}}
    off = {"A": {"spac": {"position_rmse_after_settle": 0.040, "status": "diverged"}}}
    assert reproduce.compare(old, same) == []
    diffs = reproduce.compare(old, off)
    assert len(diffs) == 2
    assert "committed 0.034, now 0.04" in diffs[0]


def _m(**kw):
    base = dict.fromkeys(reproduce.KEYS, 0.0)
    base.update(status="completed", convergence_time=math.nan, chattering_T_per_s=[0.0] * 3,
                s_norm_bound=math.sqrt(3 / 200), position_rmse_last_half=math.nan,
                slip_threshold=0.02, convergence_time_bands=[], convergence_bands=[],
                chattering_T_hp_rms=[None] * 3)  # fmt: skip
    base.update(kw)
    return base


def _all_confirmed():
    """Synthetic numbers for which every claim's rule says "confirmed"."""
    setup = {
        "settle_time": 5.0,
        "timing": {"control_period": 0.001, "duration": 20.0},
        "reference": {"kind": "circle", "radius": 1.0, "rate": 0.5},
        "q0": [0.5, 0.5, 0.5],
    }
    params = {"plant": Params.table1().to_dict(), "table1": Params.table1().to_dict()}
    feasibility = {"traction_limit": 40.0, "peak_traction": 2.0}
    return {
        "scenarios": {
            "A": {
                "spac": _m(convergence_time=1.0, position_rmse_after_settle=0.01,
                           chattering_v_per_s=1.0, chattering_T_per_s=[1.0, 2.0, 3.0],
                           s_bound_fraction_after_settle=1.0, s_norm_max_after_settle=0.1),
                "tsmc": _m(convergence_time=2.0, position_rmse_after_settle=0.02,
                           chattering_v_per_s=5.0, chattering_T_per_s=[5.0, 6.0, 7.0]),
                "tsmc_aw": _m(position_rmse_after_settle=0.015),
                "_cost_us": {"spac": 10.0, "tsmc": 8.0, "tsmc_aw": 8.0, "rbf_smc": 5000.0},
                "_setup": setup, "_params": params, "_feasibility": feasibility,
            },
            "B": {
                "spac": _m(position_max_error_after_settle=0.02, s_bound_fraction_after_settle=1.0),
                "tsmc": _m(position_max_error_after_settle=2.0),
                "tsmc_aw": _m(position_max_error_after_settle=1.0),
                "_cost_us": {"spac": 10.0, "tsmc": 8.0, "tsmc_aw": 8.0},
                "_setup": setup, "_params": params, "_feasibility": feasibility,
            },
        },
        "validation": {"models": {
            "paper/mjcf": {"nrmse": {"overall": 0.05}, "skew": {"max_positive": -0.1}},
            "derived/mjcf": {"nrmse": {"overall": 0.04}, "skew": {"max_positive": -2.0}},
        }},
        "cost": {"spac": {"median_us": 10.0}, "rbf_smc": {"median_us": 5000.0}},
        "drift": {
            "spac": {"t_half": 60.0, "t_end": 120.0, "phi_hat_at_60s": 100.0,
                     "phi_hat_final": 100.5, "growth_last_half": 0.5,
                     "position_rmse_after_settle": 0.03},
            "spac_leak": {"t_half": 60.0, "t_end": 120.0, "phi_hat_at_60s": 10.0,
                          "phi_hat_final": 10.01, "growth_last_half": 0.01,
                          "position_rmse_after_settle": 0.02},
        },
    }  # fmt: skip


def _set(numbers, path, value):
    *keys, last = path.split(".")
    d = numbers
    for k in keys:
        d = d[k]
    d[last] = value


def test_verdict_rules_follow_the_numbers():
    rows = verdicts(_all_confirmed())
    assert [r["verdict"] for r in rows] == ["confirmed"] * 7
    why = [r["why"] for r in rows]
    assert "SPAC stays within 5 cm from 1 s, TSMC from 2 s" in why[0] and "2× smaller" in why[0]
    assert "5× less in x and 3× less in y" in why[1] and "voltages vary 5× less" in why[1]
    assert "TSMC as specified loses the path (max 2 m > 0.5 m)" in why[2]
    assert "stays within the bound 100 % (A) and 100 % (B)" in why[3]
    assert "500× as much as SPAC" in why[4] and "RBF-SMC exceeds the 1 ms" in why[4]
    assert "stays ≤ 0" in why[5] and "within 0.2" in why[5]
    assert "grows only 0.5 %" in why[6] and "σ-leakage" not in why[6]
    notes = [r["variants"] for r in rows]
    assert "TSMC with conditional integration (anti-windup) loses the path (max 1 m)" in notes[2]
    assert "tsmc_aw keeps it" in notes[2]  # in place of TSMC it loses the path too
    assert "With σ-leakage the position RMSE is 0.02 m; φ̂ levels off" in notes[6]
    assert notes[4] == notes[5] == ""  # the cost and the model: no variant is read
    # Without T's total variation (a law that logs no T: NaN, null in JSON) it is not judged.
    no_t = _all_confirmed()
    no_t["scenarios"]["A"]["spac"]["chattering_T_per_s"] = [None] * 3
    assert verdicts(no_t)[1]["verdict"] == "not measured"


CASES = [
    # (claim index, changes, verdict, phrases its "why" must contain, phrases it must not)
    (
        0,
        {
            "scenarios.A.spac.convergence_time": 3.0,
            "scenarios.A.spac.position_rmse_last_half": 0.03,
            "scenarios.A.tsmc.position_rmse_last_half": 0.0001,
            "scenarios.A._setup.timing.duration": 20.0,
        },
        "refuted",
        [
            "SPAC's RMSE for t ≥ 5 s is 2× smaller (0.01 m against 0.02 m), but only through "
            "TSMC's transient: for t ≥ 10 s TSMC's RMSE is 300× smaller",
        ],
        ["smaller too"],
    ),
    (
        0,
        {
            "scenarios.A.spac.position_rmse_last_half": 0.001,
            "scenarios.A.tsmc.position_rmse_last_half": 0.002,
            "scenarios.A._setup.timing.duration": 20.0,
        },
        "confirmed",
        ["and for t ≥ 10 s SPAC's is smaller too (0.001 m against TSMC's 0.002 m)"],
        ["transient"],
    ),
    (
        0,
        {
            "scenarios.A.spac.position_rmse_last_half": 0.003,
            "scenarios.A.tsmc.position_rmse_last_half": 0.002,
        },
        "partly",
        ["but only through TSMC's transient: for t ≥ 10 s TSMC's RMSE is 1.5×"],
        [],
    ),
    (
        0,
        {
            "scenarios.A.spac.convergence_time": 3.0,
            "scenarios.A.spac.position_rmse_after_settle": 0.04,
        },
        "refuted",
        [
            "TSMC stays within 5 cm first (2 s against SPAC's 3 s)",
            "TSMC's RMSE for t ≥ 5 s is smaller",
        ],
        ["SPAC's RMSE"],
    ),
    (
        0,
        {
            "scenarios.A.spac.convergence_time": math.nan,
            "scenarios.A.spac.saturation_fraction_after_settle": 0.8,
        },
        "partly",
        [
            "SPAC never stays within 5 cm, TSMC does from 2 s",
            "clipped at ±24 V in 80 % of the wheel-steps",
            "2× smaller",
        ],
        ["TSMC's RMSE"],
    ),
    (
        0,
        {"scenarios.A.spac.position_rmse_after_settle": 0.03},
        "partly",
        [
            "SPAC stays within 5 cm from 1 s",
            "TSMC's RMSE for t ≥ 5 s is smaller (0.02 m against SPAC's 0.03 m)",
        ],
        [],
    ),
    (
        1,
        {
            "scenarios.A.spac.chattering_T_per_s": [50.0, 60.0, 1.0],
            "scenarios.A.spac.chattering_v_per_s": 50.0,
        },
        "refuted",
        ["10× more in x and 10× more in y", "voltages vary 10× more"],
        ["less"],
    ),
    (
        1,
        {"scenarios.A.spac.chattering_T_per_s": [1.0, 60.0, 1.0]},
        "partly",
        ["5× less than TSMC's in x but 10× more in y", "voltages vary 5× less"],
        [],
    ),
    (
        1,
        {
            "scenarios.A.spac.chattering_T_per_s": [50.0, 60.0, 1.0],
            "scenarios.A.spac.saturation_fraction_after_settle": 0.9,
            "scenarios.A.spac.phi_hat_final": 5000.0,
        },
        "refuted",
        ["more in x", "φ̂ (final 5e+03)", "clipped at ±24 V in 90 % of the wheel-steps"],
        [],
    ),
    (
        2,
        {"scenarios.B.tsmc_aw.position_max_error_after_settle": 0.001},
        "confirmed",  # the rule judges the printed TSMC; anti-windup explains, in the note
        ["loses the path (max 2 m > 0.5 m)"],
        ["wind", "anti-windup"],
    ),
    (
        2,
        {"scenarios.B.tsmc.position_max_error_after_settle": 0.3},
        "refuted",
        ["TSMC does not lose the path (max 0.3 m ≤ 0.5 m)"],
        ["SPAC does not"],
    ),
    (
        2,
        {"scenarios.B.spac.position_max_error_after_settle": 0.2},
        "refuted",
        ["SPAC does not stay on it (max 0.2 m ≥ 0.1 m)"],
        ["TSMC does not"],
    ),
    (
        3,
        {"scenarios.A.spac.s_bound_fraction_after_settle": 0.5},
        "partly",
        ["within the bound only 50 % (A) and 100 % (B)"],
        ["stays within the bound"],
    ),
    (
        3,
        {
            "scenarios.A.spac.s_bound_fraction_after_settle": 0.0,
            "scenarios.B.spac.s_bound_fraction_after_settle": 0.0,
            "scenarios.A.spac.s_norm_max_after_settle": 1.224744871391589,
            "scenarios.A.spac.saturation_fraction_after_settle": 0.8,
            "validation.models.paper/mjcf.skew.max_positive": 0.1,
        },
        "refuted",
        [
            "only 0 % (A) and 0 % (B)",
            "10× the bound",
            "clipped at ±24 V in 80 % of the wheel-steps",
            "fails for the paper's C (max +0.1",
        ],
        [],
    ),
    (4, {"cost.rbf_smc.median_us": 15.0}, "refuted", ["only 1.5× as much"], []),
    (
        4,
        {"cost.rbf_smc.median_us": 50.0},
        "refuted",  # 5× the cost, but both fit in the period: real time does not separate them
        ["costs 5× as much", "at most 5 % of the 1 ms", "does not separate them"],
        ["only"],
    ),
    (
        5,
        {"validation.models.derived/mjcf.skew.max_positive": 0.2},
        "confirmed",
        ["violates the inequality (max +0.2"],
        ["too"],
    ),
    (4, {"cost.rbf_smc.median_us": 8.0}, "refuted", ["no more than SPAC (0.8×"], ["only"]),
    (
        4,
        {"cost.rbf_smc.median_us": 5000.0},
        "confirmed",
        ["500× as much", "RBF-SMC exceeds the 1 ms"],
        [],
    ),
    (
        5,
        {"validation.models.paper/mjcf.skew.max_positive": 0.1},
        "partly",
        ["reaches +0.1 1/s", "NRMSE 0.05 (within 0.2)"],
        ["stays ≤ 0"],
    ),
    (
        5,
        {"validation.models.paper/mjcf.nrmse.overall": 0.7},
        "partly",
        ["stays ≤ 0", "NRMSE 0.7 (above 0.2)"],
        [],
    ),
    (
        5,
        {
            "validation.models.paper/mjcf.skew.max_positive": 0.1,
            "validation.models.paper/mjcf.nrmse.overall": 0.7,
            "validation.models.derived/mjcf.skew.max_positive": 0.2,
        },
        "refuted",
        ["reaches +0.1", "above 0.2", "violates the inequality too"],
        ["satisfies"],
    ),
    (
        6,
        {"drift.spac.growth_last_half": 5.0, "drift.spac.phi_hat_final": 105.0},
        "partly",
        ["still grows 5 % over the last 60 s (100 → 105)"],
        ["still growing", "σ-leakage"],
    ),
    (
        6,
        {
            "drift.spac.growth_last_half": 100.0,
            "drift.spac.phi_hat_final": 200.0,
            "drift.spac_leak.growth_last_half": 10.0,
            "drift.spac_leak.phi_hat_final": 20.0,
        },
        "refuted",
        ["grows 100 % over the last 60 s (100 → 200)"],
        ["levels off", "σ-leakage"],
    ),
]


# The contact mechanisms in the cause sentences (omni_mj.paper.report.causes): slip against the
# traction limit (Table I's stall force: Kt n Vs / (Ra r) = 0.0259·22·24 / (0.611·0.1) = 224 N),
# wind-up under saturation, a wheel off the floor.
_B_AW_TRACKS = {"scenarios.B.tsmc_aw.position_max_error_after_settle": 0.001}
_B_SLIPS = {
    "scenarios.B.tsmc.slip_fraction_before_settle": 0.4,
    "scenarios.B.tsmc.slip_fraction_after_settle": 0.1,
}
_B_SATURATED = {"scenarios.B.tsmc.saturation_fraction_after_settle": 0.9}
_A_HOPS = {
    "scenarios.A.spac.wheel_off_floor_fraction_after_settle": 0.92,
    "scenarios.A.tsmc.wheel_off_floor_fraction_after_settle": 0.08,
    "scenarios.A.spac.max_tilt_after_settle_deg": 0.48,
}
_HOP = (
    "a wheel is off the floor in 92 % of the control steps for t ≥ 5 s (TSMC's: 8 %), "
    "tilt at most 0.48°"
)
CONTACT_CASES = [
    (
        2,
        {**_B_AW_TRACKS, **_B_SLIPS, **_B_SATURATED,
         "scenarios.B.tsmc_aw.slip_fraction_before_settle": 0.05},
        "confirmed",
        [
            "TSMC's wheels slip on 40 % of the wheel-steps for t < 5 s and 10 % for t ≥ 5 s "
            "(|slip| > 20 mm/s; the traction limit of the wheel closest to slipping is 40 N "
            "(μ N_k) against a stall force of 224 N per wheel, so the motors can break traction), "
            "its voltage request is clipped at ±24 V in 90 % of the wheel-steps for t ≥ 5 s",
            "and a wheel is off the floor in 0 % of the control steps for t ≥ 5 s",
        ],
        ["hopping", "winds up", "so the loss"],
    ),
    (
        2,
        {**_B_AW_TRACKS, **_B_SLIPS, "scenarios.A._feasibility.traction_limit": 300.0,
         "scenarios.B._feasibility": {"traction_limit": 300.0, "peak_traction": 2.0},
         "scenarios.B.tsmc.wheel_off_floor_fraction_after_settle": 0.5},
        "confirmed",
        ["300 N (μ N_k) against a stall force of 224 N per wheel, so a stalled motor alone cannot",
         "alone cannot), and a wheel is off the floor in 50 %"],
        ["clipped", "winds up"],
    ),
    (2, {}, "confirmed", ["TSMC's wheels slip on 0 %"], ["so the loss"]),
    (
        2,
        {**_B_AW_TRACKS, "scenarios.B.tsmc.slip_fraction_before_settle": None,
         "scenarios.B.tsmc.wheel_off_floor_fraction_after_settle": None},
        "confirmed",  # a claims.json without the contact numbers: only what is measured is said
        ["SPAC stays on it (max 0.02 m < 0.1 m)."],
        ["slip", "floor", "winds up"],
    ),
    (
        1,
        {**_A_HOPS, "scenarios.A.spac.chattering_T_per_s": [50.0, 60.0, 1.0],
         "scenarios.A.spac.saturation_fraction_after_settle": 0.9},
        "refuted",
        [f"Its ±24 V bang-bang makes the chassis hop: {_HOP}."],
        [],
    ),
    (
        1,
        {**_A_HOPS, "scenarios.A.spac.chattering_T_per_s": [50.0, 60.0, 1.0],
         "scenarios.A.spac.saturation_fraction_after_settle": 0.9,
         "scenarios.A.spac.wheel_off_floor_fraction_after_settle": 0.2},
        "refuted",
        ["clipped at ±24 V in 90 %"],
        ["hop"],  # 20 % of the steps is not hopping (HOPS = 25 %)
    ),
    (
        0,
        {**_A_HOPS, "scenarios.A.spac.position_rmse_last_half": 0.03,
         "scenarios.A.tsmc.position_rmse_last_half": 0.0001},
        "partly",
        ["SPAC's larger steady-state error comes with its chattering command making the "
         f"chassis hop: {_HOP}."],
        [],
    ),
    (
        0,
        {**_A_HOPS, "scenarios.A.spac.position_rmse_last_half": 0.001,
         "scenarios.A.tsmc.position_rmse_last_half": 0.002},
        "confirmed",
        ["smaller too"],
        ["hop"],  # SPAC's steady state is the smaller one: its hopping explains nothing
    ),
]  # fmt: skip


# What the variants' notes say (omni_mj.paper.report.variant_notes): the verdict a variant would
# give
# in place of its printed controller, and the mechanism its one change isolates. The verdict is
# the printed controllers' in every case.
VARIANT_CASES = [
    (
        2,
        {**_B_AW_TRACKS, **_B_SLIPS, **_B_SATURATED,
         "scenarios.B.tsmc_aw.slip_fraction_before_settle": 0.05},
        "confirmed",
        [
            "In place of its printed controller, tsmc_aw would make it refuted.",
            "TSMC with conditional integration (anti-windup) stays on the path (max 0.001 m): the "
            "printed TSMC's integrator winds up while its voltage request is clipped at ±24 V in "
            "90 % of the wheel-steps for t ≥ 5 s",
            "so the loss is wind-up under saturation and slip together (with anti-windup the "
            "wheels slip on 5 % of the wheel-steps for t < 5 s and 0 % for t ≥ 5 s",
        ],
        ["hopping", "not slip"],
    ),
    (
        2,
        {**_B_AW_TRACKS, **_B_SATURATED, "scenarios.B.tsmc.slip_fraction_before_settle": 0.01},
        "confirmed",
        ["so the loss is TSMC's integrator wind-up under saturation, not slip"],
        ["together"],
    ),
    (
        2,
        {**_B_AW_TRACKS, **_B_SLIPS, "scenarios.A._feasibility.traction_limit": 300.0,
         "scenarios.B._feasibility": {"traction_limit": 300.0, "peak_traction": 2.0},
         "scenarios.B.tsmc.wheel_off_floor_fraction_after_settle": 0.5},
        "confirmed",
        ["the printed TSMC's integrator winds up — so the loss is wind-up and slip together, "
         "with the chassis hopping on its contacts"],
        ["clipped", "under saturation"],
    ),
    (
        2,
        _B_SLIPS,
        "confirmed",  # anti-windup loses the path too (max 1 m): wind-up is not the mechanism
        ["anti-windup) loses the path (max 1 m) — so the loss is not wind-up alone (anti-windup "
         "does not keep the path); slip is what", "tsmc_aw keeps it"],
        ["winds up"],
    ),
    (
        2,
        {"scenarios.B.tsmc_aw.position_max_error_after_settle": 0.3},
        "confirmed",
        ["anti-windup) neither loses the path nor tracks within 0.1 m (max 0.3 m)",
         "tsmc_aw would make it refuted"],
        ["loses the path (max"],
    ),
    (
        2,
        {**_B_AW_TRACKS, "scenarios.B.tsmc.slip_fraction_before_settle": None,
         "scenarios.B.tsmc.wheel_off_floor_fraction_after_settle": None},
        "confirmed",  # a claims.json without the contact numbers: only what is measured is said
        ["stays on the path (max 0.001 m): the printed TSMC's integrator winds up — so the loss "
         "is TSMC's integrator wind-up."],
        ["slip", "floor"],
    ),
    (
        6,
        {"drift.spac_leak.growth_last_half": -5.0, "drift.spac_leak.phi_hat_final": 5.0},
        "confirmed",
        ["φ̂ decreases (-50 %", "spac_leak keeps it"],
        ["levels off"],
    ),
    (
        6,
        {"drift.spac.growth_last_half": 5.0, "drift.spac.phi_hat_final": 105.0},
        "partly",
        ["levels off (0.1 %", "spac_leak would make it confirmed"],
        ["still growing"],
    ),
    (
        6,
        {
            "drift.spac.growth_last_half": 100.0,
            "drift.spac.phi_hat_final": 200.0,
            "drift.spac_leak.growth_last_half": 10.0,
            "drift.spac_leak.phi_hat_final": 20.0,
        },
        "refuted",
        ["still growing (100 %", "ends 10× smaller", "spac_leak keeps it"],
        ["levels off"],
    ),
]  # fmt: skip


def _row(index, changes):
    numbers = _all_confirmed()
    for path, value in changes.items():
        _set(numbers, path, value)
    return verdicts(numbers)[index]


@pytest.mark.parametrize(("index", "changes", "verdict", "says", "not_says"), CASES + CONTACT_CASES)
def test_each_branch_has_a_true_sentence(index, changes, verdict, says, not_says):
    row = _row(index, changes)
    assert row["verdict"] == verdict, row
    for phrase in says:
        assert phrase in row["why"], (phrase, row["why"])
    for phrase in not_says:
        assert phrase not in row["why"], (phrase, row["why"])


@pytest.mark.parametrize(("index", "changes", "verdict", "says", "not_says"), VARIANT_CASES)
def test_each_variant_note_has_a_true_sentence(index, changes, verdict, says, not_says):
    row = _row(index, changes)
    assert row["verdict"] == verdict, row
    for phrase in says:
        assert phrase in row["variants"], (phrase, row["variants"])
    for phrase in not_says:
        assert phrase not in row["variants"], (phrase, row["variants"])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_no_variant_decides_a_verdict(seed):
    """The rules judge the printed controllers: removing every named variant from the numbers,
    or giving each one random numbers, leaves every verdict and every "why" as it was."""
    import numpy as np

    from omni_mj.paper.report.settings import VARIANTS

    rng = np.random.default_rng(seed)
    base = _all_confirmed()
    for key in ("A", "B"):  # every variant present, with the printed TSMC's or SPAC's numbers
        for label, variant in VARIANTS.items():
            base["scenarios"][key][label] = copy.deepcopy(base["scenarios"][key][variant.kind])
    judged = [(r["verdict"], r["why"]) for r in verdicts(base)]
    without = copy.deepcopy(base)
    for key in ("A", "B"):
        for label in VARIANTS:
            del without["scenarios"][key][label]
    del without["drift"]["spac_leak"]
    assert [(r["verdict"], r["why"]) for r in verdicts(without)] == judged
    shuffled = copy.deepcopy(base)
    for key in ("A", "B"):
        for label in VARIANTS:
            m = shuffled["scenarios"][key][label]
            for k, v in m.items():
                if isinstance(v, float):
                    m[k] = float(rng.uniform(0.0, 3.0))
                elif isinstance(v, list):
                    m[k] = [float(x) for x in rng.uniform(0.0, 3.0, len(v))]
    for k in ("growth_last_half", "phi_hat_final", "position_rmse_after_settle"):
        shuffled["drift"]["spac_leak"][k] = float(rng.uniform(0.0, 300.0))
    assert [(r["verdict"], r["why"]) for r in verdicts(shuffled)] == judged


def test_report_prose_quotes_the_numbers():
    """The testbed section takes the plant's parameters and the friction limit from the numbers."""
    numbers = _all_confirmed()
    committed = storage.read_json(reproduce.report_dir() / "claims.json")
    numbers["validation"] = committed["validation"]  # the summary table needs a whole report
    plant = Params.table1().replace(J=0.7, Jw=0.02).to_dict()
    numbers["scenarios"]["A"]["_params"] = {"plant": plant, "table1": Params.table1().to_dict()}
    numbers["scenarios"]["A"]["_feasibility"] = {"traction_limit": 61.5, "peak_traction": 3.0}
    numbers["claims"] = verdicts(numbers)
    text = render(numbers)
    assert "J = 0.7 kg·m², Jw = 0.02 kg·m²" in text
    assert "can pass 61.5 N" in text and "56 N" not in text
    assert "±24 V, stall 22.4 N·m" in text


def test_compare_reports_keys_on_either_side():
    old = {"spac": {"a": 1.0, "T": [1.0, 2.0]}}
    assert reproduce.compare(old, {"spac": {"a": 1.0, "T": [1.0, 2.0], "added": 5.0}}) == [
        "/spac/added: not in the committed numbers"
    ]
    assert reproduce.compare(old, {"spac": {"T": [1.0, 2.0]}}) == [
        "/spac/a: missing in the new numbers"
    ]
    assert reproduce.compare(old, {"spac": {"a": 1.0, "T": [1.0, 2.01]}}) == []
    assert reproduce.compare(old, {"spac": {"a": 1.0, "T": [1.0, 3.0]}}) == [
        "/spac/T/1: committed 2, now 3"
    ]


def test_fast_needs_check(capsys):
    assert cli.main(["reproduce", "--fast"]) == 2
    assert "--fast goes with --check" in capsys.readouterr().err


def test_cost_claim_uses_the_separate_timing():
    """The real-time claim is judged on omni_mj.paper.cost's timing, not on the in-loop medians."""
    numbers = _all_confirmed()  # in-loop: RBF-SMC 500× SPAC
    numbers["cost"] = {"spac": {"median_us": 10.0}, "rbf_smc": {"median_us": 12.0}}
    row = verdicts(numbers)[4]
    assert row["verdict"] == "refuted" and "only 1.2× as much" in row["why"]
    assert "timed apart from the simulation" in row["metric"]


def test_controller_costs_time_every_variant():
    from omni_mj.paper.cost import controller_costs

    costs = controller_costs(reproduce.COST_VARIANTS, steps=50, repeats=2)
    assert sorted(costs) == ["rbf_smc", "spac"]
    for c in costs.values():
        assert 0 < c["median_us"] <= c["p90_us"] < 1e5  # µs: finite, ordered


def test_report_tables_carry_the_contact_metrics_with_their_definitions():
    """Slip before/after settling, the wheel-off-floor fraction and the max tilt, defined once."""
    numbers = _all_confirmed()
    committed = storage.read_json(reproduce.report_dir() / "claims.json")
    numbers["validation"] = committed["validation"]
    for path, value in {**_B_SLIPS, **_B_AW_TRACKS, **_A_HOPS,
                        "scenarios.B.tsmc.wheel_off_floor_fraction_after_settle": 0.125,
                        "scenarios.B.tsmc.max_tilt_after_settle_deg": 0.12}.items():  # fmt: skip
        _set(numbers, path, value)
    numbers["claims"] = verdicts(numbers)
    text = render(numbers)
    assert (
        "| saturated wheel-steps t ≥ 5 s | slipping wheel-steps t < 5 s / t ≥ 5 s "
        "| steps with a wheel off the floor t ≥ 5 s | max tilt t ≥ 5 s [°] |" in text
    )
    assert "| 0 % | 40 % / 10 % | 12 % | 0.12 |" in text  # TSMC in B (12.5 % → "12 %")
    assert text.count("Saturated and slipping are fractions of wheel-steps") == 2
    assert "slipping: |slip| > 20 mm/s, slip being the rim speed against the chassis' speed" in text
    assert "so a wheel off the floor that spins counts), before settling (t < 5 s) or after" in text
    header = next(line for line in text.splitlines() if line.startswith("| controller | status"))
    row = next(line for line in text.splitlines() if line.startswith("| tsmc |"))
    assert header.count("|") == row.count("|")
    # "What the testbed adds" names the same mechanisms: TSMC's slip beside its wind-up, SPAC's hop
    assert "it loses the path because the integral winds up, and its wheels slip on 40 %" in text
    assert f"In A, SPAC's chattering ±24 V makes the chassis hop: {_HOP}." in text


def _with_variants_and_bands():
    """_all_confirmed with every named variant (the printed controller's numbers, TSMC + k_sw
    keeping the path in B) and the settle-band and chattering-amplitude metrics."""
    from omni_mj.paper.report.settings import VARIANTS

    numbers = _all_confirmed()
    numbers["validation"] = storage.read_json(reproduce.report_dir() / "claims.json")["validation"]
    for key in ("A", "B"):
        scenario = numbers["scenarios"][key]
        for label, variant in VARIANTS.items():
            scenario[label] = copy.deepcopy(scenario[variant.kind])
            scenario["_cost_us"][label] = 9.0
        for label, m in scenario.items():
            if not label.startswith("_"):
                m.update(convergence_bands=[0.02, 0.03, 0.05, 0.07, 0.1],
                         convergence_time_bands=[None, 4.0, 2.0, 1.0, 0.5], iae=0.5,
                         chattering_T_hp_rms=[1.0, 2.0, 3.0], chattering_v_hp_rms=0.5,
                         chattering_cutoff_hz=5.0)  # fmt: skip
    numbers["scenarios"]["B"]["tsmc_ksw"]["position_max_error_after_settle"] = 0.05
    numbers["scenarios"]["B"]["_uncertainty"] = [69.818, 116.295, 3.3254]
    numbers["claims"] = verdicts(numbers)
    return numbers


def test_the_report_shows_the_variants_bands_and_amplitudes():
    numbers = _with_variants_and_bands()
    text = render(numbers)
    lines = text.splitlines()
    head = next(line for line in lines if line.startswith("| claim |"))
    assert head.endswith("| why | named variants (not judged) |")
    row = next(line for line in lines if line.startswith("| §IV.B"))
    assert row.count("|") - row.count("\\|") == head.count("|")  # "|slip|" escaped in a cell
    assert "(\\|slip\\| > 20 mm/s" in row
    row = row.replace("\\|", "|")
    assert "**confirmed**" in row  # the printed TSMC loses the path; the variants only explain
    assert (
        "In place of its printed controller, tsmc_ksw would make it refuted; spac_bl, spac_leak, "
        "spac_ff, spac_k10, tsmc_aw, tsmc_rf keep it. TSMC with conditional integration "
        "(anti-windup) loses the path (max 2 m)." in row
    )
    assert (
        "TSMC with k_sw = 117 N (the uncertainty bound, the largest magnitude of ΔD q̈_d + "
        "ΔC q̇_d along the reference, is 69.82 N, 116.3 N, 3.325 N·m on x, y, θ) stays on the "
        "path (max 0.05 m)." in row
    )
    for key in ("A", "B"):
        assert f"Settling per band ({key}):" in text
        assert f"Chattering ({key}, t ≥ 5 s): total variation and amplitude" in text
    for label in ("spac_bl", "spac_leak", "spac_ff", "spac_k10", "tsmc_rf", "tsmc_ksw"):
        # in the metrics, band and chattering tables of both scenarios (and the drift table)
        rows = sum(line.startswith(f"| {label} |") for line in lines)
        assert rows == 6 + (label in numbers["drift"]), label
    assert "| spac | never | 4 | 2 | 1 | 0.5 | 0.5 |" in text
    # equal amplitudes: not smaller on either axis, while its total variation is
    assert "it is confirmed on the total variation and refuted on the amplitude" in text
    assert "So that verdict depends on the measure." in text
    assert "`tsmc_ksw`'s one scalar k_sw = 117 N is the largest plus the printed 0.7 N" in text
    assert "its maximum along the reference is 69.82 N, 116.3 N and 3.325 N·m on x, y and θ" in text


def test_the_headline_lists_the_fair_baselines_when_the_numbers_hold_them():
    from omni_mj.paper.report.headline import headline

    numbers = _with_variants_and_bands()
    block = headline(numbers)
    for row in ("| A | SPAC + feed-forward |", "| B | TSMC, reaching-free |",
                "| B | TSMC, k_sw = 117 N |", "| B | TSMC + anti-windup |"):  # fmt: skip
        assert row in block
    assert "| B | TSMC, k_sw = 117 N | 0 mm | 50 mm | 0 % | named variant; stays on the path |" in (
        block
    )
    assert "- §IV.B: under F → 1.5F, TSMC loses the path and SPAC does not — **confirmed**" in block
    old = _all_confirmed()  # numbers written before the variants existed: their rows left out
    old["claims"] = verdicts(old)
    assert "TSMC, reaching-free" not in headline(old)


def test_the_bound_s_refutation_names_rung_0_not_the_voltage_limit():
    """The map's rung 0 (the analytic plant, no voltage limit) has the bound fail in every seed:
    the reason then says the voltage limit is not why; without a map it says nothing of it."""
    numbers = _all_confirmed()
    numbers["scenarios"]["A"]["spac"]["s_bound_fraction_after_settle"] = 0.0
    half = {"k": 0, "n": 16, "verdict": "refuted"}
    numbers["map_ladder"] = [{"name": "0: ode", "ode": True, "tsmc_loses": half,
                              "spac_keeps": half, "bound_A": half,
                              "bound_B": {"k": 0, "n": 64, "verdict": "refuted"}}]  # fmt: skip
    why = verdicts(numbers)[3]["why"]
    assert (
        "(the claim map's rung 0: the analytic plant, no voltage limit, within it in 0/16 " in why
    )
    assert "seeds in A, 0/64 in B), so the voltage limit is not why." in why
    numbers["map_ladder"] = []
    assert "voltage limit is not why" not in verdicts(numbers)[3]["why"]
