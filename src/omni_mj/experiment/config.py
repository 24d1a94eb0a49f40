"""Experiment files (TOML) parsed into typed, validated config objects.

Every field is checked; an unknown key, a wrong type or an out-of-range value raises one
:class:`~omni_mj.errors.ConfigError` whose message names the field (dotted path) and the allowed
values. See ``experiments/paper_a_exact.toml`` for an annotated example.
"""

from __future__ import annotations

import dataclasses
import math
import re
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from omni_mj.errors import ConfigError
from omni_mj.experiment.tables import Table
from omni_mj.sim.plant import PlantVariant, variant_from_mapping
from omni_mj.sim.references import HEADING_MODES, Trajectory, circle, figure8, line

REFERENCE_KINDS = ("circle", "figure8", "line")
NOMINAL_MODELS = ("derived", "paper")
PARAM_SOURCES = ("mjcf", "plant", "table1")
FORCE_KINDS = ("constant", "step", "impulse", "sinusoid")
MAX_PHYSICS_STEP = 0.005
"""Largest MuJoCo timestep [s] accepted: the roller contacts (solref 0.004) need ≤ 0.002 to be
accurate and become unstable beyond ~0.005."""
NAME_PATTERN = re.compile(r"[A-Za-z0-9_-][A-Za-z0-9_.-]*")


@dataclasses.dataclass(frozen=True)
class NominalConfig:
    """The controllers' nominal model: ``model`` (derived | paper), ``params`` source, back-EMF."""

    model: str = "derived"
    params: str = "mjcf"
    back_emf: bool = False


@dataclasses.dataclass(frozen=True)
class ReferenceConfig:
    """Reference path and heading law (see :mod:`omni_mj.sim.references`)."""

    kind: str = "circle"
    radius: float = 1.0
    rate: float = 0.5
    center: tuple[float, float] = (0.0, 0.0)
    size: float = 1.0
    start: tuple[float, float] = (0.0, 0.0)
    velocity: tuple[float, float] = (0.3, 0.0)
    heading_mode: str = "fixed"
    heading: float = 0.0
    spin_rate: float = 0.0

    def build(self) -> Trajectory:
        """The callable reference q_d(t)."""
        if self.kind == "circle":
            path = circle(self.radius, self.rate, self.center)
        elif self.kind == "figure8":
            path = figure8(self.size, self.rate, self.center)
        else:
            path = line(self.start, self.velocity)
        return Trajectory(self.kind, path, self.heading_mode, self.heading, self.spin_rate)


@dataclasses.dataclass(frozen=True)
class ControllerConfig:
    """One controller of the experiment: its type, a unique label, and gain overrides."""

    type: str
    label: str
    gains: Mapping[str, Any]


@dataclasses.dataclass(frozen=True)
class ForceConfig:
    """External wrench [Fx, Fy, Mz] (world frame, N and N m) at the robot's centre of mass.

    ``constant``: always; ``step``: from ``start`` on; ``impulse``: during ``[start, start +
    width)``; ``sinusoid``: value·sin(2π·frequency·(t − start)) from ``start`` on.
    """

    kind: str
    value: tuple[float, float, float]
    start: float = 0.0
    width: float = 0.01
    frequency: float = 1.0


@dataclasses.dataclass(frozen=True)
class DisturbanceConfig:
    """Disturbances and sensing imperfections; all random draws come from the experiment seed."""

    forces: tuple[ForceConfig, ...] = ()
    noise_q: tuple[float, float, float] = (0.0, 0.0, 0.0)
    noise_qdot: tuple[float, float, float] = (0.0, 0.0, 0.0)
    noise_wheel_speed: float = 0.0
    delay_steps: int = 0
    supply_voltage_changes: tuple[tuple[float, float], ...] = ()


@dataclasses.dataclass(frozen=True)
class TimingConfig:
    """Physics step, control period (a whole multiple of it) and duration, all in seconds."""

    physics_step: float = 0.001
    control_period: float = 0.001
    duration: float = 20.0

    @property
    def substeps(self) -> int:
        """Physics steps per control period."""
        return round(self.control_period / self.physics_step)


@dataclasses.dataclass(frozen=True)
class ExperimentConfig:
    """One experiment file, parsed."""

    name: str
    description: str
    seed: int
    plant: PlantVariant
    nominal: NominalConfig
    reference: ReferenceConfig
    controllers: tuple[ControllerConfig, ...]
    disturbances: DisturbanceConfig
    timing: TimingConfig
    q0: tuple[float, float, float]
    settle_time: float
    slip_threshold: float
    record: bool
    figures: bool
    frame_rate: float
    run_anyway: bool
    source: str = ""

    def as_dict(self) -> dict[str, Any]:
        """A JSON-serialisable view (for ``config.json`` in the run folder)."""
        return dataclasses.asdict(self)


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


