"""What a sweep computes, and in which order: each distinct experiment once, the longest first.

Two cells are **the same experiment** when their documents parse to the same configuration
(:func:`omni_mj.experiment.config.parse`, its ``source`` aside), however the documents spell
it: an axis that holds the base's own value (the claim map's ``supply = 24 V`` is its operating
point, written out), a grid's row at an axis' value (``control period 2 ms, supply 24 V`` is
``control period 2 ms``). A configuration and its seed determine a run bit for bit
(``tests/sweep/test_plan.py``), so such a cell is run once and each of the others gets a copy of
its record: the same ``status``, ``reason`` and ``runs``, its own ids, ``same_as`` naming the
cell that ran and ``wall_time_s`` 0 (it cost nothing).

The cells that run are ordered by their physics steps, most first (stable): a worker that
takes the last batches then takes short ones, so no core idles through a long last batch.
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
    """The tasks to run (longest first) and, per task that runs, the cells that copy it."""

    run: tuple[Task, ...]
    copies: dict[str, tuple[Task, ...]]
    """``cell_id`` of a task that runs → the tasks that are its experiment too."""
    reused: tuple[tuple[Task, Record], ...]
    """Tasks whose experiment a finished cell already ran, with that cell's record."""


def plan(todo: Iterable[Task], finished: Iterable[tuple[Task, Record]] = ()) -> Plan:
    """Group ``todo`` by experiment (:func:`experiment_key`): one task of each group runs
    unless a ``finished`` cell (a task and its reusable record) already is that experiment."""
    done = {experiment_key(task): record for task, record in finished}
    first: dict[str, Task] = {}
    steps: dict[str, float] = {}
    copies: dict[str, list[Task]] = {}
    reused: list[tuple[Task, Record]] = []
    for task in todo:
        key, steps[task["cell_id"]] = _parsed(task)
        if key in done:
            reused.append((task, done[key]))
        elif key in first:
            copies[first[key]["cell_id"]].append(task)
        else:
            first[key] = task
            copies[task["cell_id"]] = []
    runs = sorted(first.values(), key=lambda t: steps[t["cell_id"]], reverse=True)
    return Plan(tuple(runs), {k: tuple(v) for k, v in copies.items()}, tuple(reused))


def shared_record(record: Record, task: Task) -> Record:
    """``record`` (of the cell that ran the experiment) as the record of ``task``."""
    source = record.get("same_as", record["cell_id"])
    shared = {**record, **{k: task[k] for k in IDS}, "same_as": source, "wall_time_s": 0.0}
    if source == task["cell_id"]:  # the cell that ran, rewritten from one of its copies
        del shared["same_as"]
    return shared
