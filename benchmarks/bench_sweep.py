"""Sweep throughput (not a test): batched cells against a bare mj_step loop and the process pool.

1. Speed-up of the process pool: three cells per core (at least six) of 2 s each (SPAC only, the
   paper's 1.5F robot at a few uncertainty levels) with ``workers=1`` and ``workers=cores``,
   one cell per task (``batch=1``, the pool as it was before batching).
2. Issue 11's batched Monte Carlo: 16 such cells on the local cores (2 here), in batches that
   step in ``mujoco.batch.Batch`` (one batch of 16 on ``cores`` threads in this process, and
   one batch per worker process), against a single-threaded bare ``mj_step`` loop (target
   ≥ 1.6×, ceiling ``cores``×) and against the process pool of the same cells one per task
   (target ≥ 2.5×), in simulated physics steps per wall second (``run_sweep`` from its start
   to its table and figure written: compiling each cell's plant and the metrics are
   included). Every table must be identical. ``make bench`` runs it with 2 s cells (setups
   weigh as much as the physics) and with 20 s cells (the claim map's).
   Beside them, ``cores`` bare loops at once, one per process: the machine's own ceiling; and
   the physics floor, ``cores`` × an open-loop replay of a SPAC run's voltages (what the claim
   map's floor counts, :mod:`omni_mj.paper.map.floor`): a closed loop's physics costs more
   than a constant drive's. Each rate is the best of :data:`ROUNDS` interleaved rounds.

Other load on the machine shrinks the ratios: run it on an otherwise idle machine.
"""

from __future__ import annotations

import multiprocessing
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from bench_step import bench_mj_step

from omni_mj.paper.map.floor import physics_steps, replay_us
from omni_mj.sweep.backends import cpu_count
from omni_mj.sweep.run import parse_sweep, run_sweep

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"
DURATION = 2.0
ROUNDS = 3


def small_sweep(n_cells: int, duration: float = DURATION):
    """A sweep of ``n_cells`` cells of ``duration`` s each (one controller)."""
    values = [1.0 + 0.05 * k for k in range(n_cells)]  # all feasible up to 2.1
    data = {
        "name": "bench",
        "base": "paper_b_uncertain.toml",
        "duration": duration,
        "controllers": ["spac"],
        "override": {"metrics": {"settle_time": 1.0}},
        "axes": [{"field": "uncertainty", "values": values}],
    }
    return parse_sweep(data, "bench_sweep", EXPERIMENTS)


def _timed(sweep, out: Path, **options) -> tuple[float, str, int]:
    t0 = time.perf_counter()
    result = run_sweep(sweep, out, **options)
    steps = physics_steps(sweep.cells, {r["cell_id"]: r for r in result.records})
    return time.perf_counter() - t0, (out / "table.csv").read_text(), steps


def pool_speedup(cores: int) -> dict[str, float]:
    sweep = small_sweep(max(6, 3 * cores))
    with tempfile.TemporaryDirectory() as tmp:
        serial, t1, _ = _timed(sweep, Path(tmp) / "serial", workers=1, batch=1)
        parallel, t2, _ = _timed(sweep, Path(tmp) / "parallel", workers=cores, batch=1)
    ratio = serial / parallel
    print(
        f"sweep of {len(sweep.cells)} cells x 2 s, one per task: 1 worker {serial:.1f} s, "
        f"{cores} workers {parallel:.1f} s: speed-up {ratio:.2f}x on {cores} cores "
        f"(ideal {cores}x); tables identical: {t1 == t2}"
    )
    return {"sweep_1_worker_s": serial, "sweep_all_cores_s": parallel, "speedup": ratio}


def parallel_bare(cores: int) -> float:
    """Physics steps per second of ``cores`` bare ``mj_step`` loops run at once, one per
    process: what the machine's cores give together (shared caches and memory bandwidth, or
    SMT siblings, make it less than ``cores`` × one loop), the ceiling of any sweep."""
    with ProcessPoolExecutor(cores, mp_context=multiprocessing.get_context("spawn")) as pool:
        us = list(pool.map(bench_mj_step, [5000] * cores))
    return sum(1e6 / u for u in us)


def batched_throughput(
    cores: int, n_cells: int = 16, duration: float = DURATION, rounds: int = ROUNDS
) -> dict[str, float]:
    """Physics steps per wall second of the batched sweep, the pool and a bare mj_step loop,
    each the best of ``rounds`` interleaved rounds; beside them the sweep's physics floor
    (``cores`` × an open-loop replay's steps per second, as the claim map's floor counts)."""
    sweep = small_sweep(n_cells, duration)
    cfg = sweep.cells[0]
    runs = {
        "pool": {"workers": cores, "batch": 1},
        "batch_1x16": {"workers": 1, "batch": n_cells},
        f"batch_{cores}x{n_cells // cores}": {"workers": cores},
    }
    rates = dict.fromkeys(["bare", "together", "floor", *runs], 0.0)
    tables = {}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(rounds):
            rates["bare"] = max(rates["bare"], 1e6 / bench_mj_step())
            rates["together"] = max(rates["together"], parallel_bare(cores))
            rates["floor"] = max(rates["floor"], cores * 1e6 / replay_us(rounds=1))
            for key, options in runs.items():
                wall, tables[f"{key}-{r}"], steps = _timed(sweep, Path(tmp) / f"{key}-{r}",
                                                           **options)  # fmt: skip
                rates[key] = max(rates[key], steps / wall)
    bare, together, floor = rates.pop("bare"), rates.pop("together"), rates.pop("floor")
    best = max((k for k in rates if k != "pool"), key=rates.__getitem__)
    print(f"{n_cells}-cell sweep ({duration:g} s each, {cfg.axes}…), physics steps per second, "
          f"best of {rounds} interleaved rounds:")  # fmt: skip
    print(f"  bare mj_step loop, 1 thread: {bare:9.0f}")
    print(f"  {cores} bare loops at once:     {together:9.0f}  = {together / bare:4.2f}x bare "
          "(the machine's ceiling)")  # fmt: skip
    print(f"  physics floor:              {floor:9.0f}  = {floor / bare:4.2f}x bare "
          f"({cores} x an open-loop replay of SPAC's voltages)")  # fmt: skip
    for key, rate in rates.items():
        print(
            f"  {key:<24} {rate:9.0f}  = {rate / bare:4.2f}x bare, {rate / rates['pool']:4.2f}x pool"
        )
    print(
        f"best batched ({best}) / bare mj_step: {rates[best] / bare:.2f}  (target ≥ 1.6, "
        f"ceiling {together / bare:.2f}); / process pool: {rates[best] / rates['pool']:.2f}  "
        f"(target ≥ 2.5); / the ceiling: {rates[best] / together:.2f}; / the physics floor: "
        f"{rates[best] / floor:.2f}; tables identical: {len(set(tables.values())) == 1}"
    )
    return {
        "bare_steps_per_s": bare,
        "parallel_bare_steps_per_s": together,
        "physics_floor_steps_per_s": floor,
        **{f"{k}_steps_per_s": v for k, v in rates.items()},
    }


def main() -> dict[str, float]:
    cores = cpu_count()
    short = batched_throughput(cores)
    long = batched_throughput(cores, duration=20.0, rounds=2)
    return {**pool_speedup(cores), **short, **{f"{k}_20s": v for k, v in long.items()}}


if __name__ == "__main__":
    import sys

    if "--batched" in sys.argv:  # [--duration S]
        args = sys.argv[1:]
        seconds = float(args[args.index("--duration") + 1]) if "--duration" in args else DURATION
        batched_throughput(cpu_count(), duration=seconds)
    else:
        main()
