"""The leaderboard's ranking: one table per condition family, ranked by a stated primary metric.

**Primary metric**: the geometric mean of the position RMSE for t ≥ settle over the family's
cells (every trajectory under each of its conditions) and the seeds, where a seed that fails
(a run that did not complete, or lost the path: :func:`omni_mj.bench.summary.failed`) counts
as :data:`FAILED_RMSE`. Per seed, the family's cells give one score (the geometric mean over
its cells); the row's value is the geometric mean of those scores, with the 95 % percentile
bootstrap interval over the seeds
(:func:`omni_mj.paper.stats.intervals.bootstrap_mean_interval` of the
per-seed log-scores, seeded): a rank rests on every seed, never on one run. Each row is
compared with the next, paired over the seeds (the sign-flip test of the per-seed log-ratio
against a 10 % margin, :func:`omni_mj.paper.stats.paired.paired_margin`), Benjamini–Hochberg within
the table: "ahead" means the row's score is lower than the next row's by more than 10 %.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from omni_mj.bench.cells import Key
from omni_mj.bench.contenders import Contender
from omni_mj.bench.suite import FAMILIES, Suite
from omni_mj.bench.summary import failed, metric_value
from omni_mj.paper.map import rules as map_rules
from omni_mj.paper.stats.intervals import BOOTSTRAP_SEED, bootstrap_mean_interval
from omni_mj.paper.stats.paired import paired_margin

__all__ = ["FAILED_RMSE", "MARGIN", "PRIMARY", "rank_families", "seed_scores"]

PRIMARY = (
    "geometric mean of the position RMSE for t ≥ settle over the family's trajectories, "
    "conditions and seeds (a failed or lost run counts as 1 m)"
)
"""The stated primary metric (the tables' caption)."""
FAILED_RMSE = 1.0
"""The RMSE a failed seed counts as [m]: the circle's radius, above every run that keeps the
path (those stay within 0.5 m of it after settling)."""
MARGIN = 0.1
"""A row is ahead of the next when its score is lower by more than 10 %."""


def _log_rmse(run: Mapping[str, Any]) -> float:
    rmse = metric_value(run, "position_rmse_after_settle")
    value = FAILED_RMSE if failed(run) or not rmse > 0 else min(rmse, FAILED_RMSE)
    return math.log(value)


def seed_scores(
    runs: Mapping[Key, Mapping[str, Any]], label: str, suite: Suite, conditions: Sequence[str]
) -> np.ndarray:
    """Per seed, the mean log-RMSE over the trajectories × ``conditions`` [ln m], shape
    (seeds,)."""
    return np.array(
        [
            np.mean(
                [
                    _log_rmse(runs[(label, t, c, seed)])
                    for t in suite.trajectories
                    for c in conditions
                ]
            )
            for seed in range(suite.seeds)
        ]
    )


def _row(
    label: str, contender: Contender, logs: np.ndarray, fails: tuple[int, int]
) -> dict[str, Any]:
    rng = np.random.default_rng(BOOTSTRAP_SEED)
    lo, hi = bootstrap_mean_interval(logs, rng)
    return {
        "label": label,
        "type": contender.type,
        "origin": contender.origin,
        "score": math.exp(float(np.mean(logs))),
        "interval": [math.exp(lo), math.exp(hi)],
        "failures": {"k": fails[0], "n": fails[1]},
        "per_seed": [math.exp(float(v)) for v in logs],
    }


def _ahead(rows: list[dict[str, Any]], logs: dict[str, np.ndarray]) -> None:
    """Each row against the next (paired log-ratio, 10 % margin), BH within the table."""
    judged: dict[str, dict[str, Any]] = {}
    for a, b in itertools.pairwise(rows):
        j = paired_margin(logs[b["label"]] - logs[a["label"]], math.log1p(MARGIN))
        judged[a["label"]] = {"verdict": j.verdict, "p": j.p, "next": b["label"],
                              "ratio": math.exp(j.mean),
                              "interval": [math.exp(v) for v in j.interval]}  # fmt: skip
    adjusted = map_rules.adjust_families(judged, {k: k for k in judged})
    for row in rows:
        mine = judged.get(row["label"])
        if mine is None:
            row["vs_next"] = None
            continue
        after = adjusted[row["label"]]["adjusted"]
        row["vs_next"] = mine | {"verdict": after, "unadjusted": mine["verdict"]}


def rank_families(
    suite: Suite, contenders: Sequence[Contender], runs: Mapping[Key, Mapping[str, Any]]
) -> list[dict[str, Any]]:
    """One table per family of the suite's conditions: its rows ranked by the primary metric.

    Returns:
        Per family (in :data:`~omni_mj.bench.suite.FAMILIES` order, those the suite has):
        ``family``, ``conditions`` and ``rows`` (``rank``, ``label``, ``type``, ``origin``,
        ``score`` [m] and its ``interval``, ``failures``, ``per_seed`` scores, ``vs_next``).
    """
    out = []
    for family in FAMILIES:
        conds = [c.name for c in suite.conditions if c.family == family]
        if not conds:
            continue
        logs, rows = {}, []
        for c in contenders:
            logs[c.label] = seed_scores(runs, c.label, suite, conds)
            mine = [runs[(c.label, t, cond, s)] for t in suite.trajectories for cond in conds
                    for s in range(suite.seeds)]  # fmt: skip
            rows.append(_row(c.label, c, logs[c.label], (sum(map(failed, mine)), len(mine))))
        rows.sort(key=lambda r: (r["score"], r["label"]))
        for i, row in enumerate(rows, 1):
            row["rank"] = i
        _ahead(rows, logs)
        out.append({"family": family, "conditions": conds, "rows": rows})
    return out
