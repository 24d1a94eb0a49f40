"""Parameter sweeps: a grid of experiments × seeds, run in parallel, resumable, tabulated.

The sweep file format is described in :mod:`omni_mj.sweep.spec`; the backends (local process
pool, Ray) in :mod:`omni_mj.sweep.backends`. Layout of the output folder::

    sweep.json              the grid: axes, seeds, controllers, every cell's id and values
    cells/<cell_id>.json    one per cell, written (atomically) as soon as it finishes
    table.csv               one row per cell × controller: axes, seed, controller, metrics, status
    figures/<metric>__vs__<axis>.png   median and 5–95 % band per controller along each axis

A cell id hashes the cell's axis values and seed. On a rerun, a cell whose file exists and
was computed from the same experiment document (its ``fingerprint``) by the same code (its
``code_version``, :mod:`omni_mj.sweep.version`) is skipped; an interrupted sweep loses only the
cells in flight. Cells that are the same experiment (their documents parse to one
configuration) run once, the others copy its record (:mod:`omni_mj.sweep.plan`). Cells compute
metrics only: no recording, no figures.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import re
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from omni_mj.errors import ConfigError
from omni_mj.experiment import storage
from omni_mj.sweep.backends import Record, SweepBackend, check_options, execute
from omni_mj.sweep.plan import Plan, plan, shared_record
from omni_mj.sweep.spec import (
    TABLE_METRICS,
    TABLE_UNITS,
    Axis,
    Cell,
    Sweep,
    load_sweep,
    parse_sweep,
)
from omni_mj.sweep.version import CODE_KEY, code_version

__all__ = [
    "TABLE_METRICS",
    "Axis",
    "Cell",
    "Sweep",
    "SweepResult",
    "has_randomness",
    "load_sweep",
    "parse_sweep",
    "plot_sweep",
    "run_sweep",
    "warnings",
    "write_table",
]


@dataclasses.dataclass(frozen=True)
class SweepResult:
    """What :func:`run_sweep` did: counts, output paths and the cell records."""

    out: Path
    table: Path
    figures: tuple[Path, ...]
    computed: int
    skipped: int
    wall_time_s: float
    records: tuple[Record, ...]
    other_code: int = 0
    """Cells found computed by another :func:`~omni_mj.sweep.version.code_version` (rerun)."""
    same: int = 0
    """Cells of ``computed`` that are another cell's experiment and copy its record
    (:mod:`omni_mj.sweep.plan`): ``computed − same`` experiments ran now."""


def _cell_file(out: Path, cell: Cell) -> Path:
    return storage.inside(out, "cells", f"{cell.cell_id}.json")


def _finished(out: Path, cell: Cell) -> Record | None:
    """The cell's file as written, if it exists and was computed from the cell's document."""
    try:
        record = json.loads(_cell_file(out, cell).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return record if record.get("fingerprint") == cell.fingerprint else None  # stale: rerun


def _done(out: Path, cell: Cell) -> Record | None:
    """The cell's record if it can be reused: same document and computed by this code."""
    record = _finished(out, cell)
    return record if record is not None and record.get(CODE_KEY) == code_version() else None


def other_code_notice(n: int) -> str:
    """What :func:`run_sweep` tells ``notice`` when ``n`` finished cells were computed by other
    code: ``"3 cells were computed by another version of omni_mj: recomputing them"``."""
    were, them = ("cell was", "it") if n == 1 else ("cells were", "them")
    return f"{n} {were} computed by another version of omni_mj: recomputing {them}"


