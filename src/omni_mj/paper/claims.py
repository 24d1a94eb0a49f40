"""Verdicts on the paper's claims, as rules on the numbers of ``docs/reproduction/claims.json``.

Every verdict is a rule on the measured numbers (``claims.json``), written next to the claim,
and every sentence of the report is generated from those numbers or chosen by the branch of
the rule that fired, so the report cannot say more than the numbers do. A claim whose numbers
are missing (an older ``claims.json``) gets the verdict ``not measured``.
"""

from __future__ import annotations

import math
from typing import Any

from omni_mj.experiment.metrics import CONVERGENCE_BAND, sliding_bound

LOST = 0.5
"""‖e_xy‖ after settling above which a controller has lost the path [m]."""
TRACKS = 0.1
"""‖e_xy‖ after settling below which a controller tracks the path [m]."""
MODEL_FITS = 0.2
"""q̈ prediction NRMSE against MuJoCo below which a nominal model predicts the plant."""
SETTLED = 0.01
"""Growth of φ̂ over the second half of the drift run, relative to φ̂ at its middle, below
which φ̂ has levelled off."""
SLOWING = 0.1
"""… below which φ̂ still grows, but slowly (the claim holds only partly)."""
SATURATES = 0.5
"""Fraction of control steps with a clipped voltage request above which a controller runs
mostly against the voltage limits."""
NOT_MEASURED = "not measured"


def _num(x: Any) -> float:
    return float(x) if isinstance(x, (int, float)) and not isinstance(x, bool) else math.nan


def _nan(*xs: float) -> bool:
    return any(math.isnan(x) for x in xs)


def _get(d: Any, *keys: Any) -> Any:
    """``d[k0][k1]…``, or None where a level is missing."""
    for k in keys:
        if isinstance(d, dict):
            d = d.get(k)
        elif isinstance(d, (list, tuple)) and isinstance(k, int) and -len(d) <= k < len(d):
            d = d[k]
        else:
            return None
    return d


def _fmt(x: Any, unit: str = "", digits: int = 3) -> str:
    v = _num(x)
    if math.isnan(v):
        return "never" if unit == "s" else "—"
    return f"{v:.{digits}g}{(' ' + unit) if unit else ''}"


def _pct(x: Any) -> str:
    """``"84 %"``; below 1 % with two significant digits (``"0.14 %"``), so that it is not "0 %"."""
    v = _num(x)
    if math.isnan(v):
        return "—"
    if 0 < abs(v) < 0.01 or 0.99 < abs(v) < 1:  # not "0 %" or "100 %" unless exact
        return f"{100 * v:.3g} %" if abs(v) > 0.5 else f"{100 * v:.2g} %"
    return f"{100 * v:.0f} %"


def _lt(a: float, b: float) -> bool:
    """a < b with NaN meaning "never" (+∞)."""
    a = math.inf if math.isnan(a) else a
    b = math.inf if math.isnan(b) else b
    return a < b


def _times(a: float, b: float, more: str = "more", less: str = "less") -> str:
    """How ``a`` compares with ``b``: ``"3.2× more"``, ``"14× less"`` or ``"as much"``."""
    if _nan(a, b):
        return "—"
    if a > b:
        return f"{_ratio(a / b)} {more}" if b > 0 else f"{more} (the other is 0)"
    if a < b:
        return f"{_ratio(b / a)} {less}" if a > 0 else f"{less} (it is 0)"
    return "as much"


def _ratio(r: float) -> str:
    """``"3.2×"``, ``"156×"``, ``"1322×"``."""
    return f"{r:.0f}×" if r >= 100 else f"{r:.3g}×"


def _rel_growth(d: dict[str, Any]) -> float:
    """Growth of φ̂ over the second half of the drift run relative to φ̂ at its middle (≥ 1)."""
    return _num(d.get("growth_last_half")) / max(_num(d.get("phi_hat_at_60s")), 1.0)


def _after(scenario: dict[str, Any]) -> str:
    t = _num(_get(scenario, "_setup", "settle_time"))
    return "after settling" if math.isnan(t) else f"for t ≥ {t:g} s"


def _supply(scenario: dict[str, Any]) -> float:
    return _num(_get(scenario, "_params", "plant", "Vs"))


