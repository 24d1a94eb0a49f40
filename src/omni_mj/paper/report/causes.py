"""Contact mechanisms in the report's cause sentences: wheel slip, the traction limit, hopping.

The verdict rules (:mod:`omni_mj.paper.report.claims`) and the variants' notes
(:mod:`omni_mj.paper.report.variant_notes`) name a mechanism only when the numbers of
``claims.json``
support it: slip when a controller's wheels slip on more than :data:`SLIPS` of
the wheel-steps in a window, hopping when a wheel is off the floor in more than :data:`HOPS` of
the control steps after settling. Each clause quotes its numbers and their definitions; a clause
whose numbers are missing (NaN, or a ``claims.json`` written before they existed) is ``""``.
"""

from __future__ import annotations

import math

from omni_mj.paper.prose import after_settling, any_nan, clipped, fmt, pct
from omni_mj.paper.report.scenario import Scenario
from omni_mj.robot.motor import stall_torque

SLIPS = 0.05
"""Fraction of wheel-steps with |slip| above the threshold beyond which slip is named [-]."""
HOPS = 0.25
"""Fraction of control steps after settling with a wheel off the floor beyond which the
chassis is said to hop [-] (TSMC's smooth command in §IV.A: 8 %; SPAC's ±24 V: 92 %)."""


def before_settling(scenario: Scenario) -> str:
    """``"for t < 5 s"``: the window of the metrics "before settling" (the first seconds)."""
    return f"for t < {scenario.settle_time:g} s"


def slips(scenario: Scenario, label: str) -> bool:
    """Do ``label``'s wheels slip on more than :data:`SLIPS` of the wheel-steps in a window?"""
    m = scenario.runs[label]
    early, late = m.slip_fraction_before_settle, m.slip_fraction_after_settle
    return (early > SLIPS or late > SLIPS) and not any_nan(early, late)


def slip_clause(scenario: Scenario, label: str, subject: str = "its wheels") -> str:
    """``"its wheels slip on 41 % of the wheel-steps for t < 5 s and 12 % for t ≥ 5 s (|slip| >
    5 mm/s"`` (the parenthesis left open for more; "" if not measured)."""
    m = scenario.runs[label]
    early, late = m.slip_fraction_before_settle, m.slip_fraction_after_settle
    if any_nan(early, late):
        return ""
    threshold = m.slip_threshold * 1000
    return (
        f"{subject} slip on {pct(early)} of the wheel-steps {before_settling(scenario)} and "
        f"{pct(late)} {after_settling(scenario)} (|slip| > {fmt(threshold, 'mm/s')}"
    )


def stall_force(scenario: Scenario) -> float:
    """Rim force of a stalled wheel at the supply voltage [N]: stall torque / wheel radius."""
    return stall_torque(scenario.plant) / scenario.plant.r


def traction_clause(scenario: Scenario) -> str:
    """``"the traction limit of the wheel closest to slipping is 93.2 N (μ N_k) against a stall
    force of 224 N per wheel, so the motors can break traction"`` ("" if not measured)."""
    limit = scenario.traction_limit
    stall = stall_force(scenario)
    if any_nan(limit, stall):
        return ""
    can = "the motors can break traction" if limit < stall else "a stalled motor alone cannot"
    return (
        f"the traction limit of the wheel closest to slipping is {fmt(limit, 'N')} (μ N_k) "
        f"against a stall force of {fmt(stall, 'N')} per wheel, so {can}"
    )


def off_floor(scenario: Scenario, label: str) -> float:
    """``label``'s fraction of control steps after settling with a wheel off the floor (NaN)."""
    return scenario.runs[label].wheel_off_floor_fraction_after_settle


def hops(scenario: Scenario, label: str) -> bool:
    """Is a wheel of ``label`` off the floor in more than :data:`HOPS` of the steps?"""
    return off_floor(scenario, label) > HOPS


def contact_clause(scenario: Scenario, label: str, other: str | None = None) -> str:
    """``"a wheel is off the floor in 92 % of the control steps for t ≥ 5 s (TSMC's: 7.8 %),
    tilt at most 0.48°"`` ("" if not measured); ``other`` is quoted beside it."""
    frac = off_floor(scenario, label)
    if any_nan(frac):
        return ""
    text = (
        f"a wheel is off the floor in {pct(frac)} of the control steps {after_settling(scenario)}"
    )
    if other is not None and not any_nan(off_floor(scenario, other)):
        text += f" ({other.upper()}'s: {pct(off_floor(scenario, other))})"
    tilt = scenario.runs[label].max_tilt_after_settle_deg
    return text + ("" if any_nan(tilt) else f", tilt at most {fmt(tilt, digits=2)}°")


