"""Per-step compute cost of every controller (not a test).

Usage::

    PYTHONPATH=src python benchmarks/bench_controllers.py [--steps 20000] [--nominal derived]

Inputs vary realistically: the default circle ``q_d(t) = [cos 0.5t, sin 0.5t, 0]`` sampled at
1 kHz, a pose that starts at the paper's ``q(0) = [0.5, 0.5, 0.5]`` and converges to it with
measurement noise, and the no-slip wheel speeds ``φ̇ = g(θ) q̇ / r``. Measurements and references
are built before timing; each ``compute`` call is timed on its own with ``perf_counter_ns`` and
the median (and 90th percentile) over all steps is reported, after a warm-up.

The paper's claim (§III.A) is that the full-weight RBF-NN SMC is too slow for real time and SPAC
fixes it; the ratio ``rbf_smc / spac`` is printed at the end.
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np

from omni_mj import kinematics as kin
from omni_mj.controllers import Measurement, Reference, make_controller
from omni_mj.dynamics import make_nominal
from omni_mj.params import Params

VARIANTS: list[tuple[str, str, dict]] = [
    ("spac", "spac", {}),
    ("spac+ff+bl+leak", "spac", {"feedforward": True, "boundary_layer": 0.05, "leakage": 0.01}),
    ("rbf_smc", "rbf_smc", {}),
    ("tsmc", "tsmc", {}),
    ("ctc", "ctc", {}),
]


def make_inputs(steps: int, dt: float, seed: int = 0) -> list[tuple[Measurement, Reference]]:
    """A converging, noisy tracking run of the default circle (see module docstring)."""
    rng = np.random.default_rng(seed)
    p = Params.table1()
    out = []
    e0 = np.array([0.5, 0.5, 0.5]) - np.array([1.0, 0.0, 0.0])
    for k in range(steps):
        t = k * dt
        w = 0.5
        qd = np.array([np.cos(w * t), np.sin(w * t), 0.0])
        qd_dot = np.array([-w * np.sin(w * t), w * np.cos(w * t), 0.0])
        qd_ddot = np.array([-w * w * np.cos(w * t), -w * w * np.sin(w * t), 0.0])
        decay = np.exp(-2.0 * t)
        q = qd + e0 * decay + rng.normal(0.0, 1e-3, 3)
        qdot = qd_dot - 2.0 * e0 * decay + rng.normal(0.0, 1e-2, 3)
        ws = kin.g(q[2], l=p.l, alpha=p.alpha) @ qdot / p.r + rng.normal(0.0, 0.05, 4)
        out.append((Measurement(q, qdot, ws), Reference(qd, qd_dot, qd_ddot)))
    return out


def time_controller(ctl, inputs, dt: float, warmup: int = 500) -> np.ndarray:
    """Per-call wall time [µs] of ``ctl.compute`` over ``inputs``."""
    for k, (m, r) in enumerate(inputs[:warmup]):
        ctl.compute(k * dt, m, r)
    ctl.reset()
    times = np.empty(len(inputs))
    clock = time.perf_counter_ns
    compute = ctl.compute
    for k, (m, r) in enumerate(inputs):
        t0 = clock()
        compute(k * dt, m, r)
        times[k] = clock() - t0
    return times / 1e3


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--dt", type=float, default=1e-3)
    ap.add_argument("--nominal", choices=["derived", "paper"], default="derived")
    args = ap.parse_args()

    nominal = make_nominal(args.nominal, Params.table1())
    inputs = make_inputs(args.steps, args.dt)
    print(
        f"controllers: {args.steps} steps, dt = {args.dt} s, nominal = {args.nominal}; "
        f"Python {platform.python_version()}, numpy {np.__version__}, {platform.machine()}"
    )
    print(f"{'controller':<18}{'median µs':>11}{'p90 µs':>9}")
    med: dict[str, float] = {}
    for label, name, gains in VARIANTS:
        ctl = make_controller(name, nominal, args.dt, gains)
        t = time_controller(ctl, inputs, args.dt)
        med[label] = float(np.median(t))
        print(f"{label:<18}{med[label]:>11.1f}{np.percentile(t, 90):>9.1f}")
    print(f"ratio full-weight RBF / SPAC (median): {med['rbf_smc'] / med['spac']:.2f}")


if __name__ == "__main__":
    main()
