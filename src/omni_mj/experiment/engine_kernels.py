"""The engine's per-step glue, compiled and written once over N rows: record the state, measure
(unwrapped heading, noise), hand the delayed, battery-clipped voltages to the plant, and screen
for a runaway (:mod:`omni_mj.experiment.engine` calls them; the Gymnasium env calls the same
ones with N = 1).

The recorded state is :attr:`~omni_mj.experiment.trace.BatchTrace.state`, ``[step, row, column]``.
Each step is written once, for one row (``*_row``: row ``i`` of the engine's arrays, row ``r`` of
the plant's: ``i`` in a batch, 0 in a row's own ``mjData``); the engine's compiled loop calls
those, the Python loop their loops over the rows, in a fixed order, so a row's numbers do not
depend on N or the other rows.
"""

from __future__ import annotations

import math

import numpy as np

from omni_mj.compiled import jit
from omni_mj.controllers.kernels import layout as lay
from omni_mj.experiment.sensing import NOISE_BLOCK
from omni_mj.experiment.trace import S_CONTACT, S_OMEGA, S_QPOS, S_QVEL, S_ROT, S_THETA, S_WHEEL
from omni_mj.sim.frames import quat2mat, world_rate
from omni_mj.sim.heading import unwrap, yaw


@jit
def observe_row(
    j: int,
    i: int,
    r: int,
    qpos: np.ndarray,
    qvel: np.ndarray,
    sens: np.ndarray,
    wheel_at: np.ndarray,
    contact_at: np.ndarray,
    state: np.ndarray,
) -> None:
    """Row ``i``'s state into trace step ``j`` of ``state`` (:data:`~omni_mj.experiment.trace.
    STATE_COLUMNS`) from row ``r`` of the data: the free joint's ``qpos[0:7]``, ``qvel[0:6]``,
    the base rotation, the world angular velocity ω = R ω_body, the wheel speeds and contacts
    (the sensors at ``wheel_at``, ``contact_at``)."""
    row = state[j, i]
    for c in range(7):
        row[S_QPOS + c] = qpos[r, c]
    for c in range(6):
        row[S_QVEL + c] = qvel[r, c]
    quat2mat(qpos[r, 3:7], row[S_ROT : S_ROT + 9])
    world_rate(row[S_ROT : S_ROT + 9], qvel[r, 3:6], row[S_OMEGA : S_OMEGA + 3])
    for c in range(4):
        row[S_WHEEL + c] = sens[r, wheel_at[c]]
        row[S_CONTACT + c] = sens[r, contact_at[c]]


@jit
def observe(
    j: int,
    qpos: np.ndarray,
    qvel: np.ndarray,
    sens: np.ndarray,
    wheel_at: np.ndarray,
    contact_at: np.ndarray,
    state: np.ndarray,
) -> None:
    """Every row's state into trace step ``j`` (:func:`observe_row`)."""
    for i in range(qpos.shape[0]):
        observe_row(j, i, i, qpos, qvel, sens, wheel_at, contact_at, state)


@jit
def measure_row(
    k: int,
    j: int,
    i: int,
    state: np.ndarray,
    heading: np.ndarray,
    noise: np.ndarray,
    ref: np.ndarray,
    inp: np.ndarray,
) -> None:
    """Step ``k``'s measurement and reference of row ``i`` into ``inp[i]`` (the packed inputs
    of the laws, :mod:`~omni_mj.controllers.kernels.layout`; the Gymnasium env's observation),
    from the state recorded at trace step ``j``.

    q = [X, Y, θ unwrapped] + noise, q̇ = [Ẋ, Ẏ, ω_z] (world) + noise, φ̇ + noise; ``noise``
    (10,) is the row's of this step, ``ref`` (9,) its reference (q_d, q̇_d, q̈_d). ``heading``
    (N, 2) holds each row's unwrapping state; the unwrapped θ is recorded in ``state[j]``.
    """
    row = state[j, i]
    yaw_now = yaw(row[S_QPOS + 3], row[S_QPOS + 4], row[S_QPOS + 5], row[S_QPOS + 6])
    theta = unwrap(k, yaw_now, heading[i], ref[2])
    row[S_THETA] = theta
    inp[i, lay.Q] = row[S_QPOS] + noise[0]
    inp[i, lay.Q + 1] = row[S_QPOS + 1] + noise[1]
    inp[i, lay.Q + 2] = theta + noise[2]
    inp[i, lay.QD] = row[S_QVEL] + noise[3]
    inp[i, lay.QD + 1] = row[S_QVEL + 1] + noise[4]
    inp[i, lay.QD + 2] = row[S_OMEGA + 2] + noise[5]
    for c in range(4):
        inp[i, lay.W + c] = row[S_WHEEL + c] + noise[6 + c]
    for a in range(9):
        inp[i, lay.R + a] = ref[a]


