"""The Markdown of ``docs/reproduction/REPORT.md``, generated from its numbers.

Every sentence is generated from the numbers (``claims.json``) or chosen by the branch of a
verdict rule in :mod:`omni_mj.paper.report.claims`, so the report cannot say more than the numbers do.
"""

from __future__ import annotations

import math
from typing import Any

from omni_mj.experiment import perturb
from omni_mj.fingerprint import summary
from omni_mj.paper.noise import TOLERANCES, K
from omni_mj.paper.prose import (
    after_settling,
    clipped,
    drift_times,
    fmt,
    fmt_pm,
    last_half,
    num,
    pct,
    pct_pm,
    rel_growth,
)
from omni_mj.paper.report.bands import (
    band_sentence,
    chattering_table,
    measure_sentence,
    settle_band_table,
)
from omni_mj.paper.report.causes import before_settling, hop_sentence, slip_clause, slips
from omni_mj.paper.report.claims import LOST, SATURATES, TRACKS, verdicts
from omni_mj.paper.report.paper_world import paper_world_section
from omni_mj.paper.report.scenario import Scenario
from omni_mj.paper.report.settings import VARIANTS
from omni_mj.paper.validation import models as validation
from omni_mj.robot.motor import max_wheel_speed, stall_torque
from omni_mj.robot.params import Params

__all__ = ["render", "verdicts"]


def _metrics_table(scenario: dict[str, Any], typed: Scenario, floors: dict[str, Any]) -> list[str]:
    """One scenario's metrics per controller (``scenario``, read as ``typed``): medians over the
    perturbed runs, each with its noise floor where the floor exceeds the printed precision
    (:func:`fmt_pm`)."""
    after = after_settling(typed).replace("for ", "")
    head = (
        f"| controller | status | RMSE {after} [m] | RMSE {last_half(typed).replace('for ', '')} [m] "
        f"| max ‖e‖ {after} [m] | settle time [s] "
        "| chattering V [V/s] | chattering T x / y / θ [N/s, N/s, N·m/s] "
        f"| saturated wheel-steps {after} | slipping wheel-steps {before_settling(typed).replace('for ', '')} / {after} "
        f"| steps with a wheel off the floor {after} | max tilt {after} [°] "
        f"| max ‖s‖ {after} | final φ̂ | compute in the loop [µs] |"
    )
    lines = [head, "|" + "---|" * 15]
    cost = scenario["_cost_us"]
    for label, m in scenario.items():
        if label.startswith("_"):
            continue
        fl = floors.get(label, {})

        def pm(key: str, unit: str = "", digits: int = 3, m=m, fl=fl) -> str:
            return fmt_pm(m.get(key), fl.get(key, 0.0), unit, digits)

        def pc(key: str, m=m, fl=fl) -> str:
            return pct_pm(m.get(key), fl.get(key, 0.0))

        chat_t = " / ".join(
            fmt_pm(v, f)
            for v, f in zip(
                m["chattering_T_per_s"], fl.get("chattering_T_per_s", [0.0] * 3), strict=False
            )
        )
        lines.append(
            f"| {label} | {m['status']} | {pm('position_rmse_after_settle')} | "
            f"{pm('position_rmse_last_half')} | "
            f"{pm('position_max_error_after_settle')} | {pm('convergence_time', 's')} | "
            f"{pm('chattering_v_per_s')} | {chat_t} | {pc('saturation_fraction_after_settle')} | "
            f"{pc('slip_fraction_before_settle')} / {pc('slip_fraction_after_settle')} | "
            f"{pc('wheel_off_floor_fraction_after_settle')} | "
            f"{pm('max_tilt_after_settle_deg', digits=2)} | "
            f"{pm('s_norm_max_after_settle')} | {pm('phi_hat_final')} | {fmt(cost[label])} |"
        )
    return [*lines, "", _definitions(typed)]


