"""The closed loop: plant (``mjData``, stepped by :class:`~omni_mj.sim.plant_step.PlantStep`) ↔
sensing ↔ controller ↔ actuation.

:func:`prepare` builds what every controller of an experiment shares, once: the compiled plant,
its parameters, the nominal model, the reference (sampled at every control instant), the
feasibility verdict and each controller's gains. :func:`run_controller` then closes the loop
through ``mjData`` directly. Per control period it reads the measurable state from preallocated
views of ``qpos``, ``qvel`` and ``sensordata``, adds the seeded measurement noise (drawn in
blocks), asks the controller for voltages, delays them by whole control periods if asked, and
steps the plant — the same :class:`PlantStep` the dm_control Environment uses. It records only
what cannot be recomputed (:mod:`omni_mj.experiment.trace`); slip, torques, currents and the
voltage the battery let through are derived after the run.

What differs per ``[plant] backend`` is :mod:`omni_mj.experiment.plants`'s: with ``"ode"`` the
plant step is an :class:`~omni_mj.sim.ode_plant.OdePlant` (the paper's own world: the nominal
model integrated by RK4 with the motors of eq. 5), which writes its state into the same
``mjData``, so that nothing downstream changes. :func:`make_plant` builds either.

A run stops early, with the reason, within one control period of:
a non-finite state, a MuJoCo warning, the robot tipping (> 30°), leaving the floor (axle
more than 5 cm above its rest height), leaving the workspace (|X| or |Y| > 50 m), or a wheel
faster than 3× its no-load speed (status ``diverged``); its controller breaking the contract
(:mod:`omni_mj.controllers.contract`: it raised, returned a bad output or wrote into its
inputs; status ``failed``, the other controllers run on). Ctrl-C stops it too (status
``interrupted``).
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import math
import time
from collections.abc import Callable, Mapping

import mujoco
import numpy as np

from omni_mj.controllers import controller_class, make_controller, make_gains
from omni_mj.controllers.batch import BatchLaw
from omni_mj.controllers.batching import RowController, RowwiseBatch, make_law
from omni_mj.controllers.contract import cause_of, controller_name
from omni_mj.errors import ConfigError, InfeasibleReferenceError
from omni_mj.experiment import perturb
from omni_mj.experiment.budget import check_run_storage, frame_stride
from omni_mj.experiment.config import ControllerConfig, ExperimentConfig
from omni_mj.experiment.engine import Engine
from omni_mj.experiment.engine_rows import Row
from omni_mj.experiment.feasibility import Feasibility
from omni_mj.experiment.plants import PlantBackend, backend_of
from omni_mj.experiment.results import RunResult
from omni_mj.experiment.runaway import LoopLimits
from omni_mj.experiment.trace import (
    BatchTrace,
    OnChunk,
    PlantFacts,
    ReferenceSamples,
    RunInProgress,
)
from omni_mj.robot.dynamics import NominalModel, make_nominal
from omni_mj.robot.motor import max_wheel_speed
from omni_mj.robot.params import Params
from omni_mj.sim import plant as plant_mod
from omni_mj.sim.model_params import params_from_model
from omni_mj.sim.plant_step import PlantStep, forward_unactuated, place
from omni_mj.sim.references import Trajectory


@dataclasses.dataclass(frozen=True)
class Prepared:
    """Everything an experiment's runs share, built once by :func:`prepare`.

    Attributes:
        config: The experiment.
        model: The compiled plant (its timestep the experiment's); each run steps a copy.
        plant_params: Parameters read from the plant.
        nominal: The controllers' nominal model (DESIGN §3).
        reference: The trajectory q_d(t).
        samples: The reference at every control instant of a full run.
        feasibility: The reference's demands against the plant's limits.
        gains: Each controller's gains, by label.
        broken: Label → why that controller cannot be built (a plugin whose constructor
            raised: its run will fail at once, the others run; :mod:`omni_mj.controllers.
            contract`).
    """

    config: ExperimentConfig
    model: mujoco.MjModel
    plant_params: Params
    nominal: NominalModel
    reference: Trajectory
    samples: ReferenceSamples
    feasibility: Feasibility
    gains: Mapping[str, object]
    broken: Mapping[str, str] = dataclasses.field(default_factory=dict)

    @property
    def backend(self) -> PlantBackend:
        """What the plant's backend does differently (:mod:`omni_mj.experiment.plants`)."""
        return backend_of(self.config.plant)


@dataclasses.dataclass
class ExperimentResult:
    """All runs of one experiment, plus what they were run with."""

    prepared: Prepared
    runs: list[RunResult]

    @property
    def config(self) -> ExperimentConfig:
        """The experiment."""
        return self.prepared.config

    @property
    def feasibility(self) -> Feasibility:
        """The reference's feasibility verdict."""
        return self.prepared.feasibility

    @property
    def plant_params(self) -> Params:
        """Parameters of the plant."""
        return self.prepared.plant_params

    @property
    def nominal_params(self) -> Params:
        """Parameters of the nominal model."""
        return self.prepared.nominal.params

    @property
    def model(self) -> mujoco.MjModel:
        """The compiled plant."""
        return self.prepared.model


def nominal_params(
    cfg: ExperimentConfig, plant_model: mujoco.MjModel, plant_params: Params | None = None
) -> Params:
    """The controllers' parameters: Table I, the nominal MJCF, or the experiment's exact plant
    (``plant_params`` if given, else read from ``plant_model``)."""
    if cfg.nominal.params == "table1":
        return Params.table1()
    if cfg.nominal.params == "plant":
        return plant_params if plant_params is not None else params_from_model(plant_model)
    return mjcf_nominal_params()


@functools.cache
def mjcf_nominal_params() -> Params:
    """Parameters of the nominal MJCF robot, compiled once per process (every cell of a sweep
    with ``nominal.params = "mjcf"`` asks for them)."""
    return params_from_model(plant_mod.load_model("nominal"))


def build_nominal(
    cfg: ExperimentConfig, plant_model: mujoco.MjModel, plant_params: Params | None = None
) -> NominalModel:
    """The nominal model the controllers use (DESIGN §3). Its ``Vs`` is the plant's battery as
    built (``plant.supply_voltage``; ``inf`` for an unlimited supply) whatever the parameter
    source: the battery is hardware the controllers are built for, not one of the parameters
    they may not know (a battery schedule, ``[[disturbances.supply_voltage]]``, stays unknown
    to them)."""
    params = with_battery(nominal_params(cfg, plant_model, plant_params), cfg)
    return make_nominal(cfg.nominal.model, params, back_emf=cfg.nominal.back_emf)


def sample_reference(reference: Trajectory, cfg: ExperimentConfig) -> ReferenceSamples:
    """The reference at the start of every control period, with a continuous heading.

    The times are the physics clock's (MuJoCo adds one timestep per substep, so period k
    starts at a sum of k·n steps, not at k·T); a tangent heading, in (−π, π], is unwrapped.
    """
    timing = cfg.timing
    n = round(timing.duration / timing.control_period)
    clock = np.cumsum(np.full(n * timing.substeps, timing.physics_step))
    times = np.concatenate([[0.0], clock[timing.substeps - 1 :: timing.substeps][: n - 1]])
    q, qdot, qddot = reference.sample(times)
    turns = np.diff(q[:, 2])
    for i in np.flatnonzero(np.abs(turns) > math.pi):  # remainder(d, 2π) is d for |d| ≤ π
        turns[i] = math.remainder(float(turns[i]), 2 * math.pi)
    q[:, 2] = np.cumsum(np.concatenate([q[:1, 2], turns]))  # n ≥ 2: 2 periods at least
    for arr in (times, q, qdot, qddot):
        arr.flags.writeable = False  # shared by every run of the experiment (as views)
    return ReferenceSamples(times, q, qdot, qddot)


def prepare(cfg: ExperimentConfig) -> Prepared:
    """Compile the plant, build the nominal model, the reference and the gains, and check the
    reference's feasibility: once per experiment.

    Raises:
        ConfigError: A run would preallocate more than
            :data:`~omni_mj.experiment.budget.MAX_RUN_BYTES`, a gain is invalid (alone or with
            the control period: every controller is built once), or the
            reference is infeasible and the file does not say ``run_anyway``.
    """
    cfg = perturb.from_environment(cfg)  # the test suite's stand-in for another CPU
    model = plant_mod.load_model(cfg.plant)
    model.opt.timestep = cfg.timing.physics_step
    check_run_storage(cfg, model.nq)  # before anything the size of the run is allocated
    backend = backend_of(cfg.plant)
    plant_params = with_battery(backend.parameters(model), cfg)
    reference = cfg.reference.build()
    timing = cfg.timing
    feas = backend.feasibility(reference, plant_params, timing.duration, timing.physics_step)
    if not feas.feasible and not cfg.feasibility.run_anyway:
        raise InfeasibleReferenceError(
            f"reference is infeasible for this robot: {feas.describe()}; change [reference] "
            "or set [feasibility] run_anyway = true"
        )
    nominal = build_nominal(cfg, model, plant_params)
    gains = {c.label: make_gains(c.type, c.gains) for c in cfg.controllers}
    broken = {}
    for i, c in enumerate(cfg.controllers):  # what a run builds is refused now, not mid-run
        try:
            make_controller(c.type, nominal, cfg.timing.control_period, gains[c.label])
        except ConfigError as exc:
            raise ConfigError(f"controllers[{i}] ({c.label!r}): {exc}") from None
        except (Exception, SystemExit) as exc:  # a plugin's broken constructor fails its run
            name = controller_name(c.label, c.type)
            broken[c.label] = f"controller {name} {cause_of(exc, 'constructor')}"
    return Prepared(
        config=cfg,
        model=model,
        plant_params=plant_params,
        nominal=nominal,
        reference=reference,
        samples=sample_reference(reference, cfg),
        feasibility=feas,
        gains=gains,
        broken=broken,
    )


def with_battery(params: Params, cfg: ExperimentConfig) -> Params:
    """``params`` with ``Vs`` = the plant's battery as built (``plant.supply_voltage``; ``inf``
    for an unlimited supply): the plant's and the controllers' parameters alike."""
    supply = cfg.plant.supply_voltage
    return params if params.Vs == supply else params.replace(Vs=supply, source=params.source)


def make_plant(prepared: Prepared) -> tuple[mujoco.MjModel, mujoco.MjData, PlantStep]:
    """A private copy of the plant placed at q0 (derived fields computed, warnings marked),
    with its plant step (:meth:`~omni_mj.experiment.plants.PlantBackend.step`: a
    :class:`PlantStep`, or an ``OdePlant`` for ``backend = "ode"``): the runner's side of the
    plant before the first period."""
    cfg = prepared.config
    model = copy.deepcopy(prepared.model)
    data = mujoco.MjData(model)
    place(model, data, cfg.initial.q)
    forward_unactuated(model, data)
    plant = prepared.backend.step(model, data, prepared.plant_params, cfg.disturbances)
    plant.mark_warnings()
    return model, data, plant


def _law(
    prepared: Prepared, ctrl_cfg: ControllerConfig, controller: RowController | BatchLaw | None
) -> BatchLaw:
    """The run's batch law with one row: ``controller`` (a batch law, or a per-row controller
    wrapped in a loop over its one row), else the one ``ctrl_cfg`` describes."""
    if isinstance(controller, BatchLaw):
        return controller
    if controller is not None:
        return RowwiseBatch([controller])
    gains = prepared.gains[ctrl_cfg.label]
    dt = prepared.config.timing.control_period
    return make_law(controller_class(ctrl_cfg.type), [prepared.nominal], dt, [gains])


def run_controller(
    prepared: Prepared,
    ctrl_cfg: ControllerConfig,
    *,
    progress: Callable[[float, bool], None] | None = None,
    controller: RowController | BatchLaw | None = None,
    on_chunk: OnChunk | None = None,
) -> RunResult:
    """Run one controller of the experiment on a private copy of the plant.

    ``controller`` replaces the one ``ctrl_cfg`` describes (anything with the controllers'
    ``compute``, run through a loop over its one row, or a one-row
    :class:`~omni_mj.controllers.batch.BatchLaw`; used by tests and tools), ``ctrl_cfg`` then
    gives only the label.

    Every controller sees the same noise realisation (its generator is seeded with the
    experiment seed alone), so that comparisons are paired. ``progress(fraction, final)`` is
    called every 100 control steps with ``final`` False, and once when the run ends with the
    fraction actually simulated (1.0 only if it completed) and ``final`` True. ``on_chunk``
    (e.g. the live Rerun stream) is called on the same ticks with the run so far.
    """
    cfg = prepared.config
    timing, dist = cfg.timing, cfg.disturbances
    model, data, plant = make_plant(prepared)
    n_steps = len(prepared.samples.time)
    stride = frame_stride(cfg.outputs.frame_rate, timing.control_period, n_steps)
    trace = BatchTrace(n_steps, 1, model.nq, stride)
    name = controller_name(ctrl_cfg.label, ctrl_cfg.type if controller is None else ctrl_cfg.label)
    row = Row(
        model=model,
        data=data,
        plant=plant,
        limits=LoopLimits.of(model, max_wheel_speed(prepared.plant_params)),
        noise_std=dist.noise_std(),
        rng=np.random.default_rng(cfg.seed),
        delay=dist.delay_steps,
        samples=prepared.samples,
        name=name,
    )
    law, one = _law(prepared, ctrl_cfg, controller), slice(0, 1)
    facts = PlantFacts(model, plant.nominal_supply, plant.supply_changes, dist.delay_steps)

    def view(steps: int) -> RunInProgress:
        tr = trace.row(0, steps, one, list(law.diagnostics), copy=False)
        return RunInProgress(ctrl_cfg.label, tr, prepared.samples, facts, timing.control_period)

    def tick(steps: int) -> None:
        if on_chunk is not None:
            on_chunk(view(steps), False)
        if progress is not None:
            progress(steps / n_steps, False)

    wall0 = time.perf_counter()
    engine = Engine([row], [(one, law)], trace, timing.substeps, timing.control_period,
                    on_tick=tick)  # fmt: skip
    engine.run()
    if on_chunk is not None:
        on_chunk(view(row.steps), True)
    tr = trace.row(0, row.steps, one, list(law.diagnostics))
    result = tr.result(ctrl_cfg.label, timing.control_period, prepared.samples, facts)
    wall = time.perf_counter() - wall0  # the loop and the signals derived after it
    result.status, result.reason, result.wall_time = row.status, row.reason, wall
    result.traceback = row.traceback
    if progress is not None:
        progress(result.n_steps / n_steps, True)
    return result


def run_experiment(
    cfg: ExperimentConfig,
    *,
    only: str | None = None,
    progress: Callable[[str, float, bool], None] | None = None,
    on_run: Callable[[RunResult], None] | None = None,
    prepared: Prepared | None = None,
    on_chunk: OnChunk | None = None,
) -> ExperimentResult:
    """Run every controller of the experiment (or only the one labelled ``only``).

    Args:
        cfg: The experiment.
        only: A controller label or type to run alone.
        progress: Called with (label, fraction simulated, final) as in :func:`run_controller`.
        on_run: Called with each finished run (the CLI saves it at once).
        prepared: The result of :func:`prepare`, if the caller has it already.
        on_chunk: Handed each run in progress, as in :func:`run_controller`.
    """
    ctrl_cfgs = cfg.select(only)
    prepared = prepared or prepare(cfg)
    runs = []
    for c in ctrl_cfgs:

        def report(fraction: float, final: bool, label: str = c.label) -> None:
            if progress is not None:
                progress(label, fraction, final)

        run = run_controller(prepared, c, progress=report, on_chunk=on_chunk)
        runs.append(run)
        if on_run is not None:
            on_run(run)
        if run.status == "interrupted":
            break
    return ExperimentResult(prepared, runs)
