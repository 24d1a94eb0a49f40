"""Sweep speed-up: the same small sweep on one core, then on every local core (not a test).

Three cells per core (at least six) of 2 s each (SPAC only, the paper's 1.5F robot at a few
uncertainty levels), run with ``workers=1`` (in this process) and ``workers=cpu_count`` (the
process pool); prints both wall times and their ratio, and checks that both tables are the same.
Other load on the machine shrinks the ratio: run it on an otherwise idle machine.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from omni_mj.sweep.backends import cpu_count
from omni_mj.sweep.run import parse_sweep, run_sweep

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"


def small_sweep(n_cells: int):
    """A sweep of ``n_cells`` cells of 2 s each (one controller)."""
    values = [1.0 + 0.1 * k for k in range(n_cells)]
    data = {
        "name": "bench",
        "base": "paper_b_uncertain.toml",
        "duration": 2.0,
        "controllers": ["spac"],
        "override": {"metrics": {"settle_time": 1.0}},
        "axes": [{"field": "uncertainty", "values": values}],
    }
    return parse_sweep(data, "bench_sweep", EXPERIMENTS)


def main() -> dict[str, float]:
    cores = cpu_count()
    sweep = small_sweep(max(6, 3 * cores))
    times = {}
    with tempfile.TemporaryDirectory() as tmp:
        for key, workers in (("serial", 1), ("parallel", cores)):
            t0 = time.perf_counter()
            run_sweep(sweep, Path(tmp) / key, workers=workers)
            times[key] = time.perf_counter() - t0
        tables = {key: (Path(tmp) / key / "table.csv").read_text() for key in times}
    ratio = times["serial"] / times["parallel"]
    print(
        f"sweep of {len(sweep.cells)} cells x 2 s: 1 worker {times['serial']:.1f} s, "
        f"{cores} workers {times['parallel']:.1f} s: speed-up {ratio:.2f}x on {cores} cores "
        f"(ideal {cores}x); tables identical: {tables['serial'] == tables['parallel']}"
    )
    return {
        "sweep_1_worker_s": times["serial"],
        "sweep_all_cores_s": times["parallel"],
        "speedup": ratio,
    }


if __name__ == "__main__":
    main()
