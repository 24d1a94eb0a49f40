"""The intervals of paired seeds: the bootstrap and Student-t intervals of a mean, and the
confidence level every interval of :mod:`omni_mj.paper.stats.intervals` uses.

Pure numpy (no MuJoCo, no scipy). :func:`bootstrap_mean_interval` is a 95 % percentile interval
of the mean of per-seed values (:data:`N_RESAMPLES` resamples drawn from an injected
``numpy.random.Generator``, by default seeded with :data:`BOOTSTRAP_SEED`, so the interval is
deterministic); :func:`t_interval` the Student-t interval of the same mean. The verdicts are
the exact rules' (:mod:`omni_mj.paper.stats.paired`, :mod:`~omni_mj.paper.stats.exact`,
:mod:`~omni_mj.paper.stats.settling`).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "BOOTSTRAP_SEED",
    "CONFIDENCE",
    "N_RESAMPLES",
    "bootstrap_mean_interval",
    "t_interval",
    "t_quantile",
]

CONFIDENCE = 0.95
"""Two-sided confidence level of every interval."""
N_RESAMPLES = 10_000
"""Bootstrap resamples per interval (the percentiles' Monte-Carlo error is then ≈ 0.2 % of
the interval's width for 16 seeds)."""
BOOTSTRAP_SEED = 20_240_731
"""Seed of the default bootstrap Generator: the same differences give the same interval."""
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
