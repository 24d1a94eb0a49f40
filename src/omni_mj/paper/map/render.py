"""``docs/reproduction/MAP.md``, generated from ``map.json``'s numbers.

Every verdict and interval comes from :mod:`omni_mj.paper.map.judge`, every contrast from
:mod:`omni_mj.paper.map.contrasts`; this module only writes them out: one table (and its
figure, :mod:`omni_mj.paper.map.figures`) per group of conditions (the operating point with the
ladder, each axis, each grid), the claims' windows, the contrasts, where two windows of a claim
disagree, and which verdicts change (significantly) away from the operating point.
"""

from __future__ import annotations

import math
import re
from typing import Any

from omni_mj.fingerprint import summary
from omni_mj.paper.map.figures import groups
from omni_mj.paper.map.judge import MECHANISMS
from omni_mj.paper.map.spec import OPERATING_POINT
from omni_mj.paper.prose import fmt, pct

__all__ = ["cell_text", "contrasts_section", "render_map"]


def cell_text(row: dict[str, Any], cell: dict[str, Any], markdown: bool = True) -> str:
    """One judged cell: its (adjusted) verdict and the numbers behind it, e.g.
    ``"**confirmed** ×[1.2, 3.4]"``, ``"**undecided** 16/16 [0.79, 1] of 0.9"``,
    ``"**confirmed** 12:3, 1 tie"`` (SPAC first : TSMC first), with the unadjusted verdict
    where the adjustment changed it and ‡ where the interval reflects the seeds' chosen
    scatter (every seed one sign, spread ≤ 5 % of the mean) rather than sampling error."""
    v = cell["verdict"]
    head = f"**{v}**" if markdown else v
    if v in ("not available", "not measured"):
        return head
    if "k" in cell:
        lo, hi = cell["interval"]
        body = f"{cell['k']}/{cell['n']} [{fmt(lo, digits=2)}, {fmt(hi, digits=2)}]"
        threshold = cell.get("threshold", row.get("threshold"))
        body += f" of {threshold:g}" if threshold not in (None, 0.5) else ""
    elif "first" in cell:
        body = f"{cell['first']}:{cell['other_first']}"
        extra = [f"{cell['ties']} tie" if cell["ties"] else "",
                 f"{cell['neither']} neither" if cell["neither"] else ""]  # fmt: skip
        body += "".join(f", {e}" for e in extra if e)
    elif cell.get("interval") is not None:
        lo, hi = (math.nan if x is None else x for x in cell["interval"])
        if row.get("compare") == "log_ratio":
            body = f"×[{fmt(math.exp(lo), digits=2)}, {fmt(math.exp(hi), digits=2)}]"
        else:
            body = f"[{fmt(lo, digits=2)}, {fmt(hi, digits=2)}]"
        body += " ‡" if cell.get("scatter_limited") else ""
    else:
        return head
    if cell.get("n_seeds", 0) > 16:
        body += f" ({cell['n_seeds']} seeds)"
    if cell.get("unadjusted") not in (None, v):
        body += f" (unadjusted: {cell['unadjusted']})"
    return f"{head} {body}" if markdown else body


def _contrasts(result: dict[str, Any]) -> dict[tuple[str, int, str, str], dict[str, Any]]:
    """(claim id, measure, base, other) → its contrast."""
    return {(c["claim_id"], c["measure"], c["base"], c["other"]): c
            for c in result.get("contrasts", [])}  # fmt: skip


def _change_text(contrast: dict[str, Any] | None) -> str:
    """How a flip's contrast came out: ``"p_BH = 0.004"`` or ``"not significant, p_BH = 0.4"``."""
    if contrast is None:
        return "the same experiment"
    p = contrast["p_adjusted"]
    return f"p_BH = {p:.2g}" if contrast["significant"] else f"not significant, p_BH = {p:.2g}"


def _groups(result: dict[str, Any]) -> dict[str, list[str]]:
    return groups(result)


def _order(result: dict[str, Any]) -> list[str]:
    """The condition ids in map order (a ``map.json`` read back has its keys sorted)."""
    return [c["id"] for c in result["conditions"]]


def _label(row: dict[str, Any]) -> str:
    """``"smaller_error (A, t ≥ 5 s)"``: the claim, the scenario and the window's short name."""
    short = f", {row['short']}" if row.get("short") else ""
    return f"{row['claim_id']} ({row['scenario']}{short})"


