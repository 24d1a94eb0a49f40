"""Benjamini–Hochberg and Holm adjusted p-values against textbook and hand values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from omni_mj.paper.stats.multiplicity import bh_adjust, holm_adjust, rejected

# Benjamini & Hochberg (1995), J. R. Stat. Soc. B 57:289, section 4: 15 p-values; at q = 0.05
# the step-up procedure rejects the four smallest, Bonferroni (and Holm) the three smallest.
BH_1995 = [0.0001, 0.0004, 0.0019, 0.0095, 0.0201, 0.0278, 0.0298, 0.0344, 0.0459, 0.3240,
           0.4262, 0.5719, 0.6528, 0.7590, 1.0000]  # fmt: skip


def test_bh_and_holm_reject_as_the_1995_paper():
    assert rejected(bh_adjust(np.array(BH_1995))).sum() == 4
    assert rejected(holm_adjust(np.array(BH_1995))).sum() == 3
    # the fourth: 15 · 0.0095 / 4 = 0.035625 ≤ 0.05
    assert bh_adjust(np.array(BH_1995))[3] == pytest.approx(15 * 0.0095 / 4)


def test_adjusted_values_by_hand_in_the_given_order():
    p = np.array([0.01, 0.04, 0.03])
    # sorted 0.01, 0.03, 0.04 → 3·0.01/1, 3·0.03/2, 3·0.04/3 = 0.03, 0.045, 0.04 → step-up min
    assert bh_adjust(p) == pytest.approx([0.03, 0.04, 0.04])
    # 3·0.01, 2·0.03, 1·0.04 = 0.03, 0.06, 0.04 → running max
    assert holm_adjust(p) == pytest.approx([0.03, 0.06, 0.06])


def test_nan_is_no_test_and_does_not_count():
    p = np.array([0.01, math.nan, 0.04])
    adj = bh_adjust(p)
    assert math.isnan(adj[1]) and adj[[0, 2]] == pytest.approx([0.02, 0.04])
    assert rejected(adj).tolist() == [True, False, True]
    assert np.isnan(bh_adjust(np.array([math.nan]))).all()


def test_p_values_are_checked():
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        bh_adjust(np.array([0.5, 1.5]))
