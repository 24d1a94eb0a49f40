"""Experiment files (TOML) parsed into typed, validated config objects.

Every field is checked; an unknown key, a key that the table's kind does not use, a wrong type
or an out-of-range value raises one :class:`~omni_mj.errors.ConfigError` whose message names
the field (dotted path) and the allowed values. :class:`ExperimentConfig` is nested like the
file: ``cfg.timing.duration`` is ``[timing] duration``, ``cfg.initial.q`` is ``[initial] q``.
The config objects are defined in :mod:`omni_mj.experiment.schema` and re-exported here. See
``experiments/paper_a_exact.toml`` for an annotated example.

The tables are read one by one (``_nominal``, ``_reference``, …, each a small step), then the
checks that involve several tables (``_check_across``) run on the assembled config.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import get_args

from omni_mj import checks
from omni_mj.controllers import available, controller_class, default_label, make_gains
from omni_mj.errors import ConfigError
from omni_mj.experiment.reference_config import (
    MAX_HEADING,
    reference_from_table,
)
from omni_mj.experiment.schema import (
    PARAM_SOURCES,
    CircleReference,
    ControllerConfig,
    DisturbanceConfig,
    ExperimentConfig,
    FeasibilityConfig,
    Figure8Reference,
    ForceConfig,
    InitialConfig,
    LineReference,
    MetricsConfig,
    NominalConfig,
    OutputsConfig,
    ReferenceConfig,
    SquareReference,
    TimingConfig,
)
from omni_mj.experiment.tables import Table, read_toml
from omni_mj.robot.dynamics import MODEL_NAMES, ModelName
from omni_mj.sim.disturbances import ForceKind
from omni_mj.sim.plant import WORKSPACE, variant_from_mapping
from omni_mj.sim.references import PathKind

__all__ = [
    "FORCE_KINDS",
    "MAX_PHYSICS_STEP",
    "MIN_PHYSICS_STEP",
    "REFERENCE_KINDS",
    "CircleReference",
    "ControllerConfig",
    "DisturbanceConfig",
    "ExperimentConfig",
    "FeasibilityConfig",
    "Figure8Reference",
    "ForceConfig",
    "InitialConfig",
    "LineReference",
    "MetricsConfig",
    "NominalConfig",
    "OutputsConfig",
    "ReferenceConfig",
    "SquareReference",
    "TimingConfig",
    "load",
    "parse",
]

REFERENCE_KINDS: tuple[PathKind, ...] = get_args(PathKind)
NOMINAL_MODELS: tuple[ModelName, ...] = MODEL_NAMES
FORCE_KINDS: tuple[ForceKind, ...] = get_args(ForceKind)


FORCE_KEYS = {
    "start": ("step", "impulse", "sinusoid"),
    "width": ("impulse",),
    "frequency": ("sinusoid",),
}
"""The keys of a ``[[disturbances.forces]]`` table that only some kinds use."""
MAX_PHYSICS_STEP = 0.005
"""Largest MuJoCo timestep [s] accepted: the roller contacts (solref 0.004) need ≤ 0.002 to be
accurate and become unstable beyond ~0.005."""
MIN_PHYSICS_STEP = 1e-5
"""Smallest MuJoCo timestep [s] accepted (100 kHz): the contacts are accurate from 0.002 s
down, so a smaller step only multiplies the run time (1e-308 would never finish)."""
MAX_FORCE = 1e12
"""Largest |entry| of a disturbance wrench [N, N, N m]: far beyond any physical shove (a test
makes MuJoCo's state invalid with 1e12); 1e300 overflowed the ode plant's RK4 in one period."""
MAX_NOISE = WORKSPACE
"""Largest standard deviation of a measurement's noise (in its units: m, rad, m/s, rad/s);
near 1e300 the controllers' arithmetic overflowed."""


def _nominal(t: Table) -> NominalConfig:
    cfg = NominalConfig(
        t.choice("model", "derived", NOMINAL_MODELS),
        t.choice("params", "mjcf", PARAM_SOURCES),
        t.boolean("back_emf", False),
    )
    t.finish()
    if cfg.back_emf and cfg.model != "derived":
        raise ConfigError(
            f"nominal.back_emf = true needs nominal.model = 'derived' (the paper's model has no "
            f"back-EMF term), got model {cfg.model!r}"
        )
    return cfg


def _controllers(value: object) -> tuple[ControllerConfig, ...]:
    if not isinstance(value, list) or not value:
        raise ConfigError(
            "controllers must be a non-empty list of [[controllers]] tables, "
            f"each with type in {list(available())}"
        )
    out: list[ControllerConfig] = []
    for i, item in enumerate(value):
        t = Table(item, f"controllers[{i}]")
        kind = t.get("type", "")
        if not (isinstance(kind, str) and (":" in kind or kind in available())):
            raise ConfigError(
                f"controllers[{i}].type must be one of {list(available())} or "
                f"'package.module:Class', got {kind!r}"
            )
        try:  # the registry decides what names a controller (not a fixed list here)
            controller_class(kind)
        except ConfigError as exc:  # a plugin that cannot be used: the registry says why
            raise ConfigError(f"controllers[{i}].type: {exc}") from None
        label = checks.name(f"controllers[{i}].label", t.get("label", default_label(kind)))
        if label.casefold() in (c.label.casefold() for c in out):
            raise ConfigError(
                f"controllers[{i}].label {label!r} is used twice; labels must be unique "
                "(ignoring case: they name files)"
            )
        gains = t.get("gains", {})
        if not isinstance(gains, Mapping):
            raise ConfigError(f"controllers[{i}].gains must be a table, got {gains!r}")
        t.finish()
        try:
            make_gains(kind, gains)
        except ConfigError as exc:
            raise ConfigError(f"controllers[{i}].gains: {exc}") from None
        out.append(ControllerConfig(kind, label, dict(gains)))
    return tuple(out)


def _force(t: Table) -> ForceConfig:
    cfg = ForceConfig(
        kind=t.choice("kind", "step", FORCE_KINDS),
        value=t.vector("value", None, 3),
        start=t.positive("start", 0.0, allow_zero=True),
        width=t.positive("width", 0.01),
        frequency=t.positive("frequency", 1.0),
    )
    t.finish()
    t.unused_by("kind", cfg.kind, FORCE_KEYS)
    if max(map(abs, cfg.value)) > MAX_FORCE:
        raise ConfigError(
            f"{t.path}.value must be within ±{MAX_FORCE:g} (N, N, N m), got {list(cfg.value)}"
        )
    return cfg


def _noise(
    t: Table,
) -> tuple[tuple[float, float, float], tuple[float, float, float], float]:
    """``[disturbances.noise]``: standard deviations of q, q̇ and the wheel speeds."""
    nq = t.vector("q", (0.0, 0.0, 0.0), 3)
    nqd = t.vector("qdot", (0.0, 0.0, 0.0), 3)
    nw = t.positive("wheel_speed", 0.0, allow_zero=True)
    for field, vec in (("q", nq), ("qdot", nqd), ("wheel_speed", (nw,))):
        if min(vec) < 0:
            raise ConfigError(
                f"disturbances.noise.{field} standard deviations must be ≥ 0, got {list(vec)}"
            )
        if max(vec) > MAX_NOISE:
            raise ConfigError(
                f"disturbances.noise.{field} standard deviations must be ≤ {MAX_NOISE:g} (the "
                f"workspace's half-width in m: more is no measurement), got {list(vec)}"
            )
    t.finish()
    return nq, nqd, nw


def _supply_voltage(events: object) -> tuple[tuple[float, float], ...]:
    """``[[disturbances.supply_voltage]]``: (time [s], value [V]) changes, sorted by time."""
    if not isinstance(events, list):
        raise ConfigError(
            "disturbances.supply_voltage must be a list of [[disturbances.supply_voltage]] tables "
            f"with time and value, got {events!r}"
        )
    changes = []
    for i, item in enumerate(events):
        c = Table(item, f"disturbances.supply_voltage[{i}]")
        changes.append((c.positive("time", None, allow_zero=True), c.positive("value", None)))
        c.finish()
    return tuple(sorted(changes))


def _disturbances(t: Table) -> DisturbanceConfig:
    forces = t.get("forces", [])
    if not isinstance(forces, list):
        raise ConfigError(f"disturbances.forces must be a list of tables, got {forces!r}")
    nq, nqd, nw = _noise(Table(t.get("noise", {}), "disturbances.noise"))
    cfg = DisturbanceConfig(
        forces=tuple(_force(Table(f, f"disturbances.forces[{i}]")) for i, f in enumerate(forces)),
        noise_q=nq,
        noise_qdot=nqd,
        noise_wheel_speed=nw,
        delay_steps=t.whole("delay_steps", 0),
        supply_voltage_changes=_supply_voltage(t.get("supply_voltage", [])),
    )
    t.finish()
    return cfg


def _timing(t: Table) -> TimingConfig:
    cfg = TimingConfig(
        physics_step=t.positive("physics_step", 0.001),
        control_period=t.positive("control_period", 0.001),
        duration=t.positive("duration", 20.0),
    )
    t.finish()
    if not MIN_PHYSICS_STEP <= cfg.physics_step <= MAX_PHYSICS_STEP:
        raise ConfigError(
            f"timing.physics_step must be ≤ {MAX_PHYSICS_STEP} s for stable contacts and "
            f"≥ {MIN_PHYSICS_STEP:g} s (smaller steps only cost time), got {cfg.physics_step}"
        )
    ratio = cfg.control_period / cfg.physics_step
    whole = math.isfinite(ratio) and math.isclose(ratio, round(ratio), rel_tol=0, abs_tol=1e-6)
    if ratio < 1 - 1e-9 or not whole:
        raise ConfigError(
            "timing.control_period must be a whole multiple (≥ 1) of timing.physics_step, got "
            f"{cfg.control_period} / {cfg.physics_step} = {ratio:.6g}"
        )
    if cfg.duration < 2 * cfg.control_period:
        raise ConfigError(
            "timing.duration must cover at least 2 control periods "
            f"(≥ {2 * cfg.control_period:g} s), got {cfg.duration}"
        )
    return cfg


def _initial(t: Table) -> InitialConfig:
    q = t.vector("q", InitialConfig.q, 3)
    t.finish()
    if max(abs(q[0]), abs(q[1])) > WORKSPACE or abs(q[2]) > MAX_HEADING:
        raise ConfigError(
            f"initial.q = {list(q)} is outside the workspace: |X|, |Y| must be ≤ {WORKSPACE:g} m "
            f"and |θ| ≤ {MAX_HEADING:g} rad"
        )
    return InitialConfig(q)


def _metrics(t: Table) -> MetricsConfig:
    cfg = MetricsConfig(
        settle_time=t.positive("settle_time", MetricsConfig.settle_time, allow_zero=True),
        slip_threshold=t.positive("slip_threshold", MetricsConfig.slip_threshold),
    )
    t.finish()
    return cfg


def _outputs(t: Table) -> OutputsConfig:
    cfg = OutputsConfig(
        record=t.boolean("record", OutputsConfig.record),
        figures=t.boolean("figures", OutputsConfig.figures),
        frame_rate=t.positive("frame_rate", OutputsConfig.frame_rate),
    )
    t.finish()
    return cfg


def _feasibility(t: Table) -> FeasibilityConfig:
    cfg = FeasibilityConfig(run_anyway=t.boolean("run_anyway", FeasibilityConfig.run_anyway))
    t.finish()
    return cfg


def _check_across(cfg: ExperimentConfig) -> None:
    """The checks that involve more than one table."""
    timing, dist = cfg.timing, cfg.disturbances
    if cfg.metrics.settle_time >= timing.duration:
        raise ConfigError(
            f"metrics.settle_time must be < timing.duration ({timing.duration}), "
            f"got {cfg.metrics.settle_time}"
        )
    if dist.delay_steps * timing.control_period >= timing.duration:
        raise ConfigError(
            f"disturbances.delay_steps ({dist.delay_steps} control periods = "
            f"{dist.delay_steps * timing.control_period:g} s) must be shorter than "
            f"timing.duration ({timing.duration} s): the controllers would never act"
        )
    for i, force in enumerate(dist.forces):
        if force.kind == "impulse" and force.width < timing.control_period - 1e-12:
            raise ConfigError(
                f"disturbances.forces[{i}].width must be ≥ timing.control_period "
                f"({timing.control_period} s): wrenches change once per period; got {force.width}"
            )
    reach = cfg.reference.reach(timing.duration)
    if not reach <= WORKSPACE:
        raise ConfigError(
            f"reference leaves the workspace: its {cfg.reference.kind} reaches |X| or |Y| = "
            f"{reach:.4g} m within timing.duration, beyond {WORKSPACE:g} m"
        )


def _root_scalars(root: Table, source: str) -> tuple[str, str, int]:
    """The experiment's ``name``, ``description`` and ``seed``."""
    name = checks.name("name", root.get("name", Path(source).stem if source else "experiment"))
    description = checks.text("description", root.get("description", ""))
    return name, description, checks.whole("seed", root.get("seed", 0))


def parse(data: Mapping[str, object], source: str = "") -> ExperimentConfig:
    """Validate a parsed TOML document. Raises ConfigError naming the bad field."""
    if isinstance(data, Mapping) and "base" in data and "axes" in data:
        raise ConfigError(
            f"{source or 'this'} is a sweep file (it has base and axes), not an experiment "
            "file: run it with omni-mj sweep"
        )
    checks.nesting("the experiment", data)
    root = Table(data, "experiment")
    name, description, seed = _root_scalars(root, source)

    def table(key: str) -> Table:
        return Table(root.get(key, {}), key)

    cfg = ExperimentConfig(
        name=name,
        description=description,
        seed=seed,
        plant=variant_from_mapping(checks.table("plant", root.get("plant", {}))),
        nominal=_nominal(table("nominal")),
        reference=reference_from_table(table("reference")),
        controllers=_controllers(root.get("controllers")),
        disturbances=_disturbances(table("disturbances")),
        timing=_timing(table("timing")),
        initial=_initial(table("initial")),
        metrics=_metrics(table("metrics")),
        outputs=_outputs(table("outputs")),
        feasibility=_feasibility(table("feasibility")),
        source=source,
    )
    root.finish()
    _check_across(cfg)
    return cfg


def load(path: str | Path) -> ExperimentConfig:
    """Read and validate an experiment file (see :func:`omni_mj.experiment.tables.read_toml`)."""
    return parse(read_toml(path, "experiment file"), str(path))
