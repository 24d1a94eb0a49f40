"""Re-judge a committed claim map (``map.json``) with the exact rules, from its per-seed values.

``python -m omni_mj.paper.map_rejudge [map.json]`` prints what changes: the verdicts under exact
intervals (Clopper–Pearson against the present threshold, then against each claim's stated
threshold), under Benjamini–Hochberg (and Holm, for reference) applied to the present verdicts,
under the margins, and under all the rules at once (:mod:`omni_mj.paper.map_rules`); §IV.B's
contrast k = 1.5 against k = 1; and which of the map's flips are significant contrasts after the
correction. It runs no simulation: a cell's identity (which conditions are one experiment) comes
from the map's documents (:func:`omni_mj.sweep.plan.experiment_key`), its numbers from the file.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats as sps

from omni_mj.experiment import storage
from omni_mj.paper import exact, map_rules, paired
from omni_mj.paper.map_exact import experiment_keys, judge_exact, measure_of
from omni_mj.paper.map_spec import MapSpec, load_map, map_cells
from omni_mj.paper.multiplicity import bh_adjust, holm_adjust, rejected
from omni_mj.paper.reproduce import report_dir
from omni_mj.paper.stats import FRACTION_THRESHOLD

__all__ = ["main", "present_p", "rejudge"]

OLD_DECIDED = ("confirmed", "refuted")


def present_p(row: dict[str, Any], cell: dict[str, Any]) -> float:
    """The p-value of the map's present rule for one cell: the bootstrap p of its percentile
    interval (paired), the score test that its Wilson interval inverts (fraction)."""
    if "values" not in cell:
        return math.nan
    if row["kind"] == "fraction":
        k, n = cell["k"], cell["n"]
        if n == 0:
            return math.nan
        z = (k / n - FRACTION_THRESHOLD) / math.sqrt(FRACTION_THRESHOLD**2 / n)
        return float(2 * sps.norm.sf(abs(z)))
    return paired.bootstrap_pvalue(map_rules.values_array(cell["values"]))


@dataclasses.dataclass(frozen=True)
class _Map:
    """A committed map with its cells judged by the exact rules (before multiplicity)."""

    spec: MapSpec
    rows: list[dict[str, Any]]
    ids: list[str]
    keys: dict[tuple[str, str], tuple[str, ...]]
    new: dict[tuple[int, str], dict[str, Any]]
    """(row index, condition id) → :func:`omni_mj.paper.map_rules.judge_values`' cell."""

    @property
    def old(self) -> dict[tuple[int, str], str]:
        return {(i, cid): self.rows[i]["cells"][cid]["verdict"] for i, cid in self.new}

    def where(self, keep: Any) -> list[tuple[int, str]]:
        return [
            (i, cid)
            for i, cid in self.new
            if keep(self.rows[i], measure_of(self.spec, self.rows[i]))
        ]


def _changes(pairs: Any) -> str:
    ch = Counter((a, b) for a, b in pairs if a != b)
    return f"{sum(ch.values())} change: {dict(ch)}"


def _fractions(m: _Map) -> list[str]:
    """Exact intervals for the fractions, at the present threshold and at the claims'."""
    frac, old = m.where(lambda row, _: row["kind"] == "fraction"), m.old
    half = {c: exact.exact_fraction(_values(m.rows, c), FRACTION_THRESHOLD) for c in frac}
    return [
        f"Exact (Clopper-Pearson) instead of Wilson, threshold 0.5, of {len(frac)} fraction "
        f"verdicts: {_changes((old[c], half[c].raw) for c in frac)}; one-seed rule on top: "
        f"{sum(half[c].fragile for c in frac)} more are 'undecided (one seed)'.",
        "... and at each claim's stated threshold (0.5 / 0.9) with the one-seed rule: "
        + _changes((old[c], m.new[c]["verdict"]) for c in frac)
        + ".",
    ]