def _reference(t: Table) -> ReferenceConfig:
    kind = t.choice("kind", "circle", REFERENCE_KINDS)
    d = ReferenceConfig()
    cfg = ReferenceConfig(
        kind=kind,
        radius=t.positive("radius", d.radius),
        rate=t.number("rate", d.rate),
        center=t.vector("center", d.center, 2),  # type: ignore[arg-type]
        size=t.positive("size", d.size),
        start=t.vector("start", d.start, 2),  # type: ignore[arg-type]
        velocity=t.vector("velocity", d.velocity, 2),  # type: ignore[arg-type]
        heading_mode=t.choice("heading_mode", "fixed", HEADING_MODES),
        heading=t.number("heading", 0.0),
        spin_rate=t.number("spin_rate", 0.0),
    )
    t.finish()
    if kind in ("circle", "figure8") and cfg.rate == 0.0:
        raise ConfigError(f"reference.rate must be non-zero for a {kind}, got 0")
    if cfg.heading_mode == "spin" and cfg.spin_rate == 0.0:
        raise ConfigError(
            "reference.spin_rate must be non-zero with heading_mode = 'spin' (0 is 'fixed'), got 0"
        )
    if cfg.heading_mode != "spin" and t.has("spin_rate"):
        raise ConfigError(
            "reference.spin_rate is only used with heading_mode = 'spin', "
            f"got heading_mode {cfg.heading_mode!r}"
        )
    return cfg


def _controllers(value: Any) -> tuple[ControllerConfig, ...]:
    from omni_mj.controllers import CONTROLLERS, make_gains

    if not isinstance(value, list) or not value:
        raise ConfigError(
            "controllers must be a non-empty list of [[controllers]] tables, "
            f"each with type in {sorted(CONTROLLERS)}"
        )
    out, labels = [], set()
    for i, item in enumerate(value):
        t = Table(item, f"controllers[{i}]")
        kind = t.choice("type", "", tuple(sorted(CONTROLLERS)))
        label = t.get("label", kind)
        if not isinstance(label, str) or not label.isidentifier():
            raise ConfigError(f"controllers[{i}].label must be an identifier string, got {label!r}")
        if label in labels:
            raise ConfigError(
                f"controllers[{i}].label {label!r} is used twice; labels must be unique"
            )
        labels.add(label)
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
        value=t.vector("value", None, 3),  # type: ignore[arg-type]
        start=t.positive("start", 0.0, allow_zero=True),
        width=t.positive("width", 0.01),
        frequency=t.positive("frequency", 1.0),
    )
    t.finish()
    return cfg


