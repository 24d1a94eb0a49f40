"""The claim map's contrasts: a verdict that changes between two conditions, tested as a change.

Two verdicts at two significance levels are no evidence that anything changed between the
conditions. Because every condition shares the seeds (the same noise, start pose and
parameter scatter), the change is tested directly on the per-seed values
(:func:`omni_mj.paper.map.rules.contrasts`: McNemar's exact test for events, the sign-flip
test of the per-seed change otherwise; Benjamini–Hochberg within the row). The pairs tested:

- every **flip**: a condition whose verdict differs from the operating point's, and a rung of
  the ladder whose verdict differs from the rung below;
- every **stated contrast** of the map file (``[[contrasts]]``), whatever the verdicts: the
  comparisons a claim's evidence rests on (§IV.B: k = 1.5 against k = 1).

A flip is claimed (MAP.md, REPORT.md) only where its contrast is significant after the
adjustment.
"""

from __future__ import annotations

import itertools
from typing import Any

from omni_mj.paper.map import rules as map_rules
from omni_mj.paper.map.spec import OPERATING_POINT, MapSpec, Measure

__all__ = ["flip_pairs", "judge_contrasts", "measure_of"]


def measure_of(spec: MapSpec, row: dict[str, Any]) -> Measure:
    """The measure a judged row is about (its claim id and measure index)."""
    claim = next(c for c in spec.claims if c.id == row["claim_id"])
    return claim.measures[row["measure"]]


def flip_pairs(row: dict[str, Any], ids: list[str], rungs: list[str]) -> list[tuple[str, str]]:
    """The flips of one row: (operating point, condition) and (rung, next rung) whose
    verdicts differ."""
    v = {cid: c["verdict"] for cid, c in row["cells"].items() if "values" in c}
    op = v.get(OPERATING_POINT)
    pairs = [(OPERATING_POINT, c) for c in ids if c in v and op is not None and v[c] != op]
    pairs += [(a, b) for a, b in itertools.pairwise(rungs) if a in v and b in v and v[a] != v[b]]
    return pairs


def judge_contrasts(
    spec: MapSpec,
    rows: list[dict[str, Any]],
    keys: dict[tuple[str, str], tuple[str, ...]],
    conditions: list[dict[str, Any]],
) -> list[dict[str, Any]]:
    """Every flip and stated contrast of the judged ``rows``.

    Args:
        spec: The map (its measures and stated contrasts).
        rows: The judged rows (:func:`omni_mj.paper.map.judge.judge`).
        keys: (condition id, scenario) → its experiments
            (:func:`omni_mj.paper.map.judge.experiment_keys`): a pair of one experiment is no
            contrast.
        conditions: The map's conditions in order (``id``, ``group``).

    Returns:
        Per tested pair: ``claim_id``, ``measure``, ``base``, ``other``, ``kind`` ("flip",
        "stated" or both), ``why`` (a stated contrast's reason), the
        :func:`~omni_mj.paper.map.rules.contrast` numbers, ``p_adjusted`` and ``significant``.
    """
    ids = [c["id"] for c in conditions]
    rungs = [c["id"] for c in conditions if c["group"] == "ladder"]
    out = []
    for row in rows:
        m = measure_of(spec, row)
        values = {
            cid: map_rules.values_array(c["values"])
            for cid, c in row["cells"].items()
            if "values" in c
        }
        flips = flip_pairs(row, ids, rungs)
        stated = {
            (c.base, c.other): c.why
            for c in spec.contrasts
            if c.claim_id == row["claim_id"] and c.measure == row["measure"]
            and c.base in values and c.other in values
        }  # fmt: skip
        pairs = list(dict.fromkeys([*flips, *stated]))
        rk = {cid: keys[(cid, row["scenario"])] for cid in values}
        head = {"claim_id": row["claim_id"], "measure": row["measure"]}
        for c in map_rules.contrasts(m, values, pairs, rk):
            pair = (c["base"], c["other"])
            kind = "+".join(
                k for k, on in (("flip", pair in flips), ("stated", pair in stated)) if on
            )
            out.append({**head, **c, "kind": kind, "why": stated.get(pair, "")})
    return out