def _clipped(scenario: dict[str, Any], label: str) -> str:
    """``"its voltage request is clipped (at ±24 V) in 84 % of the wheel-steps for t ≥ 5 s"``."""
    vs = _supply(scenario)
    at = "" if math.isnan(vs) else f" at ±{vs:g} V"
    sat = _get(scenario, label, "saturation_fraction_after_settle")
    return (
        f"its voltage request is clipped{at} in {_pct(sat)} of the wheel-steps {_after(scenario)}"
    )


def _late(scenario: dict[str, Any]) -> str:
    """``"for t ≥ 10 s"``: the window of ``position_rmse_last_half``."""
    t = _num(_get(scenario, "_setup", "timing", "duration")) / 2
    return "in the last half of the run" if math.isnan(t) else f"for t ≥ {t:g} s"


def _claim_speed(A: dict[str, Any]) -> dict[str, str]:
    spac_t, tsmc_t = _num(A["spac"]["convergence_time"]), _num(A["tsmc"]["convergence_time"])
    spac_e = _num(A["spac"]["position_rmse_after_settle"])
    tsmc_e = _num(A["tsmc"]["position_rmse_after_settle"])
    aw_e = _num(_get(A, "tsmc_aw", "position_rmse_after_settle"))
    faster, smaller = _lt(spac_t, tsmc_t), spac_e < tsmc_e
    band = f"{CONVERGENCE_BAND * 100:.0f} cm"
    after = _after(A)
    if faster:
        timing = f"SPAC stays within {band} from {_fmt(spac_t, 's')}, " + (
            "TSMC never does" if math.isnan(tsmc_t) else f"TSMC from {_fmt(tsmc_t, 's')}"
        )
    elif math.isnan(spac_t) and math.isnan(tsmc_t):
        timing = f"Neither stays within {band} to the end of the run"
    elif math.isnan(spac_t):
        timing = f"SPAC never stays within {band}, TSMC does from {_fmt(tsmc_t, 's')}"
        if _num(A["spac"]["saturation_fraction_after_settle"]) > SATURATES:
            timing += f" (SPAC runs against the voltage limits: {_clipped(A, 'spac')})"
    elif spac_t == tsmc_t:
        timing = f"Both stay within {band} from {_fmt(spac_t, 's')}"
    else:
        timing = f"TSMC stays within {band} first ({_fmt(tsmc_t, 's')} against SPAC's {_fmt(spac_t, 's')})"
    spac_l = _num(_get(A, "spac", "position_rmse_last_half"))
    tsmc_l = _num(_get(A, "tsmc", "position_rmse_last_half"))
    late = _late(A)
    if not _nan(spac_l, tsmc_l):
        smaller = spac_l < tsmc_l  # the steady state decides; the first window is reported
    if _nan(spac_e, tsmc_e):
        error = "the RMSE is not measured"
    else:
        first = (
            f"SPAC's RMSE {after} is {_times(spac_e, tsmc_e, 'larger', 'smaller')} "
            f"({_fmt(spac_e, 'm')} against {_fmt(tsmc_e, 'm')})"
            if spac_e < tsmc_e
            else f"TSMC's RMSE {after} is {'the same' if tsmc_e == spac_e else 'smaller'} "
            f"({_fmt(tsmc_e, 'm')} against SPAC's {_fmt(spac_e, 'm')})"
        )
        if _nan(spac_l, tsmc_l):
            error = first
        elif (spac_e < tsmc_e) == smaller:
            who = "SPAC's" if smaller else "TSMC's"
            error = f"{first}, and {late} {who} is smaller too ({_fmt(spac_l, 'm')} against TSMC's {_fmt(tsmc_l, 'm')})"
        elif spac_e < tsmc_e:
            error = (
                f"{first}, but only through TSMC's transient: {late} TSMC's RMSE is "
                f"{_times(tsmc_l, spac_l, 'larger', 'smaller')} ({_fmt(tsmc_l, 'm')} against SPAC's {_fmt(spac_l, 'm')})"
            )
        else:
            error = f"{first}, but {late} SPAC's is smaller ({_fmt(spac_l, 'm')} against TSMC's {_fmt(tsmc_l, 'm')})"
        if spac_e < tsmc_e and aw_e < spac_e:
            error += (
                f"; TSMC with anti-windup reaches {_fmt(aw_e, 'm')} {after}, so TSMC's larger "
                "early error is its integrator wind-up, not its sliding law"
            )
    measured_l = (
        "" if _nan(spac_l, tsmc_l) else f" ({_fmt(spac_l, 'm')} {late})",
        "" if _nan(spac_l, tsmc_l) else f" ({_fmt(tsmc_l, 'm')} {late})",
    )
    return {
        "claim": "§IV.A: with the model known exactly, SPAC tracks faster and with smaller error than TSMC",
        "metric": f"A: time to stay within {band}; position RMSE {after} and {late} (the steady state, which decides)",
        "measured": f"SPAC {_fmt(spac_t, 's')}, {_fmt(spac_e, 'm')}{measured_l[0]}; TSMC {_fmt(tsmc_t, 's')}, {_fmt(tsmc_e, 'm')}{measured_l[1]}",
        "verdict": "confirmed"
        if faster and smaller
        else ("refuted" if not (faster or smaller) else "partly"),
        "why": f"{timing}; {error}.",
    }


