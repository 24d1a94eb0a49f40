"""Confidence for the claim map: paired comparisons over seeds and fractions of seeds.

Pure numpy (no MuJoCo, no scipy). Two kinds of judgement (DESIGN §8, "Paired comparisons"):

- A **comparative** claim ("SPAC's error is smaller than TSMC's") is judged on the per-seed
  differences ``d_i`` of a metric between the two controllers, each pair run with the same seed
  (same noise realisation, same initial-pose and parameter scatter). The interval is a 95 %
  bootstrap percentile interval of the mean of ``d`` (:data:`N_RESAMPLES` resamples drawn from
  an injected ``numpy.random.Generator``, by default seeded with :data:`BOOTSTRAP_SEED`, so the
  interval is deterministic); the verdict uses it. A 95 % Student-t interval of the mean is
  reported beside it. :func:`side_verdict`: ``confirmed`` when the interval lies strictly on the
  claimed side of zero, ``refuted`` when strictly on the other, ``undecided`` when it contains 0.
- A claim about **one controller** ("‖s‖ stays within the bound of eq. 31") is judged per seed
  (the event holds or not) and then on the fraction of seeds where it holds, with a 95 % Wilson
  score interval: ``confirmed`` when the interval lies above :data:`FRACTION_THRESHOLD`,
  ``refuted`` when below it, ``undecided`` when it contains it (:func:`fraction_verdict`).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

__all__ = [
    "BOOTSTRAP_SEED",
    "CONFIDENCE",
    "FRACTION_THRESHOLD",
    "N_RESAMPLES",
    "VERDICTS",
    "Fraction",
    "Paired",
    "bootstrap_mean_interval",
    "fraction_of_seeds",
    "fraction_verdict",
    "paired_comparison",
    "side_verdict",
    "t_interval",
    "t_quantile",
    "wilson_interval",
]

CONFIDENCE = 0.95
"""Two-sided confidence level of every interval."""
N_RESAMPLES = 10_000
"""Bootstrap resamples per interval (the percentiles' Monte-Carlo error is then ≈ 0.2 % of
the interval's width for 16 seeds)."""
BOOTSTRAP_SEED = 20_240_731
"""Seed of the default bootstrap Generator: the same differences give the same interval."""
FRACTION_THRESHOLD = 0.5
"""A one-controller claim is confirmed when its fraction of seeds is above this with 95 %
confidence (Wilson lower bound > 0.5: it holds in most seeds), refuted when below it. With 16
seeds, 16/16 gives a lower bound of 0.806, 12/16 of 0.505; 0.9 could never be confirmed."""
VERDICTS = ("confirmed", "refuted", "undecided", "not measured")
"""Every verdict a map cell can get (``not measured``: fewer than 2 usable seeds)."""
MIN_SEEDS = 2
"""Fewest usable seeds (finite pairs) for an interval."""


def _z(confidence: float = CONFIDENCE) -> float:
    """The standard normal quantile for a two-sided ``confidence`` (1.959964 for 95 %)."""
    p, lo, hi = 0.5 + confidence / 2, 0.0, 10.0
    for _ in range(80):  # bisection on the normal CDF, ½(1 + erf(x/√2))
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if 0.5 * (1 + math.erf(mid / math.sqrt(2))) < p else (lo, mid)
    return 0.5 * (lo + hi)


def _t_cdf_upper_half(x: float, df: int) -> float:
    """P(0 ≤ T ≤ x) for Student's t with ``df`` degrees of freedom (Simpson, 4001 nodes)."""
    c = math.exp(math.lgamma((df + 1) / 2) - math.lgamma(df / 2)) / math.sqrt(df * math.pi)
    u = np.linspace(0.0, x, 4001)
    f = c * (1.0 + u**2 / df) ** (-(df + 1) / 2)
    h = x / 4000
    return float(h / 3 * (f[0] + f[-1] + 4 * f[1:-1:2].sum() + 2 * f[2:-1:2].sum()))


def t_quantile(df: int, confidence: float = CONFIDENCE) -> float:
    """Two-sided Student-t quantile t_{(1+confidence)/2, df} (2.776 for df = 4 at 95 %)."""
    if df < 1:
        raise ValueError(f"df must be ≥ 1, got {df}")
    target, lo, hi = confidence / 2, 0.0, 100.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _t_cdf_upper_half(mid, df) < target else (lo, mid)
    return 0.5 * (lo + hi)


def t_interval(d: np.ndarray, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """Student-t interval of the mean of ``d``: mean ± t·s/√n (n ≥ 2)."""
    d = np.asarray(d, dtype=float)
    n = d.size
    if n < MIN_SEEDS:
        return math.nan, math.nan
    half = t_quantile(n - 1, confidence) * float(np.std(d, ddof=1)) / math.sqrt(n)
    mean = float(np.mean(d))
    return mean - half, mean + half


def bootstrap_mean_interval(
    d: np.ndarray,
    rng: np.random.Generator | None = None,
    n_resamples: int = N_RESAMPLES,
    confidence: float = CONFIDENCE,
) -> tuple[float, float]:
    """Percentile bootstrap interval of the mean of ``d``.

    Args:
        d: Per-seed values, shape (n,), n ≥ 2.
        rng: The Generator that draws the resamples (default: seeded with BOOTSTRAP_SEED).
        n_resamples: Resamples of size n drawn with replacement.
        confidence: Two-sided level.

    Returns:
        The (lower, upper) percentiles of the resampled means (NaN, NaN for n < 2).
    """
    d = np.asarray(d, dtype=float)
    if d.size < MIN_SEEDS:
        return math.nan, math.nan
    rng = np.random.default_rng(BOOTSTRAP_SEED) if rng is None else rng
    means = d[rng.integers(0, d.size, size=(n_resamples, d.size))].mean(axis=1)
    alpha = (1 - confidence) / 2
    lo, hi = np.quantile(means, [alpha, 1 - alpha])
    return float(lo), float(hi)


def side_verdict(lo: float, hi: float, claimed: int = 1) -> str:
    """``confirmed`` if [lo, hi] lies strictly on the ``claimed`` side of 0 (+1: d > 0, −1:
    d < 0), ``refuted`` if strictly on the other, ``undecided`` if it contains 0."""
    if claimed not in (1, -1):
        raise ValueError(f"claimed must be +1 or -1, got {claimed!r}")
    if math.isnan(lo) or math.isnan(hi):
        return "not measured"
    lo, hi = (lo, hi) if claimed == 1 else (-hi, -lo)
    if lo > 0:
        return "confirmed"
    if hi < 0:
        return "refuted"
    return "undecided"


@dataclasses.dataclass(frozen=True)
class Paired:
    """A paired comparison over seeds: the differences, their intervals and the verdict."""

    n: int
    """Seeds with a finite difference (pairs with a NaN are left out)."""
    n_seeds: int
    """Seeds in the cell."""
    mean: float
    bootstrap: tuple[float, float]
    """95 % percentile-bootstrap interval of the mean difference (the verdict uses it)."""
    t: tuple[float, float]
    """95 % Student-t interval of the mean difference (reported beside it)."""
    verdict: str


def paired_comparison(
    a: np.ndarray, b: np.ndarray, claimed: int = 1, rng: np.random.Generator | None = None
) -> Paired:
    """Judge "a − b lies on the ``claimed`` side of 0" over seeds paired by index.

    Args:
        a, b: One value per seed for each controller, shape (n_seeds,), same seed order.
        claimed: +1 if the claim says a − b > 0, −1 if it says a − b < 0.
        rng: Bootstrap Generator (default: seeded with BOOTSTRAP_SEED).
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape or a.ndim != 1:
        raise ValueError(f"a and b must be paired 1-D arrays, got shapes {a.shape}, {b.shape}")
    d = a - b
    d = d[np.isfinite(d)]
    boot = bootstrap_mean_interval(d, rng)
    return Paired(
        n=int(d.size),
        n_seeds=int(a.size),
        mean=float(np.mean(d)) if d.size else math.nan,
        bootstrap=boot,
        t=t_interval(d),
        verdict=side_verdict(*boot, claimed),
    )


def wilson_interval(k: int, n: int, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """Wilson score interval of a proportion k/n (Wilson 1927; Newcombe 1998, method 3)."""
    if n < 1 or not 0 <= k <= n:
        raise ValueError(f"need 0 ≤ k ≤ n and n ≥ 1, got k = {k}, n = {n}")
    z = _z(confidence)
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def fraction_verdict(lo: float, hi: float, threshold: float = FRACTION_THRESHOLD) -> str:
    """``confirmed`` if the interval lies above ``threshold``, ``refuted`` if below it."""
    if math.isnan(lo) or math.isnan(hi):
        return "not measured"
    if lo > threshold:
        return "confirmed"
    if hi < threshold:
        return "refuted"
    return "undecided"


@dataclasses.dataclass(frozen=True)
class Fraction:
    """The fraction of seeds in which a one-controller claim holds, with its Wilson interval."""

    k: int
    """Seeds in which the claim holds."""
    n: int
    """Seeds in which it could be judged (the event is defined)."""
    n_seeds: int
    wilson: tuple[float, float]
    verdict: str


def fraction_of_seeds(holds: np.ndarray, threshold: float = FRACTION_THRESHOLD) -> Fraction:
    """Judge a one-controller claim from one event per seed (True, False or NaN: undefined)."""
    x = np.asarray(holds, dtype=float)
    ok = x[np.isfinite(x)]
    k, n = int(np.count_nonzero(ok)), int(ok.size)
    lo, hi = wilson_interval(k, n) if n >= 1 else (math.nan, math.nan)
    return Fraction(k, n, int(x.size), (lo, hi), fraction_verdict(lo, hi, threshold))
