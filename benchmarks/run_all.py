"""`make bench`: every benchmark of the project, one after the other (benchmarks, not tests)."""

from __future__ import annotations

import importlib
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

MODULES = [
    "model_report",
    "bench_step",
    "bench_controllers",
    "bench_baselines",
    "bench_closed_loop",
    "bench_engine",
    "bench_sweep",
    "bench_ode",
]

if __name__ == "__main__":
    for name in MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name != name:
                raise
            print(f"[{name}: not present]")
            continue
        print(f"== {name}")
        module.main()
