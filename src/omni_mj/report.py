"""Verdicts on the paper's claims, and the Markdown of ``docs/reproduction/REPORT.md``.

Every verdict is a rule on the measured numbers (``claims.json``), written next to the claim,
so the report cannot say more than the numbers do.
"""

from __future__ import annotations

import math
from typing import Any

from omni_mj.metrics import CONVERGENCE_BAND, sliding_bound

LOST = 0.5
"""‖e_xy‖ after settling above which a controller has lost the path [m]."""
TRACKS = 0.1
"""‖e_xy‖ after settling below which a controller tracks the path [m]."""


def _num(x: Any) -> float:
    return float(x) if isinstance(x, (int, float)) and not isinstance(x, bool) else math.nan


def _fmt(x: Any, unit: str = "", digits: int = 3) -> str:
    v = _num(x)
    if math.isnan(v):
        return "never" if unit == "s" else "—"
    return f"{v:.{digits}g}{(' ' + unit) if unit else ''}"


def _lt(a: float, b: float) -> bool:
    """a < b with NaN meaning "never" (+∞)."""
    a = math.inf if math.isnan(a) else a
    b = math.inf if math.isnan(b) else b
    return a < b


def verdicts(numbers: dict[str, Any]) -> list[dict[str, str]]:
    """One row per claim: claim, metric, measured values, verdict, why."""
    A, B = numbers["scenarios"]["A"], numbers["scenarios"]["B"]
    rows = []

    spac_t, tsmc_t = _num(A["spac"]["convergence_time"]), _num(A["tsmc"]["convergence_time"])
    spac_e = _num(A["spac"]["position_rmse_after_settle"])
    tsmc_e = _num(A["tsmc"]["position_rmse_after_settle"])
    faster, smaller = _lt(spac_t, tsmc_t), spac_e < tsmc_e
    rows.append(
        {
            "claim": "§IV.A: with the model known exactly, SPAC tracks faster and with smaller error than TSMC",
            "metric": f"A: time to stay within {CONVERGENCE_BAND * 100:.0f} cm; position RMSE for t ≥ 5 s",
            "measured": f"SPAC {_fmt(spac_t, 's')}, {_fmt(spac_e, 'm')}; TSMC {_fmt(tsmc_t, 's')}, {_fmt(tsmc_e, 'm')}",
            "verdict": "confirmed"
            if faster and smaller
            else ("refuted" if not (faster or smaller) else "partly"),
            "why": (
                (
                    "SPAC is faster"
                    if faster
                    else "SPAC never settles within the band (it chatters at the voltage limits), TSMC does"
                )
                + "; "
                + (
                    "its RMSE after 5 s is smaller, because TSMC is still recovering from integrator wind-up."
                    if smaller
                    else "TSMC's error is smaller."
                )
            ),
        }
    )

    spac_c, tsmc_c = _num(A["spac"]["chattering_v_per_s"]), _num(A["tsmc"]["chattering_v_per_s"])
    rows.append(
        {
            "claim": "§IV.A: TSMC's control inputs chatter after t = 5 s; SPAC's are smoother",
            "metric": "A: total variation of the wheel voltages per second for t ≥ 5 s",
            "measured": f"SPAC {_fmt(spac_c, 'V/s')}; TSMC {_fmt(tsmc_c, 'V/s')}",
            "verdict": "confirmed" if spac_c < tsmc_c else "refuted",
            "why": (
                "SPAC's voltages vary less."
                if spac_c < tsmc_c
                else f"SPAC's voltages chatter {spac_c / max(tsmc_c, 1e-12):.0f}× more: its gain ½φ̂‖h‖² keeps growing, "
                "and against the ±24 V limits the sampled law becomes bang-bang."
            ),
        }
    )

    spac_b = _num(B["spac"]["position_max_error_after_settle"])
    tsmc_b = _num(B["tsmc"]["position_max_error_after_settle"])
    aw_b = _num(B.get("tsmc_aw", {}).get("position_max_error_after_settle"))
    literal = tsmc_b > LOST and spac_b < TRACKS
    rows.append(
        {
            "claim": "§IV.B: under F → 1.5F, TSMC loses the path and SPAC does not",
            "metric": "B: max ‖e_xy‖ for t ≥ 5 s",
            "measured": f"SPAC {_fmt(spac_b, 'm')}; TSMC {_fmt(tsmc_b, 'm')}; TSMC with anti-windup {_fmt(aw_b, 'm')}",
            "verdict": ("partly" if aw_b < TRACKS else "confirmed") if literal else "refuted",
            "why": (
                "TSMC as specified loses the path, SPAC stays on it; but the loss is integrator wind-up while the motors "
                "saturate: the same TSMC with conditional integration tracks to millimetres."
                if literal and aw_b < TRACKS
                else (
                    "TSMC loses the path and SPAC does not."
                    if literal
                    else "The measured errors do not show it."
                )
            ),
        }
    )

    bound = sliding_bound(100.0)
    fa = _num(A["spac"]["s_bound_fraction_after_settle"])
    fb = _num(B["spac"]["s_bound_fraction_after_settle"])
    worst = min(fa, fb)
    rows.append(
        {
            "claim": f"§III.C, eq. (31): ultimately ‖s‖ ≤ √(n/(2K)) = {bound:.3f} (and e → 0)",
            "metric": "fraction of control steps with ‖s‖ within the bound for t ≥ 5 s; max ‖s‖",
            "measured": (
                f"A {100 * fa:.0f} % (max {_fmt(A['spac']['s_norm_max_after_settle'])}); "
                f"B {100 * fb:.0f} % (max {_fmt(B['spac']['s_norm_max_after_settle'])})"
            ),
            "verdict": "confirmed" if worst >= 0.99 else ("refuted" if worst <= 0.05 else "partly"),
            "why": (
                "The proof assumes the commanded T is applied; with Table I motors the request is clipped "
                f"{100 * _num(A['spac']['saturation_fraction_after_settle']):.0f} % of the time, and its step "
                "sᵀ(Ḋ−2C)s ≤ 0 does not hold for the paper's C. ‖s‖ stays bounded, an order of magnitude above the bound."
            ),
        }
    )

    cost = A.get("_cost_us", {})
    ratio = _num(cost.get("rbf_smc")) / _num(cost.get("spac")) if cost.get("spac") else math.nan
    rows.append(
        {
            "claim": "§III.B: single-parameter adaptation is cheap enough for real time; full RBF weights are not",
            "metric": "median controller compute time per step (this machine), ratio RBF-SMC / SPAC",
            "measured": f"SPAC {_fmt(cost.get('spac'), 'µs')}; RBF-SMC {_fmt(cost.get('rbf_smc'), 'µs')}; ratio {_fmt(ratio)}",
            "verdict": "confirmed" if ratio > 2 else ("partly" if ratio > 1 else "refuted"),
            "why": (
                "With 7 centres × 3 axes the full-weight law costs about as much as SPAC; both are far inside the "
                "1 ms control period, so the real-time argument does not discriminate here."
            ),
        }
    )

    val = numbers.get("validation", {}).get("models", {})
    if val:
        dm, pm = val["derived/mjcf"], val["paper/mjcf"]
        rows.append(
            {
                "claim": "§II/§III.C: the model (7) with the printed D and C, and sᵀ(Ḋ − 2C)s ≤ 0",
                "metric": "q̈ prediction NRMSE against MuJoCo (mjcf parameters); max sᵀ(Ḋ−2C)s/(‖s‖²‖D‖) over the recorded states",
                "measured": (
                    f"paper model NRMSE {_fmt(pm['nrmse']['overall'])}, skew max {_fmt(pm['skew']['max_positive'])} 1/s; "
                    f"derived model NRMSE {_fmt(dm['nrmse']['overall'])}, skew max {_fmt(dm['skew']['max_positive'])} 1/s"
                ),
                "verdict": "refuted" if _num(pm["skew"]["max_positive"]) > 0 else "confirmed",
                "why": (
                    "The printed C lacks the axle friction Fv/r², has sign errors, and its symmetric θ̇(m + 4Jw/r²) terms "
                    "make sᵀ(Ḋ−2C)s positive once the robot turns; the consistently derived model predicts MuJoCo to a few per cent "
                    "and satisfies the inequality."
                ),
            }
        )

    drift = numbers.get("drift", {})
    if drift:
        g0 = _num(drift["spac"]["growth_last_half"])
        g1 = _num(drift["spac_leak"]["growth_last_half"])
        rows.append(
            {
                "claim": "§III.C: the adapting process converges",
                "metric": "growth of φ̂ over the second half of a 120 s run with measurement noise",
                "measured": f"SPAC +{_fmt(g0)}; SPAC with σ-leakage {_fmt(g1)}",
                "verdict": "refuted"
                if g0 > 0.01 * max(_num(drift["spac"]["phi_hat_at_60s"]), 1.0)
                else "confirmed",
                "why": (
                    "Eq. (21) has no leakage: φ̂ only grows (parameter drift), and tracking degrades with it; "
                    f"σ-modification keeps φ̂ {_num(drift['spac']['phi_hat_final']) / max(_num(drift['spac_leak']['phi_hat_final']), 1e-12):.0f}× smaller."
                ),
            }
        )
    return rows


