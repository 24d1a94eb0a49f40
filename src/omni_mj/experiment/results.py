"""Results of a closed-loop run: data first; metrics, figures and Rerun logging consume it."""

from __future__ import annotations

import dataclasses
from typing import Literal

import numpy as np

Status = Literal["completed", "diverged", "failed", "interrupted"]
"""How a run ended: to its duration; stopped by the plant's state (a runaway, a MuJoCo
warning); stopped by its controller breaking the contract (:mod:`omni_mj.controllers.
contract`: it raised, or returned what it may not); by the user (Ctrl-C)."""

SAMPLED_FIELDS = (
    "t",
    "q",
    "qdot",
    "q_ref",
    "qdot_ref",
    "qddot_ref",
    "wheel_speed",
    "voltage",
    "torque",
    "current",
    "slip",
    "compute_us",
    "supply_voltage",
    "wheel_contact",
    "tilt",
)
"""Fields of :class:`RunResult` sampled once per logged control step (first axis N)."""


@dataclasses.dataclass
class RunResult:
    """Everything one controller's run produced, sampled once per control period.

    All arrays share the first axis ``N`` (number of control steps taken). Row ``k`` holds the
    state at ``t[k]`` (noise-free truth: q, q̇, φ̇, slip, the playback qpos), the reference at
    ``t[k]``, the controller's internals computed from the (noisy) measurement at ``t[k]``, the
    voltage the plant applied during ``[t[k], t[k] + control_period)`` (after any actuation
    delay and clipping to the battery), and the motor torque and current at the end of that
    period (the last physics substep; NaN if MuJoCo reset the state there).

    Attributes:
        controller: Controller label (unique within one experiment), e.g. ``"spac"``.
        t: Times [s], shape (N,).
        q: True pose [X, Y, θ] [m, m, rad], shape (N, 3); θ is unwrapped (continuous).
        qdot: True world-frame velocity [m/s, m/s, rad/s], shape (N, 3).
        q_ref: Reference pose, shape (N, 3).
        qdot_ref: Reference velocity, shape (N, 3).
        qddot_ref: Reference acceleration, shape (N, 3).
        wheel_speed: True wheel speeds φ̇ [rad/s], shape (N, 4).
        voltage: Terminal voltages applied [V], shape (N, 4) (after delay and clipping).
        supply_voltage: Battery voltage Vs during the period [V], shape (N,).
        wheel_contact: 1.0 where the wheel touches the floor (its ``wheel{k}_contact`` sensor
            reads a contact), 0.0 where it does not, shape (N, 4); NaN if unknown (runs made
            by hand). The ode plant has all four down by construction.
        tilt: Chassis tilt, the angle between the base z axis and the vertical [rad], shape
            (N,) (0 for the ode plant; NaN if unknown).
        torque: Wheel-axle torques produced by the motors [N m], shape (N, 4).
        current: Armature currents [A], shape (N, 4).
        slip: Wheel slip speed [m/s] (rim speed minus ground speed of the contact point along
            the rolling direction), shape (N, 4).
        qpos: Full MuJoCo ``qpos`` for 3D playback, decimated to the recording frame rate,
            shape (F, nq).
        qpos_t: Times of the ``qpos`` rows [s], shape (F,).
        diagnostics: Controller internals, each of shape (N, ...) (e.g. ``"s"`` (N, 3),
            ``"T"`` (N, 3), ``"phi_hat"`` (N,)).
        compute_us: Wall-clock controller compute time per step [µs], shape (N,).
        control_period: Control period [s].
        status: ``"completed"``, ``"diverged"``, ``"failed"`` or ``"interrupted"``
            (:data:`Status`).
        reason: Why the run stopped early ("" when completed), one line.
        wall_time: Wall-clock duration of the simulation loop [s].
        traceback: The full traceback of what a failed run's controller raised ("" if none).
    """

    controller: str
    t: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    q_ref: np.ndarray
    qdot_ref: np.ndarray
    qddot_ref: np.ndarray
    wheel_speed: np.ndarray
    voltage: np.ndarray
    torque: np.ndarray
    current: np.ndarray
    slip: np.ndarray
    qpos: np.ndarray
    qpos_t: np.ndarray
    diagnostics: dict[str, np.ndarray]
    compute_us: np.ndarray
    control_period: float
    status: Status = "completed"
    reason: str = ""
    wall_time: float = 0.0
    traceback: str = ""
    supply_voltage: np.ndarray | None = None
    wheel_contact: np.ndarray | None = None
    tilt: np.ndarray | None = None

    def __post_init__(self) -> None:
        n = len(self.t)
        if self.supply_voltage is None:  # runs made by hand (tests, other tools): unknown Vs
            self.supply_voltage = np.full(n, np.nan)
        if self.wheel_contact is None:  # ... or files saved before contact was recorded
            self.wheel_contact = np.full((n, 4), np.nan)
        if self.tilt is None:
            self.tilt = np.full(n, np.nan)

    def truncated(self, n: int) -> RunResult:
        """The first ``n`` samples (a run as it would be had it stopped after n steps)."""
        keep = self.qpos_t <= (self.t[n - 1] if n else -1.0)
        return dataclasses.replace(
            self,
            **{name: getattr(self, name)[:n] for name in SAMPLED_FIELDS},
            qpos=self.qpos[keep],
            qpos_t=self.qpos_t[keep],
            diagnostics={k: v[:n] for k, v in self.diagnostics.items()},
        )

    @property
    def e(self) -> np.ndarray:
        """Tracking error e = q_d − q (eq. 9), shape (N, 3)."""
        return self.q_ref - self.q

    @property
    def wheels_down(self) -> np.ndarray:
        """Number of wheels touching the floor per step, shape (N,) (NaN if unknown)."""
        return np.asarray(self.wheel_contact, dtype=float).sum(axis=1)

    @property
    def n_steps(self) -> int:
        """Number of control steps recorded."""
        return int(self.t.shape[0])
