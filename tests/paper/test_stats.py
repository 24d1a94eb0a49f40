"""The claim map's statistics (omni_mj.paper.stats.intervals) against hand-computed and textbook
values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from omni_mj.paper.stats import intervals as stats


@pytest.mark.parametrize(
    ("k", "n", "lo", "hi"),
    [  # Newcombe (1998), Stat. Med. 17:857, Table II, method 3 (Wilson score), 4 decimals
        (81, 263, 0.2553, 0.3662),
        (15, 148, 0.0624, 0.1605),
        (0, 20, 0.0, 0.1611),
        (1, 29, 0.0061, 0.1718),
    ],
)
def test_wilson_interval_matches_newcombe(k, n, lo, hi):
    got = stats.wilson_interval(k, n)
    assert got == pytest.approx((lo, hi), abs=5e-5)  # the table's rounding


def test_wilson_all_successes_is_n_over_n_plus_z_squared():
    """For k = n the lower bound is n / (n + z²) (by hand from the score formula)."""
    z2 = 1.959964**2
    assert stats.wilson_interval(16, 16)[0] == pytest.approx(16 / (16 + z2), rel=1e-6)
    assert stats.wilson_interval(16, 16)[1] == 1.0


@pytest.mark.parametrize(("df", "t"), [(1, 12.706), (4, 2.776), (15, 2.131), (30, 2.042)])
def test_t_quantile_matches_the_table(df, t):
    assert stats.t_quantile(df) == pytest.approx(t, abs=5e-4)


def test_t_interval_by_hand():
    """[1..5]: mean 3, s = √2.5, t(0.975, 4) = 2.7764 → 3 ± 2.7764·√2.5/√5."""
    half = 2.776445 * math.sqrt(2.5) / math.sqrt(5)
    assert stats.t_interval(np.arange(1.0, 6.0)) == pytest.approx((3 - half, 3 + half), rel=1e-5)


def test_bootstrap_of_two_points_is_their_range():
    """Resampling {0, 1}: means 0, ½, 1 with probabilities ¼, ½, ¼, so the 2.5 % and 97.5 %
    percentiles are exactly 0 and 1."""
    assert stats.bootstrap_mean_interval(np.array([0.0, 1.0])) == (0.0, 1.0)


def test_bootstrap_of_a_constant_is_that_constant():
    assert stats.bootstrap_mean_interval(np.full(16, 0.3)) == pytest.approx((0.3, 0.3))


def test_bootstrap_approaches_the_normal_interval_and_is_deterministic():
    """For n = 400 normal values the percentile interval is mean ± 1.96·σ/√n up to the
    bootstrap's O(1/√n) skew and its Monte-Carlo error (both well below 10 % of the width)."""
    d = np.random.default_rng(3).normal(1.0, 2.0, 400)
    lo, hi = stats.bootstrap_mean_interval(d)
    half = 1.96 * d.std(ddof=1) / math.sqrt(d.size)
    assert (hi - lo) / 2 == pytest.approx(half, rel=0.1)
    assert (lo + hi) / 2 == pytest.approx(d.mean(), abs=0.1 * half)
    assert stats.bootstrap_mean_interval(d) == (lo, hi)  # same default Generator seed
    other = stats.bootstrap_mean_interval(d, np.random.default_rng(1))
    assert other != (lo, hi)  # the injected Generator is the one used


@pytest.mark.parametrize(
    ("lo", "hi", "claimed", "verdict"),
    [
        (0.1, 0.5, 1, "confirmed"),
        (-0.5, -0.1, 1, "refuted"),
        (-0.1, 0.5, 1, "undecided"),
        (0.0, 0.5, 1, "undecided"),  # touching zero is not "on the side"
        (-0.5, -0.1, -1, "confirmed"),
        (0.1, 0.5, -1, "refuted"),
        (math.nan, math.nan, 1, "not measured"),
    ],
)
def test_side_verdict_branches(lo, hi, claimed, verdict):
    assert stats.side_verdict(lo, hi, claimed) == verdict


def test_paired_comparison_pairs_by_seed_and_drops_nan_pairs():
    """A seed-to-seed spread far larger than the difference cancels in the pairs."""
    base = np.random.default_rng(0).normal(0, 10, 16)
    a, b = base + 1.0 + 0.01 * np.arange(16), base.copy()
    b[3] = math.nan
    p = stats.paired_comparison(a, b, claimed=1)
    assert (p.n, p.n_seeds) == (15, 16)
    assert p.verdict == "confirmed"
    assert p.bootstrap[0] > 1.0 and p.bootstrap[1] < 1.16
    assert p.t[0] > 1.0 and p.t[1] < 1.16
    assert stats.paired_comparison(b, a, claimed=1).verdict == "refuted"


def test_fraction_verdict_branches():
    assert stats.fraction_of_seeds(np.ones(16)).verdict == "confirmed"
    assert stats.fraction_of_seeds(np.zeros(16)).verdict == "refuted"
    half = stats.fraction_of_seeds(np.r_[np.ones(8), np.zeros(8)])
    assert half.verdict == "undecided" and (half.k, half.n) == (8, 16)
    nan = stats.fraction_of_seeds(np.full(4, math.nan))
    assert nan.verdict == "not measured" and nan.n == 0
    # 12/16: Wilson lower 0.505 > 0.5 (by the formula); 11/16: 0.444
    assert stats.fraction_of_seeds(np.r_[np.ones(12), np.zeros(4)]).verdict == "confirmed"
    assert stats.fraction_of_seeds(np.r_[np.ones(11), np.zeros(5)]).verdict == "undecided"
