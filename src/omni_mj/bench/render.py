"""``SCORECARD.md``: a :class:`~omni_mj.bench.scorecard.Scorecard` as a document.

Every number comes from the scorecard object (the same data as ``scorecard.json``); nothing
here computes a statistic.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from omni_mj.bench.card import Scorecard
from omni_mj.bench.compare import COMPARISONS, word
from omni_mj.bench.summary import LOST_PATH, METRICS
from omni_mj.bench.timing import PERIOD_S
from omni_mj.fingerprint import summary
from omni_mj.paper.prose import fmt, num
from omni_mj.paper.stats.multiplicity import FDR

__all__ = ["cell_text", "render_scorecard", "timing_rows"]

READING = (
    "Each comparison pairs the two controllers seed by seed (the same seed: the same "
    "measurement noise, start pose and plant-parameter scatter). A metric is judged on the "
    "per-seed log-ratio ln(other / {me}) by the exact sign-flip test and its 95 % interval, "
    "against a margin of 10 %: **better** means {me}'s metric is smaller by more than the "
    "margin (the interval of the ratio other/{me} lies above 1.1), **worse** larger by more "
    "than it, **equivalent** within it (the interval inside [1/1.1, 1.1]), else undecided. "
    "Settling (the time after which ‖e_xy‖ stays within 5 cm) is censored: the exact sign test "
    "of who settles first, a tie within 0.5 s, 'neither settles' a verdict of its own. "
    "Failures (a run that did not complete, or lost the path: max ‖e‖ ≥ {lost:g} m after "
    "settling) by McNemar's exact test. No verdict rests on one seed (undecided (one seed)), "
    "and the verdicts are adjusted by Benjamini–Hochberg at {fdr:g} % over the scorecard's "
    "family: all of its {m} comparisons (a decided verdict the adjustment undoes reads "
    "undecided (FDR))."
)


def _num(x: object, scale: float = 1.0, digits: int = 3) -> str:
    v = num(x)
    return "—" if math.isnan(v) else f"{scale * v:.{digits}g}"


def cell_text(row: dict[str, Any]) -> str:
    """One comparison as a table entry: ``better ×1.82 [1.41, 2.3]``, ``worse 2–9 (1 tie)``,
    ``no difference 0/16 vs 0/16``."""
    verdict = word(row["verdict"])
    if row["comparison"] == "failures":
        return f"{verdict} {row['k']}/{row['n']} vs {row['k_other']}/{row['n']}"
    if row["comparison"] == "settling":
        ties = f", {row['ties']} tie" if row.get("ties") else ""
        never = f", {row['neither']} neither" if row.get("neither") else ""
        return f"{verdict} {row['first']}–{row['other_first']}{ties}{never}"
    lo, hi = (row.get("interval") or [None, None])[:2]
    mean = num(row.get("mean"))
    if math.isnan(mean):
        return verdict
    lo_t = "0" if lo is None or num(lo) == -math.inf else f"{math.exp(num(lo)):.3g}"
    hi_t = "∞" if hi is None or num(hi) == math.inf else f"{math.exp(num(hi)):.3g}"
    return f"{verdict} ×{math.exp(mean):.3g} [{lo_t}, {hi_t}]"


def _counts(rows: Sequence[dict[str, Any]]) -> str:
    c = Counter(word(r["verdict"]) for r in rows)
    order = ("better", "worse", "equivalent", "no difference")
    parts = [f"{c[w]} {w}" for w in order if c[w]]
    rest = sum(n for w, n in c.items() if w not in order)
    return " · ".join(parts + ([f"{rest} undecided"] if rest else [])) or "—"


def _verdict_table(card: Scorecard) -> list[str]:
    head = "| against | " + " | ".join(c.title for c in COMPARISONS) + " |"
    lines = [head, "|" + "---|" * (len(COMPARISONS) + 1)]
    for other in card.against:
        mine = [r for r in card.comparisons if r["against"] == other.label]
        entries = [_counts([r for r in mine if r["comparison"] == c.key]) for c in COMPARISONS]
        lines.append(f"| {other.label} | " + " | ".join(entries) + " |")
    return lines


def _metric_table(card: Scorecard, label: str) -> list[str]:
    titles = [f"{m.title} [{m.unit}]" for m in METRICS]
    lines = [
        "| trajectory | condition | " + " | ".join(titles) + " | settle (5 cm) | failures |",
        "|" + "---|" * (len(METRICS) + 4),
    ]
    for t, by_cond in card.summaries[label].items():
        for cond, s in by_cond.items():
            vals = [_num(s["metrics"][m.key]["median"], m.scale) for m in METRICS]
            st = s["settling"]
            settle = f"{st['settled']}/{st['n']}, " + (
                fmt(st["median_s"], "s") if st["median_s"] is not None else "never"
            )
            f = s["failures"]
            lo, hi = f["interval"]
            fails = f"{f['k']}/{f['n']} [{_num(lo, 100, 2)}, {_num(hi, 100, 2)} %]"
            lines.append(f"| {t} | {cond} | " + " | ".join(vals) + f" | {settle} | {fails} |")
    return lines


def _side_by_side(card: Scorecard) -> list[str]:
    """Median RMSE of every contender per cell (failures beside it where there are any)."""
    labels = [c.label for c in card.contenders]
    lines = ["| trajectory | condition | " + " | ".join(labels) + " |",
             "|" + "---|" * (len(labels) + 2)]  # fmt: skip
    first = card.summaries[labels[0]]
    for t, by_cond in first.items():
        for cond in by_cond:
            entries = []
            for label in labels:
                s = card.summaries[label][t][cond]
                f = s["failures"]
                fails = f" ({f['k']}/{f['n']} fail)" if f["k"] else ""
                entries.append(_num(s["metrics"]["rmse"]["median"], 1e3) + fails)
            lines.append(f"| {t} | {cond} | " + " | ".join(entries) + " |")
    return lines


def timing_rows(timing: dict[str, dict[str, Any]]) -> list[str]:
    """The compute-time table (P50, P99, max per step against the control period)."""
    lines = [
        f"| controller | P50 [µs] | P99 [µs] | max [µs] | P99 / {PERIOD_S * 1e3:g} ms period |",
        "|---|---|---|---|---|",
    ]
    for label, t in timing.items():
        if "error" in t:
            lines.append(f"| {label} | — | — | — | could not be timed: {t['error']} |")
            continue
        share = f"{100 * t['p99_of_period']:.2g} %"
        lines.append(
            f"| {label} | {t['p50_us']:.3g} | {t['p99_us']:.3g} | {t['max_us']:.3g} | {share} |"
        )
    return lines


def _details(card: Scorecard, other: str) -> list[str]:
    mine = [r for r in card.comparisons if r["against"] == other]
    lines = [
        f"<details><summary>{card.controller.label} against {other}, cell by cell</summary>",
        "",
        "| trajectory | condition | " + " | ".join(c.title for c in COMPARISONS) + " |",
        "|" + "---|" * (len(COMPARISONS) + 2),
    ]
    cells: dict[tuple[str, str], dict[str, str]] = {}
    for r in mine:
        cells.setdefault((r["trajectory"], r["condition"]), {})[r["comparison"]] = cell_text(r)
    for (t, cond), by in cells.items():
        lines.append(f"| {t} | {cond} | " + " | ".join(by[c.key] for c in COMPARISONS) + " |")
    return [*lines, "", "</details>", ""]


def _run_text(card: Scorecard) -> str:
    r = card.run
    text = (
        f"{r['cells']} cells ({r['computed']} computed now, {r['resumed']} resumed from the "
        f"cell cache), {r['wall_time_s']:.0f} s wall on {r['workers']} worker(s), "
        f"{r['cell_cpu_time_s']:.0f} s of CPU in the cells"
    )
    per = r.get("full_suite_cpu_per_contender_s")
    if per:
        text += (
            f"; at the measured {r['cpu_per_physics_step_us']:.0f} µs of CPU per physics step, "
            f"the full suite costs at most {per / 60:.0f} min of CPU per contender "
            f"({per / 120:.0f} min on 2 free cores)"
        )
    return text + "."


def render_scorecard(card: Scorecard, figures: Sequence[Path]) -> str:
    """The whole ``SCORECARD.md``."""
    me = card.controller
    m = len(card.comparisons)
    out = [
        f"# Scorecard: {me.label}",
        "",
        f"`{me.type}` ({me.origin}{', gains ' + str(dict(me.gains)) if me.gains else ''}), "
        f"against {', '.join(c.label for c in card.against)}. The {card.suite.name} suite: "
        f"{card.suite.describe()}. Made by `omni-mj evaluate` with {summary(card.fingerprint)}. "
        + _run_text(card),
        "",
        "## Verdicts",
        "",
        READING.format(me=me.label, lost=LOST_PATH, fdr=100 * FDR, m=m),
        "",
        *_verdict_table(card),
        "",
        f"## {me.label}, cell by cell",
        "",
        "Medians over the seeds whose run completed; settling: seeds that settle and the median "
        "time (never: more than half never do); failures: k of n with the exact 95 % interval.",
        "",
        *_metric_table(card, me.label),
        "",
        "## Every contender: position RMSE t ≥ settle [mm]",
        "",
        "Medians over the seeds whose run completed, with the failures where there are any.",
        "",
        *_side_by_side(card),
        "",
        "## Compute time per step",
        "",
        "Each `compute` call's CPU time, apart from the simulation, on a converging noisy "
        "circle (`omni_mj.paper.cost`), after 500 warm-up calls.",
        "",
        *timing_rows(card.timing),
        "",
        "## Comparisons in detail",
        "",
        "Entries: the verdict, then the mean ratio other/"
        f"{me.label} with its 95 % interval (> 1: {me.label} smaller); settling: seeds where "
        f"{me.label} settles first – the other first; failures: {me.label}'s against the other's.",
        "",
    ]
    for other in card.against:
        out += _details(card, other.label)
    if figures:
        out += ["## Figures", ""] + [f"![{f.stem}]({f.as_posix()})" for f in figures] + [""]
    faults = card.run["faults"]
    if faults:
        out += [f"## Runs that failed ({len(faults)})", ""]
        out += [
            f"- {f['contender']}, {f['trajectory']}, {f['condition']}, seed {f['seed']}: "
            f"{f['status']}: {f['reason']}"
            for f in faults[:20]
        ]
        out += [""] + (
            [f"… and {len(faults) - 20} more (scorecard.json)", ""] if len(faults) > 20 else []
        )
    return "\n".join(out) + "\n"
