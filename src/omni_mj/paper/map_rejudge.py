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


def _family_count(rows, ids, keys, verdict_of, p_of, adjust) -> tuple[int, int]:
    """Over every row's family: (decided distinct tests, those the adjustment undoes)."""
    decided = undone = 0
    for row in rows:
        groups: dict[Any, str] = {}
        for cid in ids:
            if cid in row["cells"] and "values" in row["cells"][cid]:
                groups.setdefault(keys[(cid, row["scenario"])], cid)
        reps = list(groups.values())
        p = np.array([p_of(row, cid) for cid in reps], dtype=float)
        ok = rejected(adjust(p))
        for cid, keep in zip(reps, ok, strict=True):
            if verdict_of(row, cid) in (*OLD_DECIDED, "equivalent"):
                decided += 1
                undone += not keep
    return decided, undone


def rejudge(result: dict[str, Any], spec: MapSpec) -> list[str]:
    """The lines of the report (see the module's docstring)."""
    rows, ids = result["rows"], [c["id"] for c in result["conditions"]]
    keys = experiment_keys(map_cells(spec))
    out: list[str] = []
    new: dict[int, dict[str, dict[str, Any]]] = {}
    for i, row in enumerate(rows):
        m = measure_of(spec, row)
        new[i] = {
            cid: map_rules.judge_values(m, map_rules.values_array(c["values"]))
            for cid, c in row["cells"].items()
            if "values" in c
        }
    cells = [(i, cid) for i in new for cid in new[i]]
    old = {(i, cid): rows[i]["cells"][cid]["verdict"] for i, cid in cells}
    n_dec = sum(v in OLD_DECIDED for v in old.values())
    out.append(
        f"{len(cells)} verdicts ({n_dec} decided) in {len(rows)} rows x {len(ids)} "
        "conditions, as committed."
    )

    # 1. exact intervals for the fractions, at the present threshold and at the claims'
    frac = [(i, cid) for i, cid in cells if rows[i]["kind"] == "fraction"]
    at_half = {c: exact.exact_fraction(_values(rows, c), FRACTION_THRESHOLD) for c in frac}
    ch = Counter((old[c], at_half[c].raw) for c in frac if old[c] != at_half[c].raw)
    n_fragile = sum(at_half[c].fragile for c in frac)
    out.append(
        f"Exact (Clopper-Pearson) instead of Wilson, threshold 0.5: {sum(ch.values())} of "
        f"{len(frac)} fraction verdicts change: {dict(ch)}; one-seed rule on top: "
        f"{n_fragile} more are 'undecided (one seed)'."
    )
    ch = Counter(
        (old[c], new[c[0]][c[1]]["verdict"]) for c in frac if old[c] != new[c[0]][c[1]]["verdict"]
    )
    out.append(
        f"... and at each claim's stated threshold (0.5 / 0.9) with the one-seed rule: "
        f"{sum(ch.values())} change: {dict(ch)}."
    )

    # 2. multiplicity on the present verdicts with their own p-values
    def old_p(row, cid):
        return present_p(row, row["cells"][cid])

    def old_v(row, cid):
        return row["cells"][cid]["verdict"]

    for name, adjust in (("Benjamini-Hochberg", bh_adjust), ("Holm", holm_adjust)):
        dec, undone = _family_count(rows, ids, keys, old_v, old_p, adjust)
        out.append(
            f"{name} at 5 % on the present verdicts (bootstrap / score-test p), family = "
            f"one row across its distinct experiments: {undone} of {dec} decided distinct "
            "tests fall."
        )

    every = {(r["claim_id"], r["measure"], cid): r for r in rows for cid in ids}
    for name, adjust in (("Benjamini-Hochberg", bh_adjust), ("Holm", holm_adjust)):
        seen: dict[Any, tuple[float, bool]] = {}
        for (_, _, cid), r in every.items():
            c = r["cells"][cid]
            if "values" in c:
                key = (r["claim_id"], r["measure"], keys[(cid, r["scenario"])])
                seen.setdefault(key, (present_p(r, c), c["verdict"] in OLD_DECIDED))
        p = np.array([v[0] for v in seen.values()])
        dec = np.array([v[1] for v in seen.values()])
        ok = rejected(adjust(p))
        out.append(
            f"... {name} with the whole map as one family ({len(seen)} distinct tests): "
            f"{int(np.sum(dec & ~ok))} of {int(dec.sum())} decided fall."
        )

    # 3. margins alone (paired, not censored): sign-flip at margin 0 against at the margin
    pm = [
        (i, cid)
        for i, cid in cells
        if rows[i]["kind"] == "paired" and not measure_of(spec, rows[i]).never_as_end
    ]
    zero = {
        c: paired.paired_margin(map_rules.values_array(rows[c[0]]["cells"][c[1]]["values"]))
        for c in pm
    }
    ch = Counter(
        (zero[c].verdict, new[c[0]][c[1]]["verdict"])
        for c in pm
        if zero[c].verdict != new[c[0]][c[1]]["verdict"]
    )
    sf = Counter((old[c], zero[c].verdict) for c in pm if old[c] != zero[c].verdict)
    out.append(
        f"Paired (non-censored) cells: sign-flip test without a margin against the present "
        f"bootstrap: {sum(sf.values())} of {len(pm)} change: {dict(sf)}."
    )
    out.append(
        f"... the margins (10 %) on top: {sum(ch.values())} change: {dict(ch)}; "
        f"{sum(zero[c].scatter_limited for c in pm)} intervals are scatter-limited "
        "(one sign, spread <= 5 % of the mean)."
    )
    fast = [(i, cid) for i, cid in cells if measure_of(spec, rows[i]).never_as_end]
    ch = Counter(
        (old[c], new[c[0]][c[1]]["verdict"]) for c in fast if old[c] != new[c[0]][c[1]]["verdict"]
    )
    out.append(
        f"'faster' censored (who settles first; tie 0.5 s): {sum(ch.values())} of "
        f"{len(fast)} change: {dict(ch)}."
    )

    # 4. all rules, then BH within each row's family (map_exact, as the map will write it)
    ex = judge_exact(spec, rows, keys, result["conditions"])
    final = {
        (i, cid): c["adjusted"] for i, r in enumerate(ex["rows"]) for cid, c in r["cells"].items()
    }
    undone = sum(v == map_rules.FDR_UNDECIDED for v in final.values())
    total_m = sum(next(iter(r["cells"].values()))["m"] for r in ex["rows"] if r["cells"])
    ch = Counter((old[c], final[c]) for c in cells if old[c] != final[c])
    out.append(
        f"All exact rules + BH per row ({total_m} distinct tests with a p-value): "
        f"{sum(ch.values())} of {len(cells)} verdicts change ({undone} by BH alone):"
    )
    out += [f"    {a} -> {b}: {n}" for (a, b), n in sorted(ch.items(), key=lambda kv: -kv[1])]
    for i, row in enumerate(rows):
        moved = Counter(
            (old[(i, c)], final[(i, c)]) for c in new[i] if old[(i, c)] != final[(i, c)]
        )
        if moved:
            out.append(
                f"    by row, {_label(row)}: "
                + ", ".join(f"{a} -> {b}: {n}" for (a, b), n in moved.items())
            )

    # 5. §IV.B: TSMC loses the path at k = 1.5 against k = 1 (and mu = 0.3 against 1)
    loses = next(r for r in rows if r["claim_id"] == "uncertain" and r["short"] == "TSMC loses")
    m_loses = measure_of(spec, loses)
    for a, b in (
        ("plant mass scale k (F → kF) = 1", "plant mass scale k (F → kF) = 1.5"),
        ("floor friction μ = 1", "floor friction μ = 0.3"),
    ):
        va, vb = (map_rules.values_array(loses["cells"][c]["values"]) for c in (a, b))
        c = map_rules.contrast(m_loses, va, vb)
        out.append(
            f"§IV.B 'TSMC loses', {_short(b)} against {_short(a)}: {c['k_other']}/{c['n']} "
            f"against {c['k_base']}/{c['n']} seeds; {c['c']} seeds lose it only at "
            f"{_short(b)}, {c['b']} only at {_short(a)}: McNemar exact p = {c['p']:.4g} "
            f"(Fisher, as if independent: p = {c['p_fisher']:.4g})."
        )

    # 6. the map's flips as contrasts (BH within each row's flips)
    by_row: dict[tuple[str, int], list[dict[str, Any]]] = {}
    for c in ex["contrasts"]:
        by_row.setdefault((c["claim_id"], c["measure"]), []).append(c)
    n_sig = sum(c["significant"] for c in ex["contrasts"])
    out.append(
        f"The map's flips (a present verdict that differs from the operating point's, or "
        f"a rung's from the rung below): {n_sig} of {len(ex['contrasts'])} are "
        "significant contrasts after BH within the row (McNemar exact for events, "
        "sign-flip on the per-seed change of the censored outcome or of d otherwise):"
    )
    for row in rows:
        got = by_row.get((row["claim_id"], row["measure"]), [])
        if not got:
            continue
        verdict = {cid: c["verdict"] for cid, c in row["cells"].items()}
        fails = "; ".join(
            f"{_short(g['base'])} -> {_short(g['other'])} ({verdict[g['base']]} -> "
            f"{verdict[g['other']]}, p = {g['p']:.2g}, p_BH = {g['p_adjusted']:.2g})"
            for g in got
            if not g["significant"]
        )
        out.append(
            f"    {_label(row)}: {sum(g['significant'] for g in got)}/{len(got)}"
            + (f"; not significant: {fails}" if fails else "")
        )
    return out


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
