"""``omni-mj evaluate CONTROLLER``: a controller scored against the others on the suite.

:func:`evaluate` resolves the contenders (:mod:`omni_mj.bench.contenders`), runs or resumes
the suite's cells (:mod:`omni_mj.bench.cells`), summarizes every contender's cells
(:mod:`omni_mj.bench.summary`), compares the controller with each other contender cell by cell
(:mod:`omni_mj.bench.compare`), times each contender's ``compute`` (:mod:`omni_mj.bench.timing`)
and returns a :class:`Scorecard`: plain data, from which :func:`write_scorecard` makes
``SCORECARD.md``, ``scorecard.json`` and the figures.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from omni_mj.bench import compare, timing
from omni_mj.bench.cells import BenchCells, Key, build_cells, physics_steps, run_cells
from omni_mj.bench.contenders import Contender, resolve_all
from omni_mj.bench.suite import FAST, FULL, Suite
from omni_mj.bench.summary import summarize_cell
from omni_mj.experiment import storage
from omni_mj.fingerprint import fingerprint
from omni_mj.sweep.backends import Record, cpu_count
from omni_mj.sweep.run import SweepResult

__all__ = ["CELLS_DIR", "Scorecard", "evaluate", "run_suite", "suite_of", "write_scorecard"]

CELLS_DIR = Path("runs") / "bench"
"""Where the benchmark's cells are kept by default: one cache for every scorecard and the
leaderboard (a cell is its experiment document, computed by this code: a contender's cells are
computed once, whichever scorecard needs them first)."""

Runs = dict[Key, dict[str, Any]]


@dataclasses.dataclass(frozen=True)
class Scorecard:
    """A scorecard: what ran, every contender's cells, and the comparisons.

    Attributes:
        controller: The controller scored.
        against: What it is compared with (it may be among them: a self-comparison).
        suite: The suite run.
        summaries: label → trajectory → condition → :func:`~omni_mj.bench.summary.
            summarize_cell`.
        comparisons: One per other contender × trajectory × condition × comparison:
            ``against``, ``trajectory``, ``condition``, ``comparison`` and the judged numbers
            (``verdict`` after Benjamini–Hochberg over them all, ``unadjusted``, ...).
        timing: label → :func:`~omni_mj.bench.timing.compute_times`'s entry.
        run: How the cells ran: counts, times, the failed runs, the full suite's estimate.
        fingerprint: The environment (:func:`omni_mj.fingerprint.fingerprint`).
    """

    controller: Contender
    against: tuple[Contender, ...]
    suite: Suite
    summaries: dict[str, dict[str, dict[str, dict[str, Any]]]]
    comparisons: list[dict[str, Any]]
    timing: dict[str, dict[str, Any]]
    run: dict[str, Any]
    fingerprint: dict[str, Any]

    @property
    def contenders(self) -> tuple[Contender, ...]:
        """The controller, then every other contender once."""
        return (self.controller, *(c for c in self.against if c is not self.controller))

    def exit_status(self) -> int:
        """1 when a run broke its controller's contract or a cell was refused, else 0 (a run
        that diverged or lost the path is a result: it counts as a failure in the tables)."""
        return 1 if self.run["faults"] else 0

    def as_dict(self) -> dict[str, Any]:
        """``scorecard.json``."""
        return storage.jsonable(
            {
                "controller": dataclasses.asdict(self.controller),
                "against": [dataclasses.asdict(c) for c in self.against],
                "suite": dataclasses.asdict(self.suite),
                "summaries": self.summaries,
                "comparisons": self.comparisons,
                "timing": self.timing,
                "run": self.run,
                "fingerprint": self.fingerprint,
            }
        )


def suite_of(fast: bool, seeds: int | None) -> Suite:
    """The full suite or its fast subset, on ``seeds`` seeds if given."""
    return (FAST if fast else FULL).with_seeds(seeds)


def summaries_of(cells: BenchCells, runs: Runs) -> dict[str, dict[str, dict[str, dict[str, Any]]]]:
    """label → trajectory → condition → the contender's summary over the seeds."""
    s = cells.suite
    return {
        c.label: {
            t: {
                cond.name: summarize_cell(
                    [runs[(c.label, t, cond.name, seed)] for seed in range(s.seeds)]
                )
                for cond in s.conditions
            }
            for t in s.trajectories
        }
        for c in cells.contenders
    }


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