def _claim_chattering(A: dict[str, Any]) -> dict[str, str]:
    spac_c, tsmc_c = _num(A["spac"]["chattering_v_per_s"]), _num(A["tsmc"]["chattering_v_per_s"])
    sx, sy = (_num(_get(A, "spac", "chattering_T_per_s", i)) for i in (0, 1))
    tx, ty = (_num(_get(A, "tsmc", "chattering_T_per_s", i)) for i in (0, 1))
    after = _after(A)
    volts = (
        f"wheel voltages vary {_times(spac_c, tsmc_c)} than TSMC's "
        f"({_fmt(spac_c, 'V/s')} against {_fmt(tsmc_c, 'V/s')})"
    )
    if _nan(sx, sy, tx, ty):
        verdict = NOT_MEASURED
        why = f"The total variation of T is not in these numbers; SPAC's {volts}."
    else:
        less = (sx < tx, sy < ty)
        verdict = "confirmed" if all(less) else ("refuted" if not any(less) else "partly")
        x, y = _times(sx, tx), _times(sy, ty)
        if verdict == "partly":
            why = f"SPAC's T varies {x} than TSMC's in x but {y} in y"
        else:
            why = f"SPAC's T varies {x} in x and {y} in y than TSMC's"
        why += f" {after}; its {volts}."
        phi = _num(A["spac"].get("phi_hat_final"))
        if (
            verdict != "confirmed"
            and _num(A["spac"]["saturation_fraction_after_settle"]) > SATURATES
        ):
            why += f" SPAC's gain ½φ̂‖h‖² has grown with φ̂ (final {_fmt(phi)}), and {_clipped(A, 'spac')}."
    return {
        "claim": "§IV.A: TSMC's control inputs chatter after t = 5 s; SPAC's are smoother",
        "metric": f"A: total variation per second of the generalized force T (x, y; the paper's Figs. 3, 5) {after}; of the wheel voltages (summed) too",
        "measured": (
            f"T_x, T_y: SPAC {_fmt(sx)}, {_fmt(sy)} N/s; TSMC {_fmt(tx)}, {_fmt(ty)} N/s. "
            f"Voltages: SPAC {_fmt(spac_c, 'V/s')}; TSMC {_fmt(tsmc_c, 'V/s')}"
        ),
        "verdict": verdict,
        "why": why,
    }