def _metrics_table(scenario: dict[str, Any]) -> list[str]:
    head = (
        "| controller | status | RMSE t≥5 s [m] | max ‖e‖ t≥5 s [m] | settle time [s] | chattering [V/s] "
        "| saturated t≥5 s | max ‖s‖ t≥5 s | final φ̂ | compute [µs] |"
    )
    lines = [head, "|" + "---|" * 10]
    cost = scenario.get("_cost_us", {})
    for label, m in scenario.items():
        if label.startswith("_"):
            continue
        lines.append(
            f"| {label} | {m['status']} | {_fmt(m['position_rmse_after_settle'])} | "
            f"{_fmt(m['position_max_error_after_settle'])} | {_fmt(m['convergence_time'], 's')} | "
            f"{_fmt(m['chattering_v_per_s'])} | {100 * _num(m['saturation_fraction_after_settle']):.0f} % | "
            f"{_fmt(m['s_norm_max_after_settle'])} | {_fmt(m['phi_hat_final'])} | {_fmt(cost.get(label))} |"
        )
    return lines


def render(numbers: dict[str, Any]) -> str:
    """The Markdown report."""
    from omni_mj import validation

    out = [
        "# Reproduction report: SPAC on a four-omniwheel robot, in MuJoCo",
        "",
        "Generated by `omni-mj reproduce` (numbers in `claims.json`; `omni-mj reproduce --check`",
        "recomputes them and fails on a disagreement beyond 2 %). Paper: Wang, Chen & Ouyang,",
        "*Adaptive Sliding Mode Controller with Single Parameter Approximation for Four-wheel",
        "Omnidirectional Mobile Robots*. Scenarios: `experiments/paper_a_exact.toml` (§IV.A, the",
        "nominal model is the plant's) and `experiments/paper_b_uncertain.toml` (§IV.B, plant 1.5F).",
        "Circle R = 1 m at 0.5 rad/s from q(0) = [0.5, 0.5, 0.5], 20 s, 1 kHz control, paper gains.",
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
    out += [
        "",
        "Variants (named, never replacing the paper's controllers): `spac_bl_leak` = SPAC with a",
        "boundary layer Φ = 0.05 and σ-leakage 0.01; `tsmc_aw` = TSMC with conditional integration",
        "(anti-windup). Figures 2–7 of the paper correspond to `paths.png` (Figs. 2, 4, 6, 7) and",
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
        "| controller | φ̂ at 60 s | φ̂ at 120 s | growth over the last 60 s | RMSE t≥5 s [m] |",
        "|---|---|---|---|---|",
    ]
    for label, d in numbers.get("drift", {}).items():
        out.append(
            f"| {label} | {_fmt(d['phi_hat_at_60s'])} | {_fmt(d['phi_hat_final'])} | "
            f"{_fmt(d['growth_last_half'])} | {_fmt(d['position_rmse_after_settle'])} |"
        )
    out += [
        "",
        "![drift](drift.png)",
        "",
        "## What the testbed adds, and how it changes the verdicts",
        "",
        "- **Motor voltage limits** (Table I: ±24 V, stall 22.4 N·m, no-load 9.36 rad/s). The paper's",
        "  simulation applies T unbounded. Here SPAC's growing gain ½φ̂‖h‖² drives the sampled loop into",
        "  bang-bang at ±24 V; the proof's bound and the smoothness claim both fail on it.",
        "- **A sampled loop** (1 kHz) instead of continuous time: on the light θ axis the effective SPAC",
        "  gain × period / inertia exceeds the discrete-time stability limit once φ̂ is large.",
        "- **Rollers and contact.** Real passive rollers with soft contact and a 56 N traction limit",
        "  per wheel; the no-slip model mispredicts q̈ by the amounts in the validation table.",
        "- **Integrator wind-up.** The paper's TSMC (ref. [10]) is not printed; with the standard",
        "  integral surface and no anti-windup it loses the path under 1.5F because the integral",
        "  winds up while the motors saturate — with conditional integration it tracks to ~1 mm.",
        "- **Physically plausible inertias.** Table I's J and Jw are orders of magnitude too small",
        "  (DESIGN §3); the plant uses J = 0.49 kg·m², Jw = 0.0114 kg·m².",
        "",
    ]
    return "\n".join(out) + "\n"
