"""``TrackingEnv``: the experiment's closed loop as a Gymnasium environment, the agent in place of
the controller.

The env runs the engine's pipeline (:mod:`omni_mj.experiment.engine`) one control period per
:meth:`step`, with the agent's voltages in place of the law's: on the plant copy of
:func:`~omni_mj.experiment.runner.make_plant`, the engine's compiled plant period
(:func:`~omni_mj.experiment.engine_loop.plant_period`: the voltages from a delay line of whole
control periods, zeros before the first arrives, clipped to the battery; the substeps; the
record of the state; MuJoCo's warnings; the runaway screen, which
:func:`~omni_mj.experiment.runaway.runaway` decides), with
:class:`~omni_mj.sim.plant_step.PlantStep` giving the battery of the moment and writing the
disturbance wrench; then the engine's compiled measurement (``measure``: the unwrapped heading,
the :class:`~omni_mj.experiment.sensing.MeasurementNoise` stream, block by block). Where the
compiled step is unavailable (:data:`omni_mj.sim.native.AVAILABLE`), ``PlantStep`` steps the
plant. The same voltages and seed give the runner's trajectory, bit for bit.

Spaces (float64 throughout: the plant's own precision, so that nothing is rounded on the way in
or out; wrap with ``gymnasium.wrappers.RescaleAction`` / ``DtypeObservation`` for [−1, 1] or
float32):

* **action**: Box(−Vs, Vs, (4,)): the four terminal voltages [V] within the nominal battery Vs.
  The plant clips to the battery of the moment (a supply schedule may lower or raise it), not to
  the Box.
* **observation**: Box(−∞, ∞, (19,)), the fields of :data:`OBSERVATION_FIELDS` in order: the
  measured q = [X, Y, θ] [m, m, rad] (θ unwrapped, continuous across ±π), q̇ (world frame)
  [m/s, m/s, rad/s], wheel speeds φ̇ [rad/s] — each with the experiment's measurement noise —
  and the reference q_d (heading unwrapped), q̇_d, q̈_d at the same time.

Reward, per step, at the state the step reached: ``−(e_X² + e_Y² + w_θ·e_θ²)`` with ``e = q_d −
q`` of the *true* (noise-free) state, in m and rad, and ``w_θ = heading_weight`` [m²/rad²]
(default 1: −‖e‖²; 0: the position error alone).
"""

from __future__ import annotations

import math
import os
from typing import Any

import gymnasium
import mujoco
import numpy as np
from gymnasium import spaces

from omni_mj import checks, resources
from omni_mj.errors import ConfigError
from omni_mj.experiment import config, engine_loop
from omni_mj.experiment import engine_kernels as kern
from omni_mj.experiment.config import ExperimentConfig
from omni_mj.experiment.engine_loop import STOP_PLANT, STOP_SCREEN
from omni_mj.experiment.engine_rows import WARNING_COUNT, DataStepper
from omni_mj.experiment.runaway import LoopLimits, limits_row, runaway
from omni_mj.experiment.runner import Prepared, make_plant, prepare
from omni_mj.experiment.sensing import NOISE_BLOCK, MeasurementNoise
from omni_mj.experiment.trace import N_STATE, S_OMEGA, S_QPOS, S_THETA, S_WHEEL
from omni_mj.robot.motor import max_wheel_speed
from omni_mj.sim import native
from omni_mj.sim.heading import TWO_PI
from omni_mj.sim.physics import wheel_contact_sensors, wheel_ids
from omni_mj.sim.plant_step import forward_unactuated, place, warning_message

__all__ = ["OBSERVATION_FIELDS", "TrackingEnv", "load_experiment"]

OBSERVATION_FIELDS = {
    "q": slice(0, 3),
    "qdot": slice(3, 6),
    "wheel_speed": slice(6, 10),
    "q_ref": slice(10, 13),
    "qdot_ref": slice(13, 16),
    "qddot_ref": slice(16, 19),
}
"""Where each quantity sits in the observation vector (``obs[OBSERVATION_FIELDS["q"]]``)."""
_Q_REF = OBSERVATION_FIELDS["q_ref"].start

Experiment = str | os.PathLike[str] | ExperimentConfig | Prepared