def _claim_uncertain(B: dict[str, Any]) -> dict[str, str]:
    spac_b = _num(B["spac"]["position_max_error_after_settle"])
    tsmc_b = _num(B["tsmc"]["position_max_error_after_settle"])
    aw_b = _num(_get(B, "tsmc_aw", "position_max_error_after_settle"))
    literal = tsmc_b > LOST and spac_b < TRACKS
    if literal:
        why = (
            f"TSMC as specified loses the path (max {_fmt(tsmc_b, 'm')} > {LOST:g} m), "
            f"SPAC stays on it (max {_fmt(spac_b, 'm')} < {TRACKS:g} m)"
        )
        if aw_b < TRACKS:
            why += (
                f"; but the same TSMC with conditional integration (anti-windup) stays within "
                f"{_fmt(aw_b, 'm')}, so the loss is TSMC's integrator winding up"
            )
            if _num(B["tsmc"]["saturation_fraction_after_settle"]) > 0:
                why += f" while the motors saturate ({_clipped(B, 'tsmc')})"
        elif aw_b > LOST:
            why += f"; TSMC with anti-windup loses it too (max {_fmt(aw_b, 'm')})"
        elif not math.isnan(aw_b):
            why += (
                f"; TSMC with anti-windup does not lose it but does not track within "
                f"{TRACKS:g} m either (max {_fmt(aw_b, 'm')})"
            )
    else:
        parts = []
        if not tsmc_b > LOST:
            parts.append(f"TSMC does not lose the path (max {_fmt(tsmc_b, 'm')} ≤ {LOST:g} m)")
        if not spac_b < TRACKS:
            parts.append(f"SPAC does not stay on it (max {_fmt(spac_b, 'm')} ≥ {TRACKS:g} m)")
        why = "; ".join(parts)
    return {
        "claim": "§IV.B: under F → 1.5F, TSMC loses the path and SPAC does not",
        "metric": f"B: max ‖e_xy‖ {_after(B)}",
        "measured": f"SPAC {_fmt(spac_b, 'm')}; TSMC {_fmt(tsmc_b, 'm')}; TSMC with anti-windup {_fmt(aw_b, 'm')}",
        "verdict": ("partly" if aw_b < TRACKS else "confirmed") if literal else "refuted",
        "why": why + ".",
    }


def _claim_bound(
    A: dict[str, Any], B: dict[str, Any], validation: dict[str, Any]
) -> dict[str, str]:
    bound = _num(A["spac"].get("s_norm_bound"))
    if not bound > 0:  # numbers from before s_norm_bound was kept: the paper's K
        from omni_mj.controllers.spac import SPACGains

        bound = sliding_bound(SPACGains().K)
    fa = _num(A["spac"]["s_bound_fraction_after_settle"])
    fb = _num(B["spac"]["s_bound_fraction_after_settle"])
    ma, mb = _num(A["spac"]["s_norm_max_after_settle"]), _num(B["spac"]["s_norm_max_after_settle"])
    worst = min(fa, fb)
    verdict = "confirmed" if worst >= 0.99 else ("refuted" if worst <= 0.05 else "partly")
    if _nan(fa, fb):
        verdict = NOT_MEASURED
    share = f"{_pct(fa)} (A) and {_pct(fb)} (B) of the control steps {_after(A)}"
    if verdict == "confirmed":
        why = f"‖s‖ stays within the bound {share} (max {_fmt(ma)}, {_fmt(mb)})."
    else:
        over = max(ma, mb) / bound
        why = (
            f"‖s‖ is within the bound only {share}; it stays bounded, but its max "
            f"({_fmt(ma)} in A, {_fmt(mb)} in B) is {over:.2g}× the bound."
        )
        reasons = []
        sat = _num(A["spac"]["saturation_fraction_after_settle"])
        if sat > 0:
            reasons.append(
                f"the commanded T is applied, but with the plant's motors {_clipped(A, 'spac')} in A"
            )
        skew = _num(_get(validation, "models", "paper/mjcf", "skew", "max_positive"))
        if skew > 0:
            reasons.append(
                f"sᵀ(Ḋ−2C)s ≤ 0, which fails for the paper's C (max +{_fmt(skew)} 1/s, see the model row)"
            )
        if reasons:
            why += " The proof assumes " + "; and ".join(reasons) + "."
        lead = {
            0: " The",
            1: " That is not the root cause. The",
            2: " Neither is the root cause. The",
        }
        why += (
            f"{lead[len(reasons)]} cause that needs neither: eq. (20) has no model term, so the"
            " force the plant needs can only come as (K + ½φ̂‖h‖²)s; on a slow circle with no"
            " voltage clipped ‖s‖ follows ‖F‖/(K + ½φ̂‖h‖²) within 10 % on ≥ 90 % of the steps,"
            " above the bound while φ̂ is still small"
            " (tests/test_tracking_bounds.py::test_spac_sliding_variable_carries_the_plant_force)."
        )
    return {
        "claim": f"§III.C, eq. (31): ultimately ‖s‖ ≤ √(n/(2K)) = {bound:.3f} (and e → 0)",
        "metric": f"fraction of control steps with ‖s‖ within the bound {_after(A)}; max ‖s‖",
        "measured": f"A {_pct(fa)} (max {_fmt(ma)}); B {_pct(fb)} (max {_fmt(mb)})",
        "verdict": verdict,
        "why": why,
    }


