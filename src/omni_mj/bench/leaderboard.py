"""``omni-mj evaluate --all``: every bundled controller and named variant on the suite, ranked.

:func:`run_leaderboard` runs (or resumes) the suite's cells of every contender
(:func:`omni_mj.bench.contenders.leaderboard_contenders`), ranks them per condition family
(:mod:`omni_mj.bench.ranking`) and times them. ``leaderboard.json`` keeps two results, like the
claim map's ``map.json``: ``full`` (the standard suite) and ``fast`` (its fast subset) with the
fast subset's noise floors (its numbers' spread over :data:`~omni_mj.paper.noise.RUNS` − 1
last-bit perturbations of every start pose, :mod:`omni_mj.experiment.perturb`).
``--check --fast`` recomputes the fast subset and judges it against the committed one the way
``omni-mj reproduce --map --check --fast`` does (:func:`omni_mj.paper.noise.compare` within
:data:`~omni_mj.paper.map.run.MAP_K` noise floors): every score and interval, every failure
count; the compute times depend on the machine and are not compared.
"""

from __future__ import annotations

import dataclasses
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from omni_mj import resources
from omni_mj.bench import timing
from omni_mj.bench.board_report import render_leaderboard
from omni_mj.bench.contenders import leaderboard_contenders
from omni_mj.bench.figures import ranking_figure
from omni_mj.bench.ranking import PRIMARY, rank_families
from omni_mj.bench.run import run_suite
from omni_mj.bench.suite import FAST, FULL, Suite
from omni_mj.errors import ConfigError
from omni_mj.experiment import perturb, storage
from omni_mj.fingerprint import fingerprint
from omni_mj.paper import noise
from omni_mj.paper.map.run import MAP_K
from omni_mj.paper.report.reproduce import Check
from omni_mj.sweep.backends import Record

__all__ = [
    "BOARD_FILE",
    "board_dir",
    "check_leaderboard",
    "fast_floors",
    "numbers",
    "run_leaderboard",
    "write_leaderboard",
]

BOARD_FILE = "leaderboard.json"


def board_dir() -> Path:
    """Where the leaderboard goes by default: ``docs/benchmark`` of the checkout this package
    runs from, else ``benchmark/`` under the current directory (an installed wheel)."""
    root = resources.checkout_root()
    return (root / "docs" if root is not None else Path.cwd()) / "benchmark"


def run_leaderboard(
    suite: Suite,
    cells_dir: Path,
    *,
    workers: int | None = None,
    progress: Callable[[int, int, Record], None] | None = None,
    notice: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Run (or resume) every contender's cells of ``suite`` in ``cells_dir`` and rank them.

    Returns:
        ``suite``, ``primary`` (the ranking's metric, stated), ``families`` (the ranked tables:
        :func:`omni_mj.bench.ranking.rank_families`), ``timing`` (per contender: P50/P99/max
        compute time per step), ``run`` (counts, times, faults) and ``fingerprint``.
    """
    contenders = leaderboard_contenders()
    _, runs, info = run_suite(suite, contenders, cells_dir, workers=workers,
                              progress=progress, notice=notice)  # fmt: skip
    return {
        "suite": dataclasses.asdict(suite),
        "primary": PRIMARY,
        "families": rank_families(suite, contenders, runs),
        "timing": timing.compute_times(contenders),
        "run": info,
        "fingerprint": fingerprint(),
    }


def numbers(result: dict[str, Any]) -> dict[str, Any]:
    """What ``--check`` compares: per family, per contender (by label, so that two rows that
    swap places within their noise are still compared with themselves) its score, interval,
    per-seed scores and failures."""
    keep = ("score", "interval", "per_seed", "failures")
    return storage.jsonable(
        {
            f["family"]: {r["label"]: {k: r[k] for k in keep} for r in f["rows"]}
            for f in result["families"]
        }
    )


def _perturbed_fast(seed: int) -> dict[str, Any]:
    """The fast subset's numbers with every start pose perturbed by ``seed`` (one process:
    the perturbation reaches the cells through :data:`omni_mj.experiment.perturb.ENV`)."""
    os.environ[perturb.ENV] = str(seed)
    try:
        with tempfile.TemporaryDirectory() as tmp:
            return numbers(run_leaderboard(FAST, Path(tmp) / "cells", workers=1))
    finally:
        del os.environ[perturb.ENV]


def fast_floors(fast: dict[str, Any], runs: int = noise.RUNS) -> dict[str, Any]:
    """Noise floors of the fast subset's numbers: ``fast`` (its unperturbed run) and
    ``runs`` − 1 perturbed runs, on every core (:func:`omni_mj.paper.noise.summarize`)."""
    replicas = noise.run_all(_perturbed_fast, list(range(1, runs)))
    return noise.summarize([numbers(fast), *replicas])[1]


def write_leaderboard(out: Path, full: dict[str, Any] | None, fast: dict[str, Any]) -> Path:
    """Write ``leaderboard.json`` (both results), the ranking figures and ``LEADERBOARD.md``
    (from the full leaderboard if there is one, else the fast subset's)."""
    out.mkdir(parents=True, exist_ok=True)
    storage.write_json(storage.inside(out, BOARD_FILE), {"full": full, "fast": fast})
    shown = full if full is not None else fast
    figures = [
        ranking_figure(
            storage.inside(out, "figures", f"{f['family'].replace(' ', '_')}.png"),
            f["family"],
            f["rows"],
            "primary metric",
        )
        for f in shown["families"]
    ]
    md = storage.inside(out, "LEADERBOARD.md")
    with storage.atomic_path(md) as tmp:
        text = render_leaderboard(shown, [p.relative_to(out) for p in figures], full is not None)
        tmp.write_text(text, encoding="utf-8")
    return md


def check_leaderboard(out: Path | None = None, *, workers: int | None = None) -> Check:
    """Recompute the fast subset in a temporary folder and judge it against the committed
    ``fast`` result of ``out/leaderboard.json``: every number within :data:`MAP_K` of its
    noise floors (:func:`omni_mj.paper.noise.compare`)."""
    path = (out or board_dir()) / BOARD_FILE
    committed = storage.read_json(path).get("fast") if path.is_file() else None
    if committed is None:
        raise ConfigError(
            f"no committed fast leaderboard in {path}; run 'omni-mj evaluate --all --fast'"
        )
    with tempfile.TemporaryDirectory() as tmp:
        new = run_leaderboard(FAST, Path(tmp) / "cells", workers=workers)
    floors = committed.get("noise_floor", 0.0)
    return Check(noise.compare(numbers(committed), numbers(new), floors, k=MAP_K),
                 committed.get("fingerprint"))  # fmt: skip


def main_leaderboard(
    *,
    fast: bool,
    out: Path,
    cells_dir: Path,
    workers: int | None = None,
    progress: Callable[[int, int, Record], None] | None = None,
    noise_runs: int = noise.RUNS,
) -> Path:
    """``omni-mj evaluate --all [--fast]``: the fast subset (with its noise floors) and, unless
    ``fast``, the full leaderboard; a committed full leaderboard is kept by ``--fast``."""
    fast_result = run_leaderboard(FAST, cells_dir, workers=workers, progress=progress)
    fast_result["noise_floor"] = fast_floors(fast_result, noise_runs) if noise_runs > 1 else 0.0
    fast_result["noise_runs"] = noise_runs
    path = out / BOARD_FILE
    old = storage.read_json(path) if path.is_file() else {}
    full = old.get("full") if fast else run_leaderboard(FULL, cells_dir, workers=workers,
                                                        progress=progress)  # fmt: skip
    return write_leaderboard(out, full, fast_result)
