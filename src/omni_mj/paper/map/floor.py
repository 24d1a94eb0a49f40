"""The claim map's time: its physics floor (what its run would cost if nothing but MuJoCo ran)
and the estimate printed before it runs (:func:`estimate_seconds`).

The floor is the MuJoCo physics steps the map's distinct experiments simulated (each run's
``t_end`` over its cell's physics step; a cell that is another cell's experiment ran once and
counts once) times the µs of one physics step of an open-loop replay (``mujoco.rollout`` of
the voltages a SPAC run of ``paper_a_exact`` applied, from the same state: the closed loop's
own physics with nothing around it), over the worker processes. The map's wall time over its
floor is then what the engine costs beyond the physics. The ``ode`` plant's cells step no
MuJoCo physics and count nothing: their time is on the wall's side of the ratio, so they can
only raise it.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Iterable, Mapping
from typing import Any

import mujoco
import mujoco.rollout
import numpy as np

from omni_mj import resources
from omni_mj.experiment import config, runner
from omni_mj.experiment.config import ControllerConfig
from omni_mj.paper.map.cells import MapCells
from omni_mj.sweep.plan import experiment_key
from omni_mj.sweep.spec import Cell

__all__ = [
    "ODE_STEP_COST_S",
    "REPLAY_SECONDS",
    "STEP_COST_S",
    "estimate_seconds",
    "floor_sentence",
    "physics_steps",
    "replay_step_us",
    "replay_us",
    "spac_prepared",
]

REPLAY_SECONDS = 5.0
"""Simulated seconds of the replay that :func:`replay_us` times (5000 physics steps)."""
STEP_COST_S = {"physics": 43e-6, "control": 3e-6}
"""Wall time per physics step and per control step of one controller's run in a batch of the
map, on each of 2 busy cores [s] (MuJoCo 4.1.0, the engine's compiled loop, an AMD EPYC): the
full map's cells of SPAC and TSMC, 20 s each, took a median 1.75 s of a worker at a 5 ms
control period and 1.68 s at 1 ms (predicted 1.84 s), 1.66 s at 2 ms (1.78 s), 3.44 s at
0.5 ms (3.68 s), 9.97 s at 0.2 ms (9.2 s): the physics step costs more where SPAC chatters
harder, within ± 9 % of these two costs. :func:`estimate_seconds` uses them (the full map:
1696 cells, 1312 distinct experiments, measured 32 min on 2 cores, 37 min with the
borderline cells' further seeds)."""
ODE_STEP_COST_S = 9.5e-6
"""Wall time per RK4 step (with its control step) of one controller's run on the ``ode``
backend, batched [s]: the map's ode cells took a median 1.9 s of a worker at 0.2 ms (20 s
runs)."""


def physics_steps(cells: Iterable[Cell], records: Mapping[str, Mapping[str, Any]]) -> int:
    """MuJoCo physics steps the distinct experiments among ``cells`` simulated, from their
    ``records`` (by cell id: each run's ``t_end`` [s] over the cell's physics step)."""
    total = 0
    for cell in cells:
        record = records.get(cell.cell_id)
        if record is None or record.get("same_as", cell.cell_id) != cell.cell_id:
            continue  # not run, or run once as another cell
        if cell.document.get("plant", {}).get("backend", "mujoco") != "mujoco":
            continue
        h = float(cell.document["timing"]["physics_step"])
        ends = [m.get("t_end") for m in record.get("runs", {}).values()]
        total += sum(round(t / h) for t in ends if isinstance(t, (int, float)))
    return total


def spac_prepared(seconds: float) -> tuple[runner.Prepared, ControllerConfig]:
    """``paper_a_exact`` with SPAC alone, ``seconds`` long, prepared; and SPAC's config."""
    cfg = config.load(resources.experiments_dir() / "paper_a_exact.toml")
    spac = tuple(c for c in cfg.controllers if c.type == "spac")
    timing = dataclasses.replace(cfg.timing, duration=seconds)
    return runner.prepare(dataclasses.replace(cfg, controllers=spac, timing=timing)), spac[0]


def replay_step_us(prepared: runner.Prepared, voltages: np.ndarray, out: np.ndarray) -> float:
    """µs per physics step of one ``mujoco.rollout`` replaying ``voltages`` (n, 4) from the
    run's start into ``out`` (1, n · substeps, full physics state)."""
    model, data, _ = runner.make_plant(prepared)
    kind = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty(mujoco.mj_stateSize(model, kind))
    mujoco.mj_getState(model, data, state, kind)
    control = np.repeat(voltages, prepared.config.timing.substeps, axis=0)[None]
    t0 = time.perf_counter()
    mujoco.rollout.rollout(model, data, state, control, state=out)
    return (time.perf_counter() - t0) / control.shape[1] * 1e6


def replay_us(seconds: float = REPLAY_SECONDS, rounds: int = 3) -> float:
    """µs per physics step of an open-loop replay of SPAC's voltages (``paper_a_exact``,
    ``seconds`` long), the best of ``rounds``."""
    prepared, spac = spac_prepared(seconds)
    voltages = runner.run_controller(prepared, spac).voltage
    n_state = mujoco.mj_stateSize(prepared.model, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    out = np.empty((1, len(voltages) * prepared.config.timing.substeps, n_state))
    return min(replay_step_us(prepared, voltages, out) for _ in range(rounds))


def floor_sentence(steps: int, us: float, workers: int, wall: float) -> tuple[float, str]:
    """The floor [s] of ``steps`` physics steps at ``us`` each on ``workers`` processes, and
    the sentence that sets the map's ``wall`` time [s] against it (none without steps)."""
    floor = steps * us * 1e-6 / workers
    if not floor:
        return floor, "It simulated no MuJoCo physics steps: it has no physics floor."
    return floor, (
        f"Its physics floor: {steps:,} MuJoCo physics steps of its distinct experiments × "
        f"{us:.1f} µs (an open-loop replay's step, measured before the run) ÷ {workers} "
        f"workers = {floor:.0f} s; the wall time is {wall / floor:.2f}× the floor."
    )


def estimate_seconds(cells: MapCells, n_controllers: int, workers: int) -> float:
    """Predicted wall time of running ``cells`` on ``workers`` free cores [s]
    (:data:`STEP_COST_S`, :data:`ODE_STEP_COST_S`; cells spread evenly over the workers; cells
    that are one experiment, :mod:`omni_mj.sweep.plan`, count once)."""
    total, seen = 0.0, set()
    for cell in cells.cells:
        key = experiment_key({"cell_id": cell.cell_id, "document": cell.document, "source": ""})
        if key in seen:
            continue
        seen.add(key)
        timing = cell.document["timing"]
        n_phys = timing["duration"] / timing["physics_step"]
        n_ctrl = timing["duration"] / timing["control_period"]
        if cell.document.get("plant", {}).get("backend") == "ode":
            total += n_controllers * n_phys * ODE_STEP_COST_S
        else:
            total += n_controllers * (
                n_phys * STEP_COST_S["physics"] + n_ctrl * STEP_COST_S["control"]
            )
    return total / workers