def _definitions(scenario: Scenario) -> str:
    """What the table's fractions count (one definition, also the figures' and the claims')."""
    vs = scenario.plant.Vs
    thresholds = [m.slip_threshold for m in scenario.runs.values()]
    threshold = next((t for t in thresholds if not math.isnan(t)), math.nan)
    return (
        "Saturated and slipping are fractions of wheel-steps (one wheel in one control step; "
        f"saturated: the voltage request clipped at ±{vs:g} V; slipping: |slip| > "
        f"{fmt(threshold * 1000, 'mm/s')}, slip being the rim speed against the chassis' speed "
        f"at the wheel, so a wheel off the floor that spins counts), before settling ({before_settling(scenario)[4:]}) or "
        f"after ({after_settling(scenario)[4:]}); a wheel off the floor: the fraction "
        "of control steps after settling in which at least one of the four wheels has no "
        "contact; tilt: the base's z axis against the vertical."
    )


def _setup_sentence(A: dict[str, Any]) -> str:
    s = A["_setup"]
    ref, timing = s["reference"], s["timing"]
    what = (
        f"Circle R = {fmt(ref['radius'])} m at {fmt(ref['rate'])} rad/s"
        if ref["kind"] == "circle"
        else f"Reference {ref['kind']}"
    )
    q0 = ", ".join(fmt(v) for v in s["q0"])
    rate = 1.0 / num(timing["control_period"])
    return (
        f"{what} from q(0) = [{q0}], {fmt(timing['duration'])} s, "
        f"{fmt(rate / 1000)} kHz control, the paper's gains."
    )


def _variants(B: dict[str, Any]) -> str:
    """Each variant's one change; the derivation of ``tsmc_ksw``'s gain from scenario B's
    uncertainty bound (``_uncertainty``) where the numbers hold it."""
    parts = [f"`{label}` = {v.kind.upper()} with {v.change}" for label, v in VARIANTS.items()]
    text = "; ".join(parts) + "."
    delta = [num(x) for x in B.get("_uncertainty", [])]
    if len(delta) == 3 and not any(math.isnan(x) for x in delta):
        k_sw = num(VARIANTS["tsmc_ksw"].value)
        text += (
            " TSMC's closed loop on the 1.5F plant is D σ̇ = Δ − Kσ − k_sw sgn(σ) with "
            "Δ = (D − D̂) a + (C − Ĉ) q̇; σ reaches 0 and stays there when k_sw exceeds |Δ_i| on "
            "every axis (Ḋ = 0 on the reference, θ_d = 0). Near the surface Δ ≈ ΔD q̈_d + ΔC q̇_d "
            "with ΔD, ΔC = 0.5 (D̂, Ĉ) (F is linear in m, J, Jw, Fv); its maximum along the "
            f"reference is {fmt(delta[0], 'N', 4)}, {fmt(delta[1], 'N', 4)} and "
            f"{fmt(delta[2], 'N·m', 4)} "
            "on x, y and θ (the axle friction 0.5 (Fv/r²) gᵀg q̇_d dominates). "
            f"`tsmc_ksw`'s one scalar k_sw = {k_sw:g} N is the largest plus the printed "
            "0.7 N (b_d = 0.2 and ε_N = 0.5 as the reaching margin), rounded up to 0.1 N "
            "(`omni_mj.paper.report.switching_bound`)."
        )
    return text


def _verdict_of(numbers: dict[str, Any], prefix: str) -> str:
    return next(row["verdict"] for row in numbers["claims"] if row["claim"].startswith(prefix))


