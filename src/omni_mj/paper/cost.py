"""Per-step compute cost of the controllers, measured apart from the simulation.

Used by ``make bench`` (``benchmarks/bench_controllers.py``) and by the reproduction report's
real-time claim (§III.B), so that both time the same thing. Inputs vary realistically: the
default circle ``q_d(t) = [cos 0.5t, sin 0.5t, 0]`` sampled at the control period, a pose that
starts at the paper's ``q(0) = [0.5, 0.5, 0.5]`` and converges to the reference with measurement
noise, and the no-slip wheel speeds ``φ̇ = g(θ) q̇ / r``. Measurements and references are built
before timing; each ``compute`` call is timed on its own with ``perf_counter_ns``.

Timing on a shared machine is noisy in one direction only (interference makes calls slower,
never faster), so :func:`controller_costs` runs the controllers interleaved, several times, and
keeps each one's smallest median.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from omni_mj.controllers import Controller, Measurement, Reference, make_controller
from omni_mj.robot import kinematics as kin
from omni_mj.robot.dynamics import ModelName, make_nominal
from omni_mj.robot.params import Params

VARIANTS: tuple[tuple[str, str, dict[str, Any]], ...] = (
    ("spac", "spac", {}),
    ("spac+ff+bl+leak", "spac", {"feedforward": True, "boundary_layer": 0.05, "leakage": 0.01}),
    ("rbf_smc", "rbf_smc", {}),
    ("tsmc", "tsmc", {}),
    ("ctc", "ctc", {}),
)
"""(label, controller, gains) timed by default: the paper's four and SPAC with every option."""


def make_inputs(steps: int, dt: float, seed: int = 0) -> list[tuple[Measurement, Reference]]:
    """A converging, noisy tracking run of the default circle (see the module docstring)."""
    rng = np.random.default_rng(seed)
    p = Params.table1()
    out = []
    e0 = np.array([0.5, 0.5, 0.5]) - np.array([1.0, 0.0, 0.0])
    w = 0.5
    for k in range(steps):
        t = k * dt
        qd = np.array([np.cos(w * t), np.sin(w * t), 0.0])
        qd_dot = np.array([-w * np.sin(w * t), w * np.cos(w * t), 0.0])
        qd_ddot = np.array([-w * w * np.cos(w * t), -w * w * np.sin(w * t), 0.0])
        decay = np.exp(-2.0 * t)
        q = qd + e0 * decay + rng.normal(0.0, 1e-3, 3)
        qdot = qd_dot - 2.0 * e0 * decay + rng.normal(0.0, 1e-2, 3)
        ws = kin.g(q[2], l=p.l, alpha=p.alpha) @ qdot / p.r + rng.normal(0.0, 0.05, 4)
        out.append((Measurement(q, qdot, ws), Reference(qd, qd_dot, qd_ddot)))
    return out


def time_controller(ctl: Controller, inputs: Sequence[tuple[Measurement, Reference]], dt: float,
                    warmup: int = 500,
                    clock: Callable[[], int] = time.perf_counter_ns) -> np.ndarray:  # fmt: skip
    """Per-call time [µs] of ``ctl.compute`` over ``inputs``, shape (len(inputs),): wall time,
    or with ``clock = time.thread_time_ns`` this thread's CPU time (which a busy machine does
    not inflate: the time the OS gives other processes is not counted)."""
    for k, (m, r) in enumerate(inputs[:warmup]):
        ctl.compute(k * dt, m, r)
    ctl.reset()
    times = np.empty(len(inputs))
    compute = ctl.compute
    for k, (m, r) in enumerate(inputs):
        t0 = clock()
        compute(k * dt, m, r)
        times[k] = clock() - t0
    return times / 1e3


def controller_costs(
    variants: Sequence[tuple[str, str, dict[str, Any]]] = VARIANTS,
    *,
    steps: int = 5000,
    repeats: int = 3,
    dt: float = 1e-3,
    nominal: ModelName = "derived",
    seed: int = 0,
) -> dict[str, dict[str, float]]:
    """Median and 90th percentile of the per-step compute time [µs] of each variant.

    Args:
        variants: ``(label, controller, gains)`` to time.
        steps: Timed steps per repeat (after a 500-step warm-up).
        repeats: Rounds, each timing every variant once (interleaved); each variant keeps the
            round with the smallest median.
        dt: Control period [s].
        nominal: Nominal model of the controllers (Table I parameters).
        seed: Seed of the measurement noise in the inputs.

    Returns:
        ``{label: {"median_us": …, "p90_us": …}}``.
    """
    model = make_nominal(nominal, Params.table1())
    inputs = make_inputs(steps, dt, seed)
    best: dict[str, dict[str, float]] = {}
    for _ in range(max(1, repeats)):
        for label, name, gains in variants:
            t = time_controller(make_controller(name, model, dt, gains), inputs, dt)
            med = float(np.median(t))
            if label not in best or med < best[label]["median_us"]:
                best[label] = {"median_us": med, "p90_us": float(np.percentile(t, 90))}
    return best