def _table(result: dict[str, Any], ids: list[str], by_condition: bool) -> list[str]:
    """A group's table: one line per condition (a grid's many) or one per measure."""
    rows = result["rows"]
    if by_condition:
        head = "| condition | " + " | ".join(_label(r) for r in rows) + " |"
        lines = [head, "|" + "---|" * (len(rows) + 1)]
        for cid in ids:
            cells = " | ".join(cell_text(r, r["cells"][cid]) for r in rows)
            lines.append(f"| {cid} | {cells} |")
        return lines
    lines = ["| measure | " + " | ".join(ids) + " |", "|" + "---|" * (len(ids) + 1)]
    for r in rows:
        lines.append(
            f"| {_label(r)} | " + " | ".join(cell_text(r, r["cells"][c]) for c in ids) + " |"
        )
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
    """Per measure: its verdict at the operating point and every condition where it differs,
    the significant changes (the contrast over the shared seeds) apart from the others."""
    out, tested = [], _contrasts(result)
    for r in result["rows"]:
        at_op = r["cells"].get(OPERATING_POINT, {}).get("verdict", "not measured")
        cells = [(cid, r["cells"][cid]) for cid in _order(result) if cid in r["cells"]]
        differ = [(cid, c) for cid, c in cells if c["verdict"] not in (at_op, "not available")]
        contrast = {cid: tested.get((r["claim_id"], r["measure"], OPERATING_POINT, cid))
                    for cid, _ in differ}  # fmt: skip
        significant = {cid for cid, c in contrast.items() if c is not None and c["significant"]}
        sig = [f"{cid} ({c['verdict']}, {_change_text(contrast[cid])})" for cid, c in differ
               if cid in significant]  # fmt: skip
        not_sig = [f"{cid} ({c['verdict']})" for cid, c in differ if cid not in significant]
        text = f"- {_label(r)}: **{at_op}** at the operating point; "
        if not differ:
            text += "the same in every condition run."
        else:
            text += f"changes significantly at {', '.join(sig)}" if sig else "no significant change"
            text += f"; a different verdict but no significant change at {', '.join(not_sig)}." if (
                not_sig) else "."  # fmt: skip
        out.append(text)
    return out