def _motor_limits_item(numbers: dict[str, Any], A: Scenario, B: Scenario) -> str:
    """What the voltage limits do to SPAC, and the verdicts they touch."""
    plant = A.plant
    sat = A.runs["spac"].saturation_fraction_after_settle
    limits = (
        f" (the plant's: ±{plant.Vs:g} V, stall {stall_torque(plant):.3g} N·m, "
        f"no-load {max_wheel_speed(plant):.3g} rad/s)"
    )
    bound_v = _verdict_of(numbers, "§III.C, eq. (31)")
    smooth_v = _verdict_of(numbers, "§IV.A: TSMC's control inputs chatter")
    if sat > SATURATES:
        effect = (
            f"Here SPAC's growing gain ½φ̂‖h‖² (final φ̂ {fmt(A.runs['spac'].phi_hat_final)} in A) "
            f"runs into them: {clipped(A, 'spac')} in A ({pct(B.runs['spac'].saturation_fraction_after_settle)} in B)"
        )
    else:
        effect = f"Here SPAC stays mostly within them: {clipped(A, 'spac')} in A"
    return (
        f"- **Motor voltage limits**{limits}. The paper's simulation applies T unbounded. "
        f"{effect}. Verdicts on the ultimate bound: {bound_v}; on smoothness: {smooth_v}."
    )


def _sampled_loop_item(A: Scenario) -> str:
    """The control rate, and why a high-gain loop on the θ axis has a stability limit."""
    period, plant = A.control_period, A.plant
    return (
        f"- **A sampled loop** ({fmt(1 / period / 1000)} kHz) instead of continuous time: a "
        f"high-gain loop on the light θ axis (J = {plant.J:.3g} kg·m²) is stable only while "
        "gain × period / inertia stays below about 2, and SPAC's gain grows with φ̂."
    )


def _contact_item(numbers: dict[str, Any], A: Scenario) -> str:
    """The grip the reference needs against what the contact gives, and the no-slip model's fit."""
    feasibility = numbers["scenarios"]["A"]["_feasibility"]
    friction, demand = num(feasibility["traction_limit"]), num(feasibility["peak_traction"])
    dm = num(numbers["validation"]["models"]["derived/mjcf"]["nrmse"]["overall"])
    return (
        "- **Rollers and contact.** Real passive rollers with soft contact; the wheel closest to "
        f"slipping can pass {friction:.3g} N (μ N_k) to the floor, scenario A's reference asks "
        f"at most {demand:.3g} N of it; the no-slip derived model predicts q̈ with NRMSE "
        f"{fmt(dm)} (validation table)."
    ) + hop_sentence(A, "spac", "tsmc", "In A, SPAC's chattering ±24 V makes the chassis hop")


def _windup_item(B: Scenario) -> str:
    """The paper's TSMC under 1.5F with and without anti-windup."""
    tsmc_b = B.runs["tsmc"].position_max_error_after_settle
    aw_b = B.runs["tsmc_aw"].position_max_error_after_settle
    item = (
        "- **Integrator wind-up.** The paper's TSMC (ref. [10]) is not printed; with the standard "
        f"integral surface and no anti-windup its max error under 1.5F is {fmt(tsmc_b, 'm')}"
    )
    if not (tsmc_b > LOST and aw_b < TRACKS):
        return item + f"; with conditional integration {fmt(aw_b, 'm')}."
    saturated = B.runs["tsmc"].saturation_fraction_after_settle > 0
    return (
        item
        + ", it loses the path because the integral winds up"
        + (f" while {clipped(B, 'tsmc')}" if saturated else "")
        + (f", and {slip_clause(B, 'tsmc')}; see the §IV.B row)" if slips(B, "tsmc") else "")
        + f"; with conditional integration it stays within {fmt(aw_b, 'm')}."
    )


