"""Exact tests and intervals for counts of seeds: fractions, and contrasts of two fractions.

The claim map judges a one-controller claim (or an event per seed) on k of n seeds. This module
gives the exact (binomial) versions of that judgement, and the exact test of a **contrast**
between two conditions that share their seeds:

- :func:`clopper_pearson`: the exact interval of a proportion (Clopper & Pearson 1934), the
  inversion of two one-sided binomial tests at (1 − confidence)/2 each; it never undercovers,
  where the Wilson interval can (4/16: Wilson [0.102, 0.495], exact [0.0727, 0.5238]).
- :func:`binomial_test`: the exact test of "the fraction is p0", its two-sided p-value the
  doubled smaller tail, so that ``p ≤ 1 − confidence`` exactly when the Clopper–Pearson
  interval excludes p0 (the p-value and the interval decide alike).
- :func:`exact_fraction`: the verdict of a fraction against its claim's threshold, with the
  rule that **no verdict is decided by one seed**: a decided verdict that one seed's event
  flipped towards the threshold would undo is ``fragile`` and reported undecided, with the
  seeds that would decide the same observed fraction (:func:`seeds_to_decide`).
- :func:`mcnemar_exact`: the paired contrast of two fractions over the same seeds. The map's
  conditions share every seed (the same noise, start pose and parameter scatter), so a seed's
  events in two conditions are not independent; McNemar's exact test conditions on the seeds
  whose event differs between the two conditions (b one way, c the other) and tests
  b ~ Binomial(b + c, ½). That is the test the map uses. :func:`fisher_exact` (two independent
  samples) is given for reference only: it ignores the pairing, so it answers a different
  question (and is usually conservative when the pairs are positively correlated).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy import stats as sps

from omni_mj.paper.stats.intervals import CONFIDENCE

__all__ = [
    "FRAGILE",
    "Binomial",
    "ExactFraction",
    "McNemar",
    "binomial_test",
    "clopper_pearson",
    "exact_fraction",
    "fisher_exact",
    "mcnemar_exact",
    "seeds_to_decide",
]

FRAGILE = "undecided (one seed)"
"""The verdict of a fraction or paired measure that one seed would decide (DESIGN §8)."""


def _check_counts(k: int, n: int) -> None:
    if n < 1 or not 0 <= k <= n:
        raise ValueError(f"need 0 ≤ k ≤ n and n ≥ 1, got k = {k}, n = {n}")


def clopper_pearson(k: int, n: int, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """Exact (Clopper–Pearson) interval of a proportion k/n.

    Args:
        k: Successes (seeds in which the event holds), 0 ≤ k ≤ n.
        n: Trials (seeds in which the event is defined), n ≥ 1.
        confidence: Two-sided level.

    Returns:
        (lower, upper): the α/2 quantile of Beta(k, n − k + 1) and the 1 − α/2 quantile of
        Beta(k + 1, n − k), α = 1 − confidence; 0 for k = 0 and 1 for k = n. 4/16 at 95 %:
        (0.0727, 0.5238); 16/16: ((α/2)^(1/16), 1) = (0.794, 1).
    """
    _check_counts(k, n)
    a = (1 - confidence) / 2
    lo = 0.0 if k == 0 else float(sps.beta.ppf(a, k, n - k + 1))
    hi = 1.0 if k == n else float(sps.beta.ppf(1 - a, k + 1, n - k))
    return lo, hi


@dataclasses.dataclass(frozen=True)
class Binomial:
    """An exact binomial test of k successes in n trials against the proportion ``p0``."""

    k: int
    n: int
    p0: float
    p_greater: float
    """P(X ≥ k | p0): the one-sided p-value for "the proportion is above p0"."""
    p_less: float
    """P(X ≤ k | p0): the one-sided p-value for "the proportion is below p0"."""

    @property
    def p_two_sided(self) -> float:
        """2 · min(p_greater, p_less), capped at 1 (the convention the Clopper–Pearson
        interval inverts: p ≤ 1 − confidence ⇔ the interval excludes p0)."""
        return min(1.0, 2 * min(self.p_greater, self.p_less))


def binomial_test(k: int, n: int, p0: float) -> Binomial:
    """Exact binomial test of k/n against ``p0`` (0 < p0 < 1); both one-sided tails."""
    _check_counts(k, n)
    if not 0 < p0 < 1:
        raise ValueError(f"p0 must lie in (0, 1), got {p0}")
    return Binomial(k, n, p0, float(sps.binom.sf(k - 1, n, p0)), float(sps.binom.cdf(k, n, p0)))


def _verdict(lo: float, hi: float, threshold: float) -> str:
    if lo > threshold:
        return "confirmed"
    if hi < threshold:
        return "refuted"
    return "undecided"


@dataclasses.dataclass(frozen=True)
class ExactFraction:
    """A fraction of seeds judged against its claim's threshold with exact statistics."""

    k: int
    n: int
    n_seeds: int
    threshold: float
    interval: tuple[float, float]
    """95 % Clopper–Pearson interval of k/n."""
    p: float
    """Two-sided exact binomial p-value against the threshold (:meth:`Binomial.p_two_sided`)."""
    raw: str
    """The interval's verdict: confirmed (above the threshold), refuted (below), undecided."""
    fragile: bool
    """The raw verdict is decided but one seed's event flipped towards the threshold undoes it."""
    verdict: str
    """``raw``, or :data:`FRAGILE` when ``fragile``; ``not measured`` without seeds."""
    seeds_needed: int | None
    """For an undecided or fragile verdict: the fewest seeds (of :func:`seeds_to_decide`'s
    ladder) at which the same observed fraction would be decided and not fragile."""


