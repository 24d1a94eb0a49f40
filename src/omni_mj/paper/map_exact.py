"""The claim map judged with the exact rules beside its present verdicts (``map.json``'s ``exact``).

:func:`judge_exact` takes the rows :func:`omni_mj.paper.map_judge.judge` made (their per-seed
values) and returns, per row and condition, the exact verdict, its p-value, the
Benjamini–Hochberg adjusted p-value within the row's family and the adjusted verdict
(:mod:`omni_mj.paper.map_rules`), and the contrasts behind the map's flips: every condition
whose present verdict differs from the operating point's, and every rung of the ladder whose
verdict differs from the rung below. With the cell records at hand the settling measures use
each controller's own (censored) times; without them (a committed ``map.json``) they are
reconstructed from the stored differences.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np

from omni_mj.paper import map_rules
from omni_mj.paper.map_spec import OPERATING_POINT, MapCells, MapSpec, Measure
from omni_mj.sweep.plan import experiment_key

__all__ = ["experiment_keys", "judge_exact", "measure_of", "settle_times_of"]

Keys = dict[tuple[str, str], tuple[str, ...]]


def experiment_keys(cells: MapCells) -> Keys:
    """(condition id, scenario) → its experiments over the seeds
    (:func:`omni_mj.sweep.plan.experiment_key`): equal keys are one test, counted once."""
    by_id = {c.cell_id: c for c in cells.cells}
    memo: dict[str, str] = {}
    out: dict[tuple[str, str], list[str]] = {}
    for (cid, scenario, _), cell_id in sorted(cells.index.items(), key=lambda kv: kv[0][2]):
        if cell_id not in memo:
            task = {"document": by_id[cell_id].document, "source": "", "cell_id": cell_id}
            memo[cell_id] = experiment_key(task)
        out.setdefault((cid, scenario), []).append(memo[cell_id])
    return {k: tuple(v) for k, v in out.items()}


def measure_of(spec: MapSpec, row: dict[str, Any]) -> Measure:
    """The measure a judged row is about (its claim id and measure index)."""
    claim = next(c for c in spec.claims if c.id == row["claim_id"])
    return claim.measures[row["measure"]]


def _time(run: dict[str, Any], measure: Measure) -> float:
    """One controller's settling time (NaN: never within the run, or the run stopped)."""
    value = run.get(measure.metric)
    if isinstance(value, list):
        value = value[measure.components[0]] if len(measure.components) == 1 else None
    if run.get("status") != "completed" or not isinstance(value, (int, float)):
        return math.nan
    return float(value)


def settle_times_of(
    measure: Measure, runs: list[dict[str, dict[str, Any]]]
) -> tuple[np.ndarray, np.ndarray]:
    """Per seed, the settling times of the measure's ``lower`` and ``than`` controllers [s]
    (NaN where one never settles within its run: censored, not the run's end)."""
    return (
        np.array([_time(r.get(measure.lower, {}), measure) for r in runs], dtype=float),
        np.array([_time(r.get(measure.than, {}), measure) for r in runs], dtype=float),
    )


def _flip_pairs(row: dict[str, Any], ids: list[str], rungs: list[str]) -> list[tuple[str, str]]:
    """The map's flips of one row: (operating point, condition) and (rung, next rung)."""
    v = {cid: c["verdict"] for cid, c in row["cells"].items() if "values" in c}
    op = v.get(OPERATING_POINT)
    pairs = [(OPERATING_POINT, c) for c in ids if c in v and op is not None and v[c] != op]
    pairs += [(a, b) for a, b in itertools.pairwise(rungs) if a in v and b in v and v[a] != v[b]]
    return pairs


def judge_exact(
    spec: MapSpec,
    rows: list[dict[str, Any]],
    keys: Keys,
    conditions: list[dict[str, Any]],
    runs: dict[str, list[dict[str, dict[str, Any]]]] | None = None,
) -> dict[str, Any]:
    """The exact rules over a judged map.

    Args:
        spec: The map (each measure's margin or threshold).
        rows: The judged rows (``map_judge.judge``'s, or a committed ``map.json``'s).
        keys: :func:`experiment_keys` of the map's cells.
        conditions: The map's conditions in order (``id``, ``group``).
        runs: Optional, for the settling measures: "condition id|scenario" → the cells' run
            documents per seed (per controller label), so that each controller's censored
            time is used instead of the stored difference.

    Returns:
        ``rows``: per row ``claim_id``, ``measure`` and ``cells`` (condition → the exact cell,
        ``p_adjusted``, ``m``, ``adjusted``); ``contrasts``: per flip ``claim_id``,
        ``measure``, ``base``, ``other`` and the contrast (``p``, ``p_adjusted``,
        ``significant``, ...).
    """
    ids = [c["id"] for c in conditions]
    rungs = [c["id"] for c in conditions if c["group"] == "ladder"]
    out_rows, out_contrasts = [], []
    for row in rows:
        m = measure_of(spec, row)
        values = {
            cid: map_rules.values_array(c["values"])
            for cid, c in row["cells"].items()
            if "values" in c
        }
        rk = {cid: keys[(cid, row["scenario"])] for cid in values}
        cells = {}
        for cid, v in values.items():
            seeds = runs.get(f"{cid}|{row['scenario']}") if runs and m.never_as_end else None
            t_lower, t_than = settle_times_of(m, seeds) if seeds else (None, None)
            cells[cid] = map_rules.judge_values(m, v, t_lower=t_lower, t_than=t_than)
        for cid, adj in map_rules.adjust_families(cells, rk).items():
            cells[cid].update(adj)
        head = {"claim_id": row["claim_id"], "measure": row["measure"]}
        out_rows.append({**head, "cells": cells})
        pairs = _flip_pairs(row, ids, rungs)
        out_contrasts += [{**head, **c} for c in map_rules.contrasts(m, values, pairs, rk)]
    return {"rows": out_rows, "contrasts": out_contrasts}