def _disturbances(t: Table) -> DisturbanceConfig:
    forces = t.get("forces", [])
    if not isinstance(forces, list):
        raise ConfigError(f"disturbances.forces must be a list of tables, got {forces!r}")
    noise = Table(t.get("noise", {}), "disturbances.noise")
    nq = noise.vector("q", (0.0, 0.0, 0.0), 3)
    nqd = noise.vector("qdot", (0.0, 0.0, 0.0), 3)
    for field, vec in (("q", nq), ("qdot", nqd)):
        if min(vec) < 0:
            raise ConfigError(
                f"disturbances.noise.{field} standard deviations must be ≥ 0, got {list(vec)}"
            )
    nw = noise.positive("wheel_speed", 0.0, allow_zero=True)
    noise.finish()
    delay = t.get("delay_steps", 0)
    if isinstance(delay, bool) or not isinstance(delay, int) or delay < 0:
        raise ConfigError(f"disturbances.delay_steps must be a whole number ≥ 0, got {delay!r}")
    changes = []
    events = t.get("supply_voltage", [])
    if not isinstance(events, list):
        raise ConfigError(
            "disturbances.supply_voltage must be a list of [[disturbances.supply_voltage]] tables "
            f"with time and value, got {events!r}"
        )
    for i, item in enumerate(events):
        c = Table(item, f"disturbances.supply_voltage[{i}]")
        changes.append((c.positive("time", None, allow_zero=True), c.positive("value", None)))
        c.finish()
    cfg = DisturbanceConfig(
        forces=tuple(_force(Table(f, f"disturbances.forces[{i}]")) for i, f in enumerate(forces)),
        noise_q=nq,  # type: ignore[arg-type]
        noise_qdot=nqd,  # type: ignore[arg-type]
        noise_wheel_speed=nw,
        delay_steps=delay,
        supply_voltage_changes=tuple(sorted(changes)),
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
    ratio = cfg.control_period / cfg.physics_step
    if ratio < 1 - 1e-9 or not math.isclose(ratio, round(ratio), rel_tol=0, abs_tol=1e-6):
        raise ConfigError(
            "timing.control_period must be a whole multiple (≥ 1) of timing.physics_step, got "
            f"{cfg.control_period} / {cfg.physics_step} = {ratio:.6g}"
        )
    if cfg.duration < 2 * cfg.control_period:
        raise ConfigError(
            "timing.duration must cover at least 2 control periods "
            f"(≥ {2 * cfg.control_period:g} s), got {cfg.duration}"
        )
    if cfg.physics_step > MAX_PHYSICS_STEP:
        raise ConfigError(
            f"timing.physics_step must be ≤ {MAX_PHYSICS_STEP} s for stable contacts, "
            f"got {cfg.physics_step}"
        )
    return cfg


def parse(data: Mapping[str, Any], source: str = "") -> ExperimentConfig:
    """Validate a parsed TOML document. Raises ConfigError naming the bad field."""
    if isinstance(data, Mapping) and "base" in data and "axes" in data:
        raise ConfigError(
            f"{source or 'this'} is a sweep file (it has base and axes), not an experiment "
            "file: run it with omni-mj sweep"
        )
    root = Table(data, "experiment")
    name = root.get("name", Path(source).stem if source else "experiment")
    if not isinstance(name, str) or not NAME_PATTERN.fullmatch(name):
        raise ConfigError(
            "name must be letters, digits, '_', '-' or '.' (not starting with '.'): it names the "
            f"run folder; got {name!r}"
        )
    description = root.get("description", "")
    if not isinstance(description, str):
        raise ConfigError(f"description must be a string, got {description!r}")
    seed = root.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"seed must be a whole number ≥ 0, got {seed!r}")
    plant_table = root.get("plant", {})
    if not isinstance(plant_table, Mapping):
        raise ConfigError(f"plant must be a table, got {plant_table!r}")
    initial = Table(root.get("initial", {}), "initial")
    q0 = initial.vector("q", (0.5, 0.5, 0.5), 3)
    initial.finish()
    metrics = Table(root.get("metrics", {}), "metrics")
    settle = metrics.positive("settle_time", 5.0, allow_zero=True)
    slip = metrics.positive("slip_threshold", 0.02)
    metrics.finish()
    outputs = Table(root.get("outputs", {}), "outputs")
    record = outputs.boolean("record", True)
    figures = outputs.boolean("figures", True)
    frame_rate = outputs.positive("frame_rate", 30.0)
    outputs.finish()
    feas = Table(root.get("feasibility", {}), "feasibility")
    run_anyway = feas.boolean("run_anyway", False)
    feas.finish()
    timing = _timing(Table(root.get("timing", {}), "timing"))
    if settle >= timing.duration:
        raise ConfigError(
            f"metrics.settle_time must be < timing.duration ({timing.duration}), got {settle}"
        )
    disturbances = _disturbances(Table(root.get("disturbances", {}), "disturbances"))
    if disturbances.delay_steps * timing.control_period >= timing.duration:
        raise ConfigError(
            f"disturbances.delay_steps ({disturbances.delay_steps} control periods = "
            f"{disturbances.delay_steps * timing.control_period:g} s) must be shorter than "
            f"timing.duration ({timing.duration} s): the controllers would never act"
        )
    for i, force in enumerate(disturbances.forces):
        if force.kind == "impulse" and force.width < timing.control_period - 1e-12:
            raise ConfigError(
                f"disturbances.forces[{i}].width must be ≥ timing.control_period "
                f"({timing.control_period} s): wrenches change once per period; got {force.width}"
            )
    cfg = ExperimentConfig(
        name=name,
        description=description,
        seed=seed,
        plant=variant_from_mapping({**plant_table}),
        nominal=_nominal(Table(root.get("nominal", {}), "nominal")),
        reference=_reference(Table(root.get("reference", {}), "reference")),
        controllers=_controllers(root.get("controllers")),
        disturbances=disturbances,
        timing=timing,
        q0=q0,  # type: ignore[arg-type]
        settle_time=settle,
        slip_threshold=slip,
        record=record,
        figures=figures,
        frame_rate=frame_rate,
        run_anyway=run_anyway,
        source=source,
    )
    root.finish()
    return cfg


def load(path: str | Path) -> ExperimentConfig:
    """Read and validate an experiment file."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"experiment file not found: {path}")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"cannot read experiment file {path}: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path} is not valid TOML: {exc}") from None
    return parse(data, str(path))
