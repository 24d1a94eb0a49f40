"""Verdicts of the claim map: each measure of each claim judged in each condition over seeds.

Reads the sweep cell records (``cells/<id>.json``: per controller label the
:class:`~omni_mj.experiment.metrics.RunMetrics` document) and applies the exact rules of
:mod:`omni_mj.paper.map.rules` to the per-seed values: a paired measure against its margin
(sign-flip test), a settling time censored, a fraction against its threshold (Clopper–Pearson),
no verdict decided by one seed; then Benjamini–Hochberg within each row (one claim measure
across the map's distinct experiments). A cell's ``verdict`` is the adjusted one, its
``unadjusted`` the verdict before the adjustment. The result is plain data (``map.json``'s
``rows``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from omni_mj.paper.map import rules as map_rules
from omni_mj.paper.map.cells import MapCells, experiment_keys
from omni_mj.paper.map.spec import MapSpec, Measure, Predicate
from omni_mj.paper.prose import num

__all__ = [
    "MECHANISMS",
    "judge",
    "measure_values",
    "mechanisms",
    "settle_times_of",
]

Record = dict[str, Any]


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


def _metric(run: dict[str, Any], measure: Measure) -> float:
    """One controller's value of the measure's metric in one run (NaN if undefined)."""
    value = run.get(measure.metric)
    if isinstance(value, list):
        parts = [value[i] for i in measure.components] if measure.components else value
        value = math.nan if any(p is None for p in parts) else float(sum(parts))
    x = num(value)
    if math.isnan(x) and measure.never_as_end and run.get("status") == "completed":
        x = float(run["t_end"])  # "never" within the run: at least its end
    return x


def _transform(x: np.ndarray, compare: str) -> np.ndarray:
    if compare == "log_ratio":
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(x > 0, np.log(np.where(x > 0, x, 1.0)), np.nan)
    return x


def _holds(run: dict[str, Any], p: Predicate) -> float:
    """1.0 / 0.0 if the predicate holds / not; NaN if its metric is undefined."""
    v = run.get(p.metric)
    if not isinstance(v, (int, float)) or isinstance(v, bool) or math.isnan(float(v)):
        return math.nan
    if p.at_least is not None:
        return float(v >= p.at_least)
    assert p.at_most is not None  # a predicate has one of the two bounds
    return float(v <= p.at_most)


def measure_values(measure: Measure, runs: list[dict[str, dict[str, Any]]]) -> np.ndarray:
    """Per seed: the paired difference g(than) − g(lower), or the event (1, 0, NaN)."""
    if measure.kind == "fraction":
        out = []
        for r in runs:
            parts = [_holds(r.get(p.controller, {}), p) for p in measure.holds]
            out.append(math.nan if any(map(math.isnan, parts)) else float(all(parts)))
        return np.array(out, dtype=float)
    than = np.array([_metric(r.get(measure.than, {}), measure) for r in runs])
    lower = np.array([_metric(r.get(measure.lower, {}), measure) for r in runs])
    return _transform(than, measure.compare) - _transform(lower, measure.compare)


def _judged(measure: Measure, runs: list[dict[str, dict[str, Any]]]) -> dict[str, Any]:
    """One cell of the map under the exact rules (:func:`omni_mj.paper.map.rules.judge_values`),
    with its per-seed values (NaN → None) and its number of seeds."""
    values = measure_values(measure, runs)
    t_lower, t_than = settle_times_of(measure, runs) if measure.never_as_end else (None, None)
    cell = map_rules.judge_values(measure, values, t_lower=t_lower, t_than=t_than)
    cell["n_seeds"] = int(values.size)
    cell["values"] = [None if math.isnan(v) else float(v) for v in values]
    return cell


def judge(spec: MapSpec, cells: MapCells, records: dict[str, Record]) -> list[dict[str, Any]]:
    """One row per claim measure: its claim, window, kind and the judged cell per condition,
    adjusted for multiplicity within the row.

    Args:
        spec: The map.
        cells: The map's cells and their index (a condition may run more seeds than
            ``cells.seeds``: :meth:`~omni_mj.paper.map.cells.MapCells.seeds_of`).
        records: Cell records by cell id (every cell of ``cells``).
    """
    settle = {
        key: cells.settle_time if cells.settle_time is not None else _settle_of(records, cells, key)
        for key in spec.scenarios
    }
    keys = experiment_keys(cells)
    rows = []
    for claim in spec.claims:
        for i, m in enumerate(claim.measures):
            row: dict[str, Any] = {
                "claim_id": claim.id,
                "claim": claim.claim,
                "measure": i,
                "window": m.window_text(settle[m.scenario], cells.duration),
                "short": m.short_text(settle[m.scenario], cells.duration),
                "scenario": m.scenario,
                "kind": m.kind,
                "compare": m.compare if m.kind == "paired" else "",
                "margin": m.margin if m.kind == "paired" else None,
                "threshold": m.threshold if m.kind == "fraction" else None,
                "cells": {},
            }
            judged = {}
            for cond in cells.conditions:
                if cond.id in cells.unavailable:
                    continue
                runs = [
                    records[cells.index[(cond.id, m.scenario, seed)]]["runs"]
                    for seed in cells.seeds_of(cond.id, m.scenario)
                ]
                judged[cond.id] = _judged(m, runs)
            rk = {cid: keys[(cid, m.scenario)] for cid in judged}
            for cid, adj in map_rules.adjust_families(judged, rk).items():
                cell = judged[cid]
                cell["unadjusted"] = cell["verdict"]
                cell["verdict"] = adj["adjusted"]
                cell["p_adjusted"], cell["m"] = adj["p_adjusted"], adj["m"]
            for cond in cells.conditions:
                row["cells"][cond.id] = judged.get(cond.id, {"verdict": "not available"})
            rows.append(row)
    return rows


def _settle_of(records: dict[str, Record], cells: MapCells, key: str) -> float:
    """The settling time of a scenario's cells (from any of its run documents)."""
    for (_, scenario, _), cid in cells.index.items():
        if scenario == key:
            for run in records[cid]["runs"].values():
                if "settle_time" in run:
                    return float(run["settle_time"])
    return math.nan