def _comparisons(
    cells: BenchCells, runs: Runs, me: Contender, against: Sequence[Contender]
) -> list[dict[str, Any]]:
    s = cells.suite
    judged: dict[str, dict[str, Any]] = {}
    where: dict[str, dict[str, str]] = {}
    for other in against:
        for t in s.trajectories:
            for cond in s.conditions:
                mine = [runs[(me.label, t, cond.name, k)] for k in range(s.seeds)]
                theirs = [runs[(other.label, t, cond.name, k)] for k in range(s.seeds)]
                for c in compare.COMPARISONS:
                    key = f"{other.label}|{t}|{cond.name}|{c.key}"
                    judged[key] = compare.compare_cell(c, mine, theirs)
                    where[key] = {"against": other.label, "trajectory": t,
                                  "condition": cond.name, "comparison": c.key}  # fmt: skip
    compare.adjust(judged)
    return [where[k] | judged[k] for k in judged]


def evaluate(
    controller: str,
    against: Sequence[str] | None = None,
    *,
    fast: bool = False,
    seeds: int | None = None,
    suite: Suite | None = None,
    cells_dir: Path = CELLS_DIR,
    workers: int | None = None,
    progress: Callable[[int, int, Record], None] | None = None,
    notice: Callable[[str], None] | None = None,
) -> Scorecard:
    """Score ``controller`` against ``against`` (default: the bundled as-printed set).

    Args:
        controller: A bundled name, an entry-point name, ``module:Class`` or a named variant.
        against: Names likewise (default: :func:`~omni_mj.bench.contenders.default_against`).
        fast: The fast subset (:data:`~omni_mj.bench.suite.FAST`) instead of the full suite.
        seeds: Seeds per cell instead of the suite's own.
        suite: Another suite altogether (``fast`` and ``seeds`` then do nothing).
        cells_dir: Where the cells are kept (resumable; shared by scorecards).
        workers: Parallel workers (default: every core).
        progress: Told of each cell as its record is written (:func:`omni_mj.sweep.run.
            run_sweep`).
        notice: Told how many finished cells other code computed (recomputed).

    Raises:
        ArgumentError: A bad controller name (argument ``controller``) or ``against`` entry.
    """
    me, others = resolve_all(controller, against)
    suite = suite or suite_of(fast, seeds)
    contenders = (me, *(c for c in others if c is not me))
    cells, runs, info = run_suite(suite, contenders, cells_dir, workers=workers,
                                  progress=progress, notice=notice)  # fmt: skip
    return Scorecard(
        controller=me,
        against=others,
        suite=suite,
        summaries=summaries_of(cells, runs),
        comparisons=_comparisons(cells, runs, me, others),
        timing=timing.compute_times(contenders),
        run=info,
        fingerprint=fingerprint(),
    )


def write_scorecard(card: Scorecard, out: Path) -> list[Path]:
    """Write ``SCORECARD.md``, ``scorecard.json`` and ``figures/*.png`` into ``out``."""
    from omni_mj.bench.figures import scorecard_figures
    from omni_mj.bench.render import render_scorecard

    out.mkdir(parents=True, exist_ok=True)
    figures = scorecard_figures(card, storage.inside(out, "figures"))
    storage.write_json(storage.inside(out, "scorecard.json"), card.as_dict())
    md = storage.inside(out, "SCORECARD.md")
    with storage.atomic_path(md) as tmp:
        tmp.write_text(render_scorecard(card, [f.relative_to(out) for f in figures]),
                       encoding="utf-8")  # fmt: skip
    return [md, out / "scorecard.json", *figures]
