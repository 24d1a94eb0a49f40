"""The closed loop: plant (dm_control Environment) ↔ sensing ↔ controller ↔ actuation.

The runner owns the loop. Per control period it reads the measurable state from the
environment's observation, adds the seeded measurement noise, asks the controller for voltages,
delays them by whole control periods if asked, and steps the environment. It records the true
state, the reference, the inputs and every controller diagnostic into a :class:`RunResult`.

A run stops early, with the reason, within one control period of:
non-finite state or inputs, a MuJoCo warning, the robot tipping (> 30°), leaving the floor (axle
more than 5 cm above its rest height), leaving the workspace (|X| or |Y| > 50 m), or a wheel
faster than 3× its no-load speed. Ctrl-C stops it too (status ``interrupted``).
"""

from __future__ import annotations

import collections
import copy
import dataclasses
import math
import time
from collections.abc import Callable

import mujoco
import numpy as np
from dm_control.rl.control import PhysicsError

from omni_mj.controllers import Measurement, Reference, make_controller
from omni_mj.errors import InfeasibleReferenceError
from omni_mj.experiment.budget import check_run_storage, frame_stride
from omni_mj.experiment.config import ControllerConfig, ExperimentConfig
from omni_mj.experiment.feasibility import Feasibility, check_reference
from omni_mj.experiment.results import RunResult
from omni_mj.robot.dynamics import NominalModel, make_nominal
from omni_mj.robot.motor import max_wheel_speed
from omni_mj.robot.params import Params
from omni_mj.sim import plant as plant_mod
from omni_mj.sim.plant import WORKSPACE
from omni_mj.sim.task import TrackingTask, make_environment

TILT_LIMIT = math.radians(30.0)
"""Runaway: the robot has tipped over [rad]."""
COS_TILT_LIMIT = math.cos(TILT_LIMIT)
LIFT_LIMIT = 0.05
"""Runaway: the axle is this far above its rest height [m]: the robot left the floor."""
SPEED_FACTOR = 3.0
"""Runaway: a wheel spins faster than this multiple of its no-load speed."""


@dataclasses.dataclass
class ExperimentResult:
    """All runs of one experiment, plus what they were run with."""

    config: ExperimentConfig
    runs: list[RunResult]
    feasibility: Feasibility
    plant_params: Params
    nominal_params: Params
    model: mujoco.MjModel


def nominal_params(cfg: ExperimentConfig, plant_model: mujoco.MjModel) -> Params:
    """The controllers' parameters: Table I, the nominal MJCF, or the experiment's exact plant."""
    if cfg.nominal.params == "table1":
        return Params.table1()
    if cfg.nominal.params == "plant":
        return Params.from_model(plant_model)
    return Params.from_model(plant_mod.load_model("nominal"))


def build_nominal(cfg: ExperimentConfig, plant_model: mujoco.MjModel) -> NominalModel:
    """The nominal model the controllers use (DESIGN §3)."""
    return make_nominal(
        cfg.nominal.model, nominal_params(cfg, plant_model), back_emf=cfg.nominal.back_emf
    )


def _committed(shape: int | tuple[int, ...], dtype: type | np.dtype = float) -> np.ndarray:
    """Zeros whose pages are written now (``np.zeros`` maps them lazily): memory use is then
    fixed before the loop starts instead of creeping up while it runs."""
    return np.full(shape, 0, dtype=dtype)


