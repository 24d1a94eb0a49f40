"""The baselines (pid_ff, lqr, mpc; CTC beside them) on scenario A: tracking, voltages and
per-step compute time against the control period (not a test).

Usage::

    PYTHONPATH=src python benchmarks/bench_baselines.py [--duration 20] [--rounds 5]

Each controller runs ``experiments/paper_a_exact.toml`` (circle R = 1 m at 0.5 rad/s, 1 kHz,
24 V) alone with its default gains. Two compute times are printed:

- in the loop: the runner's ``compute_us`` of every step (wall clock around the law, with
  whatever else the machine ran at that moment);
- replayed: the run's own measurements and reference fed again, ``--rounds`` times, to a fresh
  controller (the same inputs, hence for the MPC the same QPs), each step timed on its own with
  the controllers interleaved, and each step's smallest time kept. Interference only ever makes a
  step slower, so this is the controller's own cost; its P99 still holds the MPC's costly
  solves (the transient's active constraints), which are the same QPs in every round.

For the MPC the replay also gives OSQP's ``update`` + ``solve`` time alone (``solve_us``).
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

from omni_mj import resources
from omni_mj.controllers import Measurement, Reference, make_controller
from omni_mj.experiment import config, pipeline, runner

NAMES = ("pid_ff", "lqr", "mpc", "ctc")


def _replay(name: str, prepared: runner.Prepared, run) -> dict[str, np.ndarray]:
    """One replay of ``run``'s inputs through a fresh controller: per-step compute time [µs]
    (and, for the MPC, its solver's ``update`` + ``solve`` time)."""
    ref = prepared.samples
    n = run.n_steps
    inputs = [
        (
            Measurement(run.q[k], run.qdot[k], run.wheel_speed[k]),
            Reference(ref.q[k], ref.qdot[k], ref.qddot[k]),
        )
        for k in range(n)
    ]
    dt = prepared.config.timing.control_period
    ctl = make_controller(name, prepared.nominal, dt)
    times, solve = np.empty(n), np.empty(n)
    clock, compute = time.perf_counter_ns, ctl.compute
    for k, (m, r) in enumerate(inputs):
        t0 = clock()
        compute(k * dt, m, r)
        times[k] = (clock() - t0) / 1e3
        if name == "mpc":
            solve[k] = ctl.solve_us
    return {"compute": times, "solve": solve} if name == "mpc" else {"compute": times}


def _p(x: np.ndarray) -> str:
    """``P50 / P99 / max`` of ``x``."""
    p50, p99 = np.percentile(x, [50, 99])
    return f"{p50:.0f} / {p99:.0f} / {np.max(x):.0f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--rounds", type=int, default=5)
    args, _ = ap.parse_known_args()
    cfg = config.load(resources.experiments_dir() / "paper_a_exact.toml")
    timing = dataclasses.replace(cfg.timing, duration=args.duration)
    ctrls = tuple(config.ControllerConfig(n, n, {}) for n in NAMES)
    cfg = dataclasses.replace(cfg, timing=timing, controllers=ctrls)
    prepared = runner.prepare(cfg)
    result = runner.run_experiment(cfg, prepared=prepared)
    metrics = pipeline.experiment_metrics(cfg, result.runs, prepared.gains)
    period_us = cfg.timing.control_period * 1e6
    vs = prepared.nominal.params.Vs
    print(
        f"scenario A, {args.duration:g} s, control period {period_us:g} µs, Vs = {vs:g} V; "
        f"compute P50 / P99 / max [µs], replay: best of {args.rounds} rounds per step"
    )
    head = (
        f"{'ctrl':<8}{'RMSE≥5s mm':>11}{'max|V| V':>10}{'max|Vreq| V':>12}{'sat %':>7}"
        f"{'in loop':>22}{'replayed':>22}"
    )
    print(head)
    replays: dict[str, dict[str, np.ndarray]] = {run.controller: {} for run in result.runs}
    for _ in range(args.rounds):  # one round of every controller, repeated: interleaved
        for run in result.runs:
            for key, arr in _replay(run.controller, prepared, run).items():
                best = replays[run.controller]
                best[key] = np.minimum(best[key], arr) if key in best else arr
    for run in result.runs:
        m = metrics[run.controller]
        rep = replays[run.controller]["compute"]
        print(
            f"{run.controller:<8}{m.position_rmse_after_settle * 1e3:>11.3f}"
            f"{np.abs(run.voltage).max():>10.3f}"
            f"{np.abs(run.diagnostics['voltage_request']).max():>12.2f}"
            f"{100 * m.saturation_fraction:>7.2f}"
            f"{_p(run.compute_us):>22}{_p(rep):>22}"
        )
        if "solve" in replays[run.controller]:
            status, count = np.unique(run.diagnostics["qp_status"], return_counts=True)
            print(
                f"{'':<8}OSQP update+solve (replayed) {_p(replays[run.controller]['solve'])} µs; "
                f"iterations {_p(run.diagnostics['qp_iter'])}; statuses "
                f"{ {int(s): int(c) for s, c in zip(status, count, strict=True)} }"
            )


if __name__ == "__main__":
    main()
