"""The ``ode`` plant backend: the paper's own world (a nominal model integrated by RK4) behind the
interface of :class:`~omni_mj.sim.plant_step.PlantStep`, so the runner's loop, the trace, the
signals derived after the run, metrics, figures and the recording work unchanged.

Per control period it does what :class:`PlantStep` does to the inputs (the battery schedule
clips the voltages into ``ctrl``, unless the supply is unlimited; the disturbance wrench of the
period start is summed), then, instead of stepping MuJoCo, integrates
``D q̈ + C q̇ = B τ + w`` with the motors of eq. (5) for ``n_substeps`` physics steps, the
voltage held (:class:`OdeRows`: the RK4 of :class:`omni_mj.robot.ode.BatchRK4` over one row;
a batch of ode runs, :class:`omni_mj.sim.ode_batch.OdeBatch`, uses the same rows, so a run
gives the same bits alone and batched). The new state is written into the real ``mjData`` of
the same scene, field by field (``mj_step`` is never called):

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
from numpy.typing import ArrayLike

from omni_mj.robot import ode
from omni_mj.robot.dynamics import NominalModel
from omni_mj.sim.frames import angular_velocity_world
from omni_mj.sim.heading import yaw
from omni_mj.sim.physics import wheel_contact_sensors, wheel_ids
from omni_mj.sim.plant_step import Force, PlantStep, force_at

__all__ = ["OdePlant", "OdeRows", "wrench_at"]

POSE = np.arange(7)
"""The free joint's ``qpos`` columns: position and quaternion."""


def wrench_at(forces: Sequence[Force], t: float) -> np.ndarray:
    """The summed generalized force [Fx, Fy, Mz] [N, N, N m] of ``forces`` at ``t`` [s], (3,)."""
    wrench = np.zeros(3)
    for force in forces:
        wrench += force_at(force, t)
    return wrench


def _put(arr: np.ndarray, rows: np.ndarray | None, cols: np.ndarray, values: np.ndarray) -> None:
    """``arr[rows, cols] = values`` (every row when ``rows`` is None)."""
    if rows is None:
        arr[:, cols] = values
    else:
        arr[np.ix_(rows, cols)] = values