def _inertia_item(plant: Params, table1: Params) -> str:
    """Table I's inertias against the plant's (from the MJCF geometry)."""
    rj, rw = plant.J / table1.J, plant.Jw / table1.Jw if table1.Jw > 0 else math.inf
    size = "orders of magnitude" if min(rj, rw) >= 100 else "much"
    if rj > 1 and rw > 1:
        return (
            f"- **Physically plausible inertias.** Table I's J = {table1.J:.3g} kg·m² and "
            f"Jw = {table1.Jw:.3g} kg·m² are {size} smaller ({rj:.2g}× and {rw:.2g}×) than the "
            f"plant's J = {plant.J:.3g} kg·m², Jw = {plant.Jw:.3g} kg·m², which follow from the "
            "MJCF geometry (DESIGN §3)."
        )
    return (
        f"- **Inertias.** Table I's J = {table1.J:.3g} kg·m², Jw = {table1.Jw:.3g} kg·m²; "
        f"the plant's J = {plant.J:.3g} kg·m², Jw = {plant.Jw:.3g} kg·m²."
    )


def _testbed(numbers: dict[str, Any], A: Scenario, B: Scenario) -> list[str]:
    """The items of "What the testbed adds": numbers from ``numbers`` (its scenarios ``A`` and
    ``B`` read typed), judgements by branch."""
    table1 = Params(**numbers["scenarios"]["A"]["_params"]["table1"])
    return [
        _motor_limits_item(numbers, A, B),
        _sampled_loop_item(A),
        _contact_item(numbers, A),
        _windup_item(B),
        _inertia_item(A.plant, table1),
    ]


def _drift_table(drift: dict[str, Any], A: Scenario, floors: dict[str, Any]) -> list[str]:
    mid, end = drift_times(next(iter(drift.values())))
    lines = [
        f"| controller | φ̂ at {mid:.0f} s | φ̂ at {end:.0f} s | growth over the last {end - mid:.0f} s "
        f"| growth / φ̂ at {mid:.0f} s | RMSE {after_settling(A).replace('for ', '')} [m] |",
        "|---|---|---|---|---|---|",
    ]
    for label, d in drift.items():
        fl = floors.get(label, {})
        lines.append(
            f"| {label} | {fmt_pm(d['phi_hat_at_60s'], fl.get('phi_hat_at_60s', 0.0))} | "
            f"{fmt_pm(d['phi_hat_final'], fl.get('phi_hat_final', 0.0))} | "
            f"{fmt_pm(d['growth_last_half'], fl.get('growth_last_half', 0.0))} | {pct(rel_growth(d))} | "
            f"{fmt_pm(d['position_rmse_after_settle'], fl.get('position_rmse_after_settle', 0.0))} |"
        )
    return lines


def _noise_paragraph(numbers: dict[str, Any]) -> list[str]:
    """How the numbers were made: medians over perturbed runs, with their noise floors, and
    what ``--check`` accepts; the environment they were made in."""
    floors = numbers.get("noise_floor")
    if not floors:
        return []
    made = (
        f"Made with {summary(numbers.get('fingerprint'))}; every package's version is in "
        "`claims.json` (`fingerprint`) and in `requirements.lock`."
    )
    return [
        f"Every number below is the median of {floors['runs']} runs of its experiment: unperturbed "
        f"and with the start pose moved by {perturb.SCALE:g} m / rad in {floors['runs'] - 1} "
        "seeded directions (`omni_mj.experiment.perturb`). SPAC's bang-bang loop is chaotic: a "
        "last-bit difference — another CPU's SIMD, libm, a MuJoCo release — grows into another "
        "trajectory, so a single run is one draw. Where the runs' spread (half their range, "
        "the *noise floor*) exceeds the printed precision, a number reads `median ± floor`. "
        "`omni-mj reproduce --check` recomputes the medians and passes when every verdict is "
        f"the committed one and every number lies within max({100 * TOLERANCES['rel']:g} %, "
        f"{TOLERANCES['abs']:g}, {K:g} × its noise floor) of the committed one. {made}",
        "",
    ]