MECHANISMS = (
    ("saturation_fraction_after_settle", "saturated wheel-steps after settling"),
    ("slip_fraction_max", "largest per-wheel fraction of steps slipping (whole run)"),
    ("wheel_off_floor_fraction_after_settle", "steps with a wheel off the floor after settling"),
    ("max_tilt_after_settle_deg", "max chassis tilt after settling [deg]"),
)
"""Per condition, scenario and controller, the median over seeds of these (what a cause
sentence may name): ``slip_fraction_max`` is the max over wheels of ``slip_fraction_per_wheel``."""


def _mechanism(run: dict[str, Any], key: str) -> float:
    if key == "slip_fraction_max":
        per_wheel = run.get("slip_fraction_per_wheel") or []
        return max((num(v) for v in per_wheel), default=math.nan)
    return num(run.get(key))


def mechanisms(spec: MapSpec, cells: MapCells, records: dict[str, Record]) -> dict[str, Any]:
    """Condition → scenario → controller → {mechanism: median over seeds, ``not_completed``:
    how many seeds' runs did not complete} (NaN medians → None)."""
    out: dict[str, Any] = {}
    for cond in cells.conditions:
        if cond.id in cells.unavailable:
            continue
        per_scenario: dict[str, Any] = {}
        for key in spec.scenarios:
            seeds = cells.seeds_of(cond.id, key)
            runs = [records[cells.index[(cond.id, key, s)]]["runs"] for s in seeds]
            per_scenario[key] = {}
            for label in spec.controllers:
                mine = [r.get(label, {}) for r in runs]
                entry: dict[str, Any] = {}
                for name, _ in MECHANISMS:
                    vals = np.array([_mechanism(r, name) for r in mine], dtype=float)
                    vals = vals[np.isfinite(vals)]
                    entry[name] = float(np.median(vals)) if vals.size else None
                entry["not_completed"] = sum(r.get("status") != "completed" for r in mine)
                per_scenario[key][label] = entry
        out[cond.id] = per_scenario
    return out
