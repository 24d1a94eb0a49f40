"""A dm_control ``Task`` for trajectory tracking, and the ``control.Environment`` over the plant.

Any dm_env agent can drive the testbed through :func:`make_environment`: observations are the
measurable state (``q``, ``qdot``, ``wheel_speed``; plus the reference), the action is the four
terminal voltages [V], and the control period is a whole multiple of the physics step
(dm_control checks the ratio; :mod:`omni_mj.experiment.config` checks it first with a clearer
message).
"""

from __future__ import annotations

import collections

import mujoco
import numpy as np
from dm_control.rl import control
from dm_env import specs

from omni_mj.sim.disturbances import DisturbanceConfig, ForceConfig
from omni_mj.sim.physics import OmniPhysics
from omni_mj.sim.references import Trajectory


def force_at(force: ForceConfig, t: float) -> np.ndarray:
    """Wrench [Fx, Fy, Mz] of one disturbance at time t, shape (3,)."""
    value = np.asarray(force.value, dtype=float)
    if force.kind == "constant":
        return value
    if t < force.start:
        return np.zeros(3)
    if force.kind == "step":
        return value
    if force.kind == "impulse":
        return value if t < force.start + force.width else np.zeros(3)
    return value * np.sin(2.0 * np.pi * force.frequency * (t - force.start))


class TrackingTask(control.Task):
    """Track ``reference`` from the initial pose ``q0``, with external disturbances.

    Args:
        reference: The trajectory q_d(t).
        q0: Initial pose [X, Y, θ].
        disturbances: External wrenches and supply-voltage changes (noise and delay are the
            runner's: they belong to the sensing and actuation chain, not to the plant).

    A supply-voltage change clips the voltages inside the step (:meth:`before_step`); the model's
    ``actuator_ctrlrange``, and so :meth:`action_spec`, keep the nominal range throughout (the
    dm_env contract: a spec does not change during or between episodes).

    Attributes:
        applied_supply: The battery voltage Vs of the last step, per motor [V], shape (4,).
    """

    def __init__(
        self,
        reference: Trajectory,
        q0: tuple[float, float, float],
        disturbances: DisturbanceConfig | None = None,
    ) -> None:
        super().__init__()
        self.reference = reference
        self.q0 = np.asarray(q0, dtype=float)
        self.disturbances = disturbances or DisturbanceConfig()
        self._base = -1
        self._vs0: np.ndarray | None = None
        self.applied_supply = np.full(4, np.nan)
        self._ref_time = float("nan")
        self._ref: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    def reference_at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q_d, q̇_d, q̈_d at time t (evaluated once per time: reward and observation share it)."""
        if t != self._ref_time or self._ref is None:
            self._ref_time, self._ref = t, self.reference(t)
        return self._ref

    def initialize_episode(self, physics: OmniPhysics) -> None:
        """Home keyframe, then the base moved and turned to q0 (wheels at rest)."""
        m, d = physics.model.ptr, physics.data.ptr
        mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
        x, y, th = self.q0
        d.qpos[0:2] = (x, y)
        d.qpos[3:7] = (np.cos(th / 2), 0.0, 0.0, np.sin(th / 2))
        self._base = m.body("base").id
        if self._vs0 is None:  # the battery of the model as built
            self._vs0 = m.actuator_ctrlrange[:, 1].copy()
        if any(v > self._vs0.min() for _, v in self.disturbances.supply_voltage_changes):
            # A battery above the nominal range: MuJoCo's clamp to ctrlrange would cut it, so
            # before_step's clip to the scheduled Vs is the only one.
            m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CLAMPCTRL)

    def supply_voltage(self, t: float) -> np.ndarray:
        """The battery voltage Vs at time t [s], per motor [V], shape (4,)."""
        if self._vs0 is None:
            raise RuntimeError("supply_voltage before initialize_episode")
        vs = self._vs0
        for t_change, value in self.disturbances.supply_voltage_changes:
            if t >= t_change:
                vs = np.full(4, value)
        return vs

    def before_step(self, action: np.ndarray, physics: OmniPhysics) -> None:
        """Apply the voltages (clipped to the battery's Vs of this period), the external
        wrench and the battery voltage of this period."""
        t = physics.data.time
        d = physics.data.ptr
        vs = self.supply_voltage(t)
        self.applied_supply = vs
        d.ctrl[:] = np.clip(action, -vs, vs)
        wrench = np.zeros(3)
        for force in self.disturbances.forces:
            wrench += force_at(force, t)
        # xfrc_applied acts at the base body's centre of mass; the wrench is meant at the whole
        # robot's (the wheels shift it by a few mm), so add the moment of that offset.
        dx, dy = d.subtree_com[self._base, 0:2] - d.xipos[self._base, 0:2]
        d.xfrc_applied[self._base, 0:2] = wrench[0:2]
        d.xfrc_applied[self._base, 5] = wrench[2] + dx * wrench[1] - dy * wrench[0]

    def get_observation(self, physics: OmniPhysics) -> collections.OrderedDict:
        """The measurable state and the reference at the current time."""
        q_d, qdot_d, qddot_d = self.reference_at(physics.data.time)
        return collections.OrderedDict(
            q=physics.pose(),
            qdot=physics.velocity(),
            wheel_speed=physics.wheel_speeds(),
            q_ref=q_d,
            qdot_ref=qdot_d,
            qddot_ref=qddot_d,
        )

    def get_reward(self, physics: OmniPhysics) -> float:
        """Negative position-tracking error norm [m] (for RL agents; not used by the runner)."""
        q_d, _, _ = self.reference_at(physics.data.time)
        dx, dy = q_d[0] - physics.data.qpos[0], q_d[1] - physics.data.qpos[1]
        return -float(np.hypot(dx, dy))

    def action_spec(self, physics: OmniPhysics) -> specs.BoundedArray:
        """Four terminal voltages within the actuators' nominal control range (a scheduled
        battery voltage clips inside the step instead)."""
        lo, hi = physics.model.actuator_ctrlrange[:, 0], physics.model.actuator_ctrlrange[:, 1]
        return specs.BoundedArray((4,), np.float64, lo, hi, name="voltage")


def make_environment(
    model: mujoco.MjModel,
    task: TrackingTask,
    control_period: float,
    duration: float = float("inf"),
) -> control.Environment:
    """A dm_env environment over ``model`` stepping ``control_period`` per action.

    Raises:
        ValueError: From dm_control if ``control_period`` is not a whole multiple of the
            model's timestep.
    """
    physics = OmniPhysics.from_mj_model(model)
    return control.Environment(physics, task, time_limit=duration, control_timestep=control_period)
