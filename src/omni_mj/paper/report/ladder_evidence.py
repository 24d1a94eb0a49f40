"""The claim map's ladder as evidence for the report's cause sentence on §IV.B.

The report's single run under 1.5F can show that TSMC's wheels slip while it loses the path, not
whether the slip is needed for the loss. The claim map's ladder answers that: rungs 0–3 are the
paper's own world (the ``ode`` plant: rigid, no rollers, no slip by construction), rung 4 the
MuJoCo contact plant. :func:`ladder_evidence` reads, from a full map result (``map.json``'s
``full``), on each rung the fraction of seeds in which TSMC loses the path and SPAC keeps it;
:func:`ladder_sentence` states what they imply, choosing its branch from the verdicts.
"""

from __future__ import annotations

from typing import Any

__all__ = ["bound_on_rung0", "ladder_evidence", "ladder_sentence", "slip_needed"]

HALVES = {"tsmc_loses": "TSMC loses", "spac_keeps": "SPAC keeps"}
"""The §IV.B measures' short names in ``claim_map.toml``."""


def ladder_evidence(full: dict[str, Any] | None) -> list[dict[str, Any]]:
    """Per ladder rung: ``name``, ``ode`` (its plant is the ode one: no slip by construction)
    and, per half of the §IV.B claim and per scenario of the bound of eq. (31) (``bound_A``,
    ``bound_B``), ``k``, ``n``, ``verdict`` (``[]`` without a full map or without the §IV.B
    measures)."""
    if not full:
        return []
    rows = {r.get("short"): r for r in full.get("rows", []) if r.get("claim_id") == "uncertain"}
    if not all(short in rows for short in HALVES.values()):
        return []
    bound = {r["scenario"]: r for r in full.get("rows", []) if r.get("claim_id") == "bound"}
    out = []
    for c in full.get("conditions", []):
        if c.get("group") != "ladder":
            continue
        name = c["id"].removeprefix("ladder ")
        entry: dict[str, Any] = {"name": name, "ode": c.get("plant") == "ode"}
        halves = {key: rows[short] for key, short in HALVES.items()}
        halves.update({f"bound_{k}": r for k, r in bound.items()})
        for key, row in halves.items():
            cell = row["cells"].get(c["id"], {})
            entry[key] = {k: cell.get(k) for k in ("k", "n", "verdict")}
        out.append(entry)
    return out


def _lost_on(rung: dict[str, Any]) -> bool:
    return rung["tsmc_loses"]["verdict"] == "confirmed"


def slip_needed(evidence: list[dict[str, Any]]) -> bool | None:
    """Whether TSMC's loss needs the contact plant: False if it loses the path on an ode rung
    (no slip there), True if only on the MuJoCo rung, None if the ladder does not tell."""
    if not evidence:
        return None
    ode_lost = any(_lost_on(r) for r in evidence if r["ode"])
    mujoco_lost = any(_lost_on(r) for r in evidence if not r["ode"])
    if ode_lost:
        return False
    return True if mujoco_lost else None


def _seeds(half: dict[str, Any]) -> str:
    return f"{half['k']}/{half['n']}"


def _rung(entry: dict[str, Any]) -> str:
    """``"rung 1 (+ voltage limit (24 V))"`` from the name ``"1: + voltage limit (24 V)"``."""
    number, _, what = entry["name"].partition(": ")
    return f"rung {number} ({what})" if what else f"rung {number}"


def ladder_sentence(evidence: list[dict[str, Any]]) -> str:
    """``" On the claim map's ladder … so slip is not needed for the loss."`` ("" without one)."""
    counted = [r for r in evidence if r["tsmc_loses"].get("n")]
    if not counted:
        return ""
    listed = ", ".join(f"{_seeds(r['tsmc_loses'])} seeds on {_rung(r)}" for r in counted)
    head = f" On the claim map's ladder (MAP.md), TSMC loses the path under 1.5F in {listed}"
    needed = slip_needed(evidence)
    if needed is False:
        first = next(r for r in evidence if r["ode"] and _lost_on(r))
        return (
            f"{head}: it loses it already on {_rung(first)}, the rigid no-slip plant, so slip is "
            "not needed for the loss (on the contact plant it comes with it)."
        )
    if needed:
        return (
            f"{head}: only the contact plant loses it, so slip (or contact) is part of the cause."
        )
    return f"{head}: no rung confirms the loss."


def bound_on_rung0(ladder: list[dict[str, Any]]) -> str:
    """The bound's seeds on the map's rung 0 (``"0/16 seeds in A, 0/64 in B"``; "" if the
    committed map does not tell)."""
    rung = ladder[0] if ladder else {}
    parts = [(key, rung.get(f"bound_{key}") or {}) for key in ("A", "B")]
    if not all(p.get("n") for _, p in parts) or any(p.get("k") for _, p in parts):
        return ""
    (a, pa), (b, pb) = parts
    return f"within it in {pa['k']}/{pa['n']} seeds in {a}, {pb['k']}/{pb['n']} in {b}"
