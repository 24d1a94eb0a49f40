"""Multiplicity: adjusted p-values within a family of tests (Benjamini–Hochberg, Holm).

The claim map judges each claim measure in some sixty conditions, each at 95 %: among the
decided verdicts some are expected by chance alone. The map's **family** is one claim measure
(a row of the map) across the map's distinct experiments (conditions that are the same
experiment, e.g. an axis at the operating point's value, are one test): the false discovery
rate is controlled within each family by :func:`bh_adjust` (Benjamini & Hochberg 1995);
:func:`holm_adjust` (Holm 1979, family-wise error) is given for reference.

Both take the p-values of a family in any order, NaN for "no test" (left NaN, not counted in
the family's size), and return the adjusted p-values in the same order; a test is rejected at
level q when its adjusted p-value is ≤ q (:func:`rejected`).
"""

from __future__ import annotations

import numpy as np

__all__ = ["FDR", "bh_adjust", "holm_adjust", "rejected"]

FDR = 0.05
"""The false discovery rate controlled within each family."""


def _prepare(p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    p = np.asarray(p, dtype=float)
    if p.ndim != 1:
        raise ValueError(f"p must be 1-D, got shape {p.shape}")
    if np.any((p < 0) | (p > 1)):
        raise ValueError(f"p-values must lie in [0, 1], got {p[(p < 0) | (p > 1)]}")
    ok = np.flatnonzero(np.isfinite(p))
    order = ok[np.argsort(p[ok], kind="stable")]
    return p, ok, order


def bh_adjust(p: np.ndarray) -> np.ndarray:
    """Benjamini–Hochberg adjusted p-values (step-up).

    Args:
        p: The family's p-values, shape (m_all,); NaN entries are not tests.

    Returns:
        Shape (m_all,): for the i-th smallest of the m finite p-values,
        min over j ≥ i of m · p₍ⱼ₎ / j, capped at 1; NaN where p is NaN. Rejecting those
        ≤ q controls the false discovery rate at q (independent or positively dependent
        tests, Benjamini & Yekutieli 2001).
    """
    p, ok, order = _prepare(p)
    out = np.full(p.shape, np.nan)
    m = ok.size
    if m == 0:
        return out
    scaled = p[order] * m / np.arange(1, m + 1)
    out[order] = np.minimum(1.0, np.minimum.accumulate(scaled[::-1])[::-1])
    return out


def holm_adjust(p: np.ndarray) -> np.ndarray:
    """Holm adjusted p-values (step-down): for the i-th smallest of m, the max over j ≤ i of
    (m − j + 1) · p₍ⱼ₎, capped at 1; NaN where p is NaN. Controls the family-wise error."""
    p, ok, order = _prepare(p)
    out = np.full(p.shape, np.nan)
    m = ok.size
    if m == 0:
        return out
    scaled = p[order] * (m - np.arange(m))
    out[order] = np.minimum(1.0, np.maximum.accumulate(scaled))
    return out


def rejected(p_adjusted: np.ndarray, q: float = FDR) -> np.ndarray:
    """Which tests are rejected at level ``q``: adjusted p ≤ q (False where NaN)."""
    p = np.asarray(p_adjusted, dtype=float)
    with np.errstate(invalid="ignore"):
        return np.isfinite(p) & (p <= q)
