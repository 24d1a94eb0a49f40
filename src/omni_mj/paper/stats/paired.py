"""Paired tests over seeds with a minimum important difference, and contrasts.

The claim map's paired measures are per-seed differences ``d_i = g(than) − g(lower)`` (the
claim says d > 0; :mod:`omni_mj.paper.stats.intervals`; censored settling times:
:mod:`omni_mj.paper.stats.settling`). This module adds what a referee asks of them:

- **p-values** (:func:`sign_flip_tails`): the exact two-sided **sign-flip permutation test**
  of the mean of ``d``. Under "the controller does not matter" the two runs of a seed are
  exchangeable, so each ``d_i`` is as likely ``−d_i``: every one of the 2ⁿ sign vectors is
  enumerated for n ≤ :data:`EXACT_MAX` (Monte Carlo with an injected Generator above). The
  p-value can never fall below 2^(1 − m) for m non-zero differences, so 15 zero differences
  and one non-zero cannot decide anything (p = 1).
- **Intervals** (:func:`sign_flip_interval`): the inversion of that test, the shifts δ for
  which "d − δ is symmetric about 0" is not rejected at (1 − confidence)/2 on either side;
  computed exactly (each sign vector rejects on one side of one shift). An interval and its
  p-value therefore decide alike.
- **Margins** (:func:`margin_verdict`, :func:`paired_margin`): with a stated minimum important
  difference δ ≥ 0, *confirmed* means the interval lies above +δ, *refuted* below −δ,
  *equivalent* within [−δ, +δ] (δ > 0), *undecided* otherwise; a decided verdict that leaving
  out one seed undoes is reported :data:`~omni_mj.paper.stats.exact.FRAGILE`.
- **Contrasts** (:func:`paired_contrast`): a change of verdict between two conditions is
  judged on the per-seed difference of their paired measures (the seeds are shared), e.g. the
  difference of two paired log-ratios (a ratio of ratios).
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np

from omni_mj.paper.stats.exact import FRAGILE
from omni_mj.paper.stats.intervals import (
    BOOTSTRAP_SEED,
    CONFIDENCE,
    bootstrap_mean_interval,
)

__all__ = [
    "EXACT_MAX",
    "N_SIGN_FLIPS",
    "Contrast",
    "PairedMargin",
    "margin_verdict",
    "paired_contrast",
    "paired_margin",
    "sign_flip_interval",
    "sign_flip_tails",
]

EXACT_MAX = 16
"""Up to this many seeds every sign vector is enumerated (2¹⁶ = 65 536)."""
N_SIGN_FLIPS = 20_000
"""Monte-Carlo sign vectors above EXACT_MAX (the identity is counted once more)."""


@functools.lru_cache(maxsize=8)
def _all_signs(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """All 2ⁿ sign vectors (2ⁿ, n), their sums, and which are not the identity."""
    bits = (np.arange(2**n, dtype=np.int64)[:, None] >> np.arange(n)) & 1
    signs = (1 - 2 * bits).astype(float)
    ssum = signs.sum(axis=1)
    return signs, ssum, ssum < n - 0.5


def _finite(d: np.ndarray) -> np.ndarray:
    d = np.asarray(d, dtype=float)
    if d.ndim != 1:
        raise ValueError(f"d must be 1-D (one value per seed), got shape {d.shape}")
    return d[np.isfinite(d)]


class _Flips:
    """The sign-flip distribution of Σ sᵢ xᵢ for one set of differences x, over all 2ⁿ sign
    vectors (n ≤ EXACT_MAX) or the identity and N_SIGN_FLIPS drawn from ``rng``."""

    def __init__(self, x: np.ndarray, rng: np.random.Generator | None) -> None:
        n = x.size
        if n <= EXACT_MAX:
            signs, self.ssum, self.other = _all_signs(n)
        else:
            rng = np.random.default_rng(BOOTSTRAP_SEED) if rng is None else rng
            drawn = rng.choice(np.array([-1.0, 1.0]), size=(N_SIGN_FLIPS, n))
            signs = np.vstack([np.ones((1, n)), drawn])
            self.ssum = signs.sum(axis=1)
            self.other = self.ssum < n - 0.5
        self.x, self.n, self.size = x, n, signs.shape[0]
        self.proj = signs @ x

    def tails(self, shift: float) -> tuple[float, float]:
        """(p_greater, p_less) of H0 "x − shift is symmetric about 0"."""
        stat = self.proj - shift * self.ssum  # Σ sᵢ (xᵢ − δ)
        obs = float(self.x.sum()) - self.n * shift
        tol = 1e-9 * float(np.abs(self.x - shift).sum())
        return float(np.mean(stat >= obs - tol)), float(np.mean(stat <= obs + tol))

    def bounds(self, a: float) -> tuple[float, float]:
        """(inf{δ: p_greater(δ) > a}, sup{δ: p_less(δ) > a}). Sign vector s (Σs < n) counts in
        p_greater(δ) exactly when δ ≥ δ_s = (s·x − Σx) / (Σs − n), so p_greater(δ) =
        (1 + #{δ_s ≤ δ}) / N; p_less mirrors it (δ ≤ δ_s)."""
        cuts = (self.proj[self.other] - self.x.sum()) / (self.ssum[self.other] - self.n)
        need = math.floor(a * self.size)  # smallest m with (1 + m) / N > a
        if need == 0:
            return -math.inf, math.inf
        if need > cuts.size:
            return math.inf, -math.inf
        part = np.partition(cuts, (need - 1, cuts.size - need))
        return float(part[need - 1]), float(part[cuts.size - need])


def sign_flip_tails(
    d: np.ndarray, shift: float = 0.0, rng: np.random.Generator | None = None
) -> tuple[float, float]:
    """One-sided sign-flip p-values of the mean of ``d − shift``.

    Args:
        d: Per-seed paired differences, shape (n,) (NaN entries are dropped).
        shift: The null's centre δ: H0 "d − δ is symmetric about 0".
        rng: Generator of the Monte-Carlo sign vectors (n > EXACT_MAX only; default seeded with
            BOOTSTRAP_SEED).

    Returns:
        (p_greater, p_less): the fractions of sign vectors s with Σ sᵢ(dᵢ − δ) ≥ (resp. ≤) the
        observed Σ(dᵢ − δ) (ties counted, so each is ≥ 1/N). NaN, NaN without seeds.
        Two-sided p: min(1, 2 · min(p_greater, p_less)).
    """
    x = _finite(d)
    if x.size == 0:
        return math.nan, math.nan
    return _Flips(x, rng).tails(shift)


def _two_sided(tails: tuple[float, float]) -> float:
    return min(1.0, 2 * min(tails))


def sign_flip_interval(
    d: np.ndarray, confidence: float = CONFIDENCE, rng: np.random.Generator | None = None
) -> tuple[float, float]:
    """The interval of the mean shift that the sign-flip test does not reject.

    Args:
        d: Per-seed paired differences, shape (n,) (NaN dropped), n ≥ 2.
        confidence: Two-sided level (each side at (1 − confidence)/2).
        rng: As :func:`sign_flip_tails` (the same sign vectors serve both bounds).

    Returns:
        (lower, upper) with p_greater(lower) > α/2 for every δ ≥ lower (and mirrored for
        upper); ±inf when n is too small to reject (2^(1−n) > α); NaN, NaN for n < 2.
    """
    x = _finite(d)
    if x.size < 2:
        return math.nan, math.nan
    return _Flips(x, rng).bounds((1 - confidence) / 2)


def margin_verdict(lo: float, hi: float, margin: float = 0.0) -> str:
    """The verdict of an interval [lo, hi] of d (claimed d > 0) against a margin δ ≥ 0:
    ``confirmed`` if lo > δ, ``refuted`` if hi < −δ, ``equivalent`` if −δ ≤ lo and hi ≤ δ
    (only for δ > 0), ``undecided`` otherwise (e.g. SPAC better, but maybe by less than δ)."""
    if margin < 0 or not math.isfinite(margin):
        raise ValueError(f"margin must be finite and ≥ 0, got {margin}")
    if math.isnan(lo) or math.isnan(hi):
        return "not measured"
    if lo > margin:
        return "confirmed"
    if hi < -margin:
        return "refuted"
    if margin > 0 and -margin <= lo and hi <= margin:
        return "equivalent"
    return "undecided"


@dataclasses.dataclass(frozen=True)
class PairedMargin:
    """A paired measure judged with the sign-flip test against its margin."""

    n: int
    mean: float
    margin: float
    interval: tuple[float, float]
    """95 % sign-flip interval of the mean difference."""
    p: float
    """Two-sided-scale p-value of the verdict reached (confirmed: H0 mean ≤ δ; refuted:
    H0 mean ≥ −δ; equivalent: the larger of the two one-sided tests of ±δ; undecided: the
    smallest of the three), each one-sided p doubled, so decided ⇔ p ≤ 1 − confidence."""
    p_zero: float
    """Two-sided sign-flip p-value against 0 (no margin)."""
    raw: str
    fragile: bool
    """``raw`` is decided but leaving out one seed undoes it."""
    verdict: str
    scatter_limited: bool
    """Every difference has one sign and they spread by ≤ 5 % of |mean|: the interval states
    how robust the result is over the seeds' chosen scatter, not a sampling error."""


def _margin_p(flips: _Flips, margin: float, verdict: str) -> float:
    (up_g, up_l), (lo_g, lo_l) = flips.tails(margin), flips.tails(-margin)
    conf, ref, eq = 2 * up_g, 2 * lo_l, 2 * max(up_l, lo_g)
    p = {"confirmed": conf, "refuted": ref, "equivalent": eq}.get(verdict, min(conf, ref, eq))
    return min(1.0, p)


def paired_margin(
    d: np.ndarray,
    margin: float = 0.0,
    confidence: float = CONFIDENCE,
    rng: np.random.Generator | None = None,
) -> PairedMargin:
    """Judge a paired measure (claimed d > 0) with the sign-flip interval and a margin.

    Args:
        d: Per-seed differences in the measure's units (seconds, or ln of a ratio), shape
            (n_seeds,); NaN pairs are dropped.
        margin: The minimum important difference δ in the same units (ln(1.1) for 10 %).
        confidence: Two-sided level.
        rng: For n > EXACT_MAX only (Monte-Carlo sign vectors).
    """
    x = _finite(d)
    if x.size < 2:
        nan = (math.nan, math.nan)
        return PairedMargin(int(x.size), math.nan, margin, nan, math.nan, math.nan,
                            "not measured", False, "not measured", False)  # fmt: skip
    flips = _Flips(x, rng)
    lo, hi = flips.bounds((1 - confidence) / 2)
    raw = margin_verdict(lo, hi, margin)
    fragile = raw not in ("undecided", "not measured") and any(
        margin_verdict(*sign_flip_interval(np.delete(x, i), confidence, rng), margin) != raw
        for i in range(x.size)
    )
    mean = float(np.mean(x))
    one_sign = bool(np.all(x > 0) or np.all(x < 0))
    limited = one_sign and float(np.ptp(x)) <= 0.05 * abs(mean)
    return PairedMargin(
        n=int(x.size),
        mean=mean,
        margin=margin,
        interval=(lo, hi),
        p=_margin_p(flips, margin, raw),
        p_zero=_two_sided(flips.tails(0.0)),
        raw=raw,
        fragile=fragile,
        verdict=FRAGILE if fragile else raw,
        scatter_limited=limited,
    )


@dataclasses.dataclass(frozen=True)
class Contrast:
    """A paired contrast between two conditions over their shared seeds: c = d_b − d_a."""

    n: int
    mean: float
    bootstrap: tuple[float, float]
    """95 % percentile-bootstrap interval of the mean contrast (seeds resampled jointly)."""
    interval: tuple[float, float]
    """95 % sign-flip interval of the mean contrast."""
    p: float
    """Two-sided sign-flip p-value of "no change between the conditions"."""


def paired_contrast(
    d_a: np.ndarray, d_b: np.ndarray, rng: np.random.Generator | None = None
) -> Contrast:
    """Contrast of a paired measure between conditions a and b that share their seeds.

    Args:
        d_a, d_b: The measure's per-seed paired differences in each condition (e.g. paired
            log-ratios ln(TSMC/SPAC)), shape (n_seeds,), the same seed at the same index.
        rng: The bootstrap Generator (default seeded with BOOTSTRAP_SEED); it also draws the
            sign vectors for n > EXACT_MAX.

    Returns:
        The mean per-seed change c = d_b − d_a (for log-ratios: ln of the ratio of the two
        conditions' TSMC/SPAC ratios), its bootstrap and sign-flip intervals and p-value.
    """
    a, b = np.asarray(d_a, dtype=float), np.asarray(d_b, dtype=float)
    if a.shape != b.shape or a.ndim != 1:
        raise ValueError(f"d_a and d_b must be paired 1-D arrays, got {a.shape}, {b.shape}")
    c = (b - a)[np.isfinite(a) & np.isfinite(b)]
    if c.size < 2:
        nan = (math.nan, math.nan)
        return Contrast(int(c.size), math.nan, nan, nan, math.nan)
    rng = np.random.default_rng(BOOTSTRAP_SEED) if rng is None else rng
    boot = bootstrap_mean_interval(c, rng)
    return Contrast(int(c.size), float(np.mean(c)), boot, sign_flip_interval(c, rng=rng),
                    _two_sided(sign_flip_tails(c, 0.0, rng)))  # fmt: skip
