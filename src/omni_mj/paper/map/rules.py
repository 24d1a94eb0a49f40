"""The claim map's exact rules: margins, exact tests, censoring, multiplicity and contrasts.

The map's verdicts (:mod:`omni_mj.paper.map.judge`) are these rules over its per-seed values:

- a **paired** measure with the sign-flip test and its interval against the measure's margin
  (:func:`omni_mj.paper.stats.paired.paired_margin`: confirmed / refuted / equivalent / undecided);
- a **settling time** (``never_as_end``) censored: who settles first, or neither
  (:mod:`omni_mj.paper.stats.settling`), the margin its tie;
- a **fraction** with the Clopper–Pearson interval against the measure's threshold
  (:func:`omni_mj.paper.stats.exact.exact_fraction`);
- no verdict decided by one seed (``undecided (one seed)``);
- **multiplicity** (:func:`adjust_families`): the family is one claim measure (a row of the map)
  across the map's distinct experiments; Benjamini–Hochberg at 5 % within it; a decided verdict
  whose adjusted p-value exceeds 5 % is ``undecided (FDR)``;
- **contrasts** (:func:`contrast`, :func:`contrasts`): a verdict that changes between two
  conditions is tested on the per-seed change, paired over the shared seeds (McNemar's exact
  test for events, the sign-flip test of the change of the censored outcome for settling and
  of the change in d otherwise), Benjamini–Hochberg within the row's contrasts.

Everything here works on per-seed values (``map.json``'s ``values``), never on runs.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from omni_mj.paper.map.margins import d_margin
from omni_mj.paper.map.spec import Measure
from omni_mj.paper.stats import exact, paired, settling
from omni_mj.paper.stats.multiplicity import FDR, bh_adjust

__all__ = [
    "DECIDED",
    "FDR_UNDECIDED",
    "VERDICTS",
    "adjust_families",
    "contrast",
    "contrasts",
    "judge_values",
    "values_array",
]

DECIDED = ("confirmed", "refuted", "equivalent")
"""The verdicts a test decides (and multiplicity can undo)."""
FDR_UNDECIDED = "undecided (FDR)"
"""A decided verdict whose Benjamini–Hochberg adjusted p-value exceeds the FDR."""
VERDICTS = (*DECIDED, "undecided", exact.FRAGILE, FDR_UNDECIDED, settling.NEITHER, "not measured")
"""Every verdict a judged cell can have (besides "not available": a condition not run)."""


def values_array(values: Sequence[float | None]) -> np.ndarray:
    """``map.json``'s per-seed values (None: undefined) as floats (NaN)."""
    return np.array([math.nan if v is None else float(v) for v in values], dtype=float)


def _interval(x: tuple[float, float]) -> list[float]:
    return [float(v) for v in x]


def judge_values(
    measure: Measure,
    values: np.ndarray,
    *,
    t_lower: np.ndarray | None = None,
    t_than: np.ndarray | None = None,
) -> dict[str, Any]:
    """One cell under the exact rules, from its per-seed values.

    Args:
        measure: The claim measure (its ``margin`` or ``threshold``).
        values: Per seed, shape (n_seeds,): the paired difference d (``map_judge``), or the
            event (1, 0, NaN).
        t_lower, t_than: For a settling-time measure, each controller's settling time per seed
            (NaN: never within the run); without them the outcomes are reconstructed from d
            (:func:`omni_mj.paper.stats.settling.outcomes_from_differences`).

    Returns:
        ``verdict`` (after the one-seed rule), ``raw`` (the test's), ``p`` (the decided
        verdict's p-value, NaN if there is no test), ``test``, ``fragile`` and the
        measure-specific numbers (``interval``, ``k``/``n``, outcome counts, ...).
    """
    if measure.kind == "fraction":
        f = exact.exact_fraction(values, measure.threshold)
        return {
            "verdict": f.verdict,
            "raw": f.raw,
            "p": f.p,
            "test": "exact binomial",
            "fragile": f.fragile,
            "k": f.k,
            "n": f.n,
            "threshold": f.threshold,
            "interval": _interval(f.interval),
            "seeds_needed": f.seeds_needed,
        }
    if measure.never_as_end:
        if t_lower is not None and t_than is not None:
            outcome, only_one = settling.settle_outcomes(t_lower, t_than, tie=measure.margin)
            n_only = int(np.sum(only_one))
        else:
            outcome, n_only = settling.outcomes_from_differences(values, measure.margin), None
        s = settling.censored_verdict(outcome)
        return {
            "verdict": s.verdict,
            "raw": s.raw,
            "p": s.p,
            "test": "sign test (censored)",
            "fragile": s.fragile,
            "first": s.first,
            "other_first": s.other_first,
            "ties": s.ties,
            "neither": s.neither,
            "only_one": n_only,
            "margin": measure.margin,
        }
    j = paired.paired_margin(values, d_margin(measure.margin, measure.compare))
    return {
        "verdict": j.verdict,
        "raw": j.raw,
        "p": j.p,
        "test": "sign-flip",
        "fragile": j.fragile,
        "interval": _interval(j.interval),
        "mean": j.mean,
        "p_zero": j.p_zero,
        "margin_d": j.margin,
        "n": j.n,
        "scatter_limited": j.scatter_limited,
    }


def _distinct(keys: Mapping[str, Any], ids: Iterable[str]) -> dict[Any, list[str]]:
    """Condition ids grouped by their experiment's key (the same experiment: one test)."""
    groups: dict[Any, list[str]] = {}
    for cid in ids:
        groups.setdefault(keys[cid], []).append(cid)
    return groups


