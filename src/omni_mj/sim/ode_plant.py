"""The ``ode`` plant backend: the paper's own world (a nominal model integrated by RK4) behind the
interface of :class:`~omni_mj.sim.plant_step.PlantStep`, so the runner's loop, the trace, the
signals derived after the run, metrics, figures and the recording work unchanged.

Per control period it does what :class:`PlantStep` does to the inputs (the battery schedule
clips the voltages into ``ctrl``, unless the supply is unlimited; the disturbance wrench of the
period start is summed), then, instead of stepping MuJoCo, integrates
``D q̈ + C q̇ = B τ + w`` with the motors of eq. (5) (:func:`omni_mj.robot.ode.rk4_step`) for
``n_substeps`` physics steps, the voltage held. The new state is written into the real ``mjData``
of the same scene, field by field (``mj_step`` is never called):

* free joint: ``qpos`` = (X, Y, the ``home`` height, yaw-only quaternion of θ); ``qvel`` =
  (Ẋ, Ẏ, 0) and the body-frame angular velocity (0, 0, θ̇);
* wheel hinges: angle φ and speed φ̇ = g q̇ / r; the wheel-speed sensors ``wheel{k}_speed``
  read φ̇, the contact sensors ``wheel{k}_contact`` read 1 (four wheels on the floor by
  construction); the rollers stay at rest;
* ``actuator_force`` = τ / gear (so that the trace's torque is τ and its current τ / (n K));
* ``data.time`` advanced by one timestep per substep (the physics clock of a MuJoCo run), and
  ``mj_kinematics`` run, so that body poses (``xpos``, ``xquat``) belong to the new state.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import mujoco
import numpy as np

from omni_mj.robot import ode
from omni_mj.robot.dynamics import NominalModel
from omni_mj.sim.physics import wheel_contact_sensors, wheel_ids
from omni_mj.sim.plant_step import Force, PlantStep, force_at

__all__ = ["OdePlant"]


class OdePlant(PlantStep):
    """The ode plant on one ``(MjModel, MjData)`` pair, started from the state in ``data``.

    Construct it after the robot is placed (:func:`~omni_mj.sim.plant_step.place`): the pose
    [X, Y, θ], the velocity and the wheel angles are read from ``data`` then.

    Args:
        model: The compiled scene (drawn and recorded; its physics is not used).
        data: Its data; the state is written here after every period.
        dynamics: The plant's model: a nominal model whose input is the axle torque
            (:mod:`omni_mj.robot.ode`), with the plant's parameters.
        forces: External wrench profiles, summed (a generalized force [Fx, Fy, Mz]).
        supply_changes: Battery schedule, ``(time [s], value [V])`` pairs sorted by time.
        supply: The battery as built [V]; ``math.inf`` is an unlimited supply (no clipping).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        dynamics: NominalModel,
        forces: Sequence[Force] = (),
        supply_changes: Sequence[tuple[float, float]] = (),
        supply: float = math.inf,
    ) -> None:
        super().__init__(model, data, forces, supply_changes, supply)
        self.dynamics = dynamics
        ids = wheel_ids(model)
        self._wheel_qpos, self._wheel_dof = ids["qpos"], ids["dof"]
        self._wheel_sensor, self._contact_sensor = ids["sensor"], wheel_contact_sensors(model)
        self._actuator = ids["actuator"]
        self._gear = model.actuator_gear[self._actuator, 0].copy()
        self._height = float(model.key("home").qpos[2])
        self._voltage, self._wrench = np.zeros(4), np.zeros(3)
        self.state = self._read_state()
        """The integrated state ``[X, Y, θ, Ẋ, Ẏ, θ̇, φ1..φ4]`` (see :mod:`omni_mj.robot.ode`)."""
        self._write_state(ode.wheel_torques(dynamics, self.state, self._voltage))

    def _read_state(self) -> np.ndarray:
        qpos, qvel = self.data.qpos, self.data.qvel
        qw, qx, qy, qz = qpos[3:7]
        theta = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        rot = np.empty(9)
        mujoco.mju_quat2Mat(rot, qpos[3:7])
        yaw_rate = float((rot.reshape(3, 3) @ qvel[3:6])[2])
        return np.r_[qpos[0:2], theta, qvel[0:2], yaw_rate, qpos[self._wheel_qpos]]

    def apply(self, voltage: np.ndarray | Sequence[float]) -> None:
        """This period's inputs: ``ctrl`` = voltage clipped to ±Vs(t), and the wrench at t."""
        super().apply(voltage)
        np.copyto(self._voltage, self._ctrl)
        self._wrench[:] = 0.0
        for force in self.forces:
            self._wrench += force_at(force, self.data.time)

    def __call__(self, voltage: np.ndarray | Sequence[float], n_substeps: int) -> None:
        """One control period: :meth:`apply`, then ``n_substeps`` (≥ 1) RK4 steps."""
        self.apply(voltage)
        h, x = float(self.model.opt.timestep), self.state
        for _ in range(n_substeps):
            x = ode.rk4_step(self.dynamics, x, self._voltage, self._wrench, h)
            self.data.time += h
        self.state = x
        self._write_state(ode.wheel_torques(self.dynamics, x, self._voltage))

    def _write_state(self, tau: np.ndarray) -> None:
        d, x = self.data, self.state
        theta = float(x[2])
        d.qpos[0:3] = (x[0], x[1], self._height)
        d.qpos[3:7] = (math.cos(theta / 2), 0.0, 0.0, math.sin(theta / 2))
        d.qvel[0:6] = (x[3], x[4], 0.0, 0.0, 0.0, x[5])
        phid = ode.wheel_speeds(self.dynamics, x)
        d.qpos[self._wheel_qpos] = x[6:10]
        d.qvel[self._wheel_dof] = phid
        d.sensordata[self._wheel_sensor] = phid
        d.sensordata[self._contact_sensor] = 1.0
        d.actuator_force[self._actuator] = tau / self._gear
        mujoco.mj_kinematics(self.model, d)
