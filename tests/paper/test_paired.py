"""Sign-flip tests, margins, contrasts (omni_mj.paper.stats.paired) and censored settling
(omni_mj.paper.stats.settling) against hand values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from omni_mj.paper.stats import intervals as stats
from omni_mj.paper.stats import paired, settling
from omni_mj.paper.stats.exact import FRAGILE


def test_sign_flip_tails_by_hand():
    """[1, 2, 3, 4, 5]: only the identity reaches the sum 15 (p = 1/32); a sum ≥ 13 needs
    at most the 1 flipped (2 of 32)."""
    d = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
    assert paired.sign_flip_tails(d) == pytest.approx((1 / 32, 1.0))
    assert paired.sign_flip_tails(d - 2.0 / 5, shift=0.0)[0] == pytest.approx(1 / 32)
    # five seeds cannot reject at 2.5 % per side (1/32 > 0.025): the interval is unbounded
    assert paired.sign_flip_interval(d) == (-math.inf, math.inf)


def test_fifteen_zeros_and_one_seed_decide_nothing():
    d = np.zeros(16)
    d[3] = 2.0
    assert paired.sign_flip_tails(d)[0] == pytest.approx(0.5)  # half the flips keep +2
    j = paired.paired_margin(d)
    assert j.verdict == "undecided" and j.p_zero == 1.0


def test_the_interval_inverts_the_test():
    """At the bounds the one-sided p-values step across α/2 = 0.025, so the interval and
    the p-value decide alike."""
    d = np.random.default_rng(1).normal(1.0, 1.0, 16)
    lo, hi = paired.sign_flip_interval(d)
    assert paired.sign_flip_tails(d, lo)[0] > 0.025 >= paired.sign_flip_tails(d, lo - 1e-9)[0]
    assert paired.sign_flip_tails(d, hi)[1] > 0.025 >= paired.sign_flip_tails(d, hi + 1e-9)[1]
    t_lo, t_hi = stats.t_interval(d)  # normal data: close to the t interval
    assert lo == pytest.approx(t_lo, abs=0.1) and hi == pytest.approx(t_hi, abs=0.1)


def test_more_than_sixteen_seeds_use_the_injected_generator():
    d = np.random.default_rng(2).normal(0.5, 1.0, 64)
    a = paired.sign_flip_interval(d, rng=np.random.default_rng(7))
    b = paired.sign_flip_interval(d, rng=np.random.default_rng(7))
    assert a == b and a[0] < np.mean(d) < a[1]


@pytest.mark.parametrize(
    ("lo", "hi", "margin", "verdict"),
    [
        (0.2, 0.5, 0.1, "confirmed"),
        (0.05, 0.5, 0.1, "undecided"),  # better, but maybe by less than the margin
        (-0.5, -0.2, 0.1, "refuted"),
        (-0.05, 0.08, 0.1, "equivalent"),
        (-0.05, 0.08, 0.0, "undecided"),  # no margin: no equivalence
        (0.01, 0.08, 0.0, "confirmed"),
        (math.nan, math.nan, 0.1, "not measured"),
    ],
)
def test_margin_verdict_branches(lo, hi, margin, verdict):
    assert paired.margin_verdict(lo, hi, margin) == verdict


def test_paired_margin_confirms_only_past_the_margin_and_flags_one_seed():
    d = np.full(16, 0.2) + np.linspace(-0.004, 0.004, 16)
    j = paired.paired_margin(d, margin=math.log(1.1))  # ×1.22 against a 10 % margin
    assert j.verdict == "confirmed" and j.scatter_limited  # one sign, spread 0.008 ≤ 5 % of 0.2
    assert j.p == pytest.approx(2 / 65536)  # every seed beyond the margin: the smallest p
    assert paired.paired_margin(d, margin=0.2).verdict == "undecided"  # straddles +0.2
    assert paired.paired_margin(d, margin=0.3).verdict == "equivalent"  # within ±0.3
    small = np.array([0.3, 0.4, 0.5, 0.35, 0.45, 0.6] + [0.0] * 10)
    k = paired.paired_margin(small)  # 6 non-zero, all positive: 2/64 < 0.05, 5 would not be
    assert k.raw == "confirmed" and k.fragile and k.verdict == FRAGILE
    eq = paired.paired_margin(np.linspace(-0.02, 0.03, 16), margin=0.1)
    assert eq.verdict == "equivalent" and eq.p <= 0.05


def test_paired_contrast_is_the_per_seed_change():
    d_a = np.random.default_rng(4).normal(0.0, 1.0, 16)
    c = paired.paired_contrast(d_a, d_a + 1.0)
    assert c.mean == pytest.approx(1.0) and c.bootstrap == pytest.approx((1.0, 1.0))
    assert c.p == pytest.approx(2 / 65536)  # a constant change: every seed one sign
    d_b = d_a.copy()
    d_b[0] = math.nan
    assert paired.paired_contrast(d_a, d_b).n == 15


def test_settle_outcomes_censor_never():
    t_spac = np.array([1.0, math.nan, 2.0, math.nan, 3.0, 4.0])
    t_tsmc = np.array([2.0, 3.0, math.nan, math.nan, 3.2, 3.0])
    out, only_one = settling.settle_outcomes(t_spac, t_tsmc, tie=0.5)
    assert out[:3].tolist() == [1.0, -1.0, 1.0] and math.isnan(out[3])
    assert out[4:].tolist() == [0.0, -1.0]
    assert only_one.tolist() == [False, True, True, False, False, False]


def test_censored_verdicts():
    nan = math.nan
    assert settling.censored_verdict(np.full(16, nan)).verdict == settling.NEITHER
    fifteen = np.array([nan] * 15 + [1.0])  # one seed cannot decide: neither settles
    assert settling.censored_verdict(fifteen).verdict == settling.NEITHER
    s = settling.censored_verdict(np.array([1.0] * 12 + [nan] * 4))
    assert (s.verdict, s.first, s.neither) == ("confirmed", 12, 4)
    assert s.p == pytest.approx(2 * 0.5**12)
    six = settling.censored_verdict(np.array([1.0] * 6 + [0.0] * 10))  # 2/64; 5 vs 1: 14/64
    assert six.raw == "confirmed" and six.verdict == FRAGILE
    ties = settling.censored_verdict(np.array([1.0, -1.0] + [0.0] * 14))  # 14/16: p = 0.0042
    assert ties.verdict == "equivalent" and ties.p == pytest.approx(2 * 137 / 65536)
    thirteen = settling.censored_verdict(np.array([1.0, 1.0, -1.0] + [0.0] * 13))
    assert thirteen.raw == "equivalent" and thirteen.verdict == FRAGILE  # 12/16: p = 0.077
    assert settling.censored_verdict(np.array([-1.0] * 14 + [1.0] * 2)).verdict == "refuted"


def test_outcomes_from_stored_differences():
    d = np.array([0.0, 0.3, -2.0, 5.0, math.nan])
    out = settling.outcomes_from_differences(d, tie=0.5)
    assert math.isnan(out[0]) and out[1:4].tolist() == [0.0, -1.0, 1.0] and math.isnan(out[4])
