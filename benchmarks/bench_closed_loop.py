"""Closed-loop cost and memory (issue: runner benchmark; issue: reliability, flat memory).

Reports, from one process each:
* closed-loop wall time per control step with SPAC (1 kHz, physics 1 ms) / bare ``mj_step``;
* the same with the Rerun recording written (recording time spread over the steps);
* peak RSS of a 10-minute simulated run (control period 5 ms) and its RSS growth from 10 % of
  the run to 90 % of it: the result arrays are allocated (and their pages written) before the
  loop, so any growth is a leak.
"""

from __future__ import annotations

import dataclasses
import resource
import sys
import tempfile
import time
from pathlib import Path

from bench_step import bench_mj_step

from omni_mj import cli
from omni_mj.experiment import config, pipeline
from omni_mj.experiment.results import SAMPLED_FIELDS
from omni_mj.experiment.runner import run_experiment

LEAK_LIMIT_MB = 5.0
"""RSS growth during the long run above which `make bench` fails: allocator noise is < 1 MB."""


def _rss_mb() -> float:
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * resource.getpagesize() / 2**20


def closed_loop_us(duration: float = 5.0, record: bool = False) -> float:
    cfg = config.load(cli.EXPERIMENTS_DIR / "paper_a_exact.toml")
    cfg = dataclasses.replace(cfg, timing=dataclasses.replace(cfg.timing, duration=duration))
    spac = [c for c in cfg.controllers if c.type == "spac"]
    cfg = dataclasses.replace(cfg, controllers=tuple(spac))
    n = round(duration / cfg.timing.control_period)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        pipeline.run_and_save(cfg, Path(tmp), record=record, figures=False)
        return (time.perf_counter() - t0) / n * 1e6


def long_run_memory(minutes: float = 10.0) -> dict[str, float]:
    cfg = config.load(cli.EXPERIMENTS_DIR / "paper_a_exact.toml")
    timing = dataclasses.replace(cfg.timing, duration=60.0 * minutes, control_period=0.005)
    spac = tuple(c for c in cfg.controllers if c.type == "spac")
    cfg = dataclasses.replace(cfg, timing=timing, controllers=spac)
    samples: dict[int, float] = {}

    def progress(_label: str, fraction: float, _final: bool) -> None:
        samples.setdefault(int(fraction * 10), _rss_mb())

    rss0 = _rss_mb()
    t0 = time.perf_counter()
    result = run_experiment(cfg, progress=progress)
    wall = time.perf_counter() - t0
    run = result.runs[0]
    stored = sum(getattr(run, f).nbytes for f in SAMPLED_FIELDS)
    stored += sum(v.nbytes for v in run.diagnostics.values()) + run.qpos.nbytes + run.qpos_t.nbytes
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return {
        "wall_s": wall,
        "rss_start_mb": rss0,
        "rss_10pct_mb": samples.get(1, float("nan")),
        "rss_end_mb": samples.get(9, float("nan")),
        "peak_rss_mb": peak,
        "result_arrays_mb": stored / 2**20,
        "status": run.status,
    }


def main() -> dict[str, float]:
    step = bench_mj_step()
    loop = closed_loop_us()
    loop_rec = closed_loop_us(record=True)
    print(f"bare mj_step:                      {step:8.1f} µs")
    print(f"closed loop, SPAC, no recording:   {loop:8.1f} µs/step  ratio {loop / step:5.2f}")
    print(
        f"closed loop, SPAC, with recording: {loop_rec:8.1f} µs/step  ratio {loop_rec / step:5.2f}"
    )
    if "--quick" in sys.argv:
        return {"mj_step_us": step, "loop_us": loop, "loop_rec_us": loop_rec}
    mem = long_run_memory()
    growth = mem["rss_end_mb"] - mem["rss_10pct_mb"]
    print(
        f"10-min simulated run (5 ms control): {mem['wall_s']:.0f} s wall, peak RSS "
        f"{mem['peak_rss_mb']:.0f} MB (of which result arrays {mem['result_arrays_mb']:.0f} MB, "
        f"allocated up front); RSS at 10 % of the run {mem['rss_10pct_mb']:.0f} MB -> at 90 % "
        f"{mem['rss_end_mb']:.0f} MB: growth {growth:+.1f} MB (flat memory: ≈ 0)"
    )
    if growth > LEAK_LIMIT_MB:
        print(f"FAIL: memory grew {growth:.1f} MB during the run (limit {LEAK_LIMIT_MB} MB)")
        sys.exit(1)
    return {"mj_step_us": step, "loop_us": loop, "loop_rec_us": loop_rec, **mem}


if __name__ == "__main__":
    main()