@jit
def measure(
    k: int,
    j: int,
    kr: int,
    state: np.ndarray,
    heading: np.ndarray,
    noise: np.ndarray,
    ref: np.ndarray,
    inp: np.ndarray,
) -> None:
    """Every row's measurement of step ``k`` (:func:`measure_row`): its noise from the block
    ``noise`` (NOISE_BLOCK, N, 10), row ``k % NOISE_BLOCK``; its reference ``ref[·, kr]`` of
    the references (N or 1, n, 9) (one row: shared by all)."""
    shared = ref.shape[0] == 1
    for i in range(inp.shape[0]):
        r = 0 if shared else i
        measure_row(k, j, i, state, heading, noise[k % NOISE_BLOCK, i], ref[r, kr], inp)


@jit
def actuate_row(
    k: int,
    i: int,
    r: int,
    command: np.ndarray,
    delay: np.ndarray,
    supply: np.ndarray,
    ctrl: np.ndarray,
) -> None:
    """Row ``i``'s voltages of step ``k`` into ``ctrl[r]``: those requested ``delay[i]`` steps
    ago (zeros before the first arrives), clipped to the battery ±``supply[i]`` (4,) [V]."""
    src = k - delay[i]
    for c in range(4):
        v = command[src, i, c] if src >= 0 else 0.0
        ctrl[r, c] = min(max(v, -supply[i, c]), supply[i, c])


@jit
def actuate(
    k: int, command: np.ndarray, delay: np.ndarray, supply: np.ndarray, ctrl: np.ndarray
) -> None:
    """Every row's voltages of step ``k`` into ``ctrl`` (:func:`actuate_row`)."""
    for i in range(ctrl.shape[0]):
        actuate_row(k, i, i, command, delay, supply, ctrl)


@jit
def screen_row(j: int, i: int, state: np.ndarray, limits: np.ndarray) -> bool:
    """Whether row ``i``'s state at trace step ``j`` may have run away (non-finite, tipped
    beyond the tilt limit, lifted off, out of the workspace, a wheel too fast); its thresholds
    are ``limits[i]`` = [cos tilt limit, max axle height, workspace half-width, max wheel
    speed], applied a hair early (:func:`~omni_mj.experiment.runaway.runaway` decides and says
    why)."""
    row = state[j, i]
    total, fast = row[S_OMEGA + 2], 0.0
    for c in range(13):  # qpos[0:7] and qvel[0:6]
        total += row[S_QPOS + c]
    for c in range(4):
        total += row[S_WHEEL + c]
        fast = max(fast, abs(row[S_WHEEL + c]))
    x, y, z, qx, qy = (
        row[S_QPOS],
        row[S_QPOS + 1],
        row[S_QPOS + 2],
        row[S_QPOS + 4],
        row[S_QPOS + 5],
    )
    cos_tilt = 1.0 - 2.0 * (qx * qx + qy * qy)
    flag = not math.isfinite(total) or cos_tilt < limits[i, 0] + 1e-9
    flag |= z > limits[i, 1] - 1e-9 or max(abs(x), abs(y)) > limits[i, 2] - 1e-6
    flag |= fast > limits[i, 3] * (1.0 - 1e-9)
    return flag


@jit
def screen(
    j: int, state: np.ndarray, limits: np.ndarray, active: np.ndarray, flags: np.ndarray
) -> bool:
    """Flag the active rows whose state at trace step ``j`` may have run away
    (:func:`screen_row`). Returns whether any row is flagged."""
    any_flag = False
    for i in range(flags.shape[0]):
        flags[i] = active[i] and screen_row(j, i, state, limits)
        any_flag |= flags[i]
    return any_flag


@jit
def settle_row(
    k: int,
    i: int,
    r: int,
    counts: np.ndarray,
    before: np.ndarray,
    status: np.ndarray,
    steps: np.ndarray,
    force: np.ndarray,
    force_at: int,
    actuator_force: np.ndarray,
) -> bool:
    """After step ``k`` of row ``i`` (row ``r`` of the plant's arrays): its steps done, its
    wheels' actuator forces (``force[r, force_at:force_at + 4]``) into ``actuator_force[k, i]``;
    returns whether its step failed (``status[r]``) or raised a MuJoCo warning (a counter of
    ``counts[r]`` above ``before[r]``, which is otherwise brought up to date; kept when it rose,
    so that the caller can name the warnings that did)."""
    steps[i] = k + 1
    for c in range(4):
        actuator_force[k, i, c] = force[r, force_at + c]
    raised = status[r] != 0
    for w in range(counts.shape[1]):
        raised |= counts[r, w] > before[r, w]
    if not raised:
        for w in range(counts.shape[1]):
            before[r, w] = counts[r, w]
    return raised


@jit
def settle(
    k: int,
    counts: np.ndarray,
    before: np.ndarray,
    status: np.ndarray,
    active: np.ndarray,
    steps: np.ndarray,
    force: np.ndarray,
    force_at: int,
    actuator_force: np.ndarray,
    bad: np.ndarray,
) -> bool:
    """After step ``k`` of the active rows (:func:`settle_row`): ``bad`` flags the rows whose
    step failed or warned. Returns whether any is bad."""
    any_bad = False
    for i in range(active.shape[0]):
        bad[i] = active[i] and settle_row(
            k, i, i, counts, before, status, steps, force, force_at, actuator_force
        )
        any_bad |= bad[i]
    return any_bad
