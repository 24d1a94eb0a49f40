"""The engine's per-step glue, compiled and written once over N rows: record the state, measure
(unwrapped heading, noise), hand the delayed, battery-clipped voltages to the plant, and screen
for a runaway (:mod:`omni_mj.experiment.engine` calls them; the Gymnasium env calls the same
ones with N = 1).

The recorded state is :attr:`~omni_mj.experiment.trace.BatchTrace.state`, ``[step, row, column]``.
Loops run in a fixed order per row, so a row's numbers do not depend on N or the other rows.
"""

from __future__ import annotations

import math

import numpy as np

from omni_mj.compiled import jit
from omni_mj.controllers.kernels import layout as lay
from omni_mj.experiment.trace import S_CONTACT, S_OMEGA, S_QPOS, S_QVEL, S_ROT, S_THETA, S_WHEEL
from omni_mj.sim.frames import quat2mat, world_rate
from omni_mj.sim.heading import unwrap, yaw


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
    """Every row's state into trace step ``j`` of ``state`` (:data:`~omni_mj.experiment.trace.
    STATE_COLUMNS`): the free joint's ``qpos[0:7]``, ``qvel[0:6]``, the base rotation, the world
    angular velocity ω = R ω_body, the wheel speeds and contacts (the sensors at ``wheel_at``,
    ``contact_at``)."""
    for i in range(qpos.shape[0]):
        row = state[j, i]
        for c in range(7):
            row[S_QPOS + c] = qpos[i, c]
        for c in range(6):
            row[S_QVEL + c] = qvel[i, c]
        quat2mat(qpos[i, 3:7], row[S_ROT : S_ROT + 9])
        world_rate(row[S_ROT : S_ROT + 9], qvel[i, 3:6], row[S_OMEGA : S_OMEGA + 3])
        for c in range(4):
            row[S_WHEEL + c] = sens[i, wheel_at[c]]
            row[S_CONTACT + c] = sens[i, contact_at[c]]


@jit
def measure(
    k: int,
    j: int,
    state: np.ndarray,
    heading: np.ndarray,
    noise: np.ndarray,
    ref: np.ndarray,
    inp: np.ndarray,
) -> None:
    """Step ``k``'s measurement and reference of every row into ``inp`` (N, 19) (the packed
    inputs of the laws, :mod:`~omni_mj.controllers.kernels.layout`; the Gymnasium env's
    observation), from the state recorded at trace step ``j``.

    q = [X, Y, θ unwrapped] + noise, q̇ = [Ẋ, Ẏ, ω_z] (world) + noise, φ̇ + noise; the noise
    of this step is ``noise`` (N, 10), the reference ``ref`` (N or 1, 9) that of step ``k``
    (q_d, q̇_d, q̈_d; one row shared by all). ``heading`` (N, 2) is each row's unwrapping state;
    the unwrapped θ is recorded in ``state[j]``.
    """
    shared = ref.shape[0] == 1
    for i in range(inp.shape[0]):
        r, row = 0 if shared else i, state[j, i]
        yaw_now = yaw(row[S_QPOS + 3], row[S_QPOS + 4], row[S_QPOS + 5], row[S_QPOS + 6])
        theta = unwrap(k, yaw_now, heading[i], ref[r, 2])
        row[S_THETA] = theta
        inp[i, lay.Q] = row[S_QPOS] + noise[i, 0]
        inp[i, lay.Q + 1] = row[S_QPOS + 1] + noise[i, 1]
        inp[i, lay.Q + 2] = theta + noise[i, 2]
        inp[i, lay.QD] = row[S_QVEL] + noise[i, 3]
        inp[i, lay.QD + 1] = row[S_QVEL + 1] + noise[i, 4]
        inp[i, lay.QD + 2] = row[S_OMEGA + 2] + noise[i, 5]
        for c in range(4):
            inp[i, lay.W + c] = row[S_WHEEL + c] + noise[i, 6 + c]
        for a in range(9):
            inp[i, lay.R + a] = ref[r, a]


@jit
def actuate(
    k: int, command: np.ndarray, delay: np.ndarray, supply: np.ndarray, ctrl: np.ndarray
) -> None:
    """Each row's voltages of step ``k`` into ``ctrl``: those requested ``delay[i]`` steps ago
    (zeros before the first arrives), clipped to the battery ±``supply`` (N, 4) [V]."""
    for i in range(ctrl.shape[0]):
        src = k - delay[i]
        for c in range(4):
            v = command[src, i, c] if src >= 0 else 0.0
            ctrl[i, c] = min(max(v, -supply[i, c]), supply[i, c])


@jit
def screen(
    j: int, state: np.ndarray, limits: np.ndarray, active: np.ndarray, flags: np.ndarray
) -> bool:
    """Flag the active rows whose state at trace step ``j`` may have run away (non-finite,
    tipped beyond the tilt limit, lifted off, out of the workspace, a wheel too fast); the
    thresholds per row are ``limits`` = [cos tilt limit, max axle height, workspace half-width,
    max wheel speed] (N, 4), applied a hair early (:func:`~omni_mj.experiment.runaway.runaway`
    decides and says why). Returns whether any row is flagged."""
    any_flag = False
    for i in range(flags.shape[0]):
        flags[i] = False
        if not active[i]:
            continue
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
        flags[i] = flag
        any_flag |= flag
    return any_flag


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
    """After step ``k`` of the active rows: their steps done, their wheels' actuator forces
    (``force[i, force_at:force_at + 4]``) into ``actuator_force[k]``, and ``bad`` flags the
    rows whose step failed (``status``) or raised a MuJoCo warning (a warning counter above
    ``before``, which is then brought up to date for the others). Returns whether any is bad."""
    any_bad = False
    for i in range(active.shape[0]):
        bad[i] = False
        if not active[i]:
            continue
        steps[i] = k + 1
        for c in range(4):
            actuator_force[k, i, c] = force[i, force_at + c]
        raised = status[i] != 0
        for w in range(counts.shape[1]):
            raised |= counts[i, w] > before[i, w]
        if raised:  # ``before`` kept: the caller names the warnings that rose
            bad[i] = any_bad = True
            continue
        for w in range(counts.shape[1]):
            before[i, w] = counts[i, w]
    return any_bad
