"""The Markdown of ``docs/reproduction/REPORT.md``, generated from its numbers.

Every sentence is generated from the numbers (``claims.json``) or chosen by the branch of a
verdict rule in :mod:`omni_mj.paper.claims`, so the report cannot say more than the numbers do.
"""

from __future__ import annotations

import math
from typing import Any

from omni_mj.paper.claims import (
    LOST,
    NOT_MEASURED,
    SATURATES,
    TRACKS,
    _after,
    _clipped,
    _drift_times,
    _fmt,
    _get,
    _late,
    _nan,
    _num,
    _pct,
    _rel_growth,
    verdicts,
)

__all__ = ["render", "verdicts"]


def _metrics_table(scenario: dict[str, Any]) -> list[str]:
    after = _after(scenario).replace("for ", "")
    head = (
        f"| controller | status | RMSE {after} [m] | RMSE {_late(scenario).replace('for ', '')} [m] "
        f"| max ‖e‖ {after} [m] | settle time [s] "
        "| chattering V [V/s] | chattering T x / y / θ [N/s, N/s, N·m/s] "
        f"| saturated {after} | max ‖s‖ {after} | final φ̂ | compute in the loop [µs] |"
    )
    lines = [head, "|" + "---|" * 12]
    cost = scenario.get("_cost_us", {})
    for label, m in scenario.items():
        if label.startswith("_"):
            continue
        chat_t = " / ".join(_fmt(_get(m, "chattering_T_per_s", i)) for i in range(3))
        lines.append(
            f"| {label} | {m['status']} | {_fmt(m['position_rmse_after_settle'])} | "
            f"{_fmt(m.get('position_rmse_last_half'))} | "
            f"{_fmt(m['position_max_error_after_settle'])} | {_fmt(m['convergence_time'], 's')} | "
            f"{_fmt(m['chattering_v_per_s'])} | {chat_t} | {_pct(m['saturation_fraction_after_settle'])} | "
            f"{_fmt(m['s_norm_max_after_settle'])} | {_fmt(m['phi_hat_final'])} | {_fmt(cost.get(label))} |"
        )
    return lines


def _setup_sentence(A: dict[str, Any]) -> str:
    s = A.get("_setup")
    if not s:
        return ""
    ref, timing = s.get("reference", {}), s.get("timing", {})
    what = (
        f"Circle R = {_fmt(ref.get('radius'))} m at {_fmt(ref.get('rate'))} rad/s"
        if ref.get("kind") == "circle"
        else f"Reference {ref.get('kind')}"
    )
    q0 = ", ".join(_fmt(v) for v in s.get("q0", ()))
    rate = 1.0 / _num(timing.get("control_period"))
    return (
        f"{what} from q(0) = [{q0}], {_fmt(timing.get('duration'))} s, "
        f"{_fmt(rate / 1000)} kHz control, the paper's gains."
    )


_GAIN_PROSE = {
    "boundary_layer": "a boundary layer Φ = {}",
    "leakage": "σ-leakage {}",
    "anti_windup": "conditional integration (anti-windup)",
}


def _variants() -> str:
    from omni_mj.paper.reproduce import VARIANTS

    parts = []
    for label, (kind, gains) in VARIANTS.items():
        prose = [_GAIN_PROSE.get(k, f"{k} = {{}}").format(v) for k, v in gains.items()]
        parts.append(f"`{label}` = {kind.upper()} with {' and '.join(prose)}")
    return "; ".join(parts)


def _verdict_of(numbers: dict[str, Any], prefix: str) -> str:
    for row in numbers.get("claims", []):
        if row["claim"].startswith(prefix):
            return row["verdict"]
    return NOT_MEASURED


