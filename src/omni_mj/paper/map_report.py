"""``docs/reproduction/MAP.md`` and the heat maps, generated from ``map.json``'s numbers.

Every verdict and interval comes from :mod:`omni_mj.paper.map_judge`; this module only writes
them out: one table and one heat map per group of conditions (the operating point with the
ladder, each axis, each grid), the claims' windows, where two windows of a claim disagree, and
which verdicts change away from the operating point.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

from omni_mj.fingerprint import summary
from omni_mj.paper import stats
from omni_mj.paper.map_judge import MECHANISMS
from omni_mj.paper.map_spec import OPERATING_POINT
from omni_mj.paper.prose import fmt, pct
from omni_mj.viz.heatmap import verdict_heatmap

__all__ = ["cell_text", "exact_section", "exact_text", "render_map", "write_heatmaps"]


def cell_text(row: dict[str, Any], cell: dict[str, Any], markdown: bool = True) -> str:
    """``"**confirmed** TSMC/SPAC ×[1.2, 3.4]"``, ``"**refuted** 0/16 [0, 0.19]"``, …"""
    v = cell["verdict"]
    head = f"**{v}**" if markdown else v
    if v in ("not available", "not measured") or "interval" not in cell:
        return head
    lo, hi = cell["interval"]
    if row["kind"] == "fraction":
        body = f"{cell['k']}/{cell['n']} [{fmt(lo, digits=2)}, {fmt(hi, digits=2)}]"
    elif row.get("compare") == "log_ratio":
        body = f"×[{fmt(math.exp(lo), digits=2)}, {fmt(math.exp(hi), digits=2)}]"
    else:
        body = f"[{fmt(lo, digits=2)}, {fmt(hi, digits=2)}]"
    return f"{head} {body}" if markdown else body


def _groups(result: dict[str, Any]) -> dict[str, list[str]]:
    """Condition ids by group, in map order (the operating point opens the ladder's group)."""
    groups: dict[str, list[str]] = {}
    for c in result["conditions"]:
        group = "ladder" if c["group"] in ("ladder", OPERATING_POINT) else c["group"]
        groups.setdefault(group, []).append(c["id"])
    return groups


def _order(result: dict[str, Any]) -> list[str]:
    """The condition ids in map order (a ``map.json`` read back has its keys sorted)."""
    return [c["id"] for c in result["conditions"]]


def _label(row: dict[str, Any]) -> str:
    """``"smaller_error (A, t ≥ 5 s)"``: the claim, the scenario and the window's short name."""
    short = f", {row['short']}" if row.get("short") else ""
    return f"{row['claim_id']} ({row['scenario']}{short})"


def _table(result: dict[str, Any], ids: list[str]) -> list[str]:
    rows = result["rows"]
    head = "| condition | " + " | ".join(_label(r) for r in rows) + " |"
    lines = [head, "|" + "---|" * (len(rows) + 1)]
    for cid in ids:
        lines.append(f"| {cid} | " + " | ".join(cell_text(r, r["cells"][cid]) for r in rows) + " |")
    return lines


def _disagreements(result: dict[str, Any]) -> list[str]:
    """Per claim with several windows: the conditions where their verdicts differ."""
    out = []
    by_claim: dict[str, list[dict[str, Any]]] = {}
    for r in result["rows"]:
        by_claim.setdefault(r["claim_id"], []).append(r)
    for claim_id, rows in by_claim.items():
        if len(rows) < 2:
            continue
        differ = [
            cid
            for cid in _order(result)
            if cid in rows[0]["cells"]
            and len({r["cells"][cid]["verdict"] for r in rows} - {"not available"}) > 1
        ]
        windows = "; ".join(f"{r['window']}" for r in rows)
        where = f"disagree at {', '.join(differ)}" if differ else "agree in every condition run"
        out.append(f"- **{claim_id}** ({windows}): the windows {where}.")
    return out


def _changes(result: dict[str, Any]) -> list[str]:
    """Per measure: its verdict at the operating point and every condition where it differs."""
    out = []
    for r in result["rows"]:
        at_op = r["cells"].get(OPERATING_POINT, {}).get("verdict", "not measured")
        cells = [(cid, r["cells"][cid]) for cid in _order(result) if cid in r["cells"]]
        flips = [
            f"{cid} ({c['verdict']})"
            for cid, c in cells
            if c["verdict"] not in (at_op, "not available")
        ]
        out.append(
            f"- {_label(r)}: **{at_op}** at the operating point; "
            + (f"differs at {', '.join(flips)}." if flips else "the same in every condition run.")
        )
    return out


def _ladder_flips(result: dict[str, Any]) -> list[str]:
    """Per measure: its verdict on rung 0 and each rung where it changes from the rung below
    (the non-ideality that flips it), then whether the operating point (no noise) agrees with
    the last rung."""
    rungs = [c["id"] for c in result["conditions"] if c["group"] == "ladder"]
    if not rungs:
        return []
    out = []
    for r in result["rows"]:
        verdicts = [r["cells"][cid]["verdict"] for cid in rungs]
        steps, before = [], None
        for cid, v in zip(rungs, verdicts, strict=True):
            if v == "not available":
                continue
            if before is None:
                steps.append(f"**{v}** on {_rung(cid)}")
            elif v != before:
                steps.append(f"**{v}** from {_rung(cid)}")
            before = v
        if not steps:
            continue
        flipped = len(steps) > 1
        tail = "" if flipped else " and on every rung above it"
        out.append(f"- {_label(r)}: " + "; ".join(steps) + tail + ".")
    return out


def _rung(cid: str) -> str:
    """``"ladder 2: + 1 ms sampling"`` → ``"rung 2 (+ 1 ms sampling)"``."""
    m = re.match(r"ladder (\d+): (.*)", cid)
    return f"rung {m.group(1)} ({m.group(2)})" if m else cid


def _statistics(result: dict[str, Any]) -> list[str]:
    s = result["setup"]
    return [
        f"{s['seeds']} seeds per condition and scenario, {fmt(s['duration'])} s runs. A seed is "
        "the same measurement-noise realisation, start-pose scatter "
        f"(±{', ±'.join(fmt(x) for x in s['scatter']['pose'])} m, m, rad on q(0)) and parameter "
        f"scatter (±{100 * s['scatter']['params']:g} % on the plant's base mass, wheel mass, "
        "armature and axle friction) for both controllers and in every condition: comparisons "
        "are paired.",
        "",
        "- **Paired measures**: per seed d = g(TSMC) − g(SPAC) (g = ln for ratios, shown as "
        "TSMC/SPAC ×[interval]; g = identity for times, in s); the 95 % percentile-bootstrap "
        f"interval of the mean d ({stats.N_RESAMPLES} resamples, numpy Generator seed "
        f"{stats.BOOTSTRAP_SEED}) decides: **confirmed** if it lies above 0 (SPAC better), "
        "**refuted** if below, **undecided** if it contains 0. The Student-t interval is in "
        "`map.json` beside it.",
        "- **Fraction measures** (claims about one controller, or an event per seed): k/n seeds "
        "in which it holds, 95 % Wilson interval; **confirmed** if above "
        f"{stats.FRACTION_THRESHOLD:g}, **refuted** if below, **undecided** if it contains it.",
        f'- "1×" measurement noise: per-sample σ of q = {s["sensor"]["q"]} (m, m, rad) and of '
        f"q̇ = {s['sensor']['qdot']} (m/s, m/s, rad/s).",
    ]


def _mechanism_text(entry: dict[str, Any], name: str) -> str:
    value = entry.get(name)
    return fmt(value, "°", 2) if name.endswith("_deg") else pct(value)


def _mechanism_table(result: dict[str, Any]) -> list[str]:
    """Per condition: each controller's median saturation and slip, per scenario."""
    mech = result.get("mechanisms", {})
    if not mech:
        return []
    cols = [(k, c) for k in result["setup"]["scenarios"] for c in result["setup"]["controllers"]]
    head = " | ".join(f"{k} {c.upper()}" for k, c in cols)
    lines = [f"| condition | {head} | runs not completed |", "|" + "---|" * (len(cols) + 2)]
    for cid in (cid for cid in _order(result) if cid in mech):
        per = mech[cid]
        cells = [
            " / ".join(_mechanism_text(per[k][c], name) for name, _ in MECHANISMS) for k, c in cols
        ]
        failed = sum(per[k][c]["not_completed"] for k, c in cols)
        lines.append(f"| {cid} | " + " | ".join(cells) + f" | {failed} |")
    return lines


def exact_text(row: dict[str, Any], cell: dict[str, Any]) -> str:
    """An exact-rules cell: ``"**equivalent** ×[0.95, 1.04], p_BH = 0.003"``,
    ``"**undecided (one seed)** 13/16 [0.54, 0.96] vs 0.5 (needs 32 seeds)"``, ..."""
    v = cell.get("adjusted", cell["verdict"])
    head = f"**{v}**"
    if "k" in cell:
        lo, hi = cell["interval"]
        body = f"{cell['k']}/{cell['n']} [{fmt(lo, digits=2)}, {fmt(hi, digits=2)}]"
        body += f" vs {cell['threshold']:g}"
        if cell.get("seeds_needed"):
            body += f" (needs {cell['seeds_needed']} seeds)"
    elif "first" in cell:
        body = (f"SPAC first {cell['first']}, TSMC first {cell['other_first']}, tie "
                f"{cell['ties']}, neither {cell['neither']}")  # fmt: skip
    elif cell.get("interval") is not None:
        lo, hi = (math.nan if x is None else x for x in cell["interval"])
        if row.get("compare") == "log_ratio":
            body = f"×[{fmt(math.exp(lo), digits=2)}, {fmt(math.exp(hi), digits=2)}]"
        else:
            body = f"[{fmt(lo, digits=2)}, {fmt(hi, digits=2)}]"
        body += " ‡" if cell.get("scatter_limited") else ""
    else:
        return head
    p_adj = cell.get("p_adjusted")
    tail = f", p_BH = {p_adj:.2g}" if p_adj is not None and math.isfinite(p_adj) else ""
    return f"{head} {body}{tail}"


def exact_section(result: dict[str, Any]) -> list[str]:
    """MAP.md's section on the exact rules: the cells whose verdict they change (the present
    verdict beside the adjusted one) and the map's flips tested as contrasts."""
    ex = result.get("exact")
    if not ex:
        return []
    out = [
        "## The exact rules beside the present verdicts",
        "",
        "Paired measures: the exact sign-flip test of the mean per-seed difference and the "
        "interval it inverts, against the claim's margin (confirmed above +margin, refuted below "
        "−margin, equivalent within ±margin); a settling time censored (per seed: SPAC first, "
        "TSMC first, a tie within the margin, or neither settles; **neither settles** in more "
        "than half the seeds is a verdict of its own, otherwise the exact sign test); fractions: "
        "the Clopper–Pearson interval against the claim's stated threshold. A verdict that one "
        "seed decides is **undecided (one seed)**. Family: one claim measure across the map's "
        "distinct experiments; Benjamini–Hochberg at 5 % within it (**undecided (FDR)**). ‡: "
        "every seed has the same sign and the seeds spread by ≤ 5 % of the mean: the interval "
        "states how robust the result is over the seeds' chosen scatter, not a sampling error.",
        "",
    ]
    order = _order(result)
    for row, new in zip(result["rows"], ex["rows"], strict=True):
        changed = [
            f"{cid}: {row['cells'][cid]['verdict']} → {exact_text(row, new['cells'][cid])}"
            for cid in order
            if cid in new["cells"]
            and new["cells"][cid].get("adjusted", new["cells"][cid]["verdict"])
            != row["cells"][cid]["verdict"]
        ]
        out.append(
            f"- {_label(row)}: "
            + ("; ".join(changed) + "." if changed else "the same verdict in every condition.")
        )
    flips = ex.get("contrasts", [])
    sig = [c for c in flips if c["significant"]]
    out += [
        "",
        f"Flips (a verdict that differs from the operating point's, or a rung's from the rung "
        f"below) tested as contrasts over the shared seeds (McNemar exact for events, sign-flip "
        f"on the per-seed change otherwise; BH within the row): {len(sig)} of {len(flips)} "
        "significant.",
    ]
    out += [
        f"- not significant: {c['claim_id']} ({c['base']} → {c['other']}): p = {c['p']:.2g}, "
        f"p_BH = {c['p_adjusted']:.2g}"
        for c in flips
        if not c["significant"]
    ]
    return out


def render_map(
    result: dict[str, Any],
    figures: dict[str, str],
    full: bool,
    fast: dict[str, Any] | None = None,
) -> str:
    """The Markdown of MAP.md from one map result (the full map, or the fast subset); ``fast``:
    the fast subset beside it (its environment is named too)."""
    s, rows = result["setup"], result["rows"]
    out = [
        "# The claim map: where the paper's claims hold, with confidence",
        "",
        f"Generated by `omni-mj reproduce --map` from `{s['source']}` (numbers in `map.json`);",
        "`omni-mj reproduce --map --check --fast` recomputes the fast subset and compares it.",
        "",
    ]
    if not full:
        out += [
            "**This is the fast subset only** (a few conditions, few seeds, short runs: the "
            "machinery's check, not the claims' verdicts); the full map has not been run yet: "
            f"`omni-mj reproduce --map` (estimated {result.get('estimate', '—')}).",
            "",
        ]
    out += ["## Operating point", "", s["operating_point"], "", "## Seeds and statistics", ""]
    out += _statistics(result)
    out += ["", "## Claims and their windows", ""]
    out += [f"- **{_label(r)}**: {r['claim']} — {r['window']} ({r['kind']})" for r in rows]
    for group, ids in _groups(result).items():
        out += ["", f"## {group}", "", *_table(result, ids), ""]
        if group in figures:
            out += [f"![{group}]({figures[group]})"]
    out += [
        "",
        "## Mechanisms: saturation, slip and contact",
        "",
        "Median over seeds, per scenario and controller, in this order: "
        + "; ".join(text for _, text in MECHANISMS)
        + " (slip: |slip| above the metrics' threshold).",
        "",
        *_mechanism_table(result),
    ]
    flips = _ladder_flips(result)
    if flips:
        out += ["", "## The ladder: the rung that flips each claim", "", *flips]
    exact = exact_section(result)
    if exact:
        out += ["", *exact]
    out += ["", "## Where two windows of a claim disagree", "", *_disagreements(result)]
    out += ["", "## Verdicts that change across the map", "", *_changes(result)]
    if result["unavailable"]:
        out += ["", "## Conditions not available in this installation", ""]
        out += [f"- {cid}: {msg}" for cid, msg in result["unavailable"].items()]
    out += ["", "## Run", "", result.get("timing_sentence", "")]
    if "workers" in result:
        out[-1] += (
            f" {result['workers']} worker processes on a machine with {result['cores']} cores."
        )
    env = result.get("fingerprint")
    out[-1] += (
        f" Environment: {summary(env)}."
        if env
        else " Environment: not recorded (this map was made before results carried a fingerprint)."
    )
    if fast is not None and fast is not result:
        floors = f"; noise floors from {fast['noise_runs']} runs" if "noise_runs" in fast else ""
        out += [
            "",
            f"The fast subset (`--check --fast`): {summary(fast.get('fingerprint'))}{floors}.",
        ]
    return "\n".join(out) + "\n"


def write_heatmaps(result: dict[str, Any], folder: Path) -> dict[str, str]:
    """One heat map per group of conditions; returns group → file name (relative to MAP.md)."""
    made = {}
    rows = result["rows"]
    for group, ids in _groups(result).items():
        slug = re.sub(r"[^A-Za-z0-9]+", "_", group).strip("_").lower()
        path = folder / f"{slug}.png"
        verdict_heatmap(
            path,
            [_label(r) for r in rows],
            ids,
            [[r["cells"][cid]["verdict"] for cid in ids] for r in rows],
            [[cell_text(r, r["cells"][cid], markdown=False) for cid in ids] for r in rows],
            f"{group}\ncolour = verdict; text = 95 % interval (TSMC/SPAC ratio, difference [s] "
            "or fraction of seeds)",
        )
        made[group] = f"{folder.name}/{path.name}"
    return made
