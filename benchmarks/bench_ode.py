"""The ``ode`` plant's cost: CPU µs per RK4 step per run, alone and in a batch.

Reports, for the claim map's ladder cells (``plant.backend = "ode"``, 0.2 ms, SPAC and TSMC on
scenario A, the 24 V battery):

* the integrator alone: one RK4 step of one state (``robot.ode.rk4_step``'s arithmetic through
  a one-row :class:`~omni_mj.robot.ode.BatchRK4`) and of 32 states at once, per state;
* a whole run's CPU time per physics step (the loop, the controller and the RK4 step), alone
  (``runner.run_experiment``) and with 16 cells × 2 controllers = 32 rows in one batch
  (``batched.run_batched``), where the installation batches ode cells.
"""

from __future__ import annotations

import time
import tomllib

import numpy as np

from omni_mj import resources
from omni_mj.experiment import batched, config, runner
from omni_mj.robot import ode
from omni_mj.robot.dynamics import DerivedModel
from omni_mj.sim import plant
from omni_mj.sim.model_params import params_from_model

DURATION = 0.4
"""Simulated seconds per run [s] (2000 steps at 0.2 ms)."""
PERIOD = 0.0002


def _cfg(seed: int) -> config.ExperimentConfig:
    path = resources.experiments_dir() / "paper_a_exact.toml"
    doc = tomllib.loads(path.read_text(encoding="utf-8"))
    doc["plant"] = {"backend": "ode"}
    doc["timing"].update(duration=DURATION, control_period=PERIOD, physics_step=PERIOD)
    doc["metrics"]["settle_time"] = DURATION / 2
    doc["controllers"] = [c for c in doc["controllers"] if c["type"] in ("spac", "tsmc")]
    doc["initial"]["q"] = [0.5 + 0.01 * seed, 0.5, 0.5]
    doc["seed"] = seed
    return config.parse(doc, str(path))


def bench_integrator(rows: int, repeats: int = 2000) -> float:
    """CPU µs per RK4 step per state, ``rows`` states stepped at once."""
    model = DerivedModel(params_from_model(plant.load_model("nominal")))
    rk4 = ode.BatchRK4([model] * rows)
    x = np.tile([0.1, -0.2, 0.3, 0.2, -0.1, 1.5, 0, 0, 0, 0], (rows, 1)).astype(float)
    volts, wrench = np.tile([6.0, -3.0, 4.0, -5.0], (rows, 1)), np.zeros((rows, 3))
    c0 = time.process_time()
    for _ in range(repeats):
        x = rk4.step(x, volts, wrench, 1e-4)
    return (time.process_time() - c0) * 1e6 / repeats / rows


def bench_runs(cells: int) -> tuple[float, float]:
    """CPU µs per physics step per run: alone, and ``cells`` cells × 2 controllers batched."""
    prepared = [runner.prepare(_cfg(s)) for s in range(cells)]
    steps = round(DURATION / PERIOD)
    c0 = time.process_time()
    for p in prepared[:2]:
        runner.run_experiment(p.config, prepared=p)
    alone = (time.process_time() - c0) * 1e6 / (2 * 2 * steps)
    if not batched.batchable(prepared[0]):
        return alone, float("nan")
    c0 = time.process_time()
    batched.run_batched(prepared)
    together = (time.process_time() - c0) * 1e6 / (2 * cells * steps)
    return alone, together


def main() -> None:
    """Print the numbers."""
    for rows in (1, 32):
        print(f"RK4 step, {rows:2d} states at once: {bench_integrator(rows):7.1f} µs CPU per state")
    alone, together = bench_runs(16)
    print(f"ode run (0.2 ms, SPAC/TSMC), alone:         {alone:7.1f} µs CPU per step per run")
    print(f"ode run (0.2 ms, SPAC/TSMC), 32-row batch:  {together:7.1f} µs CPU per step per run")


if __name__ == "__main__":
    main()