def run_sweep(
    sweep: Sweep,
    out: str | Path,
    *,
    workers: int | None = None,
    backend: SweepBackend = "process",
    address: str | None = None,
    progress: Callable[[int, int, Record], None] | None = None,
    batch: int | None = None,
    notice: Callable[[str], None] | None = None,
) -> SweepResult:
    """Run the cells not already in ``out/cells``, then write ``table.csv`` and the figures.

    Args:
        sweep: The parsed sweep.
        out: Output folder.
        workers: Parallel workers (default: all local cores).
        backend: One of :data:`omni_mj.sweep.backends.BACKENDS`.
        address: Ray cluster address (``ray`` only; default: a local instance).
        progress: Called with (cells done, cells to do, record) after each cell's record is
            written: computed, or copied from a cell of the same experiment (the copies of
            finished cells first).
        batch: Cells per batch (default: one batch per worker, at most
            :data:`omni_mj.sweep.backends.MAX_BATCH`); a cell's numbers do not depend on it.
        notice: Told once, before any cell runs, how many finished cells were computed by
            other code (:func:`other_code_notice`) and are recomputed.

    Raises:
        ConfigError: ``out`` is a file or a non-empty folder without ``sweep.json``, or a bad
            backend option.
    """
    check_options(backend, workers, address, batch)
    out, t0 = Path(out), time.perf_counter()
    _, lock = storage.claim_folder(out, "sweep.json", "sweep")  # a second sweep is refused
    try:
        done = {c.cell_id: _done(out, c) for c in sweep.cells}
        todo = [c for c in sweep.cells if done[c.cell_id] is None]
        other_code = sum(_finished(out, c) is not None for c in todo)
        if other_code and notice is not None:
            notice(other_code_notice(other_code))
        storage.write_json(storage.inside(out, "sweep.json"), _grid(sweep))
        finished = [(t, r) for t in sweep.tasks() if (r := done[t["cell_id"]]) is not None]
        work = plan(sweep.tasks(todo), finished)
        write, save = _writers(sweep, out, work, len(todo), progress)
        for task, record in work.reused:
            write(shared_record(record, task))
        execute(list(work.run), save, backend=backend, workers=workers, address=address,
                batch=batch, cost=work.steps)  # fmt: skip
        records = [r for r in (_done(out, c) for c in sweep.cells) if r is not None]
        if len(records) != len(sweep.cells):
            raise ConfigError(
                f"a finished cell's file under {out / 'cells'} is missing or stale (computed by "
                f"other code than this process's {code_version()}: do the workers run it?); "
                "the cells that match are kept, run the sweep again once they do"
            )
        table = write_table(sweep, records, storage.inside(out, "table.csv"))
        figures = plot_sweep(sweep, records, storage.inside(out, "figures"))
    finally:
        lock.release()
    n, wall = len(todo), time.perf_counter() - t0
    return SweepResult(
        out, table, tuple(figures), n, len(sweep.cells) - n, wall, tuple(records),
        other_code=other_code, same=n - len(work.run),
    )  # fmt: skip


def _writers(
    sweep: Sweep,
    out: Path,
    work: Plan,
    todo: int,
    progress: Callable[[int, int, Record], None] | None,
) -> tuple[Callable[[Record], None], Callable[[Record], None]]:
    """What writes one cell's record (telling ``progress``), and what writes a computed record
    with the copies of its experiment (:mod:`omni_mj.sweep.plan`)."""
    by_id, count = {c.cell_id: c for c in sweep.cells}, iter(range(1, todo + 1))

    def write(record: Record) -> None:
        storage.write_json(_cell_file(out, by_id[record["cell_id"]]), record)
        if progress is not None:
            progress(next(count), todo, record)

    def save(record: Record) -> None:
        write(record)
        for task in work.copies[record["cell_id"]]:
            write(shared_record(record, task))

    return write, save


def _grid(sweep: Sweep) -> dict[str, Any]:
    """``sweep.json``: the grid as run."""
    return {
        "name": sweep.name,
        "source": sweep.source,
        "base": str(sweep.base),
        "seeds": sweep.seeds,
        "controllers": sweep.controllers,
        "axes": [dataclasses.asdict(a) for a in sweep.axes],
        "cells": [{"cell_id": c.cell_id, "seed": c.seed, "axes": c.axes} for c in sweep.cells],
    }


def _cell_text(value: object) -> object:
    return "" if value is None else json.dumps(value) if isinstance(value, (list, dict)) else value