def hop_sentence(scenario: Scenario, label: str, other: str, lead: str) -> str:
    """``" {lead}: a wheel is off the floor in 92 % of …."`` if ``label``'s chassis hops, else
    ""; ``other``'s fraction is quoted beside it."""
    if not hops(scenario, label):
        return ""
    return f" {lead}: {contact_clause(scenario, label, other)}."


def _tsmc_slip(B: Scenario) -> bool | None:
    """Do the printed TSMC's wheels slip under 1.5F (None: not measured)?"""
    return slips(B, "tsmc") if slip_clause(B, "tsmc") else None


def _saturated(B: Scenario) -> bool:
    return B.runs["tsmc"].saturation_fraction_after_settle > 0


def loss_conclusion(B: Scenario, aw_tracks: bool, slip_needed: bool | None = None) -> str:
    """What the mechanisms add up to once the anti-windup variant is known: ``" — so the loss is
    wind-up under saturation and slip together (…)"`` ("" where the numbers choose no branch).

    Args:
        B: Scenario B's numbers, the variant ``tsmc_aw`` among them.
        aw_tracks: TSMC with anti-windup keeps the path (the one change: its integrator).
        slip_needed: What the claim map's ladder says
            (:func:`omni_mj.paper.report.ladder_evidence.slip_needed`), None where it is not known.
    """
    slip, saturated = _tsmc_slip(B), _saturated(B)
    windup = "wind-up under saturation" if saturated else "wind-up"
    if aw_tracks and slip and slip_needed is False:
        what = f"{windup}; slip comes with it on the contact plant but is not needed for it"
    elif aw_tracks and slip:
        what = f"{windup} and slip together"
    elif aw_tracks:
        what = f"TSMC's integrator {windup}" + ("" if slip is None else ", not slip")
    elif slip:
        what = (
            "not wind-up alone (anti-windup does not keep the path); slip is what the numbers show"
        )
    else:
        return ""
    if hops(B, "tsmc"):
        what += ", with the chassis hopping on its contacts"
    aw = B.runs.get("tsmc_aw")
    early, late = (
        (aw.slip_fraction_before_settle, aw.slip_fraction_after_settle)
        if aw is not None
        else (math.nan, math.nan)
    )
    if aw_tracks and slip and not any_nan(early, late):
        what += (
            f" (with anti-windup the wheels slip on {pct(early)} of the wheel-steps "
            f"{before_settling(B)} and {pct(late)} {after_settling(B)}, and the path is kept)"
        )
    return f" — so the loss is {what}"


def loss_evidence(B: Scenario) -> str:
    """What the printed TSMC's own numbers show while it loses the path under 1.5F (§IV.B): slip
    against the traction limit, its voltage request clipped, wheel contact; ``". TSMC's wheels
    slip on … (…), its voltage request is clipped at ±24 V in 88 % …, and a wheel is off the
    floor in …"`` ("" if nothing is measured). No mechanism is concluded here: that needs the
    variants (:func:`loss_conclusion`)."""
    slip = slips(B, "tsmc")
    parts: list[tuple[bool, str]] = []  # (TSMC's own: "TSMC's"/"its" before it, text)
    wheels = slip_clause(B, "tsmc", subject="wheels")
    if wheels:
        traction = traction_clause(B)
        parts.append((True, wheels + (f"; {traction})" if slip and traction else ")")))
    if _saturated(B):
        parts.append((True, clipped(B, "tsmc").removeprefix("its ")))
    contact = contact_clause(B, "tsmc")
    if contact:
        parts.append((False, contact))
    if not parts:
        return ""
    said = [
        (("TSMC's " if i == 0 else "its ") if own else ("" if i else "For TSMC, ")) + text
        for i, (own, text) in enumerate(parts)
    ]
    listed = said[0] if len(said) == 1 else ", ".join(said[:-1]) + ", and " + said[-1]
    return f". {listed}"


def steady_state_hop(A: Scenario, spac_l: float, tsmc_l: float) -> str:
    """SPAC's larger steady-state error, with its chassis hopping (when the numbers show it)."""
    if not spac_l > tsmc_l:
        return ""
    lead = (
        "SPAC's larger steady-state error comes with its chattering command making the chassis hop"
    )
    return hop_sentence(A, "spac", "tsmc", lead)
