"""The engine's compiled loop: one row's control periods without returning to Python.

When every law of an engine is a bundled compiled one and every plant a MuJoCo plant without
a battery schedule or a disturbance wrench (:func:`eligible`), the engine steps each row by
:func:`run_row`: the pipeline of :mod:`omni_mj.experiment.engine` — measure, the law
(:func:`~omni_mj.controllers.kernels.laws.dispatch`, timed by the monotonic clock), record,
actuate, the physics steps in the row's own ``mjData`` (:func:`omni_mj.sim.native.advance`),
observe, settle, screen — with the same kernels in the same order, so its numbers are the
Python loop's bit for bit. A row runs until the end of a segment (a block of the measurement
noise, or the engine's progress interval) or until something needs Python: the law gave
non-finite voltages, the plant warned, or the screen flagged a possible runaway (which
:func:`~omni_mj.experiment.runaway.runaway` then decides). Rows are independent, so the engine
runs them on its threads, each row a kernel call that holds no GIL.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import mujoco
import numpy as np

from omni_mj.compiled import jit
from omni_mj.controllers.batch import BatchLaw, CompiledLaw
from omni_mj.controllers.kernels import layout as lay
from omni_mj.controllers.kernels.laws import dispatch
from omni_mj.experiment.engine_kernels import (
    actuate_row,
    measure_row,
    observe_row,
    screen_row,
    settle_row,
)
from omni_mj.experiment.engine_rows import WARNING_COUNT, DataStepper, Row
from omni_mj.experiment.sensing import NOISE_BLOCK
from omni_mj.experiment.trace import packed_diagnostics
from omni_mj.sim import native
from omni_mj.sim.ode_plant import OdePlant

__all__ = [
    "STOP_LAW",
    "STOP_NONE",
    "STOP_PLANT",
    "STOP_SCREEN",
    "eligible",
    "plant_period",
    "run_row",
]

STOP_NONE, STOP_LAW, STOP_PLANT, STOP_SCREEN = 0, 1, 2, 3
"""Why :func:`run_row` returned: the segment's end; the law's voltages are not finite (the row
stops before they reach the plant); the plant warned or failed; the screen flagged the state."""

_RK4 = int(mujoco.mjtIntegrator.mjINT_RK4)


def eligible(rows: Sequence[Row], laws: Sequence[BatchLaw[object]]) -> bool:
    """Whether the compiled loop can step these rows and laws (see the module doc)."""
    return (
        native.AVAILABLE
        and all(isinstance(law, CompiledLaw) and law.compiled_loop for law in laws)
        and all(packed_diagnostics(law) for law in laws)
        and not any(isinstance(r.plant, OdePlant) for r in rows)
        and not any(r.plant.forces or r.plant.supply_changes for r in rows)
    )


@jit
def run_row(
    k0: int,
    k1: int,
    i: int,
    stride: int,
    plant: tuple,
    mj: tuple,
    sensing: tuple,
    law: tuple,
    record: tuple,
    loop: tuple,
) -> tuple[int, int]:
    """Control periods ``k0`` … ``k1 − 1`` of row ``i``.

    Args:
        k0, k1: The periods to run.
        i: The row (of the engine's and the trace's arrays).
        stride: Every ``stride``-th period's ``qpos`` is kept in ``frames``.
        plant: (addresses [mjModel*, mjData*], physics steps per period, RK4 or not).
        mj: The row's own ``mjData`` views (1, …): qpos, qvel, sensordata, ctrl,
            actuator_force, the warning counters, the status; then the wheel sensors', contact
            sensors' and first wheel actuator's indices.
        sensing: The rows' unwrapping states (N, 2), noise block (NOISE_BLOCK, N, 10),
            references (N or 1, n, 9) and packed inputs (N, 19), and the row's reference row.
        law: The row's packed inputs (1, 19), then :func:`~omni_mj.controllers.kernels.laws.
            dispatch`'s arguments after ``inp`` for the row ((1, …) views).
        record: The trace's state, command, actuator force, compute time [µs] and frames; the
            law's ``out`` log and its saturation flags' log, and the row's row in them.
        loop: Delay [periods], battery [V], runaway limits, steps done (N rows), and the row's
            warning counters before (1, …).

    Returns:
        ``(why, k)``: :data:`STOP_NONE` and ``k1``, or the reason and the period it stopped in.
    """
    qpos = mj[0]
    heading, noise, ref, inp, r = sensing
    one, code, model, given, gains, centres, neg_inv_2b2, state, first, out, saturated = law
    states, command, actuator_force, compute_us, frames, out_log, saturated_log, m = record
    delay, supply, limits, steps, before = loop
    for k in range(k0, k1):
        measure_row(k, k, i, states, heading, noise[k % NOISE_BLOCK, i], ref[r, k], inp)
        if k % stride == 0:
            f = k // stride
            for c in range(qpos.shape[1]):
                frames[f, i, c] = qpos[0, c]
        t0 = native.clock_ns()
        dispatch(code, one, model, given, gains, centres, neg_inv_2b2, state, first, out, saturated)
        compute_us[k, i] = (native.clock_ns() - t0) * 1e-3
        for c in range(out.shape[1]):
            out_log[k, m, c] = out[0, c]
        finite = True
        for c in range(4):
            v = out[0, lay.V + c]
            command[k, i, c] = v
            saturated_log[k, m, c] = saturated[0, c]
            finite &= math.isfinite(v)
        if not finite:
            return STOP_LAW, k
        why = plant_period(
            k, k + 1, i, plant, mj, command, delay, supply, steps, before, actuator_force,
            states, limits,
        )  # fmt: skip
        if why != STOP_NONE:
            return why, k
    return STOP_NONE, k1


@jit
def plant_period(
    k: int,
    j: int,
    i: int,
    plant: tuple,
    mj: tuple,
    command: np.ndarray,
    delay: np.ndarray,
    supply: np.ndarray,
    steps: np.ndarray,
    before: np.ndarray,
    actuator_force: np.ndarray,
    states: np.ndarray,
    limits: np.ndarray,
) -> int:
    """The plant's side of period ``k`` of row ``i`` in its own data (``plant`` and ``mj`` as
    :func:`run_row` takes them): the voltages of ``command[k − delay[i], i]`` clipped to the
    battery, the physics steps, the state into trace step ``j``, the plant's warnings and the
    screen. Returns :data:`STOP_NONE`, :data:`STOP_PLANT` or :data:`STOP_SCREEN`."""
    address, substeps, rk4 = plant
    qpos, qvel, sens, ctrl, force, counts, status, wheel_at, contact_at, force_at = mj
    actuate_row(k, i, 0, command, delay, supply, ctrl)
    native.advance(address[0], address[1], substeps, rk4)
    observe_row(j, i, 0, qpos, qvel, sens, wheel_at, contact_at, states)
    if settle_row(k, i, 0, counts, before, status, steps, force, force_at, actuator_force):
        return STOP_PLANT
    if screen_row(j, i, states, limits):
        return STOP_SCREEN
    return STOP_NONE


def plant_of(
    model: mujoco.MjModel, data: mujoco.MjData, substeps: int
) -> tuple[np.ndarray, int, bool]:
    """``run_row``'s and ``plant_period``'s ``plant``: the addresses, the physics steps per
    period, whether the integrator is RK4."""
    rk4 = int(model.opt.integrator) == _RK4
    return native.addresses(model, data), substeps, rk4


def row_plant(row: Row, substeps: int) -> tuple[np.ndarray, int, bool]:
    """``run_row``'s ``plant`` of a row."""
    return plant_of(row.model, row.data, substeps)


def row_data(stepper: DataStepper, ids: tuple[np.ndarray, np.ndarray, int]) -> tuple:
    """``run_row``'s ``mj`` of a row's own data."""
    b = stepper
    return (
        b.bind("qpos"), b.bind("qvel"), b.bind("sensordata"), b.bind("ctrl"),
        b.bind("actuator_force"), b.warning[:, :, WARNING_COUNT], b.status, *ids,
    )  # fmt: skip


def law_row(law: CompiledLaw[object], j: int, inp: np.ndarray) -> tuple:
    """``run_row``'s ``law`` of row ``j`` of ``law``, whose packed inputs are ``inp`` (1, 19):
    (1, …) views of its arrays."""
    gains, centres, neg_inv_2b2, state, first = law.kernel_args()
    one = slice(j, j + 1)
    return (
        inp, law.code, law.model[one], law.given[one], gains[one], centres, neg_inv_2b2,
        state[one], first[one], law.out[one], law.allocation.saturated[one],
    )  # fmt: skip


def segments(n: int, tick: int | None) -> list[tuple[int, int]]:
    """The periods 0 … n − 1 cut at every noise block and, with ``tick``, every ``tick``."""
    cuts = set(range(0, n, NOISE_BLOCK)) | (set(range(0, n, tick)) if tick else set())
    edges = sorted(cuts | {n})
    return list(itertools.pairwise(edges))
