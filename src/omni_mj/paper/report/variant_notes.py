"""What the named variants show beside each verdict: explanation, never a verdict's input.

A variant (:data:`~omni_mj.paper.report.settings.VARIANTS`) is one of the paper's controllers with
one
gain changed. The verdict rules (:mod:`omni_mj.paper.report.claims`) see only the printed
controllers
(:func:`printed`); each claim's ``variants`` note says

- which verdicts a variant would change if it stood in place of its printed controller
  (:func:`in_place`: the same rule on the same numbers, the printed controller's entry replaced
  by the variant's), and
- what a variant's one change isolates: TSMC's integrator wind-up (``tsmc_aw``) behind its
  §IV.A transient and its §IV.B loss, a switching gain sized to the 1.5F uncertainty bound
  (``tsmc_ksw``), σ-leakage against φ̂'s drift (the drift run's ``spac_leak``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

from omni_mj.paper.prose import (
    after_settling,
    any_nan,
    clipped,
    drift_times,
    fmt,
    num,
    pct,
    rel_growth,
    times,
)
from omni_mj.paper.report.causes import loss_conclusion
from omni_mj.paper.report.ladder_evidence import slip_needed
from omni_mj.paper.report.scenario import Numbers, Scenario
from omni_mj.paper.report.settings import VARIANTS
from omni_mj.paper.report.thresholds import LOST, SETTLED, TRACKS

__all__ = ["in_place", "notes", "printed"]

_READS: tuple[tuple[tuple[str, ...], tuple[str, ...]], ...] = (
    (("A",), ("spac", "tsmc")),  # §IV.A speed and error
    (("A",), ("spac", "tsmc")),  # §IV.A smoothness
    (("B",), ("spac", "tsmc")),  # §IV.B
    (("A", "B"), ("spac",)),  # eq. (31)'s bound
    ((), ()),  # §III.B cost: timed apart, no variant
    ((), ()),  # the model
    (("drift",), ("spac",)),  # φ̂ converges: the drift run
)
"""Per claim (in :func:`omni_mj.paper.report.claims.verdicts`' order): where its rule reads the
controllers (scenario keys, or the drift run) and which printed controllers it reads."""


def printed(scenario: Scenario) -> Scenario:
    """``scenario`` without the named variants: what the verdict rules judge."""
    runs = {k: v for k, v in scenario.runs.items() if k not in VARIANTS}
    return dataclasses.replace(scenario, runs=runs)


def _sources(numbers: Numbers, where: tuple[str, ...]) -> list[Mapping[str, object]]:
    return [numbers.drift if w == "drift" else numbers.scenarios[w].runs for w in where]


def in_place(numbers: Numbers) -> dict[str, Numbers]:
    """Per variant present in the numbers: the numbers with the variant's entry in place of its
    printed controller's (in every scenario and in the drift run that holds the variant)."""
    out = {}
    for label, variant in VARIANTS.items():
        scenarios = dict(numbers.scenarios)
        found = False
        for key, scenario in scenarios.items():
            if label in scenario.runs:
                runs = {**scenario.runs, variant.kind: scenario.runs[label]}
                scenarios[key] = dataclasses.replace(scenario, runs=runs)
                found = True
        drift = numbers.drift
        if label in drift:
            drift = {**drift, variant.kind: drift[label]}
            found = True
        if found:
            out[label] = dataclasses.replace(numbers, scenarios=scenarios, drift=drift)
    return out


def _swaps(numbers: Numbers, index: int, verdict: str, swapped: dict[str, list[str]]) -> str:
    """``"In place of its printed controller, tsmc_aw would make it refuted; spac_bl, … keep
    it"`` for the variants this claim's rule reads ("" if none)."""
    where, kinds = _READS[index]
    sources = _sources(numbers, where)
    labels = [
        label
        for label in swapped
        if VARIANTS[label].kind in kinds and any(label in s for s in sources)
    ]
    if not labels:
        return ""
    change = [f"{label} would make it {swapped[label][index]}" for label in labels
              if swapped[label][index] != verdict]  # fmt: skip
    keep = [label for label in labels if swapped[label][index] == verdict]
    parts = []
    if change:
        parts.append(", ".join(change))
    if keep:
        parts.append(f"{', '.join(keep)} {'keeps' if len(keep) == 1 else 'keep'} it")
    return "In place of its printed controller, " + "; ".join(parts) + "."


def _speed(A: Scenario) -> str:
    """TSMC's early error with and without its integrator's wind-up (§IV.A)."""
    if "tsmc_aw" not in A.runs:
        return ""
    spac_e, tsmc_e, aw_e = (
        A.runs[label].position_rmse_after_settle for label in ("spac", "tsmc", "tsmc_aw")
    )
    if not (spac_e < tsmc_e and aw_e < spac_e):
        return ""
    return (
        f" TSMC with anti-windup reaches {fmt(aw_e, 'm')} {after_settling(A)}, so TSMC's larger "
        "early error is its integrator wind-up, not its sliding law."
    )


def _max_error(B: Scenario, label: str) -> str:
    worst = B.runs[label].position_max_error_after_settle
    if worst > LOST:
        return f"loses the path (max {fmt(worst, 'm')})"
    if worst < TRACKS:
        return f"stays on the path (max {fmt(worst, 'm')})"
    return f"neither loses the path nor tracks within {TRACKS:g} m (max {fmt(worst, 'm')})"


def _windup(B: Scenario, ladder: list[dict[str, Any]]) -> str:
    """What TSMC with anti-windup (its integrator the one change) says about the §IV.B loss."""
    if "tsmc_aw" not in B.runs or not B.runs["tsmc"].position_max_error_after_settle > LOST:
        return ""
    aw_b = B.runs["tsmc_aw"].position_max_error_after_settle
    if any_nan(aw_b):
        return ""
    aw_tracks = aw_b < TRACKS
    text = f" TSMC with conditional integration (anti-windup) {_max_error(B, 'tsmc_aw')}"
    if aw_tracks:
        saturated = B.runs["tsmc"].saturation_fraction_after_settle > 0
        clip = f" while {clipped(B, 'tsmc')}" if saturated else ""
        text += f": the printed TSMC's integrator winds up{clip}"
    return text + loss_conclusion(B, aw_tracks, slip_needed(ladder)) + "."


def _bound(B: Scenario) -> str:
    """TSMC with its switching gain sized to the uncertainty bound of 1.5F (§IV.B)."""
    if "tsmc_ksw" not in B.runs:
        return ""
    k_sw = num(VARIANTS["tsmc_ksw"].value)
    delta = B.uncertainty
    sized = (
        " (the uncertainty bound, the largest magnitude of ΔD q̈_d + ΔC q̇_d along the "
        "reference, is "
        f"{fmt(delta[0], 'N', 4)}, {fmt(delta[1], 'N', 4)}, {fmt(delta[2], 'N·m', 4)} on x, "
        "y, θ)"
        if len(delta) == 3 and not any_nan(*delta)
        else ""
    )
    text = f" TSMC with k_sw = {k_sw:g} N{sized} {_max_error(B, 'tsmc_ksw')}"
    if B.runs["tsmc_ksw"].saturation_fraction_after_settle > 0:
        text += f"; {clipped(B, 'tsmc_ksw')}, and a saturated motor gives no switching term"
    return text + "."


def _leakage(drift: Mapping[str, Mapping[str, object]]) -> str:
    """φ̂ with σ-leakage over the drift run (the same noise, a convex Euler update)."""
    if "spac_leak" not in drift:
        return ""
    s0, s1 = drift["spac"], drift["spac_leak"]
    r1 = rel_growth(s1)
    mid, end = drift_times(s0)
    last = f"the last {end - mid:.0f} s"
    smaller = times(num(s1["phi_hat_final"]), num(s0["phi_hat_final"]), "larger", "smaller")
    lf = f"{fmt(s1['phi_hat_at_60s'])} → {fmt(s1['phi_hat_final'])}"
    text = f" With σ-leakage the position RMSE is {fmt(s1['position_rmse_after_settle'], 'm')}; "
    if r1 < -SETTLED:
        return text + f"φ̂ decreases ({pct(r1)} over {last}, {lf}) and ends {smaller}."
    if r1 <= SETTLED:
        return text + f"φ̂ levels off ({pct(r1)} over {last}, {lf}) and ends {smaller}."
    return text + f"φ̂ is still growing ({pct(r1)} over {last}, {lf}), but ends {smaller}."


def notes(numbers: Numbers, verdicts: list[str], swapped: dict[str, list[str]]) -> list[str]:
    """One note per claim (the rules' order): the verdicts the variants would give in place of
    their printed controllers, then what a variant's one change isolates ("" if nothing).

    Args:
        numbers: The report's numbers, variants included.
        verdicts: The printed controllers' verdicts, one per claim.
        swapped: Per variant, the verdicts with it in place (:func:`in_place`, judged).
    """
    A, B = numbers.scenarios["A"], numbers.scenarios["B"]
    specific = [
        _speed(A),
        "",
        _windup(B, numbers.ladder) + _bound(B),
        "",
        "",
        "",
        _leakage(numbers.drift),
    ]
    return [
        (_swaps(numbers, i, verdict, swapped) + specific[i]).strip()
        for i, verdict in enumerate(verdicts)
    ]
