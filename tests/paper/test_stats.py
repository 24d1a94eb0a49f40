"""The intervals of paired seeds (omni_mj.paper.stats.intervals) against hand-computed and
textbook values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from omni_mj.paper.stats import intervals as stats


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
