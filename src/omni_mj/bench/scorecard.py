"""``omni-mj evaluate CONTROLLER``: a controller scored against the others on the suite.

:func:`evaluate` resolves the contenders (:mod:`omni_mj.bench.contenders`), runs or resumes
the suite's cells (:mod:`omni_mj.bench.cells`), summarizes every contender's cells
(:mod:`omni_mj.bench.summary`), compares the controller with each other contender cell by cell
(:mod:`omni_mj.bench.compare`), times each contender's ``compute`` (:mod:`omni_mj.bench.timing`)
and returns a :class:`~omni_mj.bench.card.Scorecard`: plain data, from which
:func:`write_scorecard` makes ``SCORECARD.md``, ``scorecard.json`` and the figures.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from omni_mj.bench import compare, timing
from omni_mj.bench.card import Scorecard
from omni_mj.bench.cells import BenchCells
from omni_mj.bench.contenders import Contender, resolve_all
from omni_mj.bench.figures import scorecard_figures
from omni_mj.bench.render import render_scorecard
from omni_mj.bench.run import CELLS_DIR, Runs, run_suite
from omni_mj.bench.suite import FAST, FULL, Suite
from omni_mj.bench.summary import summarize_cell
from omni_mj.experiment import storage
from omni_mj.fingerprint import fingerprint
from omni_mj.sweep.backends import Record

__all__ = ["CELLS_DIR", "Scorecard", "evaluate", "suite_of", "summaries_of", "write_scorecard"]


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
    out.mkdir(parents=True, exist_ok=True)
    figures = scorecard_figures(card, storage.inside(out, "figures"))
    storage.write_json(storage.inside(out, "scorecard.json"), card.as_dict())
    md = storage.inside(out, "SCORECARD.md")
    with storage.atomic_path(md) as tmp:
        tmp.write_text(render_scorecard(card, [f.relative_to(out) for f in figures]),
                       encoding="utf-8")  # fmt: skip
    return [md, out / "scorecard.json", *figures]
