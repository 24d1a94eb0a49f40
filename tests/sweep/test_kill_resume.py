"""A sweep killed with SIGKILL at any moment resumes to the cells and table of one never killed.

A real ``omni-mj sweep`` runs in its own session and is killed, with its workers, at several
moments (one of them right after its first cell file appears, inside its only batch); rerun
into the same folder, it must give the cell files (but for their wall times) and the table of
the uninterrupted sweep, byte for byte. The batch holds cells of three durations, so three
groups that step apart: a cell's file is written as soon as its group is done, not when the
batch is, and a kill loses only the cells in flight.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from omni_mj import cli

CELLS = 6
SWEEP = f"""name = "killed"
base = "{cli.EXPERIMENTS_DIR / "paper_a_exact.toml"}"
seeds = 1
controllers = ["tsmc", "ctc"]

[override.metrics]
settle_time = 0.2

[[axes]]
field = "timing.duration"
values = [0.6, 1.2, 1.8]

[[axes]]
field = "uncertainty"
values = [1.0, 1.5]
"""


def _start(sweep: Path, out: Path, workers: int) -> subprocess.Popen:
    argv = [sys.executable, "-m", "omni_mj.cli", "sweep", str(sweep), "--out", str(out)]
    argv += ["--workers", str(workers), "--batch", str(CELLS // workers), "--quiet"]
    return subprocess.Popen(
        argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True
    )


def _finish(sweep: Path, out: Path, workers: int) -> None:
    proc = _start(sweep, out, workers)
    _, err = proc.communicate(timeout=600)
    assert proc.returncode == 0, err.decode()


def _kill(proc: subprocess.Popen) -> None:
    """SIGKILL to the sweep and every process it started (its session)."""
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=60)


def _cells(out: Path) -> dict[str, dict]:
    """Every cell file, but for its wall and CPU times (which no two runs share)."""
    cells = {}
    for path in sorted((out / "cells").glob("*.json")):
        record = json.loads(path.read_text(encoding="utf-8"))
        record.pop("wall_time_s")
        record.pop("cpu_time_s")
        cells[path.name] = record
    return cells


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory) -> tuple[Path, dict[str, dict], str, float]:
    folder = tmp_path_factory.mktemp("whole")
    sweep = folder / "sweep.toml"
    sweep.write_text(SWEEP, encoding="utf-8")
    t0 = time.perf_counter()
    _finish(sweep, folder / "out", 1)
    wall = time.perf_counter() - t0
    cells = _cells(folder / "out")
    assert len(cells) == CELLS and {c["status"] for c in cells.values()} == {"completed"}
    return sweep, cells, (folder / "out" / "table.csv").read_text(encoding="utf-8"), wall


def _resumed_is_whole(sweep: Path, out: Path, workers: int, uninterrupted) -> None:
    _, cells, table, _ = uninterrupted
    kept = _cells(out)
    assert all(kept[name] == cells[name] for name in kept)  # what survived the kill is whole
    _finish(sweep, out, workers)
    assert _cells(out) == cells
    assert (out / "table.csv").read_text(encoding="utf-8") == table
    assert not list(out.rglob("*.tmp"))  # what a killed write left is cleared on resume


@pytest.mark.slow
def test_a_kill_inside_the_batch_keeps_the_cells_already_done(tmp_path, uninterrupted) -> None:
    sweep, *_ = uninterrupted
    out = tmp_path / "out"
    proc = _start(sweep, out, 1)
    deadline = time.monotonic() + 300
    while not list((out / "cells").glob("*.json")) and time.monotonic() < deadline:
        assert proc.poll() is None, proc.communicate()[1].decode()
        time.sleep(0.005)
    _kill(proc)
    kept = _cells(out)
    assert 1 <= len(kept) < CELLS  # written while the batch (all 6 cells) was still running
    _resumed_is_whole(sweep, out, 1, uninterrupted)


@pytest.mark.slow
@pytest.mark.parametrize("workers", [1, 2])
def test_a_kill_at_random_moments_resumes_to_the_uninterrupted_sweep(
    workers, tmp_path, uninterrupted
) -> None:
    """Killed three times in a row at random moments, then run to the end."""
    sweep, *_, wall = uninterrupted
    out = tmp_path / "out"
    rng = np.random.default_rng(workers)
    for fraction in rng.uniform(0.2, 0.95, size=3):
        proc = _start(sweep, out, workers)
        time.sleep(fraction * wall)
        if proc.poll() is None:
            _kill(proc)
    _resumed_is_whole(sweep, out, workers, uninterrupted)