def _extra_tables(
    numbers: dict[str, Any], key: str, typed: Scenario, floors: dict[str, Any]
) -> list[str]:
    """Scenario ``key``'s (read as ``typed``) settle bands and chattering amplitudes (nothing for
    numbers written before these metrics existed)."""
    scenario = numbers["scenarios"][key]
    out = []
    bands = settle_band_table(scenario, floors)
    if bands:
        said = band_sentence(scenario, claim=key == "A")
        out += [f"Settling per band ({key}):", "", *bands, "", said, ""]
    chatter = chattering_table(scenario, floors)
    if chatter:
        window = after_settling(typed).removeprefix("for ")
        out += [f"Chattering ({key}, {window}): total variation and amplitude", "", *chatter, ""]
        if key == "A":
            out += [measure_sentence(numbers), ""]
    return out


def render(numbers: dict[str, Any]) -> str:
    """The Markdown report."""
    A = numbers["scenarios"]["A"]
    typed = {key: Scenario.from_json(s) for key, s in numbers["scenarios"].items()}
    floors = numbers.get("noise_floor", {})
    out = [
        "# Reproduction report: SPAC on a four-omniwheel robot, in MuJoCo",
        "",
        "Generated by `omni-mj reproduce` (numbers in `claims.json`). Paper: Wang, Chen & Ouyang,",
        "*Adaptive Sliding Mode Controller with Single Parameter Approximation for Four-wheel",
        "Omnidirectional Mobile Robots*. Scenarios: `experiments/paper_a_exact.toml` (§IV.A, the",
        "nominal model is the plant's) and `experiments/paper_b_uncertain.toml` (§IV.B, plant 1.5F).",
        _setup_sentence(A),
        "",
        *_noise_paragraph(numbers),
        "## Claims",
        "",
        "The verdicts judge the controllers as printed; the named variants (each one change, "
        "below) explain them and never decide one.",
        "",
        "| claim | metric | measured | verdict | why | named variants (not judged) |",
        "|---|---|---|---|---|---|",
    ]
    for row in numbers["claims"]:
        cells = [row["claim"], row["metric"], row["measured"], f"**{row['verdict']}**",
                 row["why"], row.get("variants") or "—"]  # fmt: skip
        # a "|" inside a cell (|slip|, |Δ|) would end the cell: Markdown's escape keeps it text
        out.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    for key, title in (("A", "Scenario A — model known exactly"), ("B", "Scenario B — F → 1.5F")):
        scenario = numbers["scenarios"][key]
        scenario_floors = floors.get("scenarios", {}).get(key, {})
        table = _metrics_table(scenario, typed[key], scenario_floors)
        out += ["", f"## {title}", "", *table, ""]
        out += _extra_tables(numbers, key, typed[key], scenario_floors)
        out += [
            f"![paths](figures_{key}/paths.png)",
            "",
            f"![errors](figures_{key}/errors.png) ![generalized forces](figures_{key}/generalized_forces.png)",
            "",
            f"![voltages](figures_{key}/voltages.png) ![sliding variable and φ̂](figures_{key}/sliding.png)",
        ]
    out += [
        "",
        f"Variants (named, never replacing the paper's controllers): {_variants(numbers['scenarios']['B'])}",
        "Figures 2–7 of the paper correspond to `paths.png` (Figs. 2, 4, 6, 7) and",
        "`generalized_forces.png` (Figs. 3, 5).",
        "",
        *(
            [
                "## The paper's own world beside the MuJoCo plant",
                "",
                *paper_world_section(numbers),
                "",
            ]
            if "paper_world" in numbers
            else []
        ),
        "## Nominal model against MuJoCo",
        "",
        validation.summary(numbers["validation"]),
        "",
        "![validation](validation.png)",
        "",
        "## Parameter drift",
        "",
        *_drift_table(numbers["drift"], typed["A"], floors.get("drift", {})),
        "",
        "![drift](drift.png)",
        "",
        "## What the testbed adds, and how it changes the verdicts",
        "",
        *_testbed(numbers, typed["A"], typed["B"]),
        "",
    ]
    return "\n".join(out) + "\n"
