"""Censored settling times: the "faster" claim judged on who settles first, or never.

A settling time (the first time after which ‖e_xy‖ stays within the band to the run's end) that
never comes within the run is *censored* at the run's end: it is not a time of 20 s, it is
"more than 20 s". Counting it as the run's end makes "both never settle" a difference of 0 s,
and a cell of such seeds an interval [0, 0] that looks like a measurement. Here each seed is one
paired outcome (:func:`settle_outcomes`): the claimed controller settles first (or alone), the
other does, a tie (within the claim's margin), or neither settles; :func:`censored_verdict`
judges the seeds' outcomes with "neither settles" a verdict of its own.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from omni_mj.paper.stats.exact import FRAGILE, binomial_test
from omni_mj.paper.stats.intervals import CONFIDENCE

__all__ = [
    "NEITHER",
    "Settling",
    "censored_verdict",
    "outcomes_from_differences",
    "settle_outcomes",
]

NEITHER = "neither settles"
"""The verdict when neither controller settles within the run in most seeds."""


def settle_outcomes(
    t_lower: np.ndarray, t_than: np.ndarray, tie: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Per seed, who settles first, with "never settles within the run" censored.

    Args:
        t_lower: Settling times of the controller the claim says is faster [s], shape (n,);
            NaN where it never settles within the run.
        t_than: The other controller's, same shape and seed order.
        tie: Times within ``tie`` seconds of each other are a tie (the claim's margin).

    Returns:
        (outcome, only_one): outcome +1 (``lower`` first, also when only it settles), −1
        (``than`` first), 0 (tie), NaN (neither settles); only_one marks the seeds where
        exactly one of the two settles (its outcome is certain whatever the censoring).
    """
    a, b = np.asarray(t_lower, dtype=float), np.asarray(t_than, dtype=float)
    if a.shape != b.shape or a.ndim != 1:
        raise ValueError(f"t_lower and t_than must be paired 1-D arrays, got {a.shape}, {b.shape}")
    fa, fb = np.isfinite(a), np.isfinite(b)
    with np.errstate(invalid="ignore"):
        both = np.where(np.abs(a - b) <= tie, 0.0, np.sign(b - a))
    out = np.where(fa & fb, both, np.where(fa, 1.0, np.where(fb, -1.0, np.nan)))
    return out, fa ^ fb


@dataclasses.dataclass(frozen=True)
class Settling:
    """A censored "faster" claim judged on its per-seed outcomes."""

    n: int
    first: int
    """Seeds where the claimed controller settles first (or alone)."""
    other_first: int
    ties: int
    neither: int
    p: float
    """Two-sided exact sign test of ``first`` against ``other_first`` (ties and neither left
    out); NaN when the verdict is ``neither settles``."""
    raw: str
    fragile: bool
    verdict: str


def censored_verdict(outcome: np.ndarray, confidence: float = CONFIDENCE) -> Settling:
    """The verdict of a censored "faster" claim from :func:`settle_outcomes`' outcomes.

    Rule: ``neither settles`` (a verdict of its own) when neither controller settles in more
    than half the seeds; otherwise the exact sign test of first against other-first (ties and
    neither left out): confirmed / refuted at two-sided p ≤ 1 − confidence; else
    ``equivalent`` when ties are more than half the seeds by the exact binomial test (ties of
    n against ½ at the same level), else undecided. A decided verdict that one seed's outcome
    moved one step towards undecided undoes is :data:`~omni_mj.paper.stats.exact.FRAGILE`.
    """
    o = np.asarray(outcome, dtype=float)
    n = int(o.size)
    neither = int(np.sum(~np.isfinite(o)))
    first, other, ties = int(np.sum(o > 0)), int(np.sum(o < 0)), int(np.sum(o == 0))
    alpha = 1 - confidence
    if n == 0 or 2 * neither > n:
        return Settling(n, first, other, ties, neither, math.nan, NEITHER, False,
                        NEITHER if n else "not measured")  # fmt: skip

    def decide(f: int, g: int, t: int) -> tuple[str, float]:
        p = binomial_test(f, f + g, 0.5).p_two_sided if f + g else 1.0
        if p <= alpha:
            return ("confirmed" if f > g else "refuted"), p
        p_tie = binomial_test(t, n, 0.5).p_two_sided
        if 2 * t > n and p_tie <= alpha:
            return "equivalent", p_tie
        return "undecided", p

    raw, p = decide(first, other, ties)
    weaker = {  # one seed's outcome one step towards undecided
        "confirmed": (first - 1, other + 1, ties),
        "refuted": (first + 1, other - 1, ties),
        "equivalent": (first + 1, other, ties - 1),
    }
    fragile = raw in weaker and decide(*weaker[raw])[0] != raw
    return Settling(n, first, other, ties, neither, p, raw, fragile, FRAGILE if fragile else raw)


def outcomes_from_differences(d: np.ndarray, tie: float = 0.0) -> np.ndarray:
    """Outcomes reconstructed from stored differences d = t(than) − t(lower), each "never"
    counted as the run's end (what ``map.json`` holds): d = 0 exactly is "neither settles"
    (both at the run's end), |d| ≤ tie a tie, else the sign of d. An approximation of
    :func:`settle_outcomes`: a seed where one controller settles within ``tie`` of the run's
    end and the other never is a tie here, and "only one settles" cannot be told apart."""
    x = np.asarray(d, dtype=float)
    with np.errstate(invalid="ignore"):
        out = np.where(np.abs(x) <= tie, 0.0, np.sign(x))
    return np.where((x == 0) | ~np.isfinite(x), np.nan, out)