def _decided(k: int, n: int, threshold: float, confidence: float) -> tuple[str, bool]:
    """The raw verdict of k/n and whether one seed flipped towards the threshold undoes it."""
    raw = _verdict(*clopper_pearson(k, n, confidence), threshold)
    if raw == "confirmed":
        return raw, _verdict(*clopper_pearson(k - 1, n, confidence), threshold) != raw
    if raw == "refuted":
        return raw, _verdict(*clopper_pearson(k + 1, n, confidence), threshold) != raw
    return raw, False


def seeds_to_decide(
    k: int,
    n: int,
    threshold: float,
    ladder: tuple[int, ...] = (32, 64, 128, 256),
    confidence: float = CONFIDENCE,
) -> int | None:
    """The fewest seeds in ``ladder`` at which the observed fraction k/n, kept (round(k/n · m)
    of m), would give a decided verdict that is not fragile; None if none of them would."""
    _check_counts(k, n)
    for m in ladder:
        km = round(k / n * m)
        raw, fragile = _decided(km, m, threshold, confidence)
        if raw != "undecided" and not fragile:
            return m
    return None


def exact_fraction(
    holds: np.ndarray, threshold: float, confidence: float = CONFIDENCE
) -> ExactFraction:
    """Judge a fraction claim from one event per seed (1, 0, or NaN: undefined).

    Args:
        holds: Per seed, shape (n_seeds,): 1.0 if the event holds, 0.0 if not, NaN if it is
            undefined (that seed is left out of n).
        threshold: The fraction the claim states (0 < threshold < 1), e.g. 0.5 for "in most
            seeds", 0.9 for "in nearly every seed".
        confidence: Two-sided level of the interval.
    """
    x = np.asarray(holds, dtype=float)
    ok = x[np.isfinite(x)]
    k, n = int(np.count_nonzero(ok)), int(ok.size)
    if n == 0:
        nan = (math.nan, math.nan)
        return ExactFraction(0, 0, x.size, threshold, nan, math.nan, "not measured", False,
                             "not measured", None)  # fmt: skip
    lo, hi = clopper_pearson(k, n, confidence)
    raw, fragile = _decided(k, n, threshold, confidence)
    verdict = FRAGILE if fragile else raw
    needed = seeds_to_decide(k, n, threshold, confidence=confidence) if (
        fragile or raw == "undecided") else None  # fmt: skip
    p = binomial_test(k, n, threshold).p_two_sided
    return ExactFraction(k, n, int(x.size), threshold, (lo, hi), p, raw, fragile, verdict, needed)


@dataclasses.dataclass(frozen=True)
class McNemar:
    """McNemar's exact test of two paired events over the same seeds."""

    n: int
    """Seeds where both events are defined."""
    k_a: int
    """Seeds (of n) where the event holds in condition a."""
    k_b: int
    """... in condition b."""
    b: int
    """Seeds where it holds in a and not in b."""
    c: int
    """Seeds where it holds in b and not in a."""
    p: float
    """Two-sided exact p-value: min(1, 2 · P(X ≤ min(b, c))), X ~ Binomial(b + c, ½);
    1 when b + c = 0."""


def mcnemar_exact(a: np.ndarray, b: np.ndarray) -> McNemar:
    """McNemar's exact test: does the event's rate differ between two conditions?

    Args:
        a, b: The event per seed in each condition, shape (n_seeds,), paired by index (the
            same seed in both); 1.0 holds, 0.0 does not, NaN undefined (that seed is dropped).

    Returns:
        The discordant counts and the exact two-sided p-value (conditional on b + c). For
        b = 9, c = 0 (14/16 against 5/16 with every k = 1 loss also a k = 1.5 loss):
        2 · 0.5⁹ = 0.0039.
    """
    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if x.shape != y.shape or x.ndim != 1:
        raise ValueError(f"a and b must be paired 1-D arrays, got shapes {x.shape}, {y.shape}")
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok] != 0, y[ok] != 0
    nb, nc = int(np.sum(x & ~y)), int(np.sum(~x & y))
    p = 1.0 if nb + nc == 0 else min(1.0, 2 * float(sps.binom.cdf(min(nb, nc), nb + nc, 0.5)))
    return McNemar(int(ok.sum()), int(x.sum()), int(y.sum()), nb, nc, p)


def fisher_exact(k_a: int, n_a: int, k_b: int, n_b: int) -> float:
    """Two-sided Fisher exact p-value of k_a/n_a against k_b/n_b as two independent samples
    (scipy's: the tables no more probable than the observed one). For reference only: the
    map's conditions share their seeds, so its contrasts use :func:`mcnemar_exact`."""
    _check_counts(k_a, n_a)
    _check_counts(k_b, n_b)
    table = [[k_a, n_a - k_a], [k_b, n_b - k_b]]
    return float(sps.fisher_exact(table, alternative="two-sided").pvalue)
