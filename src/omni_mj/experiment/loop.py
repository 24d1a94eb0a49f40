"""The per-step closed loop over ``mjData``: read, measure, control, actuate, check.

The loop itself allocates no array: the state is read from views of ``qpos``, ``qvel`` and
``sensordata`` (created once) into the preallocated rows of a :class:`~omni_mj.experiment.trace.
Trace` and handed on as plain floats, the noise is drawn in blocks, the delay line is an index
into the recorded commands, and nothing derivable (slip, torque, current, …) is computed per
step. The controller is a batch law (:mod:`omni_mj.controllers.batch`) run with one row
through its contract's guard (:class:`~omni_mj.controllers.contract.LawGuard`): the measurement
is written into (1, 3) / (1, 4) arrays it may only read, and its voltages and diagnostics are
read from its own preallocated arrays, so no object is built per step. A controller that
breaks its contract ends the run ``failed`` before its voltages reach the plant.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable

import mujoco
import numpy as np

from omni_mj.controllers.contract import Fault, LawGuard
from omni_mj.experiment.results import Status
from omni_mj.experiment.trace import ReferenceSamples, Trace
from omni_mj.sim.physics import wheel_contact_sensors, wheel_ids
from omni_mj.sim.plant import WORKSPACE
from omni_mj.sim.plant_step import PlantStep

TILT_LIMIT = math.radians(30.0)
"""Runaway: the robot has tipped over [rad]."""
COS_TILT_LIMIT = math.cos(TILT_LIMIT)
LIFT_LIMIT = 0.05
"""Runaway: the axle is this far above its rest height [m]: the robot left the floor."""
SPEED_FACTOR = 3.0
"""Runaway: a wheel spins faster than this multiple of its no-load speed."""
NOISE_BLOCK = 1024
"""Control steps of measurement noise drawn at a time (the stream is the same as per step)."""


@dataclasses.dataclass(frozen=True)
class LoopLimits:
    """Runaway thresholds of one plant: axle height [m] and wheel speed [rad/s]."""

    max_height: float
    max_wheel_speed: float

    @classmethod
    def of(cls, model: mujoco.MjModel, no_load_speed: float) -> LoopLimits:
        """The limits for ``model`` (rest height from its ``home`` keyframe)."""
        rest = float(model.key("home").qpos[2])
        return cls(rest + LIFT_LIMIT, SPEED_FACTOR * no_load_speed)


def runaway(state: list[float], wheel: list[float], limits: LoopLimits, rest: float) -> str:
    """Why the state is beyond recovery, or "" if it is not (cheap: runs every control step).

    The voltages are not looked at: they were checked finite before they reached the plant
    (:mod:`omni_mj.controllers.contract`, :func:`omni_mj.checks.voltages`), and any magnitude
    is legal (the plant clips).

    Args:
        state: ``qpos[0:7]`` and ``qvel[0:6]`` of the free joint (and the yaw rate), as floats.
        wheel: Wheel speeds [rad/s].
        limits: The thresholds.
        rest: Rest height of the axle [m] (for the message).
    """
    if not math.isfinite(sum(state) + sum(wheel)):  # NaN/Inf propagate through sums
        return "non-finite state (NaN/Inf)"
    x, y, z, _, qx, qy, _ = state[0:7]
    cos_tilt = 1.0 - 2.0 * (qx * qx + qy * qy)  # cos of the base z axis' tilt
    if cos_tilt < COS_TILT_LIMIT:
        tilt = math.degrees(math.acos(max(-1.0, min(1.0, cos_tilt))))
        return f"robot tipped over (tilt {tilt:.0f}° > {math.degrees(TILT_LIMIT):.0f}°)"
    if z > limits.max_height:
        return f"robot left the floor (axle {z - rest:.3f} m above rest)"
    if max(abs(x), abs(y)) > WORKSPACE:
        return f"robot left the workspace (|X|, |Y| ≤ {WORKSPACE:g} m)"
    if max(map(abs, wheel)) > limits.max_wheel_speed:
        limit = limits.max_wheel_speed
        return f"wheel speed beyond {SPEED_FACTOR:g}× the no-load speed ({limit:.1f} rad/s)"
    return ""


class MeasurementNoise:
    """Measurement noise [q (3), q̇ (3), φ̇ (4)] per step, drawn NOISE_BLOCK steps at a time."""

    def __init__(self, rng: np.random.Generator, std: np.ndarray) -> None:
        self.rng, self.std = rng, std
        self.active = bool(np.any(std))
        self.block = np.zeros((NOISE_BLOCK, len(std)))
        self.pose_rate, self.wheel = self.block[:, 0:6], np.zeros((NOISE_BLOCK, 4))

    def refill(self) -> tuple[np.ndarray, np.ndarray]:
        """The next block of scaled draws: pose and rate (NOISE_BLOCK, 6), wheels (…, 4)."""
        if self.active:
            self.rng.standard_normal(out=self.block)
            self.block *= self.std
            np.copyto(self.wheel, self.block[:, 6:10])
        return self.pose_rate, self.wheel


class ClosedLoop:
    """One run's loop over a plant (``model``, ``data``, ``plant``) into ``trace``."""

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        plant: PlantStep,
        trace: Trace,
        limits: LoopLimits,
        substeps: int,
        control_period: float,
    ) -> None:
        self.model, self.data, self.plant, self.trace = model, data, plant, trace
        self.limits, self.substeps, self.dt = limits, substeps, control_period
        self.rest = float(model.key("home").qpos[2])
        ids = wheel_ids(model)
        self._qpos = data.qpos
        self._qpos7, self._quat = data.qpos[0:7], data.qpos[3:7]
        self._qvel6, self._omega_body = data.qvel[0:6], data.qvel[3:6]
        self._wheel = _contiguous(data.sensordata, ids["sensor"], "wheel-speed sensors")
        contact = wheel_contact_sensors(model)
        self._contact = _contiguous(data.sensordata, contact, "wheel-contact sensors")
        self._force = _contiguous(data.actuator_force, ids["actuator"], "wheel actuators")
        self._rot33 = trace.base_rot.reshape(-1, 3, 3)

    def observe(self, j: int) -> tuple[list[float], list[float]]:
        """Copy the state into trace row ``j``.

        Returns:
            ``qpos[0:7] + qvel[0:6]`` of the free joint and the world yaw rate (14 floats), and
            the wheel speeds (4 floats).
        """
        tr = self.trace
        np.copyto(tr.base_qpos[j], self._qpos7)
        np.copyto(tr.base_qvel[j], self._qvel6)
        np.copyto(tr.wheel_speed[j], self._wheel)
        np.copyto(tr.wheel_contact[j], self._contact)
        mujoco.mju_quat2Mat(tr.base_rot[j], self._quat)
        np.matmul(self._rot33[j], self._omega_body, out=tr.omega[j])
        state = self._qpos7.tolist() + self._qvel6.tolist()
        state.append(tr.omega.item(j, 2))
        return state, self._wheel.tolist()

    def run(
        self,
        law: LawGuard,
        ref: ReferenceSamples,
        noise_std: np.ndarray,
        rng: np.random.Generator,
        delay: int,
        progress: Callable[[float, bool], None] | None,
    ) -> tuple[Status, str]:
        """Run up to ``len(ref.time)`` steps; return (status, reason).

        A controller's fault (:mod:`omni_mj.controllers.contract`) ends the run ``failed``
        before its voltages reach the plant; the record ends with the last step the controller
        completed, and :attr:`fault` keeps the fault (with its traceback).
        """
        self.fault: Fault | None = None
        try:
            why, k = self._steps(law, ref, MeasurementNoise(rng, noise_std), delay, progress)
        except KeyboardInterrupt:
            t = self.trace.rows * self.dt
            return "interrupted", f"interrupted by the user at t = {t:.3f} s"
        if self.fault is not None:
            return "failed", self.fault.reason
        if why:
            return "diverged", f"{why} at t = {k * self.dt + self.dt:.3f} s"
        return "completed", ""

    def _steps(
        self,
        law: LawGuard,
        ref: ReferenceSamples,
        noise: MeasurementNoise,
        delay: int,
        progress: Callable[[float, bool], None] | None,
    ) -> tuple[str, int]:
        """The loop proper; returns (why it stopped early or "", the last step taken)."""
        tr, plant, n_sub, dt = self.trace, self.plant, self.substeps, self.dt
        n, stride, step, clock = tr.n, tr.frame_stride, law.step, time.perf_counter
        mq, mqd, mw_buf, zeros = np.empty((1, 3)), np.empty((1, 3)), np.empty((1, 4)), np.zeros(4)
        mq0, mqd0, voltage = mq[0], mqd[0], law.law.voltage[0]
        mq_in, mqd_in, mw_in = _read_only(mq), _read_only(mqd), _read_only(mw_buf)
        diag_rows: list[tuple[np.ndarray, np.ndarray]] = []
        state, wheel = self.observe(0)
        theta_prev = theta_u = math.nan
        for k in range(n):
            x, y, _, qw, qx, qy, qz = state[0:7]
            # np.arctan2, not math.atan2: every committed number was made with its SIMD last bits
            theta = float(np.arctan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz)))
            if k == 0:  # the first θ on the 2π-branch nearest the reference
                theta_u = theta + 2 * math.pi * round((ref.q[0, 2] - theta) / (2 * math.pi))
            else:
                theta_u += math.remainder(theta - theta_prev, 2 * math.pi)
            theta_prev, tr.theta[k] = theta, theta_u
            if k % NOISE_BLOCK == 0:
                block, block_w = noise.refill()
            n0, n1, n2, n3, n4, n5 = block[k % NOISE_BLOCK].tolist()
            mq0[0], mq0[1], mq0[2] = x + n0, y + n1, theta_u + n2
            mqd0[0], mqd0[1], mqd0[2] = state[7] + n3, state[8] + n4, state[13] + n5
            if noise.active:
                np.add(tr.wheel_speed[k : k + 1], block_w[k % NOISE_BLOCK], out=mw_buf)
                mw = mw_in
            else:
                mw = tr.wheel_speed[k : k + 1]
                mw.flags.writeable = False  # the controller reads the record, never writes it
            if k % stride == 0:
                np.copyto(tr.frames[tr.n_frames], self._qpos)
                tr.frame_t[tr.n_frames] = k * dt
            c0 = clock()
            faults = step(
                k * dt, mq_in, mqd_in, mw, ref.q[k : k + 1], ref.qdot[k : k + 1],
                ref.qddot[k : k + 1],
            )  # fmt: skip
            tr.compute_us[k] = (clock() - c0) * 1e6
            if faults:  # nothing of this step is the controller's: the record ends before it
                self.fault = faults[0]
                return "", k
            if k == 0:
                diag_rows = tr.diagnostics_rows(law.law.diagnostics)
            for dst, src in diag_rows:
                dst[k] = src
            tr.command[k] = voltage
            applied = voltage if not delay else (tr.command[k - delay] if k >= delay else zeros)
            plant(applied, n_sub)
            warning = plant.new_warnings()
            if warning:  # MuJoCo reset mjData: nothing after the step is meaningful
                tr.actuator_force[k] = np.nan
                self._complete_row(k, stride)
                return f"MuJoCo warning: {warning}", k
            np.copyto(tr.actuator_force[k], self._force)
            state, wheel = self.observe(k + 1)
            self._complete_row(k, stride)
            why = runaway(state, wheel, self.limits, self.rest)
            if why:
                return why, k
            if progress is not None and k % 100 == 0:
                progress((k + 1) / n, False)
        return "", n - 1

    def _complete_row(self, k: int, stride: int) -> None:
        self.trace.rows = k + 1
        if k % stride == 0:
            self.trace.n_frames += 1


def _read_only(arr: np.ndarray) -> np.ndarray:
    """A read-only view of ``arr`` (the engine writes ``arr``; the controller only reads)."""
    view = arr.view()
    view.flags.writeable = False
    return view


def _contiguous(arr: np.ndarray, index: np.ndarray, what: str) -> np.ndarray:
    """``arr[index]`` as a view (the indices must be consecutive)."""
    first = int(index[0])
    if not np.array_equal(index, np.arange(first, first + len(index))):
        raise ValueError(f"the {what} must be consecutive in mjData, got indices {index}")
    return arr[first : first + len(index)]