def write_table(sweep: Sweep, records: list[Record], path: Path) -> Path:
    """``table.csv``: one row per cell × controller (axes, seed, controller, metrics, status);
    a cell that runs some of the sweep's controllers only (a benchmark's cells run one each)
    has rows for those."""
    header = [a.name for a in sweep.axes] + [
        "seed",
        "controller",
        *TABLE_METRICS,
        "status",
        "cell_id",
    ]
    with storage.atomic_path(path) as tmp, open(tmp, "w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(header)
        for cell, record in zip(sweep.cells, records, strict=True):
            for label in (c for c in sweep.controllers if c in record["runs"]):
                m = record["runs"][label]
                row = [*cell.axes.values(), cell.seed, label, *(m.get(k) for k in TABLE_METRICS)]
                writer.writerow([_cell_text(v) for v in (*row, m["status"], cell.cell_id)])
    return path


def plot_sweep(sweep: Sweep, records: list[Record], folder: Path) -> list[Path]:
    """One PNG per axis × figure metric: median and 5–95 % band per controller.

    The band at an axis value pools every cell with that value (all seeds, all other axes'
    values); runs without the metric (NaN, or a controller that has none) are left out.
    """
    import numpy as np
    from matplotlib.figure import Figure

    paths, pairs = [], list(zip(sweep.cells, records, strict=True))
    for i, axis in enumerate(sweep.axes):
        numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in axis.values)
        x = np.array(axis.values if numeric else range(len(axis.values)), dtype=float)
        for metric in sweep.figure_metrics:
            fig = Figure(figsize=(6.4, 4.2), dpi=120, layout="constrained")
            ax = fig.add_subplot()
            for label in sweep.controllers:
                band = np.full((len(x), 3), np.nan)
                for j in range(len(x)):
                    got = [
                        r["runs"].get(label, {}).get(metric) for c, r in pairs if c.index[i] == j
                    ]
                    got = [v for v in got if isinstance(v, (int, float)) and np.isfinite(v)]
                    if got:
                        band[j] = np.percentile(got, [5, 50, 95])
                (line,) = ax.plot(x, band[:, 1], "o-", label=label)
                ax.fill_between(x, band[:, 0], band[:, 2], color=line.get_color(), alpha=0.2, lw=0)
            medians = np.array([line.get_ydata() for line in ax.get_lines()], dtype=float)
            finite = medians[np.isfinite(medians)]
            if finite.size and finite.min() > 0 and finite.max() > 30 * finite.min():
                ax.set_yscale("log")  # e.g. one controller 10× worse than the others
            if not numeric:
                ax.set_xticks(x, [json.dumps(v) for v in axis.values], rotation=20)
            ax.set(xlabel=axis.name, ylabel=f"{metric} [{TABLE_UNITS[metric]}]")
            ax.set_title(
                f"{sweep.name}: median, 5–95 % band over {len(sweep.seeds)} seed(s)", fontsize=10
            )
            ax.grid(alpha=0.3)
            ax.legend()
            safe = re.sub(r"[^A-Za-z0-9_.-]+", "_", f"{metric}__vs__{axis.name}")
            path = storage.inside(folder, f"{safe}.png")
            with storage.atomic_path(path) as tmp, open(tmp, "wb") as fh:
                fig.savefig(fh, format="png")
            paths.append(path)
    return paths


def has_randomness(document: dict) -> bool:
    """True when an experiment document has measurement noise (what its seed drives)."""
    noise = document.get("disturbances", {}).get("noise", {})
    return any(
        (v if isinstance(v, (int, float)) else max(map(abs, v), default=0)) > 0
        for v in noise.values()
    )


def warnings(sweep: Sweep) -> list[str]:
    """What is legal but probably not meant in a sweep (one sentence each)."""
    randomness = sweep.scatter is not None or any(has_randomness(c.document) for c in sweep.cells)
    if len(sweep.seeds) > 1 and not randomness:
        return [
            "the seeds drive measurement noise and [scatter], and no cell has any: every seed "
            "gives the same numbers (the 5-95 % bands are degenerate); add "
            "[override.disturbances.noise] or [scatter], or use seeds = 1"
        ]
    return []