class _Recorder:
    """Preallocated per-step storage (memory is fixed before the loop starts)."""

    def __init__(self, n: int, nq: int, frame_stride: int) -> None:
        self.n, self.k = n, 0
        self.arrays = {
            "t": _committed(n),
            **{key: _committed((n, 3)) for key in ("q", "qdot", "q_ref", "qdot_ref", "qddot_ref")},
            **{
                key: _committed((n, 4))
                for key in ("wheel_speed", "voltage", "torque", "current", "slip")
            },
            "compute_us": _committed(n),
            "supply_voltage": _committed(n),
        }
        self.frame_stride = frame_stride
        self.qpos = _committed((n // frame_stride + 1, nq))
        self.qpos_t = _committed(n // frame_stride + 1)
        self.n_frames = 0
        self.diagnostics: dict[str, np.ndarray] = {}

    def add(
        self, row: dict[str, np.ndarray | float], diagnostics: dict, qpos: np.ndarray | None
    ) -> None:
        k = self.k
        for key, value in row.items():
            self.arrays[key][k] = value
        if not self.diagnostics:
            for key, value in diagnostics.items():
                arr = np.asarray(value)
                self.diagnostics[key] = _committed((self.n, *arr.shape), dtype=arr.dtype)
        for key, value in diagnostics.items():
            self.diagnostics[key][k] = value
        if qpos is not None:
            self.qpos[self.n_frames] = qpos
            self.qpos_t[self.n_frames] = row["t"]
            self.n_frames += 1
        self.k += 1

    def result(self, label: str, control_period: float) -> RunResult:
        """The recorded rows as a RunResult: views of the storage when the run is complete (no
        second copy in memory), copies of the filled part when it stopped early (so that the
        unused rest of the storage is freed)."""
        k, f = self.k, self.n_frames

        def take(arr: np.ndarray, m: int) -> np.ndarray:
            return arr[:m] if m == len(arr) else arr[:m].copy()

        return RunResult(
            controller=label,
            **{key: take(arr, k) for key, arr in self.arrays.items()},
            qpos=take(self.qpos, f) if k == self.n else self.qpos[:f].copy(),
            qpos_t=take(self.qpos_t, f) if k == self.n else self.qpos_t[:f].copy(),
            diagnostics={key: take(arr, k) for key, arr in self.diagnostics.items()},
            control_period=control_period,
        )


def _runaway(physics, rest_height: float, speed_limit: float, voltage: np.ndarray) -> str:
    """Why the state is beyond recovery, or "" if it is not (cheap: runs every control step)."""
    d = physics.data
    if not math.isfinite(float(d.qpos.sum() + d.qvel.sum() + voltage.sum())):  # NaN/Inf propagate
        return "non-finite state or input (NaN/Inf)"
    x, y, z, _, qx, qy, _ = d.qpos[0:7].tolist()
    if 1.0 - 2.0 * (qx * qx + qy * qy) < COS_TILT_LIMIT:  # cos of the base z axis' tilt
        return f"robot tipped over (tilt {math.degrees(physics.tilt()):.0f}° > 30°)"
    if z > rest_height + LIFT_LIMIT:
        return f"robot left the floor (axle {z - rest_height:.3f} m above rest)"
    if max(abs(x), abs(y)) > WORKSPACE:
        return f"robot left the workspace (|X|, |Y| ≤ {WORKSPACE:g} m)"
    if np.abs(physics.wheel_speeds()).max() > speed_limit:
        return f"wheel speed beyond {SPEED_FACTOR:g}× the no-load speed ({speed_limit:.1f} rad/s)"
    return ""


def run_controller(
    cfg: ExperimentConfig,
    model: mujoco.MjModel,
    nominal: NominalModel,
    ctrl_cfg: ControllerConfig,
    *,
    progress: Callable[[float, bool], None] | None = None,
) -> RunResult:
    """Run one controller of the experiment on a private copy of the plant.

    Every controller sees the same noise realisation (its generator is seeded with the
    experiment seed alone), so that comparisons are paired. ``progress(fraction, final)`` is
    called every 100 control steps with ``final`` False, and once when the run ends with the
    fraction actually simulated (1.0 only if it completed) and ``final`` True.
    """
    timing = cfg.timing
    model = copy.deepcopy(model)
    model.opt.timestep = timing.physics_step
    dist = cfg.disturbances
    reference = cfg.reference.build()
    task = TrackingTask(reference, cfg.initial.q, dist)
    env = make_environment(model, task, timing.control_period)
    physics = env.physics
    controller = make_controller(ctrl_cfg.type, nominal, timing.control_period, ctrl_cfg.gains)
    controller.reset()
    rng = np.random.default_rng(cfg.seed)
    n_steps = round(timing.duration / timing.control_period)
    stride = frame_stride(cfg.outputs.frame_rate, timing.control_period, n_steps)
    rec = _Recorder(n_steps, model.nq, stride)
    delay: collections.deque[np.ndarray] = collections.deque(
        [np.zeros(4)] * dist.delay_steps, maxlen=dist.delay_steps + 1
    )
    rest_height = float(model.key("home").qpos[2])
    speed_limit = SPEED_FACTOR * max_wheel_speed(Params.from_model(model))
    nq_std, nqd_std = np.asarray(dist.noise_q), np.asarray(dist.noise_qdot)
    nw_std = dist.noise_wheel_speed
    status, reason = "completed", ""
    timestep = env.reset()
    theta_prev = ref_prev = math.nan
    theta_unwrapped = ref_unwrapped = 0.0
    nan4 = np.full(4, np.nan)
    wall0 = time.perf_counter()
    t = 0.0
    try:
        for k in range(n_steps):
            obs = timestep.observation
            t = k * timing.control_period
            # Continuous headings: the measured yaw and a tangent reference are in (-π, π].
            # The first measured θ is put on the 2π-branch nearest the reference.
            theta, theta_ref = float(obs["q"][2]), float(obs["q_ref"][2])
            if k == 0:
                ref_unwrapped = theta_ref
                theta_unwrapped = theta + 2 * math.pi * round((theta_ref - theta) / (2 * math.pi))
            else:
                ref_unwrapped += math.remainder(theta_ref - ref_prev, 2 * math.pi)
                theta_unwrapped += math.remainder(theta - theta_prev, 2 * math.pi)
            theta_prev, ref_prev = theta, theta_ref
            q_true = np.array([obs["q"][0], obs["q"][1], theta_unwrapped])
            q_ref = np.array([obs["q_ref"][0], obs["q_ref"][1], ref_unwrapped])
            meas = Measurement(
                q=q_true + nq_std * rng.standard_normal(3),
                qdot=obs["qdot"] + nqd_std * rng.standard_normal(3),
                wheel_speed=obs["wheel_speed"] + nw_std * rng.standard_normal(4),
            )
            ref = Reference(q=q_ref, qdot=obs["qdot_ref"], qddot=obs["qddot_ref"])
            c0 = time.perf_counter()
            out = controller.compute(t, meas, ref)
            compute_us = (time.perf_counter() - c0) * 1e6
            delay.append(out.voltage)
            applied = delay.popleft() if dist.delay_steps else out.voltage
            row = {  # everything at t_k, before the step ...
                "t": t,
                "q": q_true,
                "qdot": obs["qdot"],
                "q_ref": ref.q,
                "qdot_ref": ref.qdot,
                "qddot_ref": ref.qddot,
                "wheel_speed": obs["wheel_speed"],
                "slip": physics.wheel_slip(),
                "compute_us": compute_us,
            }
            qpos = physics.data.qpos.copy() if k % stride == 0 else None
            physics_error = ""
            try:
                timestep = env.step(applied)
            except PhysicsError as exc:
                physics_error = f"MuJoCo warning: {exc}"
            # ... except what the plant did during [t_k, t_k + T): the voltage it applied (the
            # task clips to the battery's range at t_k) and the motors' torque and current at
            # the end of the period (the last physics substep).
            vs = task.applied_supply  # the battery at t_k, as the task clipped to it
            row["voltage"] = np.clip(applied, -vs, vs)
            row["supply_voltage"] = float(vs.min())
            if physics_error:  # MuJoCo reset mjData: nothing after the step is meaningful
                row["torque"] = row["current"] = nan4
            else:
                row["torque"], row["current"] = physics.motor_torques(), physics.currents()
            rec.add(row, out.diagnostics, qpos)
            why = physics_error or _runaway(physics, rest_height, speed_limit, out.voltage)
            if why:
                t_stop = t + timing.control_period
                status, reason = "diverged", f"{why} at t = {t_stop:.3f} s"
                break
            if progress is not None and k % 100 == 0:
                progress((k + 1) / n_steps, False)
    except KeyboardInterrupt:
        status, reason = "interrupted", f"interrupted by the user at t = {t:.3f} s"
    result = rec.result(ctrl_cfg.label, timing.control_period)
    result.status, result.reason = status, reason  # type: ignore[assignment]
    result.wall_time = time.perf_counter() - wall0
    if progress is not None:
        progress(result.n_steps / n_steps, True)
    return result


def prepare(cfg: ExperimentConfig) -> tuple[mujoco.MjModel, NominalModel, Feasibility, Params]:
    """Compile the plant, build the nominal model, and check the reference's feasibility.

    Raises:
        ConfigError: A run would preallocate more than
            :data:`~omni_mj.experiment.budget.MAX_RUN_BYTES`, or the reference is infeasible and
            the file does not say ``run_anyway``.
    """
    model = plant_mod.load_model(cfg.plant)
    model.opt.timestep = cfg.timing.physics_step
    check_run_storage(cfg, model.nq)  # before anything the size of the run is allocated
    plant_params = Params.from_model(model)
    nominal = build_nominal(cfg, model)
    feas = check_reference(
        cfg.reference.build(), plant_params, cfg.timing.duration, cfg.plant.floor_friction
    )
    if not feas.feasible and not cfg.feasibility.run_anyway:
        raise InfeasibleReferenceError(
            f"reference is infeasible for this robot: {feas.describe()}; change [reference] "
            "or set [feasibility] run_anyway = true"
        )
    return model, nominal, feas, plant_params


def run_experiment(
    cfg: ExperimentConfig,
    *,
    only: str | None = None,
    progress: Callable[[str, float, bool], None] | None = None,
    on_run: Callable[[RunResult], None] | None = None,
    prepared: tuple[mujoco.MjModel, NominalModel, Feasibility, Params] | None = None,
) -> ExperimentResult:
    """Run every controller of the experiment (or only the one labelled ``only``).

    Args:
        cfg: The experiment.
        only: A controller label or type to run alone.
        progress: Called with (label, fraction simulated, final) as in :func:`run_controller`.
        on_run: Called with each finished run (the CLI saves it at once).
        prepared: The result of :func:`prepare`, if the caller has it already.
    """
    ctrl_cfgs = cfg.select(only)
    model, nominal, feas, plant_params = prepared or prepare(cfg)
    runs = []
    for c in ctrl_cfgs:

        def report(fraction: float, final: bool, label: str = c.label) -> None:
            if progress is not None:
                progress(label, fraction, final)

        run = run_controller(cfg, model, nominal, c, progress=report)
        runs.append(run)
        if on_run is not None:
            on_run(run)
        if run.status == "interrupted":
            break
    return ExperimentResult(cfg, runs, feas, plant_params, nominal.params, model)
