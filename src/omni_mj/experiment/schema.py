"""The typed, frozen objects an experiment file is parsed into, nested like the file.

``cfg.timing.duration`` is ``[timing] duration``, ``cfg.initial.q`` is ``[initial] q``,
``cfg.metrics.settle_time`` is ``[metrics] settle_time``, and so on;
:mod:`omni_mj.experiment.config` reads and validates the file into them (and re-exports them).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any, Literal, get_args

from omni_mj.errors import ArgumentError
from omni_mj.robot.dynamics import ModelName
from omni_mj.sim.disturbances import DisturbanceConfig, ForceConfig
from omni_mj.sim.plant import PlantVariant
from omni_mj.sim.references import (
    HeadingMode,
    PathKind,
    Trajectory,
    circle,
    figure8,
    line,
    square,
)

__all__ = [
    "PARAM_SOURCES",
    "ControllerConfig",
    "DisturbanceConfig",
    "ExperimentConfig",
    "FeasibilityConfig",
    "ForceConfig",
    "InitialConfig",
    "MetricsConfig",
    "NominalConfig",
    "OutputsConfig",
    "ParamSource",
    "ReferenceConfig",
    "TimingConfig",
]

ParamSource = Literal["mjcf", "plant", "table1"]
"""Where the nominal model's parameters come from: the nominal robot's MJCF, this plant (exact),
or Table I."""
PARAM_SOURCES: tuple[ParamSource, ...] = get_args(ParamSource)


@dataclasses.dataclass(frozen=True)
class NominalConfig:
    """The controllers' nominal model: ``model`` (derived | paper), ``params`` source, back-EMF."""

    model: ModelName = "derived"
    params: ParamSource = "mjcf"
    back_emf: bool = False


@dataclasses.dataclass(frozen=True)
class ReferenceConfig:
    """Reference path and heading law (see :mod:`omni_mj.sim.references`)."""

    kind: PathKind = "circle"
    radius: float = 1.0
    rate: float = 0.5
    center: tuple[float, float] = (0.0, 0.0)
    size: float = 1.0
    start: tuple[float, float] = (0.0, 0.0)
    velocity: tuple[float, float] = (0.3, 0.0)
    speed: float = 0.5
    heading_mode: HeadingMode = "fixed"
    heading: float = 0.0
    spin_rate: float = 0.0

    def build(self) -> Trajectory:
        """The callable reference q_d(t)."""
        if self.kind == "circle":
            path = circle(self.radius, self.rate, self.center)
        elif self.kind == "figure8":
            path = figure8(self.size, self.rate, self.center)
        elif self.kind == "square":
            path = square(self.size, self.speed, self.center)
        else:
            path = line(self.start, self.velocity)
        return Trajectory(self.kind, path, self.heading_mode, self.heading, self.spin_rate)

    def reach(self, duration: float) -> float:
        """Largest |X| or |Y| [m] of the path during ``[0, duration]`` (a bound for figure8)."""
        if self.kind == "circle":
            return max(map(abs, self.center)) + self.radius
        if self.kind == "figure8":
            return max(abs(self.center[0]) + self.size, abs(self.center[1]) + self.size / 2)
        if self.kind == "square":
            return max(map(abs, self.center)) + self.size / 2
        end = [p + v * duration for p, v in zip(self.start, self.velocity, strict=True)]
        return max(map(abs, (*self.start, *end)))


@dataclasses.dataclass(frozen=True)
class ControllerConfig:
    """One controller of the experiment: its type, a unique label, and gain overrides."""

    type: str
    label: str
    gains: Mapping[str, Any]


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
class InitialConfig:
    """``[initial]``: the start pose ``q`` = [X, Y, θ] [m, m, rad]."""

    q: tuple[float, float, float] = (0.5, 0.5, 0.5)


@dataclasses.dataclass(frozen=True)
class MetricsConfig:
    """``[metrics]``: "after settling" means t ≥ ``settle_time`` [s]; a wheel slips when its
    slip speed exceeds ``slip_threshold`` [m/s]."""

    settle_time: float = 5.0
    slip_threshold: float = 0.02


@dataclasses.dataclass(frozen=True)
class OutputsConfig:
    """``[outputs]``: write the Rerun ``record``ing (at ``frame_rate`` [1/s]) and the figures."""

    record: bool = True
    figures: bool = True
    frame_rate: float = 30.0


@dataclasses.dataclass(frozen=True)
class FeasibilityConfig:
    """``[feasibility]``: ``run_anyway`` runs a reference the robot cannot follow."""

    run_anyway: bool = False


@dataclasses.dataclass(frozen=True)
class ExperimentConfig:
    """One experiment file, parsed; one attribute per table of the file."""

    name: str
    description: str
    seed: int
    plant: PlantVariant
    nominal: NominalConfig
    reference: ReferenceConfig
    controllers: tuple[ControllerConfig, ...]
    disturbances: DisturbanceConfig = dataclasses.field(default_factory=DisturbanceConfig)
    timing: TimingConfig = dataclasses.field(default_factory=TimingConfig)
    initial: InitialConfig = dataclasses.field(default_factory=InitialConfig)
    metrics: MetricsConfig = dataclasses.field(default_factory=MetricsConfig)
    outputs: OutputsConfig = dataclasses.field(default_factory=OutputsConfig)
    feasibility: FeasibilityConfig = dataclasses.field(default_factory=FeasibilityConfig)
    source: str = ""

    def as_dict(self) -> dict[str, Any]:
        """A JSON-serialisable view (for ``config.json`` in the run folder), nested likewise."""
        return dataclasses.asdict(self)

    def select(self, only: str | None) -> tuple[ControllerConfig, ...]:
        """The controllers labelled ``only`` or of type ``only`` (all of them for ``None``).

        Raises:
            ArgumentError: (argument ``only``) ``"no controller labelled 'pid' nor of that
                type; labels: [...]"``.
        """
        if only is None:
            return self.controllers
        chosen = tuple(c for c in self.controllers if only in (c.label, c.type))
        if not chosen:
            labels = [c.label for c in self.controllers]
            raise ArgumentError(
                "only", f"no controller labelled {only!r} nor of that type; labels: {labels}"
            )
        return chosen