def _claim_cost(A: dict[str, Any], timed: dict[str, Any] | None = None) -> dict[str, str]:
    if timed:  # timed apart from the simulation (omni_mj.paper.cost): what the claim is about
        spac = _num(_get(timed, "spac", "median_us"))
        rbf = _num(_get(timed, "rbf_smc", "median_us"))
        how = "timed apart from the simulation, best of interleaved rounds"
    else:  # older numbers: the medians inside the closed-loop runs
        cost = A.get("_cost_us", {})
        spac, rbf = _num(cost.get("spac")), _num(cost.get("rbf_smc"))
        how = "inside the scenario-A runs"
    ratio = rbf / spac if spac > 0 else math.nan
    if math.isnan(ratio):
        verdict = NOT_MEASURED
        why = "The compute times of SPAC and RBF-SMC are not both in these numbers."
    else:
        period = _num(_get(A, "_setup", "timing", "control_period")) * 1e6
        # Real time is the claim: confirmed only if SPAC fits in the control period and the
        # full-weight law does not; partly if the full-weight law merely costs more.
        separates = not math.isnan(period) and spac < period <= rbf
        verdict = "confirmed" if separates else ("partly" if ratio > 1 else "refuted")
        why = (
            f"The full-weight law costs {ratio:.3g}× as much as SPAC per step"
            if ratio > 2
            else f"The full-weight law costs only {ratio:.3g}× as much as SPAC per step"
            if ratio > 1
            else f"The full-weight law costs no more than SPAC ({ratio:.3g}× SPAC's time)"
        )
        if not math.isnan(period):
            p = f"the {_fmt(period / 1000, 'ms')} control period"
            worst = max(spac, rbf)
            if worst < period:
                why += (
                    f"; both take at most {100 * worst / period:.0f} % of {p}, so on this machine "
                    "the real-time argument does not separate them"
                )
            elif spac < period:
                why += f"; RBF-SMC exceeds {p}, SPAC fits in it"
            elif rbf < period:
                why += f"; SPAC exceeds {p}, RBF-SMC fits in it"
            else:
                why += f"; both exceed {p}"
        why += "."
    return {
        "claim": "§III.B: single-parameter adaptation is cheap enough for real time; full RBF weights are not",
        "metric": f"median controller compute time per step ({how}; this machine), ratio RBF-SMC / SPAC",
        "measured": f"SPAC {_fmt(spac, 'µs')}; RBF-SMC {_fmt(rbf, 'µs')}; ratio {_fmt(ratio)}",
        "verdict": verdict,
        "why": why,
    }


def _claim_model(val: dict[str, Any]) -> dict[str, str]:
    dm, pm = val["derived/mjcf"], val["paper/mjcf"]
    skew, dskew = _num(pm["skew"]["max_positive"]), _num(dm["skew"]["max_positive"])
    nrmse, dnrmse = _num(pm["nrmse"]["overall"]), _num(dm["nrmse"]["overall"])
    holds, fits = skew <= 0, nrmse <= MODEL_FITS
    verdict = "confirmed" if holds and fits else ("refuted" if not (holds or fits) else "partly")
    if holds:
        why = (
            f"With the printed C, sᵀ(Ḋ−2C)s stays ≤ 0 on the recorded states (max {_fmt(skew)} 1/s)"
        )
    else:
        why = (
            f"With the printed C, sᵀ(Ḋ−2C)s/(‖s‖²‖D‖) reaches +{_fmt(skew)} 1/s on the recorded "
            "states (the printed C has no axle friction Fv/r² and symmetric θ̇(m + 4Jw/r²) terms)"
        )
    why += (
        f"; the printed model predicts q̈ with NRMSE {_fmt(nrmse)} "
        f"({'within' if fits else 'above'} {MODEL_FITS:g})"
    )
    why += f"; the consistently derived model predicts it with NRMSE {_fmt(dnrmse)} and " + (
        f"satisfies the inequality (max {_fmt(dskew)} 1/s)."
        if dskew <= 0
        else f"violates the inequality{' too' if skew > 0 else ''} (max +{_fmt(dskew)} 1/s)."
    )
    return {
        "claim": "§II/§III.C: the model (7) with the printed D and C, and sᵀ(Ḋ − 2C)s ≤ 0",
        "metric": "q̈ prediction NRMSE against MuJoCo (mjcf parameters); max sᵀ(Ḋ−2C)s/(‖s‖²‖D‖) over the recorded states",
        "measured": (
            f"paper model NRMSE {_fmt(nrmse)}, skew max {_fmt(skew)} 1/s; "
            f"derived model NRMSE {_fmt(dnrmse)}, skew max {_fmt(dskew)} 1/s"
        ),
        "verdict": verdict,
        "why": why,
    }