def _testbed(numbers: dict[str, Any]) -> list[str]:
    """The items of "What the testbed adds": numbers from ``numbers``, judgements by branch."""
    from omni_mj.robot.motor import max_wheel_speed, stall_torque
    from omni_mj.robot.params import Params

    A, B = numbers["scenarios"]["A"], numbers["scenarios"]["B"]
    plant_d = _get(A, "_params", "plant")
    table1_d = _get(A, "_params", "table1")
    plant = Params(**plant_d) if plant_d else None
    table1 = Params(**table1_d) if table1_d else None
    out = []

    sat = _num(A["spac"]["saturation_fraction_after_settle"])
    limits = (
        f" (the plant's: ±{plant.Vs:g} V, stall {stall_torque(plant):.3g} N·m, "
        f"no-load {max_wheel_speed(plant):.3g} rad/s)"
        if plant
        else ""
    )
    bound_v = _verdict_of(numbers, "§III.C, eq. (31)")
    smooth_v = _verdict_of(numbers, "§IV.A: TSMC's control inputs chatter")
    if sat > SATURATES:
        effect = (
            f"Here SPAC's growing gain ½φ̂‖h‖² (final φ̂ {_fmt(A['spac']['phi_hat_final'])} in A) "
            f"runs into them: {_clipped(A, 'spac')} in A ({_pct(_get(B, 'spac', 'saturation_fraction_after_settle'))} in B)"
        )
    else:
        effect = f"Here SPAC stays mostly within them: {_clipped(A, 'spac')} in A"
    out += [
        f"- **Motor voltage limits**{limits}. The paper's simulation applies T unbounded. "
        f"{effect}. Verdicts on the ultimate bound: {bound_v}; on smoothness: {smooth_v}."
    ]

    period = _num(_get(A, "_setup", "timing", "control_period"))
    rate = f"({_fmt(1 / period / 1000)} kHz) " if not math.isnan(period) else ""
    inertia = f" (J = {plant.J:.3g} kg·m²)" if plant else ""
    out += [
        f"- **A sampled loop** {rate}instead of continuous time: a high-gain loop on the light θ "
        f"axis{inertia} is stable only while gain × period / inertia stays below about 2, and "
        "SPAC's gain grows with φ̂."
    ]

    friction = _num(_get(A, "_feasibility", "traction_limit"))
    demand = _num(_get(A, "_feasibility", "peak_traction"))
    grip = (
        f"; the wheel closest to slipping can pass {friction:.3g} N (μ N_k) to the floor, "
        f"scenario A's reference asks at most {demand:.3g} N of it"
        if not _nan(friction, demand)
        else ""
    )
    dm = _num(_get(numbers, "validation", "models", "derived/mjcf", "nrmse", "overall"))
    predicts = (
        f"the no-slip derived model predicts q̈ with NRMSE {_fmt(dm)} (validation table)"
        if not math.isnan(dm)
        else "see the validation table for how well the no-slip model predicts q̈"
    )
    out += [f"- **Rollers and contact.** Real passive rollers with soft contact{grip}; {predicts}."]

    tsmc_b = _num(B["tsmc"]["position_max_error_after_settle"])
    aw_b = _num(_get(B, "tsmc_aw", "position_max_error_after_settle"))
    item = (
        "- **Integrator wind-up.** The paper's TSMC (ref. [10]) is not printed; with the standard "
        f"integral surface and no anti-windup its max error under 1.5F is {_fmt(tsmc_b, 'm')}"
    )
    if tsmc_b > LOST and aw_b < TRACKS:
        item += (
            ", it loses the path because the integral winds up"
            + (
                f" while {_clipped(B, 'tsmc')}"
                if _num(B["tsmc"]["saturation_fraction_after_settle"]) > 0
                else ""
            )
            + "; "
            f"with conditional integration it stays within {_fmt(aw_b, 'm')}."
        )
    else:
        item += f"; with conditional integration {_fmt(aw_b, 'm')}."
    out += [item]

    if plant and table1:
        rj, rw = plant.J / table1.J, plant.Jw / table1.Jw if table1.Jw > 0 else math.inf
        size = "orders of magnitude" if min(rj, rw) >= 100 else "much"
        out += [
            f"- **Physically plausible inertias.** Table I's J = {table1.J:.3g} kg·m² and "
            f"Jw = {table1.Jw:.3g} kg·m² are {size} smaller ({rj:.2g}× and {rw:.2g}×) than the "
            f"plant's J = {plant.J:.3g} kg·m², Jw = {plant.Jw:.3g} kg·m², which follow from the "
            "MJCF geometry (DESIGN §3)."
            if rj > 1 and rw > 1
            else f"- **Inertias.** Table I's J = {table1.J:.3g} kg·m², Jw = {table1.Jw:.3g} kg·m²; "
            f"the plant's J = {plant.J:.3g} kg·m², Jw = {plant.Jw:.3g} kg·m²."
        ]
    return out