def _ladder_flips(result: dict[str, Any]) -> list[str]:
    """Per measure: its verdict on rung 0 and each rung where it changes from the rung below
    (the non-ideality that flips it, with the contrast of the two rungs: a flip is claimed
    only where it is significant)."""
    rungs = [c["id"] for c in result["conditions"] if c["group"] == "ladder"]
    if not rungs:
        return []
    out, tested = [], _contrasts(result)
    for r in result["rows"]:
        verdicts = [r["cells"][cid]["verdict"] for cid in rungs]
        steps, before, below = [], None, ""
        for cid, v in zip(rungs, verdicts, strict=True):
            if v == "not available":
                continue
            if before is None:
                steps.append(f"**{v}** on {_rung(cid)}")
            elif v != before:
                c = tested.get((r["claim_id"], r["measure"], below, cid))
                steps.append(f"**{v}** from {_rung(cid)} ({_change_text(c)})")
            before, below = v, cid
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
    more = s.get("more_seeds")
    extended = result.get("more_seeds") or []
    return [
        f"{s['seeds']} seeds per condition and scenario, {fmt(s['duration'])} s runs. A seed is "
        "the same measurement-noise realisation, start-pose scatter "
        f"(±{', ±'.join(fmt(x) for x in s['scatter']['pose'])} m, m, rad on q(0)) and parameter "
        f"scatter (±{100 * s['scatter']['params']:g} % on the plant's base mass, wheel mass, "
        "armature and axle friction) for both controllers and in every condition: comparisons "
        "are paired, and an interval states how the result varies over this chosen scatter of "
        "starts, plants and noise — not a sampling error of some population of robots. Where "
        "every seed has one sign and the seeds spread by ≤ 5 % of the mean (‡), the interval "
        "is as narrow as the scatter makes it.",
        "",
        "- **Paired measures**: per seed d = g(TSMC) − g(SPAC) (g = ln for ratios, shown as "
        "TSMC/SPAC ×[interval]; g = identity for times, in s). The exact sign-flip test of the "
        "mean d and the 95 % interval it inverts, against the claim's margin (its minimum "
        "important difference, stated per measure in the map file): **confirmed** if the "
        "interval lies above +margin, **refuted** below −margin, **equivalent** within "
        "±margin, **undecided** otherwise.",
        "- **Settling times** are censored (a controller that never stays within the band has "
        "no time, not the run's end): per seed SPAC first, TSMC first, a tie (within the "
        "margin), or neither settles, shown as SPAC first : TSMC first; **neither settles** in "
        "more than half the seeds is a verdict of its own, otherwise the exact sign test of "
        "first against first.",
        "- **Fraction measures** (an event per seed): k/n seeds in which it holds, the exact "
        "Clopper–Pearson 95 % interval against the claim's threshold (0.5 where the paper "
        'reports what its run shows; 0.9, shown as "of 0.9", where it states a guarantee): '
        "**confirmed** above it, **refuted** below, **undecided** if it contains it."
        + (
            f" A fraction cell that {s['seeds']} seeds leave undecided or fragile, and that "
            f"{more} seeds could decide, runs {more} seeds where the claims' evidence is (the "
            f"map file's `borderline_in`: {', '.join(s.get('more_seeds_in', []))}): "
            f"{', '.join(extended)}; elsewhere such a cell stays undecided at {s['seeds']}."
            if more
            else ""
        ),
        "- **No verdict is decided by one seed**: a decided verdict that one seed's outcome "
        "flipped towards the threshold (or across the margin) would undo is **undecided (one "
        "seed)**.",
        "- **Multiplicity**: the family is one claim measure (a row of the tables) across the "
        "map's distinct experiments (conditions that are the same experiment count once); "
        "Benjamini–Hochberg at 5 % within it. Every verdict shown is the adjusted one; a "
        "decided verdict the adjustment undoes is **undecided (FDR)**, the unadjusted verdict "
        "beside it.",
        "- **Changes are contrasts**: a verdict that differs between two conditions is claimed "
        "as a change only where the change itself is significant, tested over the shared "
        "seeds (McNemar's exact test for events, the sign-flip test of the per-seed change "
        "otherwise; Benjamini–Hochberg within the row): see Contrasts.",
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


def _judged_by(row: dict[str, Any]) -> str:
    """How a row is judged: ``"paired, margin 0.5 s"``, ``"paired, margin 10 %"``,
    ``"fraction, threshold 0.9"`` (a map.json without them: its kind)."""
    if row["kind"] == "fraction" and row.get("threshold") is not None:
        return f"fraction of seeds, threshold {row['threshold']:g}"
    margin = row.get("margin")
    if margin is None:
        return row["kind"]
    what = f"{100 * margin:g} %" if row.get("compare") == "log_ratio" else f"{margin:g} s"
    return f"paired, margin {what}"


def _contrast_numbers(c: dict[str, Any]) -> str:
    if c["test"] == "McNemar exact":
        return (f"{c['k_base']}/{c['n']} against {c['k_other']}/{c['n']} seeds, {c['b']} only "
                f"in the first, {c['c']} only in the second; McNemar exact p = {c['p']:.2g} "
                f"(Fisher, as if independent: {c['p_fisher']:.2g})")  # fmt: skip
    if "up" in c:
        return (f"{c['up']} seeds moved towards the claim, {c['down']} away; sign-flip "
                f"p = {c['p']:.2g}")  # fmt: skip
    lo, hi = c["interval"]
    return (f"change of d {fmt(c['mean'], digits=2)} [{fmt(lo, digits=2)}, {fmt(hi, digits=2)}]; "
            f"sign-flip p = {c['p']:.2g}")  # fmt: skip


def contrasts_section(result: dict[str, Any]) -> list[str]:
    """MAP.md's Contrasts: the stated contrasts, then how many flips are significant and which
    are not."""
    tested = result.get("contrasts")
    if not tested:
        return []
    labels = {(r["claim_id"], r["measure"]): _label(r) for r in result["rows"]}
    out = ["## Contrasts", ""]
    for c in (c for c in tested if "stated" in c["kind"]):
        sig = "**significant**" if c["significant"] else "not significant"
        out.append(
            f"- {labels[(c['claim_id'], c['measure'])]}, {c['base']} → {c['other']}: "
            f"{_contrast_numbers(c)}; p_BH = {c['p_adjusted']:.2g}, {sig}. {c['why']}"
        )
    flips = [c for c in tested if "flip" in c["kind"]]
    sig_flips = [c for c in flips if c["significant"]]
    out += [
        "",
        f"Flips (a verdict that differs from the operating point's, or a rung's from the rung "
        f"below), each tested as a contrast: {len(sig_flips)} of {len(flips)} significant after "
        "Benjamini–Hochberg within the row.",
    ]
    out += [
        f"- not significant: {labels[(c['claim_id'], c['measure'])]}, {c['base']} → "
        f"{c['other']}: {_contrast_numbers(c)}; p_BH = {c['p_adjusted']:.2g}"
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
    out += [f"- **{_label(r)}**: {r['claim']} — {r['window']} ({_judged_by(r)})" for r in rows]
    for group, ids in _groups(result).items():
        out += ["", f"## {group}", "", *_table(result, ids, " × " in group), ""]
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
    contrasts = contrasts_section(result)
    if contrasts:
        out += ["", *contrasts]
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