def _drift_times(d: dict[str, Any]) -> tuple[float, float]:
    """Middle and end of the drift run [s] (60 s and 120 s in numbers that predate them)."""
    mid, end = _num(d.get("t_half")), _num(d.get("t_end"))
    return (60.0 if math.isnan(mid) else mid), (120.0 if math.isnan(end) else end)


def _claim_drift(drift: dict[str, Any]) -> dict[str, str]:
    s0, s1 = drift["spac"], drift["spac_leak"]
    g0, g1 = _num(s0["growth_last_half"]), _num(s1["growth_last_half"])
    r0, r1 = _rel_growth(s0), _rel_growth(s1)
    mid, end = _drift_times(s0)
    last = f"the last {end - mid:.0f} s"
    verdict = "confirmed" if r0 <= SETTLED else ("partly" if r0 <= SLOWING else "refuted")
    start, final = _fmt(s0["phi_hat_at_60s"]), _fmt(s0["phi_hat_final"])
    why = {
        "confirmed": f"Without leakage (eq. 21) φ̂ grows only {_pct(r0)} over {last} ({start} → {final}): it has levelled off",
        "partly": f"Without leakage (eq. 21) φ̂ still grows {_pct(r0)} over {last} ({start} → {final}): slowing, not settled",
        "refuted": f"Eq. (21) has no leakage: φ̂ grows {_pct(r0)} over {last} ({start} → {final}), parameter drift",
    }[verdict]
    e0, e1 = _num(s0["position_rmse_after_settle"]), _num(s1["position_rmse_after_settle"])
    why += f"; position RMSE {_fmt(e0, 'm')}, against {_fmt(e1, 'm')} with σ-leakage. "
    smaller = _times(_num(s1["phi_hat_final"]), _num(s0["phi_hat_final"]), "larger", "smaller")
    lf = f"{_fmt(s1['phi_hat_at_60s'])} → {_fmt(s1['phi_hat_final'])}"
    if r1 < -SETTLED:
        why += f"With σ-modification φ̂ decreases ({_pct(r1)} over {last}, {lf}) and ends {smaller}."
    elif r1 <= SETTLED:
        why += (
            f"With σ-modification φ̂ levels off ({_pct(r1)} over {last}, {lf}) and ends {smaller}."
        )
    else:
        why += f"With σ-modification φ̂ is still growing ({_pct(r1)} over {last}, {lf}), but ends {smaller}."
    return {
        "claim": "§III.C: the adapting process converges",
        "metric": f"growth of φ̂ over the second half of a {end:.0f} s run with measurement noise, relative to φ̂ at {mid:.0f} s",
        "measured": f"SPAC {g0:+.3g} ({_pct(r0)}); SPAC with σ-leakage {g1:+.3g} ({_pct(r1)})",
        "verdict": verdict,
        "why": why,
    }


def verdicts(numbers: dict[str, Any]) -> list[dict[str, str]]:
    """One row per claim: claim, metric, measured values, verdict, why."""
    A, B = numbers["scenarios"]["A"], numbers["scenarios"]["B"]
    validation = numbers.get("validation", {})
    rows = [
        _claim_speed(A),
        _claim_chattering(A),
        _claim_uncertain(B),
        _claim_bound(A, B, validation),
        _claim_cost(A, numbers.get("cost")),
    ]
    if validation.get("models"):
        rows.append(_claim_model(validation["models"]))
    if numbers.get("drift"):
        rows.append(_claim_drift(numbers["drift"]))
    return rows