def adjust_families(
    cells: Mapping[str, dict[str, Any]], keys: Mapping[str, Any], q: float = FDR
) -> dict[str, dict[str, Any]]:
    """Benjamini–Hochberg within one family: one claim measure across the map's conditions.

    Args:
        cells: Condition id → the cell of :func:`judge_values` (every condition of the row that
            was judged).
        keys: Condition id → the identity of its experiment (e.g. the tuple of its cells' ids
            over the seeds): conditions with the same key are one test, counted once.
        q: The false discovery rate.

    Returns:
        Condition id → ``{"p_adjusted", "m", "adjusted"}``: the BH-adjusted p-value (NaN: no
        test), the family's size (distinct tests with a p-value), and the verdict after the
        adjustment (a decided verdict with p_adjusted > q becomes :data:`FDR_UNDECIDED`).
    """
    groups = _distinct(keys, cells)
    reps = list(groups)
    p = np.array([cells[groups[k][0]].get("p", math.nan) for k in reps], dtype=float)
    adj = bh_adjust(p)
    m = int(np.sum(np.isfinite(p)))
    out = {}
    for key, a in zip(reps, adj, strict=True):
        for cid in groups[key]:
            v = cells[cid]["verdict"]
            after = FDR_UNDECIDED if v in DECIDED and not (math.isfinite(a) and a <= q) else v
            out[cid] = {"p_adjusted": float(a), "m": m, "adjusted": after}
    return out


def _order(measure: Measure, values: np.ndarray) -> np.ndarray:
    """A settling measure's per-seed censored outcome on one scale: +1 the claimed controller
    first, 0 a tie or neither settles, −1 the other first."""
    outcome = settling.outcomes_from_differences(values, measure.margin)
    return np.where(np.isfinite(outcome), outcome, 0.0)


def contrast(measure: Measure, base: np.ndarray, other: np.ndarray) -> dict[str, Any]:
    """The change of a measure between two conditions over their shared seeds.

    Args:
        measure: The claim measure.
        base, other: Its per-seed values in the two conditions (the same seed at one index).

    Returns:
        ``test``, ``p`` (two-sided) and: for events (McNemar exact) ``k_base``/``k_other``,
        ``b`` (seeds with the event only in ``base``), ``c`` (only in ``other``) and Fisher's
        p-value for reference (``p_fisher``: as if the seeds were independent); for a settling
        measure the sign-flip test of the per-seed change of its censored outcome
        (:func:`_order`), with the seeds that moved towards the claim (``up``) and away
        (``down``); for a paired measure the sign-flip test of the per-seed change of d, its
        mean and intervals.
    """
    if measure.kind == "fraction":
        mc = exact.mcnemar_exact(base, other)
        fisher = exact.fisher_exact(mc.k_a, mc.n, mc.k_b, mc.n) if mc.n else math.nan
        return {
            "test": "McNemar exact",
            "p": mc.p,
            "p_fisher": fisher,
            "n": mc.n,
            "k_base": mc.k_a,
            "k_other": mc.k_b,
            "b": mc.b,
            "c": mc.c,
        }
    if measure.never_as_end:
        change = _order(measure, other) - _order(measure, base)
        p = min(1.0, 2 * min(paired.sign_flip_tails(change)))
        return {
            "test": "sign-flip (change of the censored outcome)",
            "p": p,
            "n": int(change.size),
            "up": int(np.sum(change > 0)),
            "down": int(np.sum(change < 0)),
        }
    c = paired.paired_contrast(base, other)
    return {
        "test": "sign-flip (paired change of d)",
        "p": c.p,
        "n": c.n,
        "mean": c.mean,
        "interval": _interval(c.interval),
        "bootstrap": _interval(c.bootstrap),
    }


def contrasts(
    measure: Measure,
    values: Mapping[str, np.ndarray],
    pairs: Sequence[tuple[str, str]],
    keys: Mapping[str, Any],
    q: float = FDR,
) -> list[dict[str, Any]]:
    """Contrasts of one measure over pairs of conditions, BH-adjusted within the row.

    Args:
        measure: The claim measure.
        values: Condition id → per-seed values.
        pairs: (base, other) condition ids (e.g. the operating point against every condition,
            or each rung of the ladder against the rung below).
        keys: Condition id → its experiment's identity: a pair of one experiment is no contrast
            and left out; pairs of the same two experiments are one test.
        q: The false discovery rate.

    Returns:
        Per pair with two different experiments: ``base``, ``other``, the :func:`contrast`
        numbers, ``p_adjusted`` (BH over the distinct pairs) and ``significant``.
    """
    done: dict[tuple[Any, Any], dict[str, Any]] = {}
    rows = []
    for base, other in pairs:
        key = (keys[base], keys[other])
        if key[0] == key[1]:
            continue
        if key not in done:
            n = min(values[base].size, values[other].size)  # the seeds both ran
            done[key] = contrast(measure, values[base][:n], values[other][:n])
        rows.append({"base": base, "other": other, **done[key], "_key": key})
    reps = list(done)
    adj = dict(
        zip(reps, bh_adjust(np.array([done[k]["p"] for k in reps], dtype=float)), strict=True)
    )
    for r in rows:
        a = float(adj[r.pop("_key")])
        r["p_adjusted"], r["significant"] = a, bool(math.isfinite(a) and a <= q)
    return rows
