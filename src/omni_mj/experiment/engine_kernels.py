"""The engine's per-step glue, compiled and written once over N rows: record the state, measure
(unwrapped heading, noise), hand the delayed, battery-clipped voltages to the plant, and screen
for a runaway (:mod:`omni_mj.experiment.engine` calls them; the Gymnasium env calls the same
ones with N = 1).

Trace arrays are indexed ``[step, row, …]`` (:class:`~omni_mj.experiment.trace.BatchTrace`).
Loops run in a fixed order per row, so a row's numbers do not depend on N or the other rows.
"""

from __future__ import annotations

import math

import numpy as np

from omni_mj.compiled import jit
from omni_mj.controllers.kernels import layout as lay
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
    base_qpos: np.ndarray,
    base_qvel: np.ndarray,
    base_rot: np.ndarray,
    omega: np.ndarray,
    wheel_speed: np.ndarray,
    wheel_contact: np.ndarray,
) -> None:
    """Every row's state into trace step ``j``: the free joint's ``qpos[0:7]``, ``qvel[0:6]``,
    the base rotation, the world angular velocity ω = R ω_body, the wheel speeds and contacts
    (the sensors at ``wheel_at``, ``contact_at``)."""
    for i in range(qpos.shape[0]):
        for c in range(7):
            base_qpos[j, i, c] = qpos[i, c]
        for c in range(6):
            base_qvel[j, i, c] = qvel[i, c]
        quat2mat(qpos[i, 3:7], base_rot[j, i])
        world_rate(base_rot[j, i], qvel[i, 3:6], omega[j, i])
        for c in range(4):
            wheel_speed[j, i, c] = sens[i, wheel_at[c]]
            wheel_contact[j, i, c] = sens[i, contact_at[c]]


@jit
def measure(
    k: int,
    j: int,
    base_qpos: np.ndarray,
    base_qvel: np.ndarray,
    omega: np.ndarray,
    wheel_speed: np.ndarray,
    theta_log: np.ndarray,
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
    the unwrapped θ goes into ``theta_log[j]``.
    """
    shared = ref.shape[0] == 1
    for i in range(inp.shape[0]):
        r = 0 if shared else i
        qp = base_qpos[j, i]
        theta = unwrap(k, yaw(qp[3], qp[4], qp[5], qp[6]), heading[i], ref[r, 2])
        theta_log[j, i] = theta
        inp[i, lay.Q], inp[i, lay.Q + 1] = qp[0] + noise[i, 0], qp[1] + noise[i, 1]
        inp[i, lay.Q + 2] = theta + noise[i, 2]
        inp[i, lay.QD] = base_qvel[j, i, 0] + noise[i, 3]
        inp[i, lay.QD + 1] = base_qvel[j, i, 1] + noise[i, 4]
        inp[i, lay.QD + 2] = omega[j, i, 2] + noise[i, 5]
        for c in range(4):
            inp[i, lay.W + c] = wheel_speed[j, i, c] + noise[i, 6 + c]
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
    j: int,
    base_qpos: np.ndarray,
    base_qvel: np.ndarray,
    omega: np.ndarray,
    wheel_speed: np.ndarray,
    limits: np.ndarray,
    active: np.ndarray,
    flags: np.ndarray,
) -> bool:
    """Flag the active rows whose state at trace step ``j`` may have run away (non-finite,
    tipped beyond the tilt limit, lifted off, out of the workspace, a wheel too fast); the
    thresholds per row are ``limits`` = [cos tilt limit, max axle height, workspace half-width,
    max wheel speed] (N, 4), applied a hair early (:func:`~omni_mj.experiment.engine.runaway`
    decides and says why). Returns whether any row is flagged."""
    any_flag = False
    for i in range(flags.shape[0]):
        flags[i] = False
        if not active[i]:
            continue
        qp, total = base_qpos[j, i], omega[j, i, 2]
        for c in range(7):
            total += qp[c]
        for c in range(6):
            total += base_qvel[j, i, c]
        fast = 0.0
        for c in range(4):
            total += wheel_speed[j, i, c]
            fast = max(fast, abs(wheel_speed[j, i, c]))
        cos_tilt = 1.0 - 2.0 * (qp[4] * qp[4] + qp[5] * qp[5])
        flag = not math.isfinite(total) or cos_tilt < limits[i, 0] + 1e-9
        flag |= qp[2] > limits[i, 1] - 1e-9 or max(abs(qp[0]), abs(qp[1])) > limits[i, 2] - 1e-6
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
