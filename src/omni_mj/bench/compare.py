"""Paired comparisons of a scorecard's controller against each other contender, cell by cell.

Each comparison asks "is the controller better than the other by at least the stated margin?"
on the per-seed pairs of one cell (the same seed: the same noise, start pose and parameter
scatter for both), with the claim map's exact rules (:func:`omni_mj.paper.map.rules.
judge_values`): a metric by the sign-flip test of the paired log-ratio against its margin,
settling censored (who settles first, or never), and the failure rate by McNemar's exact test
(:func:`omni_mj.paper.stats.exact.mcnemar_exact`). The family is the whole scorecard: every
comparison of every cell against every other contender, Benjamini–Hochberg at 5 %
(:func:`omni_mj.paper.map.rules.adjust_families`); a decided verdict the adjustment undoes is
``undecided (FDR)``. A run that did not complete has no tracking numbers: its pairs drop out of
the metric comparisons and count in the failure comparison.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any, Literal

import numpy as np

from omni_mj.bench.summary import failed
from omni_mj.paper.map import rules as map_rules
from omni_mj.paper.map.judge import measure_values, settle_times_of
from omni_mj.paper.map.spec import Measure
from omni_mj.paper.stats.exact import mcnemar_exact
from omni_mj.paper.stats.multiplicity import FDR

__all__ = ["COMPARISONS", "WORDS", "Comparison", "adjust", "compare_cell", "word"]

Kind = Literal["log_ratio", "settling", "failures"]


@dataclasses.dataclass(frozen=True)
class Comparison:
    """One paired comparison of a cell.

    Attributes:
        key: Its name in the scorecard.
        title: What is compared.
        kind: ``log_ratio`` (a metric, smaller is better), ``settling`` (censored time to stay
            within the 5 cm band) or ``failures`` (seeds that fail).
        field: The ``RunMetrics`` field compared (``log_ratio``, ``settling``).
        margin: The minimum important difference: relative for a log-ratio (0.1: the other's
            metric at least 10 % larger), seconds for settling (closer times are a tie).
    """

    key: str
    title: str
    kind: Kind
    field: str = ""
    margin: float = 0.0


COMPARISONS = (
    Comparison("rmse", "RMSE t ≥ settle", "log_ratio", "position_rmse_after_settle", 0.1),
    Comparison(
        "max_error", "max ‖e‖ t ≥ settle", "log_ratio", "position_max_error_after_settle", 0.1
    ),
    Comparison("iae", "IAE (whole run)", "log_ratio", "iae", 0.1),
    Comparison("settling", "time to stay within 5 cm", "settling", "convergence_time", 0.5),
    Comparison("chatter_v", "V RMS > 5 Hz", "log_ratio", "chattering_v_hp_rms", 0.1),
    Comparison("failures", "failures", "failures"),
)
"""The comparisons of every cell. Margins as the claim map's: 10 % for a ratio (what the ± 5 %
parameter scatter alone can move), 0.5 s for settling (10 % of the paper's 5 s)."""

WORDS = {
    "confirmed": "better",
    "refuted": "worse",
    "equivalent": "equivalent",
    "no difference": "no difference",
}
"""A verdict as the scorecard words it (the controller against the other); the others
(``undecided``, ``undecided (FDR)``, ``undecided (one seed)``, ``neither settles``, ``not
measured``) are shown as they are."""
NO_DIFFERENCE = "no difference"
"""The failure comparison when both fail in exactly the same seeds (nothing to test)."""


def word(verdict: str) -> str:
    """The scorecard's word for a verdict."""
    return WORDS.get(verdict, verdict)


def _measure(c: Comparison, mine: str, other: str) -> Measure:
    """The claim map's measure for a comparison: the claim "``mine`` is lower than ``other``"."""
    return Measure(
        scenario="",
        kind="paired",
        window=c.title,
        metric=c.field,
        compare="difference" if c.kind == "settling" else "log_ratio",
        never_as_end=c.kind == "settling",
        lower=mine,
        than=other,
        margin=c.margin,
    )


def _tracking(run: Mapping[str, Any]) -> dict[str, Any]:
    """A run's metrics if it completed; a stub without numbers otherwise."""
    return dict(run) if run.get("status") == "completed" else {"status": run.get("status")}


def _failures(
    mine: Sequence[Mapping[str, Any]], other: Sequence[Mapping[str, Any]]
) -> dict[str, Any]:
    a = np.array([float(failed(r)) for r in mine])
    b = np.array([float(failed(r)) for r in other])
    mc = mcnemar_exact(a, b)
    if mc.b + mc.c == 0:
        verdict, p = NO_DIFFERENCE, math.nan
    else:
        p = mc.p
        better = mc.k_a < mc.k_b
        verdict = ("confirmed" if better else "refuted") if p <= FDR else "undecided"
    return {"verdict": verdict, "raw": verdict, "p": p, "test": "McNemar exact",
            "k": mc.k_a, "k_other": mc.k_b, "n": mc.n, "b": mc.b, "c": mc.c}  # fmt: skip


def compare_cell(
    c: Comparison, mine: Sequence[Mapping[str, Any]], other: Sequence[Mapping[str, Any]]
) -> dict[str, Any]:
    """One comparison over a cell's seeds.

    Args:
        c: The comparison.
        mine, other: Per seed (the same seed at one index), the two contenders' run metrics.

    Returns:
        The map rules' judged cell (``verdict``, ``raw``, ``p``, ``interval`` of the mean
        log-ratio ln(other/mine) or the settling counts, ...), or the failure test's counts.
    """
    if c.kind == "failures":
        return _failures(mine, other)
    runs = [{"mine": _tracking(a), "other": _tracking(b)} for a, b in zip(mine, other, strict=True)]
    measure = _measure(c, "mine", "other")
    values = measure_values(measure, runs)
    if c.kind == "settling":
        t_mine, t_other = settle_times_of(measure, runs)
        judged = map_rules.judge_values(measure, values, t_lower=t_mine, t_than=t_other)
    else:
        judged = map_rules.judge_values(measure, values)
    return judged | {"n_seeds": len(runs)}


def adjust(judged: Mapping[str, dict[str, Any]], q: float = FDR) -> None:
    """Benjamini–Hochberg over the scorecard's family (every comparison), in place: each
    comparison's ``unadjusted`` verdict, its ``verdict`` after the adjustment, ``p_adjusted``
    and the family's size ``m``."""
    keys = {k: k for k in judged}  # every comparison is its own test
    for k, adj in map_rules.adjust_families(judged, keys, q).items():
        cell = judged[k]
        cell["unadjusted"], cell["verdict"] = cell["verdict"], adj["adjusted"]
        cell["p_adjusted"], cell["m"] = adj["p_adjusted"], adj["m"]
