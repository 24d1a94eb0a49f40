"""The claim map's physics floor: what its run would cost if nothing but MuJoCo ran.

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
from collections.abc import Mapping
from typing import Any

import mujoco
import mujoco.rollout
import numpy as np

from omni_mj import resources
from omni_mj.experiment import config, runner
from omni_mj.paper.map.cells import MapCells

__all__ = ["REPLAY_SECONDS", "floor_sentence", "physics_steps", "replay_us"]

REPLAY_SECONDS = 5.0
"""Simulated seconds of the replay that :func:`replay_us` times (5000 physics steps)."""


def physics_steps(cells: MapCells, records: Mapping[str, Mapping[str, Any]]) -> int:
    """MuJoCo physics steps the distinct experiments among ``cells`` simulated, from their
    ``records`` (by cell id: each run's ``t_end`` [s] over the cell's physics step)."""
    total = 0
    for cell in cells.cells:
        record = records.get(cell.cell_id)
        if record is None or record.get("same_as", cell.cell_id) != cell.cell_id:
            continue  # not run, or run once as another cell
        if cell.document.get("plant", {}).get("backend", "mujoco") != "mujoco":
            continue
        h = float(cell.document["timing"]["physics_step"])
        ends = [m.get("t_end") for m in record.get("runs", {}).values()]
        total += sum(round(t / h) for t in ends if isinstance(t, (int, float)))
    return total


def replay_us(seconds: float = REPLAY_SECONDS, rounds: int = 3) -> float:
    """µs per physics step of an open-loop replay of SPAC's voltages (``paper_a_exact``,
    ``seconds`` long), the best of ``rounds``."""
    cfg = config.load(resources.experiments_dir() / "paper_a_exact.toml")
    spac = tuple(c for c in cfg.controllers if c.type == "spac")
    timing = dataclasses.replace(cfg.timing, duration=seconds)
    prepared = runner.prepare(dataclasses.replace(cfg, controllers=spac, timing=timing))
    run = runner.run_controller(prepared, spac[0])
    model, data, _ = runner.make_plant(prepared)
    kind = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty(mujoco.mj_stateSize(model, kind))
    mujoco.mj_getState(model, data, state, kind)
    control = np.repeat(run.voltage, cfg.timing.substeps, axis=0)[None]
    out = np.empty((1, control.shape[1], state.size))
    best = np.inf
    for _ in range(rounds):
        t0 = time.perf_counter()
        mujoco.rollout.rollout(model, data, state, control, state=out)
        best = min(best, (time.perf_counter() - t0) / control.shape[1] * 1e6)
    return float(best)


def floor_sentence(steps: int, us: float, workers: int, wall: float) -> tuple[float, str]:
    """The floor [s] of ``steps`` physics steps at ``us`` each on ``workers`` processes, and
    the sentence that sets the map's ``wall`` time [s] against it."""
    floor = steps * us * 1e-6 / workers
    return floor, (
        f"Its physics floor: {steps:,} MuJoCo physics steps of its distinct experiments × "
        f"{us:.1f} µs (an open-loop replay's step, measured before the run) ÷ {workers} "
        f"workers = {floor:.0f} s; the wall time is {wall / floor:.2f}× the floor."
    )
