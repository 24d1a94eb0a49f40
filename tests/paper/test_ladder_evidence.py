"""The claim map's ladder as evidence for §IV.B's cause sentence
(omni_mj.paper.report.ladder_evidence):
which rung's verdict decides whether slip is needed for TSMC's loss, and what the sentence says."""

from __future__ import annotations

from typing import Any

from omni_mj.paper.report.ladder_evidence import ladder_evidence, ladder_sentence, slip_needed

RUNGS = [
    "ladder 0: ode, no voltage limit, 0.2 ms, no noise",
    "ladder 1: + voltage limit (24 V)",
    "ladder 4: + the MuJoCo contact plant",
]


def _full(tsmc_lost: list[int], n: int = 16) -> dict[str, Any]:
    """A full map whose rungs have TSMC losing the path in ``tsmc_lost[i]`` of ``n`` seeds."""

    def verdict(k: int) -> str:
        return "confirmed" if k == n else "refuted" if k == 0 else "undecided"

    def row(short: str, ks: list[int]) -> dict[str, Any]:
        cells = {
            cid: {"k": k, "n": n, "verdict": verdict(k)} for cid, k in zip(RUNGS, ks, strict=True)
        }
        return {"claim_id": "uncertain", "short": short, "cells": cells}

    return {
        "conditions": [
            {"id": cid, "group": "ladder", "plant": plant}
            for cid, plant in zip(RUNGS, ["ode", "ode", "mujoco"], strict=True)
        ]
        + [{"id": "supply [V] = 12", "group": "supply [V]", "plant": "mujoco"}],
        "rows": [row("both", tsmc_lost), row("TSMC loses", tsmc_lost), row("SPAC keeps", [n] * 3)],
    }


def test_a_loss_on_the_rigid_rung_means_slip_is_not_needed() -> None:
    ev = ladder_evidence(_full([0, 16, 16]))
    assert [r["ode"] for r in ev] == [True, True, False]  # the rung's plant
    assert ev[1]["tsmc_loses"] == {"k": 16, "n": 16, "verdict": "confirmed"}
    assert slip_needed(ev) is False
    text = ladder_sentence(ev)
    assert (
        "0/16 seeds on rung 0 (ode, no voltage limit, 0.2 ms, no noise), 16/16 seeds on rung 1"
        in text
    )
    assert "already on rung 1 (+ voltage limit (24 V))" in text
    assert "slip is not needed" in text


def test_a_loss_only_on_the_contact_plant_makes_slip_part_of_the_cause() -> None:
    ev = ladder_evidence(_full([0, 0, 16]))
    assert slip_needed(ev) is True
    assert "only the contact plant loses it" in ladder_sentence(ev)


def test_no_confirmed_loss_and_no_map_say_nothing_they_cannot() -> None:
    ev = ladder_evidence(_full([0, 8, 8]))  # undecided everywhere: no branch is supported
    assert slip_needed(ev) is None
    assert ladder_sentence(ev).endswith("no rung confirms the loss.")
    assert ladder_evidence(None) == [] and ladder_sentence([]) == ""
    assert slip_needed([]) is None
    old = _full([0, 16, 16])
    old["rows"] = old["rows"][:1]  # a map.json without the two halves
    assert ladder_evidence(old) == []