def render(numbers: dict[str, Any]) -> str:
    """The Markdown report."""
    from omni_mj.paper import validation
    from omni_mj.paper.reproduce import TOLERANCES

    A = numbers["scenarios"]["A"]
    out = [
        "# Reproduction report: SPAC on a four-omniwheel robot, in MuJoCo",
        "",
        "Generated by `omni-mj reproduce` (numbers in `claims.json`; `omni-mj reproduce --check`",
        f"recomputes them and fails on a disagreement beyond {100 * TOLERANCES['rel']:g} %). Paper: Wang, Chen & Ouyang,",
        "*Adaptive Sliding Mode Controller with Single Parameter Approximation for Four-wheel",
        "Omnidirectional Mobile Robots*. Scenarios: `experiments/paper_a_exact.toml` (§IV.A, the",
        "nominal model is the plant's) and `experiments/paper_b_uncertain.toml` (§IV.B, plant 1.5F).",
        _setup_sentence(A),
        "",
        "## Claims",
        "",
        "| claim | metric | measured | verdict | why |",
        "|---|---|---|---|---|",
    ]
    for row in numbers["claims"]:
        out.append(
            f"| {row['claim']} | {row['metric']} | {row['measured']} | **{row['verdict']}** | {row['why']} |"
        )
    for key, title in (("A", "Scenario A — model known exactly"), ("B", "Scenario B — F → 1.5F")):
        out += ["", f"## {title}", "", *_metrics_table(numbers["scenarios"][key]), ""]
        out += [
            f"![paths](figures_{key}/paths.png)",
            "",
            f"![errors](figures_{key}/errors.png) ![generalized forces](figures_{key}/generalized_forces.png)",
            "",
            f"![voltages](figures_{key}/voltages.png) ![sliding variable and φ̂](figures_{key}/sliding.png)",
        ]
    drift = numbers.get("drift", {})
    mid, end = _drift_times(next(iter(drift.values()), {}))
    out += [
        "",
        f"Variants (named, never replacing the paper's controllers): {_variants()}.",
        "Figures 2–7 of the paper correspond to `paths.png` (Figs. 2, 4, 6, 7) and",
        "`generalized_forces.png` (Figs. 3, 5).",
        "",
        "## Nominal model against MuJoCo",
        "",
        validation.summary(numbers["validation"]) if "validation" in numbers else "(not run)",
        "",
        "![validation](validation.png)",
        "",
        "## Parameter drift",
        "",
        f"| controller | φ̂ at {mid:.0f} s | φ̂ at {end:.0f} s | growth over the last {end - mid:.0f} s "
        f"| growth / φ̂ at {mid:.0f} s | RMSE {_after(A).replace('for ', '')} [m] |",
        "|---|---|---|---|---|---|",
    ]
    for label, d in drift.items():
        out.append(
            f"| {label} | {_fmt(d['phi_hat_at_60s'])} | {_fmt(d['phi_hat_final'])} | "
            f"{_fmt(d['growth_last_half'])} | {_pct(_rel_growth(d))} | {_fmt(d['position_rmse_after_settle'])} |"
        )
    out += [
        "",
        "![drift](drift.png)",
        "",
        "## What the testbed adds, and how it changes the verdicts",
        "",
        *_testbed(numbers),
        "",
    ]
    return "\n".join(out) + "\n"
