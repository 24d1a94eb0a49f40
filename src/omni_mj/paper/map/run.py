"""``omni-mj reproduce --map``: run the claim map, judge it, write MAP.md, map.json, heat maps.

The map's cells run through the sweep machinery (:func:`omni_mj.sweep.run.run_sweep`): one
sweep whose two axes are the condition and the scenario, its cells the map's
(:func:`omni_mj.paper.map.cells.map_cells`), so a run is resumable (``runs/map/<name>/cells``:
a finished cell is never recomputed; an interrupted run loses only the cells in flight) and
reports its progress per cell. ``map.json`` keeps two results: ``full`` (the whole map) and
``fast`` (the stated subset of ``--check --fast``); ``--fast`` alone recomputes and writes the
fast subset, keeping a committed full map.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from omni_mj.errors import ConfigError
from omni_mj.experiment import perturb, storage
from omni_mj.fingerprint import fingerprint
from omni_mj.paper import noise
from omni_mj.paper.blocks import update_block
from omni_mj.paper.committed import Check, print_check, report_dir
from omni_mj.paper.map.cells import MapCells, map_cells, with_more_seeds
from omni_mj.paper.map.contrasts import judge_contrasts
from omni_mj.paper.map.figures import write_figures
from omni_mj.paper.map.floor import estimate_seconds, floor_sentence, physics_steps, replay_us
from omni_mj.paper.map.judge import experiment_keys, judge, mechanisms
from omni_mj.paper.map.render import render_map
from omni_mj.paper.map.spec import MapSpec, load_map
from omni_mj.paper.map.summary import BEGIN, END, map_summary
from omni_mj.paper.stats.exact import FRAGILE
from omni_mj.sweep.backends import Record, cpu_count
from omni_mj.sweep.run import run_sweep
from omni_mj.sweep.spec import Axis, Sweep

__all__ = [
    "MAP_K",
    "RUNS_DIR",
    "borderline",
    "check_map",
    "fast_floors",
    "inconsistent_intervals",
    "main_map",
    "render_committed",
    "run_map",
    "write_map",
]

RUNS_DIR = Path("runs") / "map"
"""Where the map's cell records go (``<name>`` and ``<name>-fast`` below it)."""
OPERATING_POINT_TEXT = (
    "The paper's scenarios as in REPORT.md: circle R = 1 m at 0.5 rad/s from q(0) = [0.5, 0.5, "
    "0.5] (scattered per seed), 1 kHz control with a 1 ms MuJoCo step, 24 V supply, floor "
    "friction μ = 1, no measurement noise, no delay, no motor inductance, the paper's gains; "
    "A: the nominal model is the plant's (model known exactly), B: the plant is 1.5F against "
    "the nominal robot's model (mass scale k = 1.5). Conditions change one field (or two, on "
    "the grids); a control period below 1 ms makes the physics step the period. Every cell runs "
    "even where the feasibility check refuses its reference (at 12 V the wheels' no-load speed "
    "is below the circle's peak): its verdicts are then about a path the robot cannot follow."
)


def _setup(spec: MapSpec, cells: MapCells) -> dict[str, Any]:
    return {
        "source": _rel(spec.source),
        "seeds": len(cells.seeds),
        "duration": cells.duration,
        "settle_time": cells.settle_time,
        "controllers": list(spec.controllers),
        "scenarios": list(spec.scenarios),
        "scatter": {"pose": list(spec.scatter.pose), "params": spec.scatter.params},
        "sensor": {k: list(v) for k, v in spec.sensor.items()},
        "operating_point": OPERATING_POINT_TEXT,
    }


def _rel(source: str) -> str:
    parts = Path(source).parts
    return "/".join(parts[parts.index("experiments") :]) if "experiments" in parts else source


def _sweep_of(spec: MapSpec, cells: MapCells, seeds: tuple[int, ...] | None = None) -> Sweep:
    """The map's cells as one sweep: axes condition × scenario, no figures."""
    axes = (
        Axis("condition", "condition", "set", tuple(c.id for c in cells.conditions)),
        Axis("scenario", "scenario", "set", tuple(spec.scenarios)),
    )
    first = next(iter(spec.scenarios.values()))
    return Sweep(spec.name, spec.source, first, axes, seeds or cells.seeds, spec.controllers, (),
                 cells.cells)  # fmt: skip


