"""Running a suite's cells for some contenders: the one path the scorecard and the leaderboard
share (:func:`run_suite`), with what it cost and the runs that broke a contract."""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from omni_mj.bench.cells import BenchCells, Key, build_cells, physics_steps, run_cells
from omni_mj.bench.contenders import Contender
from omni_mj.bench.suite import FULL, Suite
from omni_mj.sweep.backends import Record, cpu_count
from omni_mj.sweep.run import SweepResult

__all__ = ["CELLS_DIR", "Runs", "run_suite"]

CELLS_DIR = Path("runs") / "bench"
"""Where the benchmark's cells are kept by default: one cache for every scorecard and the
leaderboard (a cell is its experiment document, computed by this code: a contender's cells are
computed once, whichever scorecard needs them first)."""

Runs = dict[Key, dict[str, Any]]
"""Every run's metrics document, by (label, trajectory, condition, seed)."""


def _faults(runs: Runs) -> list[dict[str, Any]]:
    """The runs that broke a contract or whose cell was refused (a line each)."""
    return [
        {
            "contender": k[0],
            "trajectory": k[1],
            "condition": k[2],
            "seed": k[3],
            "status": r.get("status"),
            "reason": r.get("reason", ""),
        }
        for k, r in sorted(runs.items())
        if r.get("status") in ("failed", "rejected", "infeasible")
    ]


def _run_info(cells: BenchCells, swept: SweepResult, wall: float, workers: int) -> dict[str, Any]:
    """Counts and times of the cells, and the full suite's cost from the measured one.

    The estimate scales the CPU time of the cells computed now by physics steps: the fixed
    cost of a cell (compiling its model, checking its reference) weighs less in longer runs,
    so for the full suite's 20 s runs it is an upper bound.
    """
    ran = [r for r in swept.records if "same_as" not in r and r.get("cpu_time_s")]
    cpu_s = sum(float(r["cpu_time_s"]) for r in ran)
    steps = {c.cell_id: _steps(c.document) for c in cells.cells}
    n_steps = sum(steps[r["cell_id"]] for r in ran)
    per_step = cpu_s / n_steps if n_steps else None
    full = physics_steps(FULL)
    return {
        "cells": len(cells.cells),
        "computed": swept.computed,
        "resumed": swept.skipped,
        "same_experiment": swept.same,
        "wall_time_s": wall,
        "cell_wall_time_s": sum(float(r.get("wall_time_s", 0.0)) for r in swept.records),
        "cell_cpu_time_s": cpu_s,
        "cpu_per_physics_step_us": None if per_step is None else per_step * 1e6,
        "full_suite_cpu_per_contender_s": None if per_step is None else per_step * full,
        "workers": workers,
        "cores": cpu_count(),
    }


def _steps(doc: Mapping[str, Any]) -> float:
    timing_ = doc["timing"]
    return float(timing_["duration"]) / float(timing_["physics_step"])


def run_suite(
    suite: Suite,
    contenders: Sequence[Contender],
    cells_dir: Path,
    *,
    workers: int | None = None,
    progress: Callable[[int, int, Record], None] | None = None,
    notice: Callable[[str], None] | None = None,
) -> tuple[BenchCells, Runs, dict[str, Any]]:
    """Run (or resume) the suite's cells of ``contenders`` in ``cells_dir``.

    Returns:
        The cells, every run's metrics document by key, and the run information (counts,
        times, the full suite's estimate per contender, ``faults``).
    """
    t0 = time.perf_counter()
    cells = build_cells(suite, contenders)
    runs, swept = run_cells(cells, cells_dir, workers=workers, progress=progress, notice=notice)
    info = _run_info(cells, swept, time.perf_counter() - t0, workers or cpu_count())
    return cells, runs, info | {"faults": _faults(runs)}
