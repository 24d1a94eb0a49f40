"""Per-step compute cost of every controller (not a test).

Usage::

    PYTHONPATH=src python benchmarks/bench_controllers.py [--steps 20000] [--nominal derived]

What is timed, and how, is :mod:`omni_mj.paper.cost` (the reproduction report's real-time claim uses
the same function). The paper's claim (§III.A) is that the full-weight RBF-NN SMC is too slow
for real time and SPAC fixes it; the ratio ``rbf_smc / spac`` is printed at the end.
"""

from __future__ import annotations

import argparse
import platform

import numpy as np

from omni_mj.paper.cost import controller_costs


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--dt", type=float, default=1e-3)
    ap.add_argument("--nominal", choices=["derived", "paper"], default="derived")
    args = ap.parse_args()

    print(
        f"controllers: {args.steps} steps × {args.repeats}, dt = {args.dt} s, nominal = "
        f"{args.nominal}; Python {platform.python_version()}, numpy {np.__version__}, "
        f"{platform.machine()}"
    )
    costs = controller_costs(
        steps=args.steps, repeats=args.repeats, dt=args.dt, nominal=args.nominal
    )
    print(f"{'controller':<18}{'median µs':>11}{'p90 µs':>9}")
    for label, c in costs.items():
        print(f"{label:<18}{c['median_us']:>11.1f}{c['p90_us']:>9.1f}")
    ratio = costs["rbf_smc"]["median_us"] / costs["spac"]["median_us"]
    print(f"ratio full-weight RBF / SPAC (median): {ratio:.2f}")


if __name__ == "__main__":
    main()