def borderline(
    spec: MapSpec, cells: MapCells, rows: list[dict[str, Any]]
) -> dict[tuple[str, str], int]:
    """(condition id, scenario) → :attr:`~MapSpec.borderline_seeds` for every fraction cell
    that the map's seeds leave undecided or fragile and that as many seeds could decide
    (its ``seeds_needed``), in the kinds of condition :attr:`~MapSpec.borderline_in`."""
    elsewhere = {c.id for c in cells.conditions if c.kind not in spec.borderline_in}
    out = {}
    for row in rows:
        if row["kind"] != "fraction":
            continue
        for cid, cell in row["cells"].items():
            needed = cell.get("seeds_needed")
            if (
                cell.get("unadjusted") in ("undecided", FRAGILE)
                and needed is not None
                and needed <= spec.borderline_seeds
                and cid not in elsewhere
            ):
                out[(cid, row["scenario"])] = spec.borderline_seeds
    return out


def run_map(
    spec: MapSpec,
    runs: Path,
    *,
    fast: bool = False,
    workers: int | None = None,
    progress: Callable[[int, int, Record], None] | None = None,
    notice: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Run (or resume) the map or its fast subset in ``runs`` and judge it (``notice``: told
    how many finished cells other code computed, as in :func:`omni_mj.sweep.run.run_sweep`).

    Returns:
        The result: ``setup``, ``conditions`` (id, group), ``unavailable``, ``rows`` (per claim
        measure, per condition: the adjusted and unadjusted verdicts, the exact interval, the
        margin or threshold, the censored counts, per-seed values), ``contrasts``
        (:func:`omni_mj.paper.map.contrasts.judge_contrasts`), ``more_seeds`` (the
        "condition / scenario" pairs run on :attr:`~MapSpec.borderline_seeds`: :func:`borderline`;
        their further seeds in ``runs``'s sibling ``<name>-more``), ``cells``, ``wall_time_s``,
        ``workers`` (processes asked for), ``cores`` (of this machine), ``physics_floor``
        (:mod:`omni_mj.paper.map.floor`: the distinct experiments' MuJoCo physics steps, the
        replay's µs per step measured before the run, the floor [s]) and ``fingerprint``
        (:func:`omni_mj.fingerprint.fingerprint`: the environment the numbers were made in).
    """
    cells = map_cells(spec, fast=fast)
    us = replay_us()  # before the workers start: on an idle machine
    swept = [run_sweep(_sweep_of(spec, cells), runs, workers=workers, progress=progress,
                       notice=notice)]  # fmt: skip
    records = {r["cell_id"]: r for r in swept[0].records}
    rows = judge(spec, cells, records)
    more = {} if fast else borderline(spec, cells, rows)
    if more:  # a second sweep beside the first: the borderline cells' further seeds
        added, cells = with_more_seeds(spec, cells, more)
        seeds = tuple(range(len(cells.seeds), spec.borderline_seeds))
        swept.append(run_sweep(_sweep_of(spec, added, seeds), runs.with_name(f"{runs.name}-more"),
                               workers=workers, progress=progress, notice=notice))  # fmt: skip
        records.update({r["cell_id"]: r for r in swept[1].records})
        rows = judge(spec, cells, records)
    every = [r for s in swept for r in s.records]
    cell_s = sum(float(r.get("wall_time_s", 0.0)) for r in every)
    same = sum("same_as" in r for r in every)
    computed, skipped = sum(s.computed for s in swept), sum(s.skipped for s in swept)
    wall = sum(s.wall_time_s for s in swept)
    conditions = [
        {"id": c.id, "group": c.group, "plant": dict(c.settings).get("plant.backend", "mujoco")}
        for c in cells.conditions
    ]
    extended = sorted({f"{cid} / {key}" for cid, key in more})
    n_workers = workers or cpu_count()
    steps = physics_steps(cells.cells, records)
    floor, against = floor_sentence(steps, us, n_workers, wall)
    if skipped:  # resumed cells cost this invocation nothing: no ratio
        against = f"Its physics floor is not set against a resumed run ({skipped} cells resumed)."
    return {
        "setup": {
            **_setup(spec, cells),
            "more_seeds": spec.borderline_seeds if more else None,
            "more_seeds_in": list(spec.borderline_in),
        },
        "conditions": conditions,
        "unavailable": cells.unavailable,
        "rows": rows,
        "contrasts": judge_contrasts(spec, rows, experiment_keys(cells), conditions),
        "more_seeds": extended,
        "mechanisms": mechanisms(spec, cells, records),
        "cells": len(cells.cells),
        "wall_time_s": wall,
        "cell_time_s": cell_s,
        "workers": n_workers,
        "cores": cpu_count(),
        "fingerprint": fingerprint(),
        "physics_floor": {"steps": steps, "replay_us": us, "floor_s": floor},
        "timing_sentence": (
            f"{len(cells.cells)} cells ({computed} computed now, {skipped} resumed), "
            f"of which {same} the same experiment as another cell, run once; "
            f"{cell_s:.0f} s of cell time, {wall:.0f} s wall in this invocation. {against}"
        ),
    }


PER_SEED = ("values", "scatter_limited")
"""What ``--check`` leaves out of a cell: its per-seed values (a chaotic seed's outcome moves
between runs whose every verdict, interval and mean holds) and what depends on one seed's
value (the ‡ flag). The contrasts are left out too: they are tests of those per-seed values,
and which pairs are tested follows the verdicts, which are compared."""


def _numbers(result: dict[str, Any]) -> dict[str, Any]:
    """What ``--check`` compares: the judged rows (their cells without :data:`PER_SEED`), the
    mechanisms and the unavailable ones."""
    rows = [
        {
            **r,
            "cells": {
                cid: {k: v for k, v in c.items() if k not in PER_SEED}
                for cid, c in r["cells"].items()
            },
        }
        for r in result["rows"]
    ]
    return storage.jsonable(
        {
            "rows": rows,
            "mechanisms": result["mechanisms"],
            "unavailable": sorted(result["unavailable"]),
        }
    )


MAP_K = 4.0
"""A recomputed number of the fast subset may differ from the committed one by ``MAP_K`` noise
floors. The committed fast subset is one unperturbed run (its floors: half the range of it and
:data:`~omni_mj.paper.noise.RUNS` − 1 perturbed runs) and ``--check --fast`` makes one run too, so
the difference of two single draws is judged, not of two medians (the report's ``K`` = 2): 4
half-ranges are two whole ranges of 9 draws, about 4σ of a difference for a normal spread."""


def _perturbed_fast(seed: int) -> dict[str, Any]:
    """The fast subset's numbers with every start pose perturbed by ``seed`` (a worker: the
    perturbation reaches the cells through :data:`omni_mj.experiment.perturb.ENV`)."""
    os.environ[perturb.ENV] = str(seed)
    try:
        with tempfile.TemporaryDirectory() as tmp:
            return _numbers(run_map(load_map(), Path(tmp) / "cells", fast=True, workers=1))
    finally:
        del os.environ[perturb.ENV]


def fast_floors(fast: dict[str, Any], runs: int = noise.RUNS) -> dict[str, Any]:
    """Noise floors of the fast subset's numbers: ``fast`` (its unperturbed run) and ``runs``
    − 1 perturbed runs, on every core (:func:`omni_mj.paper.noise.summarize`; a verdict's floor
    is the list of verdicts the runs gave)."""
    replicas = noise.run_all(_perturbed_fast, list(range(1, runs)))
    return noise.summarize([_numbers(fast), *replicas])[1]


def inconsistent_intervals(
    old_rows: list[dict[str, Any]], new_rows: list[dict[str, Any]]
) -> list[str]:
    """Cells whose recomputed interval does not overlap the committed one.

    Two 95 % intervals of the same quantity from the same seeds overlap unless the quantity
    moved by more than the sum of their half-widths: the rule the map's check states for every
    judged cell (a degenerate interval, e.g. [0, 0], is a point and must lie in the other)."""
    lines = []
    for old, new in zip(old_rows, new_rows, strict=False):
        for cond, cell in old["cells"].items():
            a, b = (cell.get("interval") or [None, None])[:2]
            other = new["cells"].get(cond, {}).get("interval")
            if a is None or b is None or not other or other[0] is None or other[1] is None:
                continue
            if other[0] > b or a > other[1]:
                lines.append(
                    f"{old['claim']} ({old.get('short') or old['window']}) at {cond}: committed "
                    f"interval [{a:.4g}, {b:.4g}], now [{other[0]:.4g}, {other[1]:.4g}] (disjoint)"
                )
    return lines


def check_map(spec: MapSpec, out: Path | None = None, fast: bool = True) -> Check:
    """Recompute the fast subset (or the full map) and judge it against the committed map.json:
    every verdict one the committed runs gave, every number within :data:`MAP_K` noise floors
    (the fast subset; the full map has no floors: the fixed tolerances), every interval
    overlapping the committed one (:func:`inconsistent_intervals`).
    """
    path = (out or report_dir()) / "map.json"
    key = "fast" if fast else "full"
    committed = storage.read_json(path).get(key) if path.is_file() else None
    if committed is None:
        raise ConfigError(f"no committed {key} map in {path}; run 'omni-mj reproduce --map'")
    with tempfile.TemporaryDirectory() as tmp:
        new = run_map(spec, Path(tmp) / "cells", fast=fast, workers=None if not fast else 1)
    old_numbers, new_numbers = _numbers(committed), _numbers(new)
    floors = committed.get("noise_floor", 0.0)
    diffs = noise.compare(old_numbers, new_numbers, floors, k=MAP_K)
    diffs += inconsistent_intervals(old_numbers["rows"], new_numbers["rows"])
    return Check(diffs, committed.get("fingerprint"))


def write_map(out: Path, full: dict[str, Any] | None, fast: dict[str, Any]) -> Path:
    """Write map.json (both results), the figures and MAP.md (from the full map if any), and
    the map summary of the findings page beside ``out`` (``../findings.md``, if it has one)."""
    out.mkdir(parents=True, exist_ok=True)
    storage.write_json(out / "map.json", {"full": full, "fast": fast})
    return render_committed(out)


def render_committed(out: Path) -> Path:
    """Write MAP.md, its figures and the findings page's map summary from ``out/map.json``."""
    committed = storage.read_json(out / "map.json")
    full, fast = committed.get("full"), committed["fast"]
    shown = full if full is not None else fast
    figures = write_figures(shown, out / "map_figures")
    with storage.atomic_path(out / "MAP.md") as tmp:
        tmp.write_text(render_map(shown, figures, full is not None, fast), encoding="utf-8")
    if full is not None:
        update_block(out.parent / "findings.md", BEGIN, END, map_summary(full))
    return out / "MAP.md"


def _progress(done: int, total: int, record: Record) -> None:
    axes = record["axes"]
    same = record.get("same_as")
    cost = f"same experiment as cell {same}" if same else f"{record['wall_time_s']:.1f} s"
    print(
        f"  [{done}/{total}] {axes['condition']} / {axes['scenario']} seed {record['seed']}: "
        f"{record['status']} ({cost})",
        file=sys.stderr,
    )


def _notice(text: str) -> None:
    print(f"omni-mj: {text}", file=sys.stderr)


def main_map(check: bool, fast: bool, out: Path | None = None, workers: int | None = None) -> int:
    """``omni-mj reproduce --map [--check] [--fast]``; 0 when written / reproduced, else 1."""
    out = out or report_dir()
    spec = load_map()
    if check:
        diffs = check_map(spec, out, fast=fast)
        print_check(diffs, "map numbers")
        return 1 if diffs else 0
    t0 = time.perf_counter()
    cells = map_cells(spec)
    estimate = f"{estimate_seconds(cells, len(spec.controllers), 2) / 60:.0f} min on 2 cores"
    print(f"omni-mj: claim map: {len(cells.cells)} cells; estimated {estimate}", file=sys.stderr)
    fast_result = run_map(spec, RUNS_DIR / f"{spec.name}-fast", fast=True, workers=workers,
                          progress=_progress, notice=_notice)  # fmt: skip
    print(f"omni-mj: the fast subset's noise floors: {noise.RUNS - 1} perturbed runs of it",
          file=sys.stderr)  # fmt: skip
    fast_result["noise_floor"] = fast_floors(fast_result)
    fast_result["noise_runs"] = noise.RUNS
    path = out / "map.json"
    old = storage.read_json(path) if path.is_file() else {}
    full = old.get("full") if fast else None
    if not fast:
        full = run_map(spec, RUNS_DIR / spec.name, workers=workers, progress=_progress,
                       notice=_notice)  # fmt: skip
    fast_result["estimate"] = (
        f"{estimate} ({len(cells.cells)} cells; omni_mj.paper.map.floor.estimate_seconds)"
    )
    written = write_map(out, full, fast_result)
    print(f"map: {written} ({time.perf_counter() - t0:.0f} s)")
    return 0
