"""A dm_control ``Task`` for trajectory tracking, and the ``control.Environment`` over the plant.

Any dm_env agent can drive the testbed through :func:`make_environment`: observations are the
measurable state (``q``, ``qdot``, ``wheel_speed``; plus the reference), the action is the four
terminal voltages [V], and the control period is a whole multiple of the physics step
(dm_control checks the ratio; :mod:`omni_mj.experiment.config` checks it first with a clearer
message). The headings ``q[2]`` and ``q_ref[2]`` are continuous across ±π within an episode
(:class:`omni_mj.sim.heading.ContinuousHeading`, as the runner reports θ): the first ``q[2]`` on
the 2π-branch nearest the reference's heading at t = 0. :func:`make_environment` has no time
limit unless given one; :func:`omni_mj.experiment.environment.tracking_environment` builds the
Environment of an experiment, limited to its duration. What happens to the plant in a period is
:class:`omni_mj.sim.plant_step.PlantStep`'s, the same code the experiment runner steps:
``before_step`` applies its inputs and :meth:`OmniPhysics.step` runs its substeps.
"""

from __future__ import annotations

import collections

import mujoco
import numpy as np
from dm_control.rl import control
from dm_env import specs

from omni_mj import checks
from omni_mj.sim.disturbances import DisturbanceConfig
from omni_mj.sim.heading import ContinuousHeading, yaw
from omni_mj.sim.physics import OmniPhysics
from omni_mj.sim.plant_step import PlantStep, force_at, place
from omni_mj.sim.references import Trajectory

__all__ = ["TrackingTask", "force_at", "make_environment"]


class TrackingTask(control.Task):
    """Track ``reference`` from the initial pose ``q0``, with external disturbances.

    Args:
        reference: The trajectory q_d(t).
        q0: Initial pose [X, Y, θ].
        disturbances: External wrenches and supply-voltage changes (noise and delay are the
            runner's: they belong to the sensing and actuation chain, not to the plant).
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
        self._plant: PlantStep | None = None
        self._ref_time = float("nan")
        self._ref: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._theta, self._theta_ref = ContinuousHeading(), ContinuousHeading()
        self._first_observation = True

    def reference_at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q_d, q̇_d, q̈_d at time t (evaluated once per time: reward and observation share it)."""
        if t != self._ref_time or self._ref is None:
            self._ref_time, self._ref = t, self.reference(t)
        return self._ref

    def initialize_episode(self, physics: OmniPhysics) -> None:
        """Home keyframe, then the base moved and turned to q0 (wheels at rest)."""
        m, d = physics.model.ptr, physics.data.ptr
        place(m, d, self.q0)
        self._first_observation = True  # the headings start again
        if self._plant is None or self._plant.data is not d:
            dist = self.disturbances
            self._plant = PlantStep(m, d, dist.forces, dist.supply_voltage_changes)

    def before_step(self, action: np.ndarray, physics: OmniPhysics) -> None:
        """This period's inputs (:meth:`PlantStep.apply`): the voltages clipped to the battery
        of the moment, and the external wrench.

        Raises:
            ValueError: ``action`` is not 4 finite real numbers (the message gives the shape
                and the battery's bounds, beyond which the plant clips).
        """
        if self._plant is None:  # dm_control resets before the first step; a caller may not
            raise RuntimeError("TrackingTask.before_step before initialize_episode (reset)")
        vs = self._plant.nominal_supply
        self._plant.apply(checks.voltages("action", action, (4,), bound=vs))

    @property
    def applied_supply(self) -> np.ndarray:
        """The battery Vs [V] per actuator, shape (4,), the last step's voltages were clipped to."""
        if self._plant is None:
            raise RuntimeError("TrackingTask.applied_supply before initialize_episode (reset)")
        return self._plant.applied_supply

    def get_observation(self, physics: OmniPhysics) -> collections.OrderedDict:
        """The measurable state and the reference at the current time, headings unwrapped.

        Called once per period (dm_control does); calling it again at the same state gives the
        same headings.
        """
        q_d, qdot_d, qddot_d = self.reference_at(physics.data.time)
        qpos = physics.data.qpos
        theta, theta_d = yaw(*qpos[3:7].tolist()), float(q_d[2])
        if self._first_observation:
            self._first_observation = False
            theta_d = self._theta_ref.start(theta_d, theta_d)
            theta = self._theta.start(theta, theta_d)
        else:
            theta_d = self._theta_ref.update(theta_d)
            theta = self._theta.update(theta)
        q_d = np.array([q_d[0], q_d[1], theta_d])
        return collections.OrderedDict(
            q=np.array([qpos[0], qpos[1], theta]),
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
        """Four terminal voltages within the actuators' control range."""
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
