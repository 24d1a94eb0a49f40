"""What a sweep computes: each distinct experiment once, and how long each cell's run is.

Two cells are **the same experiment** when their documents parse to the same configuration
(:func:`omni_mj.experiment.config.parse`, its ``source`` aside), however the documents spell
it: an axis that holds the base's own value (the claim map's ``supply = 24 V`` is its operating
point, written out), a grid's row at an axis' value (``control period 2 ms, supply 24 V`` is
``control period 2 ms``). A configuration and its seed determine a run bit for bit
(``tests/sweep/test_plan.py``), so such a cell is run once and each of the others gets a copy of
its record: the same ``status``, ``reason`` and ``runs``, its own ids, ``same_as`` naming a
cell whose record holds the run and ``wall_time_s`` and ``cpu_time_s`` 0 (it cost nothing).

The plan also gives each cell that runs its physics steps (all its runs), by which the
backends hand out the batches, the longest first (:func:`omni_mj.sweep.backends.batches`).
"""

from __future__ import annotations

import dataclasses
import hashlib
from collections.abc import Iterable

from omni_mj.errors import ConfigError
from omni_mj.experiment import config
from omni_mj.sweep.backends import Record
from omni_mj.sweep.spec import Task

__all__ = ["Plan", "experiment_key", "plan", "shared_record"]

IDS = ("cell_id", "fingerprint", "seed", "axes")
"""The fields of a record that are the cell's own (:meth:`omni_mj.sweep.spec.Sweep.tasks`)."""


def experiment_key(task: Task) -> str:
    """The task's experiment: a hash of its parsed configuration without its ``source``
    (a document the parser refuses is its own experiment: its worker reports the error)."""
    return _parsed(task)[0]


def _parsed(task: Task) -> tuple[str, float]:
    """:func:`experiment_key` and the physics steps of every run of the task."""
    try:
        cfg = config.parse(task["document"], task["source"])
    except ConfigError:
        return f"cell {task['cell_id']}", 0.0
    key = hashlib.sha256(repr(dataclasses.replace(cfg, source="")).encode()).hexdigest()
    return key, cfg.timing.duration / cfg.timing.physics_step * len(cfg.controllers)


@dataclasses.dataclass(frozen=True)
class Plan:
    """The tasks to run (in the sweep's order), the cells that copy each, and their lengths."""

    run: tuple[Task, ...]
    copies: dict[str, tuple[Task, ...]]
    """``cell_id`` of a task that runs → the tasks that are its experiment too."""
    reused: tuple[tuple[Task, Record], ...]
    """Tasks whose experiment a finished cell already ran, with a record to copy."""
    steps: dict[str, float]
    """``cell_id`` of a task that runs → physics steps of all its runs."""


def _reusable(finished: Iterable[tuple[Task, Record]]) -> dict[str, Record]:
    """Per experiment, a finished record to copy: one that ran it if any, else a copy whose
    ``same_as`` no longer names a finished cell of the experiment, made to name itself."""
    groups: dict[str, list[tuple[Task, Record]]] = {}
    for task, record in finished:
        groups.setdefault(experiment_key(task), []).append((task, record))
    chosen = {}
    for key, members in groups.items():
        ids = {task["cell_id"] for task, _ in members}
        record = next((r for _, r in members if "same_as" not in r), members[0][1])
        if record.get("same_as", record["cell_id"]) not in ids:  # its source changed or is gone
            record = {k: v for k, v in record.items() if k != "same_as"}
        chosen[key] = record
    return chosen


def plan(todo: Iterable[Task], finished: Iterable[tuple[Task, Record]] = ()) -> Plan:
    """Group ``todo`` by experiment (:func:`experiment_key`): one task of each group runs
    unless a ``finished`` cell (a task and its reusable record) already is that experiment."""
    done = _reusable(finished)
    first: dict[str, Task] = {}
    steps: dict[str, float] = {}
    copies: dict[str, list[Task]] = {}
    reused: list[tuple[Task, Record]] = []
    for task in todo:
        key, n_steps = _parsed(task)
        if key in done:
            reused.append((task, done[key]))
        elif key in first:
            copies[first[key]["cell_id"]].append(task)
        else:
            first[key], steps[task["cell_id"]] = task, n_steps
            copies[task["cell_id"]] = []
    runs = tuple(first.values())
    return Plan(runs, {k: tuple(v) for k, v in copies.items()}, tuple(reused), steps)


def shared_record(record: Record, task: Task) -> Record:
    """``record`` (of a cell whose record holds the run) as the record of ``task``."""
    source = record.get("same_as", record["cell_id"])
    return {**record, **{k: task[k] for k in IDS}, "same_as": source, "wall_time_s": 0.0,
            "cpu_time_s": 0.0}  # fmt: skip
