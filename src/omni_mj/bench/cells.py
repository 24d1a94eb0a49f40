"""A suite's experiments as sweep cells, run (or resumed) by the sweep machinery.

Every cell is one contender on one trajectory under one condition with one seed: an experiment
*document* (the claim map's condition document, :func:`omni_mj.paper.map.spec.
condition_document`, with the trajectory's ``[reference]``, the contender's ``[[controllers]]``
entry, the seed's scatter and the seed), validated by :func:`omni_mj.experiment.config.parse`.
One contender per cell keeps faults apart: a controller that breaks its contract ends its own
runs (each its cell, recorded ``failed``) and every other contender's cells are computed as
without it. The cells run through :func:`omni_mj.sweep.run.run_sweep`: resumable (a finished
cell of the same document and code is never recomputed), each cell's record written as it
finishes, cells that share the plant's structure batched together.
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from omni_mj.bench.contenders import Contender
from omni_mj.bench.suite import TRAJECTORIES, Suite
from omni_mj.experiment import config
from omni_mj.paper.map.cells import condition_document
from omni_mj.paper.map.spec import MapSpec, load_map
from omni_mj.sweep.backends import Record
from omni_mj.sweep.run import SweepResult, run_sweep
from omni_mj.sweep.spec import Axis, Cell, Sweep

__all__ = ["AXES", "BenchCells", "Key", "build_cells", "physics_steps", "run_cells"]

AXES = ("trajectory", "condition", "contender")
"""The axes of a benchmark sweep (``table.csv``'s first columns)."""
Key = tuple[str, str, str, int]
"""(contender label, trajectory, condition name, seed)."""


@dataclasses.dataclass(frozen=True)
class BenchCells:
    """The cells of a suite × contenders and where each run's cell is."""

    suite: Suite
    contenders: tuple[Contender, ...]
    cells: tuple[Cell, ...]
    index: dict[Key, str]
    """(label, trajectory, condition, seed) → cell id."""

    def sweep(self) -> Sweep:
        """The cells as one sweep (no figures: a scorecard draws its own)."""
        axes = (
            Axis("trajectory", "trajectory", "set", self.suite.trajectories),
            Axis("condition", "condition", "set", tuple(c.name for c in self.suite.conditions)),
            Axis("contender", "contender", "set", tuple(c.label for c in self.contenders)),
        )
        spec = load_map()
        return Sweep(f"bench-{self.suite.name}", f"omni_mj.bench {self.suite.name} suite",
                     spec.scenarios["A"], axes, tuple(range(self.suite.seeds)),
                     tuple(c.label for c in self.contenders), (), self.cells)  # fmt: skip


def _document(base: dict[str, Any], trajectory: str, contender: Contender) -> dict[str, Any]:
    """A condition's document with the trajectory and the contender (validated)."""
    doc = copy.deepcopy(base)
    doc["reference"] = copy.deepcopy(TRAJECTORIES[trajectory])
    doc["controllers"] = [contender.controller_table()]
    # The name enters the cell's fingerprint: a plugin whose source changed is a new cell.
    doc["name"] = f"bench-{contender.code}" if contender.code else "bench"
    config.parse(doc, f"benchmark {trajectory} / {contender.label}")
    return doc


def build_cells(
    suite: Suite, contenders: Sequence[Contender], spec: MapSpec | None = None
) -> BenchCells:
    """Every (contender, trajectory, condition, seed) of ``suite`` as a validated cell."""
    spec = spec or load_map()
    cells: dict[str, Cell] = {}
    index: dict[Key, str] = {}
    for ci, cond in enumerate(suite.conditions):
        base = condition_document(spec, spec.condition(cond.map_condition), cond.scenario,
                                  suite.duration, suite.settle_time)  # fmt: skip
        for ti, trajectory in enumerate(suite.trajectories):
            for k, contender in enumerate(contenders):
                doc = _document(base, trajectory, contender)
                axes = {"trajectory": trajectory, "condition": cond.name,
                        "contender": contender.label}  # fmt: skip
                for seed in range(suite.seeds):
                    seeded = copy.deepcopy(doc)
                    spec.scatter.apply(seeded, seed)  # the map's scatter: one draw per seed
                    seeded["seed"] = seed
                    cell = Cell("", seed, (ti, ci, k), axes, seeded)
                    cell = dataclasses.replace(cell, cell_id=cell.fingerprint)
                    cells.setdefault(cell.cell_id, cell)
                    index[(contender.label, trajectory, cond.name, seed)] = cell.cell_id
    return BenchCells(suite, tuple(contenders), tuple(cells.values()), index)


def physics_steps(suite: Suite, spec: MapSpec | None = None) -> float:
    """Physics steps of one contender's runs over the whole suite (its conditions' physics
    steps: the 2 ms control period keeps the 1 ms step)."""
    spec = spec or load_map()
    per_seed = 0.0
    for cond in suite.conditions:
        doc = condition_document(spec, spec.condition(cond.map_condition), cond.scenario,
                                 suite.duration, suite.settle_time)  # fmt: skip
        per_seed += suite.duration / float(doc["timing"]["physics_step"])
    return per_seed * suite.seeds * len(suite.trajectories)


def run_cells(
    cells: BenchCells,
    folder: Path,
    *,
    workers: int | None = None,
    progress: Callable[[int, int, Record], None] | None = None,
    notice: Callable[[str], None] | None = None,
) -> tuple[dict[Key, dict[str, Any]], SweepResult]:
    """Run (or resume) the cells in ``folder``.

    Returns:
        Per (label, trajectory, condition, seed) the run's metrics document (its ``status``
        among them: ``failed`` for a contract break, ``rejected`` or ``infeasible`` for a cell
        that could not start), and the sweep's result (counts, wall time, records).
    """
    swept = run_sweep(cells.sweep(), folder, workers=workers, progress=progress, notice=notice)
    records = {r["cell_id"]: r for r in swept.records}
    runs = {key: records[cid]["runs"][key[0]] for key, cid in cells.index.items()}
    return runs, swept