def _multiplicity(m: _Map) -> list[str]:
    """BH and Holm on the present verdicts with their own p-values, per row and map-wide."""
    out = []
    for name, adjust in (("Benjamini-Hochberg", bh_adjust), ("Holm", holm_adjust)):
        families: dict[Any, dict[Any, tuple[float, bool]]] = {}
        for row in m.rows:
            for cid in m.ids:
                c = row["cells"].get(cid, {})
                if "values" in c:
                    fam = families.setdefault((row["claim_id"], row["measure"]), {})
                    key = m.keys[(cid, row["scenario"])]
                    fam.setdefault(key, (present_p(row, c), c["verdict"] in OLD_DECIDED))
        for scope, groups in (
            ("per row", list(families.values())),
            (
                "the whole map as one family",
                [{(f, k): v for f, fam in families.items() for k, v in fam.items()}],
            ),
        ):
            dec = undone = n = 0
            for fam in groups:
                p = np.array([v[0] for v in fam.values()])
                decided = np.array([v[1] for v in fam.values()])
                ok = rejected(adjust(p))
                dec, undone, n = dec + decided.sum(), undone + (decided & ~ok).sum(), n + p.size
            out.append(
                f"{name} at 5 % on the present verdicts (bootstrap / score-test p), "
                f"{scope} ({n} distinct tests): {undone} of {dec} decided fall."
            )
    return out


def _paired(m: _Map) -> list[str]:
    """The sign-flip test against the bootstrap, the margins on top, and censored settling."""
    old = m.old
    pm = m.where(lambda row, ms: row["kind"] == "paired" and not ms.never_as_end)
    zero = {c: paired.paired_margin(_values(m.rows, c)) for c in pm}
    fast = m.where(lambda _, ms: ms.never_as_end)
    return [
        f"Paired (non-censored) cells, of {len(pm)}: the sign-flip test without a margin "
        f"against the present bootstrap: {_changes((old[c], zero[c].verdict) for c in pm)}.",
        f"... the margins (10 %) on top: "
        f"{_changes((zero[c].verdict, m.new[c]['verdict']) for c in pm)}; "
        f"{sum(zero[c].scatter_limited for c in pm)} intervals are scatter-limited (one sign, "
        "spread <= 5 % of the mean).",
        f"'faster' censored (who settles first; tie 0.5 s), of {len(fast)}: "
        f"{_changes((old[c], m.new[c]['verdict']) for c in fast)}.",
    ]


def _all_rules(m: _Map, ex: dict[str, Any]) -> list[str]:
    """Every exact rule, then BH within each row's family (as the map will write it)."""
    final = {(i, c): v["adjusted"] for i, r in enumerate(ex["rows"]) for c, v in r["cells"].items()}
    old = m.old
    undone = sum(v == map_rules.FDR_UNDECIDED for v in final.values())
    total_m = sum(next(iter(r["cells"].values()))["m"] for r in ex["rows"] if r["cells"])
    ch = Counter((old[c], final[c]) for c in final if old[c] != final[c])
    out = [
        f"All exact rules + BH per row ({total_m} distinct tests with a p-value): "
        f"{sum(ch.values())} of {len(final)} verdicts change ({undone} by BH alone):"
    ]
    out += [f"    {a} -> {b}: {n}" for (a, b), n in sorted(ch.items(), key=lambda kv: -kv[1])]
    for i, row in enumerate(m.rows):
        moved = Counter((old[c], final[c]) for c in final if c[0] == i and old[c] != final[c])
        if moved:
            out.append(
                f"    by row, {_label(row)}: "
                + ", ".join(f"{a} -> {b}: {n}" for (a, b), n in moved.items())
            )
    return out


def _iv_b(m: _Map) -> list[str]:
    """§IV.B: TSMC loses the path at k = 1.5 against k = 1 (and μ = 0.3 against μ = 1)."""
    loses = next(r for r in m.rows if r["claim_id"] == "uncertain" and r["short"] == "TSMC loses")
    out = []
    for a, b in (
        ("plant mass scale k (F → kF) = 1", "plant mass scale k (F → kF) = 1.5"),
        ("floor friction μ = 1", "floor friction μ = 0.3"),
    ):
        va, vb = (map_rules.values_array(loses["cells"][c]["values"]) for c in (a, b))
        c = map_rules.contrast(measure_of(m.spec, loses), va, vb)
        out.append(
            f"§IV.B 'TSMC loses', {_short(b)} against {_short(a)}: {c['k_other']}/{c['n']} "
            f"against {c['k_base']}/{c['n']} seeds; {c['c']} seeds lose it only at "
            f"{_short(b)}, {c['b']} only at {_short(a)}: McNemar exact p = {c['p']:.4g} "
            f"(Fisher, as if independent: p = {c['p_fisher']:.4g})."
        )
    return out


