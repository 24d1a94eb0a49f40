"""Verdicts on the paper's claims, as rules on the numbers of ``docs/reproduction/claims.json``.

Every verdict is a rule on the measured numbers (``claims.json``), written next to the claim,
and every sentence of the report is generated from those numbers or chosen by the branch of
the rule that fired, so the report cannot say more than the numbers do. A claim whose numbers
are undefined (NaN, e.g. a controller that logs no T) gets the verdict ``not measured``. The
rules read each controller's numbers typed (:class:`~omni_mj.paper.report.scenario.Scenario`).

The rules judge the controllers as printed: :func:`verdicts` hands them the scenarios without
the named variants (:data:`~omni_mj.paper.report.settings.VARIANTS`), so no variant can decide a
verdict. What the variants show is each row's ``variants`` note
(:mod:`omni_mj.paper.report.variant_notes`): the verdict each rule would give with a variant in place
of its printed controller, and the mechanisms a variant's one change isolates.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from omni_mj.experiment.metrics import CONVERGENCE_BAND
from omni_mj.paper.prose import (
    after_settling,
    any_nan,
    clipped,
    drift_times,
    fmt,
    last_half,
    num,
    pct,
    rel_growth,
    times,
)
from omni_mj.paper.report import variant_notes
from omni_mj.paper.report.causes import hop_sentence, loss_evidence, steady_state_hop
from omni_mj.paper.report.ladder_evidence import bound_on_rung0, ladder_sentence
from omni_mj.paper.report.scenario import Numbers, Scenario
from omni_mj.paper.report.thresholds import (
    LOST,
    MODEL_FITS,
    NOT_MEASURED,
    SATURATES,
    SETTLED,
    SLOWING,
    TRACKS,
)

__all__ = ["LOST", "MODEL_FITS", "NOT_MEASURED", "SATURATES", "SETTLED", "SLOWING", "TRACKS",
           "smoother", "verdicts"]  # fmt: skip


def _lt(a: float, b: float) -> bool:
    """a < b with NaN meaning "never" (+∞)."""
    a = math.inf if math.isnan(a) else a
    b = math.inf if math.isnan(b) else b
    return a < b


def _convergence_sentence(A: Scenario, spac_t: float, tsmc_t: float, band: str) -> str:
    """Who stays within the band first (NaN: never)."""
    if _lt(spac_t, tsmc_t):
        return f"SPAC stays within {band} from {fmt(spac_t, 's')}, " + (
            "TSMC never does" if math.isnan(tsmc_t) else f"TSMC from {fmt(tsmc_t, 's')}"
        )
    if math.isnan(spac_t) and math.isnan(tsmc_t):
        return f"Neither stays within {band} to the end of the run"
    if math.isnan(spac_t):
        timing = f"SPAC never stays within {band}, TSMC does from {fmt(tsmc_t, 's')}"
        if A.runs["spac"].saturation_fraction_after_settle > SATURATES:
            timing += f" (SPAC runs against the voltage limits: {clipped(A, 'spac')})"
        return timing
    if spac_t == tsmc_t:
        return f"Both stay within {band} from {fmt(spac_t, 's')}"
    return f"TSMC stays within {band} first ({fmt(tsmc_t, 's')} against SPAC's {fmt(spac_t, 's')})"


def _claim_speed(A: Scenario) -> dict[str, str]:
    spac, tsmc = A.runs["spac"], A.runs["tsmc"]
    spac_t, tsmc_t = spac.convergence_time, tsmc.convergence_time
    spac_e, tsmc_e = spac.position_rmse_after_settle, tsmc.position_rmse_after_settle
    faster, smaller = _lt(spac_t, tsmc_t), spac_e < tsmc_e
    band = f"{CONVERGENCE_BAND * 100:.0f} cm"
    after = after_settling(A)
    timing = _convergence_sentence(A, spac_t, tsmc_t, band)
    spac_l, tsmc_l = spac.position_rmse_last_half, tsmc.position_rmse_last_half
    late = last_half(A)
    windowed: bool | None = smaller  # None: the two windows disagree (window-dependent)
    if not any_nan(spac_l, tsmc_l) and (spac_l < tsmc_l) != smaller:
        windowed = None
    if any_nan(spac_e, tsmc_e):
        error = "the RMSE is not measured"
    else:
        first = (
            f"SPAC's RMSE {after} is {times(spac_e, tsmc_e, 'larger', 'smaller')} "
            f"({fmt(spac_e, 'm')} against {fmt(tsmc_e, 'm')})"
            if spac_e < tsmc_e
            else f"TSMC's RMSE {after} is {'the same' if tsmc_e == spac_e else 'smaller'} "
            f"({fmt(tsmc_e, 'm')} against SPAC's {fmt(spac_e, 'm')})"
        )
        if any_nan(spac_l, tsmc_l):
            error = first
        elif windowed is not None:
            who = "SPAC's" if smaller else "TSMC's"
            error = f"{first}, and {late} {who} is smaller too ({fmt(spac_l, 'm')} against TSMC's {fmt(tsmc_l, 'm')})"
        elif spac_e < tsmc_e:
            error = (
                f"{first}, but only through TSMC's transient: {late} TSMC's RMSE is "
                f"{times(tsmc_l, spac_l, 'larger', 'smaller')} ({fmt(tsmc_l, 'm')} against SPAC's {fmt(spac_l, 'm')}): "
                "the error claim depends on the window"
            )
        else:
            error = (
                f"{first}, but {late} SPAC's is smaller ({fmt(spac_l, 'm')} against TSMC's {fmt(tsmc_l, 'm')}): "
                "the error claim depends on the window"
            )
    measured_l = (
        "" if any_nan(spac_l, tsmc_l) else f" ({fmt(spac_l, 'm')} {late})",
        "" if any_nan(spac_l, tsmc_l) else f" ({fmt(tsmc_l, 'm')} {late})",
    )
    return {
        "claim": "§IV.A: with the model known exactly, SPAC tracks faster and with smaller error than TSMC",
        "metric": f"A: time to stay within {band}; position RMSE {after} and {late} (both must agree: where they do not, the error claim is window-dependent and does not hold)",
        "measured": f"SPAC {fmt(spac_t, 's')}, {fmt(spac_e, 'm')}{measured_l[0]}; TSMC {fmt(tsmc_t, 's')}, {fmt(tsmc_e, 'm')}{measured_l[1]}",
        "verdict": "confirmed"
        if faster and windowed
        else ("refuted" if not (faster or windowed) else "partly"),
        "why": f"{timing}; {error}." + steady_state_hop(A, spac_l, tsmc_l),
    }


def smoother(spac_xy: tuple[float, float], tsmc_xy: tuple[float, float]) -> str:
    """The §IV.A smoothness rule on one chattering measure of T's x and y axes (any unit, the
    same for both controllers): ``confirmed`` if SPAC's is smaller on both axes, ``refuted`` on
    neither, else ``partly``; ``not measured`` if a value is NaN."""
    if any_nan(*spac_xy, *tsmc_xy):
        return NOT_MEASURED
    less = [a < b for a, b in zip(spac_xy, tsmc_xy, strict=True)]
    return "confirmed" if all(less) else ("refuted" if not any(less) else "partly")


def _claim_chattering(A: Scenario) -> dict[str, str]:
    spac, tsmc = A.runs["spac"], A.runs["tsmc"]
    spac_c, tsmc_c = spac.chattering_v_per_s, tsmc.chattering_v_per_s
    sx, sy = spac.chattering_T_per_s[:2]
    tx, ty = tsmc.chattering_T_per_s[:2]
    after = after_settling(A)
    volts = (
        f"wheel voltages vary {times(spac_c, tsmc_c)} than TSMC's "
        f"({fmt(spac_c, 'V/s')} against {fmt(tsmc_c, 'V/s')})"
    )
    verdict = smoother((sx, sy), (tx, ty))
    if verdict == NOT_MEASURED:
        why = f"The total variation of T is not in these numbers; SPAC's {volts}."
    else:
        x, y = times(sx, tx), times(sy, ty)
        if verdict == "partly":
            why = f"SPAC's T varies {x} than TSMC's in x but {y} in y"
        else:
            why = f"SPAC's T varies {x} in x and {y} in y than TSMC's"
        why += f" {after}; its {volts}."
        phi = num(spac.phi_hat_final)
        if verdict != "confirmed" and spac.saturation_fraction_after_settle > SATURATES:
            why += f" SPAC's gain ½φ̂‖h‖² has grown with φ̂ (final {fmt(phi)}), and {clipped(A, 'spac')}."
            why += hop_sentence(A, "spac", "tsmc", "Its ±24 V bang-bang makes the chassis hop")
    return {
        "claim": "§IV.A: TSMC's control inputs chatter after t = 5 s; SPAC's are smoother",
        "metric": f"A: total variation per second of the generalized force T (x, y; the paper's Figs. 3, 5) {after}; of the wheel voltages (summed) too",
        "measured": (
            f"T_x, T_y: SPAC {fmt(sx)}, {fmt(sy)} N/s; TSMC {fmt(tx)}, {fmt(ty)} N/s. "
            f"Voltages: SPAC {fmt(spac_c, 'V/s')}; TSMC {fmt(tsmc_c, 'V/s')}"
        ),
        "verdict": verdict,
        "why": why,
    }


def _claim_uncertain(B: Scenario, ladder: list[dict[str, Any]]) -> dict[str, str]:
    spac_b = B.runs["spac"].position_max_error_after_settle
    tsmc_b = B.runs["tsmc"].position_max_error_after_settle
    literal = tsmc_b > LOST and spac_b < TRACKS
    if literal:
        why = (
            f"TSMC as specified loses the path (max {fmt(tsmc_b, 'm')} > {LOST:g} m), "
            f"SPAC stays on it (max {fmt(spac_b, 'm')} < {TRACKS:g} m)"
        ) + loss_evidence(B)
    else:
        parts = []
        if not tsmc_b > LOST:
            parts.append(f"TSMC does not lose the path (max {fmt(tsmc_b, 'm')} ≤ {LOST:g} m)")
        if not spac_b < TRACKS:
            parts.append(f"SPAC does not stay on it (max {fmt(spac_b, 'm')} ≥ {TRACKS:g} m)")
        why = "; ".join(parts)
    return {
        "claim": "§IV.B: under F → 1.5F, TSMC loses the path and SPAC does not",
        "metric": f"B: max ‖e_xy‖ {after_settling(B)}",
        "measured": f"SPAC {fmt(spac_b, 'm')}; TSMC {fmt(tsmc_b, 'm')}",
        "verdict": "confirmed" if literal else "refuted",
        "why": why + "." + ladder_sentence(ladder),
    }


def _claim_bound(
    A: Scenario,
    B: Scenario,
    validation: Mapping[str, Any],
    ladder: list[dict[str, Any]] | None = None,
) -> dict[str, str]:
    a, b = A.runs["spac"], B.runs["spac"]
    bound = num(a.s_norm_bound)
    fa, fb = num(a.s_bound_fraction_after_settle), num(b.s_bound_fraction_after_settle)
    ma, mb = num(a.s_norm_max_after_settle), num(b.s_norm_max_after_settle)
    worst = min(fa, fb)
    verdict = "confirmed" if worst >= 0.99 else ("refuted" if worst <= 0.05 else "partly")
    if any_nan(fa, fb):
        verdict = NOT_MEASURED
    share = f"{pct(fa)} (A) and {pct(fb)} (B) of the control steps {after_settling(A)}"
    if verdict == "confirmed":
        why = f"‖s‖ stays within the bound {share} (max {fmt(ma)}, {fmt(mb)})."
    else:
        over = max(ma, mb) / bound
        why = (
            f"‖s‖ is within the bound only {share}; it stays bounded, but its max "
            f"({fmt(ma)} in A, {fmt(mb)} in B) is {over:.2g}× the bound."
        )
        rung0 = bound_on_rung0(ladder or [])
        if rung0:
            why += (
                f" It fails in the paper's own world too (the claim map's rung 0: the analytic "
                f"plant, no voltage limit, {rung0}), so the voltage limit is not why."
            )
        reasons = []
        if a.saturation_fraction_after_settle > 0:
            reasons.append(
                f"the commanded T is applied, but with the plant's motors {clipped(A, 'spac')} in A"
            )
        skew = num(validation["models"]["paper/mjcf"]["skew"]["max_positive"])
        if skew > 0:
            reasons.append(
                f"sᵀ(Ḋ−2C)s ≤ 0, which fails for the paper's C (max +{fmt(skew)} 1/s, see the model row)"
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
            " force the plant needs can only come as (K + ½φ̂‖h‖²)s, which keeps ‖s‖ near"
            " ‖F‖/(K + ½φ̂‖h‖²), above the bound while φ̂ is still small (on a slow circle with no"
            " voltage clipped, a test asserts it:"
            " tests/experiment/test_tracking_bounds.py::test_spac_sliding_variable_carries_the_plant_force)."
        )
    return {
        "claim": f"§III.C, eq. (31): ultimately ‖s‖ ≤ √(n/(2K)) = {bound:.3f} (and e → 0)",
        "metric": f"fraction of control steps with ‖s‖ within the bound {after_settling(A)}; max ‖s‖",
        "measured": f"A {pct(fa)} (max {fmt(ma)}); B {pct(fb)} (max {fmt(mb)})",
        "verdict": verdict,
        "why": why,
    }


def _claim_cost(A: Scenario, timed: Mapping[str, Mapping[str, object]]) -> dict[str, str]:
    # timed apart from the simulation (omni_mj.paper.cost): what the claim is about
    spac, rbf = num(timed["spac"]["median_us"]), num(timed["rbf_smc"]["median_us"])
    how = "timed apart from the simulation, best of interleaved rounds"
    ratio = rbf / spac
    period = A.control_period * 1e6
    # Real time is the claim: confirmed only if SPAC fits in the control period and the
    # full-weight law does not; refuted if the full-weight law fits too (or costs no more):
    # then real time does not separate them, whatever the ratio; partly if neither fits but
    # the full-weight law costs more.
    separates = spac < period <= rbf
    if separates:
        verdict = "confirmed"
    elif rbf < period or ratio <= 1:
        verdict = "refuted"
    else:
        verdict = "partly"
    why = (
        f"The full-weight law costs {ratio:.3g}× as much as SPAC per step"
        if ratio > 2
        else f"The full-weight law costs only {ratio:.3g}× as much as SPAC per step"
        if ratio > 1
        else f"The full-weight law costs no more than SPAC ({ratio:.3g}× SPAC's time)"
    )
    p = f"the {fmt(period / 1000, 'ms')} control period"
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
        "measured": f"SPAC {fmt(spac, 'µs')}; RBF-SMC {fmt(rbf, 'µs')}; ratio {fmt(ratio)}",
        "verdict": verdict,
        "why": why,
    }


def _claim_model(val: Mapping[str, Any]) -> dict[str, str]:
    dm, pm = val["derived/mjcf"], val["paper/mjcf"]
    skew, dskew = num(pm["skew"]["max_positive"]), num(dm["skew"]["max_positive"])
    nrmse, dnrmse = num(pm["nrmse"]["overall"]), num(dm["nrmse"]["overall"])
    holds, fits = skew <= 0, nrmse <= MODEL_FITS
    verdict = "confirmed" if holds and fits else ("refuted" if not (holds or fits) else "partly")
    if holds:
        why = (
            f"With the printed C, sᵀ(Ḋ−2C)s stays ≤ 0 on the recorded states (max {fmt(skew)} 1/s)"
        )
    else:
        why = (
            f"With the printed C, sᵀ(Ḋ−2C)s/(‖s‖²‖D‖) reaches +{fmt(skew)} 1/s on the recorded "
            "states (the printed C has no axle friction Fv/r² and symmetric θ̇(m + 4Jw/r²) terms)"
        )
    why += (
        f"; the printed model predicts q̈ with NRMSE {fmt(nrmse)} "
        f"({'within' if fits else 'above'} {MODEL_FITS:g})"
    )
    why += f"; the consistently derived model predicts it with NRMSE {fmt(dnrmse)} and " + (
        f"satisfies the inequality (max {fmt(dskew)} 1/s)."
        if dskew <= 0
        else f"violates the inequality{' too' if skew > 0 else ''} (max +{fmt(dskew)} 1/s)."
    )
    return {
        "claim": "§II/§III.C: the model (7) with the printed D and C, and sᵀ(Ḋ − 2C)s ≤ 0",
        "metric": "q̈ prediction NRMSE against MuJoCo (mjcf parameters); max sᵀ(Ḋ−2C)s/(‖s‖²‖D‖) over the recorded states",
        "measured": (
            f"paper model NRMSE {fmt(nrmse)}, skew max {fmt(skew)} 1/s; "
            f"derived model NRMSE {fmt(dnrmse)}, skew max {fmt(dskew)} 1/s"
        ),
        "verdict": verdict,
        "why": why,
    }


def _claim_drift(drift: Mapping[str, Mapping[str, object]]) -> dict[str, str]:
    s0 = drift["spac"]
    g0, r0 = num(s0["growth_last_half"]), rel_growth(s0)
    mid, end = drift_times(s0)
    last = f"the last {end - mid:.0f} s"
    verdict = "confirmed" if r0 <= SETTLED else ("partly" if r0 <= SLOWING else "refuted")
    start, final = fmt(s0["phi_hat_at_60s"]), fmt(s0["phi_hat_final"])
    why = {
        "confirmed": f"Without leakage (eq. 21) φ̂ grows only {pct(r0)} over {last} ({start} → {final}): it has levelled off",
        "partly": f"Without leakage (eq. 21) φ̂ still grows {pct(r0)} over {last} ({start} → {final}): slowing, not settled",
        "refuted": f"Eq. (21) has no leakage: φ̂ grows {pct(r0)} over {last} ({start} → {final}), parameter drift",
    }[verdict]
    why += f"; position RMSE {fmt(s0['position_rmse_after_settle'], 'm')}."
    return {
        "claim": "§III.C: the adapting process converges",
        "metric": f"growth of φ̂ over the second half of a {end:.0f} s run with measurement noise, relative to φ̂ at {mid:.0f} s",
        "measured": f"SPAC {g0:+.3g} ({pct(r0)})",
        "verdict": verdict,
        "why": why,
    }


def _judged(numbers: Numbers) -> list[dict[str, str]]:
    """The rules on the printed controllers' numbers (the variants left out), one row per claim."""
    A, B = (variant_notes.printed(numbers.scenarios[k]) for k in ("A", "B"))
    validation = numbers.validation
    return [
        _claim_speed(A),
        _claim_chattering(A),
        _claim_uncertain(B, numbers.ladder),
        _claim_bound(A, B, validation, numbers.ladder),
        _claim_cost(A, numbers.cost),
        _claim_model(validation["models"]),
        _claim_drift({"spac": numbers.drift["spac"]}),
    ]


def verdicts(numbers: dict[str, Any]) -> list[dict[str, str]]:
    """One row per claim: claim, metric, measured values, verdict, why (the printed
    controllers), and ``variants`` (what the named variants show; never part of the verdict).

    Raises:
        ConfigError: A controller's entry that is not a ``RunMetrics`` document.
    """
    typed = Numbers.from_json(numbers)
    rows = _judged(typed)
    swapped = {
        label: [row["verdict"] for row in _judged(numbers_with)]
        for label, numbers_with in variant_notes.in_place(typed).items()
    }
    notes = variant_notes.notes(typed, [row["verdict"] for row in rows], swapped)
    return [{**row, "variants": note} for row, note in zip(rows, notes, strict=True)]
