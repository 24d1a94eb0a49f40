"""The claim map's cells: one experiment document per condition, scenario and seed.

:func:`map_cells` builds them from a :class:`~omni_mj.paper.map.spec.MapSpec` (each document
validated), :func:`with_more_seeds` adds seeds to borderline cells (and their twins), and
:func:`experiment_keys` says which conditions are the same experiment (one test).
"""

from __future__ import annotations

import copy
import dataclasses
from typing import Any

from omni_mj.errors import ConfigError
from omni_mj.experiment import config
from omni_mj.experiment.tables import read_toml
from omni_mj.paper.map.spec import MAX_PHYSICS_STEP, Condition, MapSpec
from omni_mj.sweep.plan import experiment_key
from omni_mj.sweep.spec import Axis, Cell

__all__ = ["MapCells", "condition_document", "experiment_keys", "map_cells", "with_more_seeds"]


def _apply(doc: dict[str, Any], field: str, value: Any, spec: MapSpec) -> None:
    """Write one ``set`` entry of a condition into an experiment document."""
    if field == "control_period_ms":
        period = float(value) / 1000
        doc.setdefault("timing", {}).update(
            control_period=period, physics_step=min(MAX_PHYSICS_STEP, period)
        )
    elif field == "noise_x":
        noise = {k: [float(value) * s for s in spec.sensor[k]] for k in ("q", "qdot")}
        doc.setdefault("disturbances", {})["noise"] = noise
    elif field == "mass_scale":
        Axis("k", "uncertainty", "set", (value,)).apply(doc, value)
    elif field == "inductance_mH":
        doc.setdefault("plant", {})["inductance"] = float(value) / 1000
    else:
        Axis(field, field, "set", (value,)).apply(doc, value)


def _base(spec: MapSpec, key: str, duration: float, settle: float | None) -> dict[str, Any]:
    """A scenario's document with the map's duration, controllers and outputs off."""
    doc = read_toml(spec.scenarios[key], "experiment file")
    doc.setdefault("timing", {})["duration"] = duration
    if settle is not None:
        doc.setdefault("metrics", {})["settle_time"] = settle
    doc["controllers"] = [
        c for c in doc["controllers"] if c.get("label", c.get("type")) in spec.controllers
    ]
    doc["outputs"] = {**doc.get("outputs", {}), "record": False, "figures": False}
    doc["feasibility"] = {"run_anyway": True}  # a refused reference is a result of the map too
    return doc


@dataclasses.dataclass(frozen=True)
class MapCells:
    """The cells of a map run and where each (condition, scenario, seed) finds its cell."""

    cells: tuple[Cell, ...]
    """Unique cells (the same settings in two conditions give one cell)."""
    index: dict[tuple[str, str, int], str]
    """(condition id, scenario, seed) → cell id."""
    unavailable: dict[str, str]
    """Condition id → why this installation cannot run it."""
    conditions: tuple[Condition, ...]
    """The conditions in map order (available or not)."""
    seeds: tuple[int, ...]
    """The seeds every available condition and scenario runs."""
    duration: float
    settle_time: float | None
    """The settling time of every cell (None: each scenario file's own)."""

    def seeds_of(self, cid: str, scenario: str) -> tuple[int, ...]:
        """The seeds condition ``cid`` runs in ``scenario``: :attr:`seeds`, and more where a
        borderline cell was given them (:func:`with_more_seeds`)."""
        return tuple(sorted(s for c, k, s in self.index if c == cid and k == scenario))


def experiment_keys(cells: MapCells) -> dict[tuple[str, str], tuple[str, ...]]:
    """(condition id, scenario) → its experiments over its seeds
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


def with_more_seeds(
    spec: MapSpec, base: MapCells, more: dict[tuple[str, str], int]
) -> tuple[MapCells, MapCells]:
    """``base`` with the (condition id, scenario) pairs of ``more`` run on that many seeds.

    Every other condition whose cells in that scenario are the same experiments (the same
    cell ids seed by seed) gets the same seeds: one experiment, one verdict.

    Returns:
        (the added cells only, to run; the union, to judge).
    """
    same: dict[tuple[str, ...], list[tuple[str, str]]] = {}
    for pair, experiments in experiment_keys(base).items():
        same.setdefault(experiments, []).append(pair)
    wanted: dict[tuple[str, str], int] = {}
    for pairs in same.values():
        n = max((more.get(p, 0) for p in pairs), default=0)
        wanted.update({p: n for p in pairs if n > len(base.seeds)})
    cells: dict[str, Cell] = {}
    index: dict[tuple[str, str, int], str] = {}
    by_id = {c.id: (i, c) for i, c in enumerate(base.conditions)}
    keys = list(spec.scenarios)
    for (cid, key), n in sorted(wanted.items()):
        i, cond = by_id[cid]
        doc = condition_document(spec, cond, key, base.duration, base.settle_time)
        for seed in range(len(base.seeds), n):
            cell = _seed_cell(spec, doc, seed, (i, keys.index(key)), cond.id, key)
            cells.setdefault(cell.cell_id, cell)
            index[(cid, key, seed)] = cell.cell_id
    added = dataclasses.replace(base, cells=tuple(cells.values()), index=index)
    union = dataclasses.replace(
        base,
        cells=base.cells + tuple(c for c in cells.values() if c.cell_id not in base.index.values()),
        index={**base.index, **index},
    )
    return added, union


def _seed_cell(
    spec: MapSpec, doc: dict[str, Any], seed: int, at: tuple[int, int], cid: str, key: str
) -> Cell:
    """One seed's cell of a condition's scenario document (its id: its fingerprint)."""
    cell_doc = copy.deepcopy(doc)
    spec.scatter.apply(cell_doc, seed)
    cell_doc["seed"] = seed
    cell = Cell("", seed, at, {"condition": cid, "scenario": key}, cell_doc)
    return dataclasses.replace(cell, cell_id=cell.fingerprint)


def condition_document(
    spec: MapSpec, cond: Condition, key: str, duration: float, settle: float | None
) -> dict[str, Any]:
    """The (validated) experiment document of one condition and scenario, before the seed."""
    doc = _base(spec, key, duration, settle)
    for field, value in cond.settings:
        _apply(doc, field, value, spec)
    config.parse(doc, f"{spec.source} {cond.id}")
    return doc


def map_cells(spec: MapSpec, *, fast: bool = False) -> MapCells:
    """The cells of the map (``fast``: of its fast subset), one per available condition ×
    scenario × seed, each document validated; ``cell.axes`` = ``{"condition", "scenario"}``."""
    conds = tuple(spec.condition(c) for c in spec.fast.conditions) if fast else spec.conditions
    seeds = tuple(range(spec.fast.seeds if fast else spec.seeds))
    duration = spec.fast.duration if fast else spec.duration
    settle = spec.fast.settle_time if fast else None
    cells: dict[str, Cell] = {}
    index: dict[tuple[str, str, int], str] = {}
    unavailable: dict[str, str] = {}
    for i, cond in enumerate(conds):
        try:
            docs = {k: condition_document(spec, cond, k, duration, settle) for k in spec.scenarios}
        except ConfigError as exc:
            unavailable[cond.id] = str(exc)
            continue
        for j, (key, doc) in enumerate(docs.items()):
            for seed in seeds:
                cell = _seed_cell(spec, doc, seed, (i, j), cond.id, key)
                cells.setdefault(cell.cell_id, cell)
                index[(cond.id, key, seed)] = cell.cell_id
    return MapCells(tuple(cells.values()), index, unavailable, conds, seeds, duration, settle)