def _flips(m: _Map, ex: dict[str, Any]) -> list[str]:
    """The map's flips as contrasts (BH within each row's flips)."""
    by_row: dict[tuple[str, int], list[dict[str, Any]]] = {}
    for c in ex["contrasts"]:
        by_row.setdefault((c["claim_id"], c["measure"]), []).append(c)
    n_sig = sum(c["significant"] for c in ex["contrasts"])
    out = [
        f"The map's flips (a present verdict that differs from the operating point's, or a "
        f"rung's from the rung below): {n_sig} of {len(ex['contrasts'])} are significant "
        "contrasts after BH within the row (McNemar exact for events, sign-flip on the "
        "per-seed change of the censored outcome or of d otherwise):"
    ]
    for row in m.rows:
        got = by_row.get((row["claim_id"], row["measure"]), [])
        verdict = {cid: c["verdict"] for cid, c in row["cells"].items()}
        fails = "; ".join(
            f"{_short(g['base'])} -> {_short(g['other'])} ({verdict[g['base']]} -> "
            f"{verdict[g['other']]}, p = {g['p']:.2g}, p_BH = {g['p_adjusted']:.2g})"
            for g in got
            if not g["significant"]
        )
        if got:
            out.append(
                f"    {_label(row)}: {sum(g['significant'] for g in got)}/{len(got)}"
                + (f"; not significant: {fails}" if fails else "")
            )
    return out


def rejudge(result: dict[str, Any], spec: MapSpec) -> list[str]:
    """The lines of the report (see the module's docstring)."""
    rows, ids = result["rows"], [c["id"] for c in result["conditions"]]
    new = {
        (i, cid): map_rules.judge_values(measure_of(spec, row), map_rules.values_array(c["values"]))
        for i, row in enumerate(rows)
        for cid, c in row["cells"].items()
        if "values" in c
    }
    m = _Map(spec, rows, ids, experiment_keys(map_cells(spec)), new)
    n_dec = sum(v in OLD_DECIDED for v in m.old.values())
    ex = judge_exact(spec, rows, m.keys, result["conditions"])
    return [
        f"{len(new)} verdicts ({n_dec} decided) in {len(rows)} rows x {len(ids)} conditions, "
        "as committed.",
        *_fractions(m),
        *_multiplicity(m),
        *_paired(m),
        *_all_rules(m, ex),
        *_iv_b(m),
        *_flips(m, ex),
    ]


SHORT = (
    ("plant mass scale k (F → kF)", "k"),
    ("floor friction μ", "μ"),
    ("control period [ms]", "T_s[ms]"),
    ("supply [V]", "V_s"),
    ("measurement noise [× sensor]", "noise"),
    ("motor inductance [mH]", "L[mH]"),
    ("delay [control periods]", "delay"),
)


def _label(row: dict[str, Any]) -> str:
    return f"{row['claim_id']} ({row['scenario']}" + (f", {row['short']})" if row["short"] else ")")


def _values(rows: list[dict[str, Any]], cell: tuple[int, str]) -> np.ndarray:
    return map_rules.values_array(rows[cell[0]]["cells"][cell[1]]["values"])


def _short(cid: str) -> str:
    """A condition's short name: ``"k = 1.5"``, ``"rung 2"``."""
    for long, short in SHORT:
        cid = cid.replace(long, short)
    return cid.split(":")[0].replace("ladder", "rung") if cid.startswith("ladder") else cid


def main(argv: list[str] | None = None) -> int:
    """Print the re-judge of ``argv[0]`` (default: the committed ``map.json``)."""
    args = sys.argv[1:] if argv is None else argv
    path = Path(args[0]) if args else report_dir() / "map.json"
    result = storage.read_json(path)["full"]
    if result is None:
        print(f"{path} holds no full map")
        return 1
    print("\n".join(rejudge(result, load_map())))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