class OdeRows:
    """The ode states of N plants of one scene, integrated together and written row by row into
    ``mjData``-shaped arrays (N, ·): the arithmetic of an ode run alone (N = 1,
    :class:`OdePlant`) and in a batch (:class:`omni_mj.sim.ode_batch.OdeBatch`).

    Args:
        model: The compiled scene (every row's layout; its timestep is the RK4 step).
        dynamics: One plant model per row (:mod:`omni_mj.robot.ode`).
        states: The rows' states ``[X, Y, θ, Ẋ, Ẏ, θ̇, φ1..φ4]``, (N, 10) (copied).
    """

    def __init__(
        self, model: mujoco.MjModel, dynamics: Sequence[NominalModel], states: ArrayLike
    ) -> None:
        self.dynamics, self.h = tuple(dynamics), float(model.opt.timestep)
        self.states = np.array(states, dtype=float).reshape(len(self.dynamics), ode.STATE_SIZE)
        ids = wheel_ids(model)
        self._wheel_qpos, self._wheel_dof = ids["qpos"], ids["dof"]
        self._wheel_sensor, self._contact_sensor = ids["sensor"], wheel_contact_sensors(model)
        self._actuator = ids["actuator"]
        self._gear = model.actuator_gear[self._actuator, 0].copy()
        self._height = float(model.key("home").qpos[2])
        self._rk4: dict[tuple[int, ...] | None, ode.BatchRK4] = {None: ode.BatchRK4(dynamics)}

    def _integrator(self, rows: np.ndarray | None) -> ode.BatchRK4:
        key = None if rows is None else tuple(rows.tolist())
        if rows is not None and key not in self._rk4:  # the running rows changed (a row stopped)
            self._rk4[key] = ode.BatchRK4([self.dynamics[i] for i in rows])
        return self._rk4[key]

    def advance(
        self,
        rows: np.ndarray | None,
        voltage: np.ndarray,
        wrench: np.ndarray,
        nstep: int,
        time: np.ndarray,
    ) -> None:
        """``nstep`` RK4 steps of ``rows`` (None: all) with ``voltage`` (n, 4) [V] and
        ``wrench`` (n, 3) held; ``time`` (N,) [s] gains one step per substep."""
        rk4, h = self._integrator(rows), self.h
        x = self.states if rows is None else self.states[rows]
        for _ in range(nstep):
            x = rk4.step(x, voltage, wrench, h)
            if rows is None:
                time += h
            else:
                time[rows] += h
        if rows is None:
            self.states = x
        else:
            self.states[rows] = x

    def write(
        self,
        rows: np.ndarray | None,
        voltage: np.ndarray,
        qpos: np.ndarray,
        qvel: np.ndarray,
        sensordata: np.ndarray,
        actuator_force: np.ndarray,
    ) -> None:
        """Write the states of ``rows`` (None: all) into the arrays (N, ·) (module docstring);
        ``voltage`` (n, 4) [V] gives the torque τ of eq. (5)."""
        rk4 = self._integrator(rows)
        x = self.states if rows is None else self.states[rows]
        half = x[:, 2] / 2
        pose = np.zeros((len(x), 7))
        pose[:, 0:2], pose[:, 2] = x[:, 0:2], self._height
        pose[:, 3], pose[:, 6] = np.cos(half), np.sin(half)
        _put(qpos, rows, POSE, pose)
        vel = np.zeros((len(x), 6))
        vel[:, 0:2], vel[:, 5] = x[:, 3:5], x[:, 5]
        _put(qvel, rows, POSE[0:6], vel)
        phid = rk4.wheel_speeds(x)
        _put(qpos, rows, self._wheel_qpos, x[:, 6:10])
        _put(qvel, rows, self._wheel_dof, phid)
        _put(sensordata, rows, self._wheel_sensor, phid)
        _put(sensordata, rows, self._contact_sensor, np.ones_like(phid))
        _put(actuator_force, rows, self._actuator, rk4.motor_torques(voltage, phid) / self._gear)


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
        self._voltage, self._wrench = np.zeros((1, 4)), np.zeros((1, 3))
        self._time = np.zeros(1)
        self._rows = OdeRows(model, [dynamics], self._read_state()[None, :])
        self._write_state()

    @property
    def state(self) -> np.ndarray:
        """The integrated state ``[X, Y, θ, Ẋ, Ẏ, θ̇, φ1..φ4]`` (see :mod:`omni_mj.robot.ode`)."""
        return self._rows.states[0]

    def _read_state(self) -> np.ndarray:
        qpos, qvel = self.data.qpos, self.data.qvel
        qw, qx, qy, qz = qpos[3:7]
        theta = yaw(qw, qx, qy, qz)
        omega = np.empty(3)
        angular_velocity_world(qpos[3:7], qvel[3:6], omega)
        yaw_rate = float(omega[2])
        return np.r_[qpos[0:2], theta, qvel[0:2], yaw_rate, qpos[wheel_ids(self.model)["qpos"]]]

    def apply(self, voltage: np.ndarray | Sequence[float]) -> None:
        """This period's inputs: ``ctrl`` = voltage clipped to ±Vs(t), and the wrench at t."""
        super().apply(voltage)
        np.copyto(self._voltage[0], self._ctrl)
        self._wrench[0] = wrench_at(self.forces, self.data.time)

    def __call__(self, voltage: np.ndarray | Sequence[float], n_substeps: int) -> None:
        """One control period: :meth:`apply`, then ``n_substeps`` (≥ 1) RK4 steps."""
        self.apply(voltage)
        self._time[0] = self.data.time
        self._rows.advance(None, self._voltage, self._wrench, n_substeps, self._time)
        self.data.time = float(self._time[0])
        self._write_state()

    def _write_state(self) -> None:
        d = self.data
        self._rows.write(
            None, self._voltage, d.qpos[None], d.qvel[None], d.sensordata[None],
            d.actuator_force[None],
        )  # fmt: skip
        mujoco.mj_kinematics(self.model, d)
