"""Exact intervals and tests for counts of seeds (omni_mj.paper.stats.exact) against hand values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from omni_mj.paper.stats import exact


@pytest.mark.parametrize(
    ("k", "n", "lo", "hi"),
    [
        (4, 16, 0.0727, 0.5238),  # the referee's 36 V cell: Wilson [0.102, 0.495] would refute
        (1, 10, 0.0025, 0.4450),  # Clopper & Pearson's tables (also Agresti & Coull 1998)
        (5, 10, 0.1871, 0.8129),
    ],
)
def test_clopper_pearson_matches_the_tables(k, n, lo, hi):
    assert exact.clopper_pearson(k, n) == pytest.approx((lo, hi), abs=5e-5)


def test_clopper_pearson_at_the_ends_is_a_power_of_alpha_over_two():
    """k = n: the lower bound solves p^n = α/2; k = 0: the upper bound solves (1 − p)^n = α/2."""
    assert exact.clopper_pearson(16, 16) == pytest.approx((0.025 ** (1 / 16), 1.0))
    assert exact.clopper_pearson(0, 16) == pytest.approx((0.0, 1 - 0.025 ** (1 / 16)))


def test_binomial_tails_by_hand_and_agree_with_the_interval():
    b = exact.binomial_test(13, 16, 0.5)
    # P(X ≥ 13) = (C(16,13) + C(16,14) + C(16,15) + C(16,16)) / 2^16 = (560+120+16+1)/65536
    assert b.p_greater == pytest.approx(697 / 65536)
    assert b.p_two_sided == pytest.approx(2 * 697 / 65536)
    for k in range(17):  # p ≤ 0.05 exactly when the exact interval excludes 0.5
        lo, hi = exact.clopper_pearson(k, 16)
        assert (exact.binomial_test(k, 16, 0.5).p_two_sided <= 0.05) == (lo > 0.5 or hi < 0.5)


def test_a_fraction_one_seed_decides_is_not_decided():
    thirteen = exact.exact_fraction(np.array([1.0] * 13 + [0.0] * 3), 0.5)
    assert thirteen.raw == "confirmed" and thirteen.fragile  # 12/16 would be undecided
    assert thirteen.verdict == exact.FRAGILE and thirteen.seeds_needed == 32
    fourteen = exact.exact_fraction(np.array([1.0] * 14 + [0.0] * 2), 0.5)
    assert fourteen.verdict == "confirmed" and not fourteen.fragile
    four = exact.exact_fraction(np.array([1.0] * 4 + [0.0] * 12 + [math.nan]), 0.5)
    assert (four.k, four.n, four.n_seeds, four.verdict) == (4, 16, 17, "undecided")


def test_a_claim_of_nearly_every_seed_needs_more_than_sixteen():
    """16/16 against 0.9: lower bound 0.794; 32/32: 0.891 (still below); 64/64: 0.944, and
    63/64 (one seed flipped) still above: 64 seeds decide it."""
    f = exact.exact_fraction(np.ones(16), 0.9)
    assert f.verdict == "undecided" and f.seeds_needed == 64
    assert exact.exact_fraction(np.zeros(16), 0.9).verdict == "refuted"
    assert exact.exact_fraction(np.full(16, math.nan), 0.9).verdict == "not measured"


def test_mcnemar_exact_by_hand():
    # a holds, b not: seeds 1, 2, 3 (b = 3); b holds, a not: seed 5 (c = 1)
    a = np.array([1, 1, 1, 1, 0, 0, 1, 0], dtype=float)
    b = np.array([1, 0, 0, 0, 0, 1, 1, 0], dtype=float)
    m = exact.mcnemar_exact(a, b)
    assert (m.b, m.c, m.k_a, m.k_b, m.n) == (3, 1, 5, 3, 8)
    assert m.p == pytest.approx(2 * (1 + 4) / 16)  # 2 P(X ≤ 1), X ~ Bin(4, ½)
    # 14/16 against 5/16 with every b-loss also an a-loss: b = 9, c = 0 → 2 / 2^9
    a = np.array([1.0] * 14 + [0.0] * 2)
    b = np.array([1.0] * 5 + [0.0] * 11)
    assert exact.mcnemar_exact(a, b).p == pytest.approx(2 / 512)
    assert exact.mcnemar_exact(a, a).p == 1.0
    with_nan = exact.mcnemar_exact(np.array([1.0, math.nan]), np.array([0.0, 1.0]))
    assert (with_nan.n, with_nan.b, with_nan.c) == (1, 1, 0)


def test_fisher_exact_matches_the_tea_tasting_lady():
    """Fisher's 2×2 table [[3, 1], [1, 3]]: two-sided p = 34/70 = 0.4857."""
    assert exact.fisher_exact(3, 4, 1, 4) == pytest.approx(34 / 70)
    assert exact.fisher_exact(14, 16, 5, 16) == pytest.approx(0.0032, abs=1e-4)


def test_counts_are_checked():
    with pytest.raises(ValueError, match="0 ≤ k ≤ n"):
        exact.clopper_pearson(5, 4)
    with pytest.raises(ValueError, match="p0"):
        exact.binomial_test(1, 4, 1.0)