def load_experiment(experiment: Experiment) -> ExperimentConfig | Prepared:
    """An experiment from a bundled name (``"paper_a_exact"``), a file path, or as given.

    Raises:
        ConfigError: Neither a file nor a bundled name (the message lists the names), or an
            invalid file.
    """
    if isinstance(experiment, ExperimentConfig | Prepared):
        return experiment
    if not isinstance(experiment, str | os.PathLike):
        raise ConfigError(
            "experiment must be a bundled experiment's name, a path to an experiment file or "
            f"an ExperimentConfig, got {type(experiment).__name__}"
        )
    path = os.fspath(experiment)
    if os.path.isfile(path):
        return config.load(path)
    bundled = resources.experiments_dir() / f"{path}.toml"
    if os.path.basename(path) == path and bundled.is_file():
        return config.load(bundled)
    names = sorted(p.stem for p in resources.experiments_dir().glob("*.toml"))
    raise ConfigError(
        f"experiment {path!r} is neither an experiment file nor a bundled experiment; "
        f"bundled: {names}"
    )


class TrackingEnv(gymnasium.Env[np.ndarray, np.ndarray]):
    """Track the experiment's reference with four wheel voltages (see the module doc).

    Episodes start at the experiment's initial pose. ``terminated``: the runner would declare
    the run diverged (non-finite state, tipped over, left the floor or the workspace,
    a wheel beyond 3× its no-load speed) or MuJoCo raised a warning (after a bad acceleration
    it resets ``mjData``: the observation is then no continuation); ``info["reason"]`` says
    which. ``truncated``: the experiment's duration is reached (after
    ``round(duration / control_period)`` steps, the runner's count).

    ``info``: ``t`` (simulation time of the observation [s]), ``voltage`` (what reached the
    motors in the step: the action, delayed, clipped to the battery [V], (4,)), ``supply`` (the
    battery Vs of the step per motor [V], (4,)), ``q`` (the true pose, heading unwrapped) and
    ``reason`` ("" unless terminated).

    Args:
        experiment: A bundled experiment's name, a path to an experiment file, an
            ``ExperimentConfig``, or a ``Prepared`` one (:func:`omni_mj.experiment.runner.
            prepare`; the plant is then not compiled again). Plant, reference, start pose,
            timing, forces, supply schedule, measurement noise and delay all come from it; its
            controllers are ignored.
        heading_weight: w_θ of the reward [m²/rad²], ≥ 0.
        render_mode: ``None`` or ``"rgb_array"`` (an offscreen ``mujoco.Renderer``, headless
            through EGL; a camera follows the robot).
        width: Width of a rendered frame [px] (≤ the model's offscreen buffer, 640).
        height: Height of a rendered frame [px] (≤ 480).

    Raises:
        ConfigError: A bad experiment, an infeasible reference that the file does not
            ``run_anyway``, a negative ``heading_weight`` or an unknown ``render_mode``.
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 30}  # noqa: RUF012

    def __init__(
        self,
        experiment: Experiment = "paper_a_exact",
        *,
        heading_weight: float = 1.0,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
    ) -> None:
        if not (math.isfinite(heading_weight) and heading_weight >= 0):
            raise ConfigError(f"heading_weight must be finite and ≥ 0, got {heading_weight}")
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ConfigError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        loaded = load_experiment(experiment)
        self.prepared = loaded if isinstance(loaded, Prepared) else prepare(loaded)
        cfg = self.config = self.prepared.config
        self.heading_weight, self.render_mode = float(heading_weight), render_mode
        self.model, self.data, self.plant = make_plant(self.prepared)
        self.control_period, self.substeps = cfg.timing.control_period, cfg.timing.substeps
        self.n_steps = len(self.prepared.samples.time)
        """Steps of an episode (the runner's): truncated after this many."""
        self.limits = LoopLimits.of(self.model, max_wheel_speed(self.prepared.plant_params))
        self._rest = float(self.model.key("home").qpos[2])
        dist = cfg.disturbances
        self._noise_std = dist.noise_std()
        vs = self.plant.nominal_supply
        self.action_space = spaces.Box(-vs, vs, shape=(4,), dtype=np.float64)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(19,), dtype=np.float64)
        self._size = (height, width)
        self._renderer: mujoco.Renderer | None = None
        self._k = -1  # no episode yet
        self._last_ref_heading = math.nan
        self._noise = MeasurementNoise(np.random.default_rng(cfg.seed), self._noise_std)
        """The runner's noise; :meth:`reset` draws it anew from ``np_random``."""
        # the engine's arrays with one row and one step: the state, its heading, the reference
        self._qpos, self._qvel = self.data.qpos[None], self.data.qvel[None]
        self._sens = self.data.sensordata[None]
        ids = wheel_ids(self.model)
        self._force_at = int(ids["actuator"][0])
        self._wheel_at = np.asarray(ids["sensor"], dtype=np.int64)
        self._contact_at = np.asarray(wheel_contact_sensors(self.model), dtype=np.int64)
        self._state = np.zeros((1, 1, N_STATE))
        self._heading, self._ref, self._inp = np.zeros((1, 2)), np.zeros((1, 9)), np.zeros((1, 19))
        self._refs = self.prepared.samples.packed()[None]
        """The references [q_d, q̇_d, q̈_d] of the episode's steps, (1, n, 9)."""
        self._compiled = native.AVAILABLE
        """Whether a step's plant side is the engine's compiled one
        (:func:`~omni_mj.experiment.engine_loop.plant_period`; else
        :class:`~omni_mj.sim.plant_step.PlantStep` steps it, with the same numbers)."""
        self._disturbed = bool(self.plant.forces or self.plant.supply_changes)
        """A battery schedule or a wrench: :class:`~omni_mj.sim.plant_step.PlantStep` gives
        each period's battery and writes the wrench."""
        own, d = DataStepper(self.model, self.data), dist.delay_steps
        self._plant_args = engine_loop.plant_of(self.model, self.data, self.substeps)
        self._mj = engine_loop.row_data(own, (self._wheel_at, self._contact_at, self._force_at))
        self._counts = own.warning[:, :, WARNING_COUNT]
        self._before = self._counts.copy()
        self._command = np.zeros((d + 1, 1, 4))
        """The delay line: ``[d, 0]`` the action of this step, ``[0, 0]`` the one that reaches
        the motors (``d`` steps old; zeros before the first arrives)."""
        self._delay, self._supply = np.array([d]), np.array([vs])
        self._limits = np.array([limits_row(self.limits)])
        self._forces, self._steps = np.zeros((d + 1, 1, 4)), np.zeros(1, dtype=np.int64)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode at the initial pose; ``seed`` seeds the measurement noise.

        The first reset without a seed uses the experiment's ``seed`` (the runner's noise);
        later ones without a seed continue the generator. ``options`` is not used.
        """
        if seed is None and self._np_random is None:
            seed = self.config.seed
        super().reset(seed=seed)
        place(self.model, self.data, self.config.initial.q)
        forward_unactuated(self.model, self.data)
        self.plant.mark_warnings()
        np.copyto(self._before, self._counts)
        self._noise = MeasurementNoise(self.np_random, self._noise_std)
        self._command[:] = 0.0
        self._k = 0
        self._record()
        obs, q = self._observe()
        zeros = np.zeros(4)
        return obs, self._info(q, zeros, self.plant.supply_voltage(self.data.time), "")

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """One control period with the voltages ``action`` [V], shape (4,).

        Raises:
            gymnasium.error.ResetNeeded: No episode yet (call :meth:`reset`).
            ValueError: ``action`` is not 4 finite real numbers (the message gives the shape
                and the battery's bounds; values beyond them are legal, the plant clips them).
        """
        if self._k < 0:
            raise gymnasium.error.ResetNeeded("call reset() before step()")
        cmd, d = self._command, len(self._command) - 1
        cmd[d, 0] = checks.voltages("action", action, (4,), bound=self.plant.nominal_supply)
        if self._compiled:
            if self._disturbed:
                self._supply[0] = self.plant.period_inputs()
            why = engine_loop.plant_period(
                d, 0, 0, self._plant_args, self._mj, cmd, self._delay, self._supply,
                self._steps, self._before, self._forces, self._state, self._limits,
            )  # fmt: skip
            raised = self._counts[0] > self._before[0] if why == STOP_PLANT else None
            warning = "" if raised is None else warning_message(raised)
        else:  # no compiled step on this platform
            self.plant(cmd[0, 0], self.substeps)
            warning, why = self.plant.new_warnings(), STOP_SCREEN
            self._record()
        if d:
            cmd[:-1] = cmd[1:]  # the delay line moves on
        self._k += 1
        obs, q = self._observe()
        reason = f"MuJoCo warning: {warning}" if warning else (self._runaway() if why else "")
        ex, ey, eth = (obs.item(_Q_REF + a) - q.item(a) for a in range(3))  # q_d − q
        reward = -(ex * ex + ey * ey + self.heading_weight * eth * eth)
        info = self._info(q, self.data.ctrl, self.plant.applied_supply, reason)
        return obs, reward, bool(reason), self._k >= self.n_steps, info

    def _observe(self) -> tuple[np.ndarray, np.ndarray]:
        """The observation of step ``self._k`` as the engine measures it (the engine's own
        compiled :func:`~omni_mj.experiment.engine_kernels.measure`, N = 1, from the state it
        recorded), and the true q (heading unwrapped) (3,)."""
        k, st = self._k, self._state
        if k % NOISE_BLOCK == 0:
            self._noise.refill()
        noise = self._noise.block[:, None]  # (NOISE_BLOCK, 1, 10): one row's block
        if k < self.n_steps:  # the runner's samples
            kern.measure(k, 0, k, st, self._heading, noise, self._refs, self._inp)
        else:
            self._ref[0, 0:3], self._ref[0, 3:6], self._ref[0, 6:9] = self._reference()
            kern.measure(k, 0, 0, st, self._heading, noise, self._ref[None], self._inp)
        row = st[0, 0]
        return self._inp[0].copy(), np.array([row[S_QPOS], row[S_QPOS + 1], row[S_THETA]])

    def _runaway(self) -> str:
        """Why the recorded state is beyond recovery, or "" (the engine's runaway)."""
        row = self._state[0, 0]
        state = [*row[S_QPOS : S_QPOS + 13].tolist(), float(row[S_OMEGA + 2])]
        return runaway(state, row[S_WHEEL : S_WHEEL + 4].tolist(), self.limits, self._rest)

    def _record(self) -> None:
        """The plant's state into the engine's record of it (:attr:`_state`)."""
        kern.observe(
            0, self._qpos, self._qvel, self._sens, self._wheel_at, self._contact_at, self._state
        )

    def _reference(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q_d, q̇_d, q̈_d of step ``self._k`` after the last step of the duration: the
        trajectory at the current time, its heading continued from the samples' last."""
        q_d, qdot_d, qddot_d = self.prepared.reference(self.data.time)
        last = self._last_ref_heading
        if self._k == self.n_steps:
            last = float(self.prepared.samples.q[-1, 2])
        self._last_ref_heading = last + math.remainder(float(q_d[2]) - last, TWO_PI)
        return np.array([q_d[0], q_d[1], self._last_ref_heading]), qdot_d, qddot_d

    def _info(
        self, q: np.ndarray, voltage: np.ndarray, supply: np.ndarray, reason: str
    ) -> dict[str, Any]:
        return {
            "t": float(self.data.time),
            "voltage": voltage.copy(),
            "supply": supply.copy(),
            "q": q,
            "reason": reason,
        }

    def render(self) -> np.ndarray | None:
        """The current frame, (height, width, 3) uint8, for ``render_mode="rgb_array"``.

        Raises:
            RuntimeError: No usable OpenGL backend (the message names ``MUJOCO_GL``, its
                value and the values that render offscreen).
        """
        if self.render_mode is None:
            return None
        if self._renderer is None:
            height, width = self._size
            try:
                self._renderer = mujoco.Renderer(self.model, height, width)
            except Exception as exc:  # no display for GLFW, MUJOCO_GL=disable, no EGL driver
                raise RuntimeError(no_gl_message(exc)) from None
            self._camera = mujoco.MjvCamera()
            self._camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
            self._camera.trackbodyid = self.model.body("base").id
            self._camera.distance, self._camera.elevation = 2.0, -35.0
        self._renderer.update_scene(self.data, camera=self._camera)
        return self._renderer.render()

    def close(self) -> None:
        """Free the renderer (idempotent: safe to call twice, before any episode, or after a
        render that failed)."""
        renderer, self._renderer = self._renderer, None
        if renderer is not None:
            renderer.close()


GL_BACKENDS = {
    "egl": "a GPU driver, headless",
    "osmesa": "software rendering, headless",
    "glfw": "a display",
}
"""The ``MUJOCO_GL`` values that render offscreen, and what each needs."""


def no_gl_message(exc: BaseException) -> str:
    """Why ``render()`` cannot render: the ``MUJOCO_GL`` in effect and the values that work."""
    value = os.environ.get("MUJOCO_GL")
    now = f"MUJOCO_GL={value}" if value else "MUJOCO_GL is unset (mujoco picks glfw)"
    works = ", ".join(f"{k} ({v})" for k, v in GL_BACKENDS.items())
    return (
        f"cannot render offscreen: {now}, and mujoco could not open an OpenGL context "
        f"({type(exc).__name__}: {exc}); set MUJOCO_GL to one of {works} before mujoco is "
        "first imported"
    )
