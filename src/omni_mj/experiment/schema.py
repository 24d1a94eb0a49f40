"""The typed, frozen objects an experiment file is parsed into, nested like the file.

``cfg.timing.duration`` is ``[timing] duration``, ``cfg.initial.q`` is ``[initial] q``,
``cfg.metrics.settle_time`` is ``[metrics] settle_time``, and so on;
:mod:`omni_mj.experiment.config` reads and validates the file into them (and re-exports them).

Two tables are tagged unions, one class per value of their tag: ``[reference]`` by ``kind``
(:data:`ReferenceConfig`: :class:`CircleReference`, :class:`Figure8Reference`,
:class:`LineReference`) and ``[plant]`` by ``backend`` (:data:`~omni_mj.sim.plant.
PlantVariant`). Each class holds only the fields its kind uses.
"""

from __future__ import annotations

import abc
import dataclasses
from collections.abc import Mapping
from typing import Any, Literal, get_args

from omni_mj.errors import ArgumentError
from omni_mj.robot.dynamics import ModelName
from omni_mj.sim.disturbances import DisturbanceConfig, ForceConfig
from omni_mj.sim.plant import PlantVariant
from omni_mj.sim.references import (
    HeadingMode,
    Path,
    PathKind,
    Trajectory,
    circle,
    figure8,
    line,
    square,
)

__all__ = [
    "PARAM_SOURCES",
    "REFERENCE_TYPES",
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
    "ParamSource",
    "ReferenceConfig",
    "SquareReference",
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


@dataclasses.dataclass(frozen=True, kw_only=True)
class _Reference(abc.ABC):
    """What every kind of reference has: its tag and the heading law (see
    :mod:`omni_mj.sim.references`). Each subclass narrows ``kind`` to its own value and adds
    its path's fields.

    Attributes:
        kind: The tag, one of :data:`~omni_mj.sim.references.PathKind` (not an argument).
        heading_mode: One of :data:`~omni_mj.sim.references.HEADING_MODES`.
        heading: θ_d for ``"fixed"``, the offset for ``"spin"`` [rad].
        spin_rate: θ̇_d for ``"spin"`` [rad/s].
    """

    kind: PathKind = dataclasses.field(init=False)
    heading_mode: HeadingMode = "fixed"
    heading: float = 0.0
    spin_rate: float = 0.0

    @abc.abstractmethod
    def path(self) -> Path:
        """The planar path p(t)."""

    @abc.abstractmethod
    def reach(self, duration: float) -> float:
        """Largest |X| or |Y| [m] of the path during ``[0, duration]`` [s] (or a bound on it)."""

    def build(self) -> Trajectory:
        """The callable reference q_d(t): the path with this heading law."""
        return Trajectory(self.kind, self.path(), self.heading_mode, self.heading, self.spin_rate)


@dataclasses.dataclass(frozen=True, kw_only=True)
class CircleReference(_Reference):
    """``kind = "circle"``: p = center + radius·[cos ωt, sin ωt] with ω = ``rate``.

    Attributes:
        kind: ``"circle"``, the tag (not an argument).
        radius: The circle's radius [m] (> 0).
        rate: ω [rad/s] (non-zero; negative: clockwise).
        center: The circle's centre [m].
    """

    kind: Literal["circle"] = dataclasses.field(default="circle", init=False)
    radius: float = 1.0
    rate: float = 0.5
    center: tuple[float, float] = (0.0, 0.0)

    def path(self) -> Path:
        """The planar path p(t)."""
        return circle(self.radius, self.rate, self.center)

    def reach(self, duration: float) -> float:
        """Largest |X| or |Y| [m] of the path during ``[0, duration]`` [s]."""
        del duration  # a closed path: the same for any duration
        return max(map(abs, self.center)) + self.radius


@dataclasses.dataclass(frozen=True, kw_only=True)
class Figure8Reference(_Reference):
    """``kind = "figure8"``, the lemniscate of Gerono: p = center + size·[sin ωt, sin ωt cos ωt].

    Attributes:
        kind: ``"figure8"``, the tag (not an argument).
        size: Its half-width [m] (> 0).
        rate: ω [rad/s] (non-zero).
        center: Its centre [m].
    """

    kind: Literal["figure8"] = dataclasses.field(default="figure8", init=False)
    size: float = 1.0
    rate: float = 0.5
    center: tuple[float, float] = (0.0, 0.0)

    def path(self) -> Path:
        """The planar path p(t)."""
        return figure8(self.size, self.rate, self.center)

    def reach(self, duration: float) -> float:
        """A bound on the largest |X| or |Y| [m] of the path during ``[0, duration]`` [s]."""
        del duration  # a closed path: the same for any duration
        return max(abs(self.center[0]) + self.size, abs(self.center[1]) + self.size / 2)


@dataclasses.dataclass(frozen=True, kw_only=True)
class LineReference(_Reference):
    """``kind = "line"``: p = start + velocity·t.

    Attributes:
        kind: ``"line"``, the tag (not an argument).
        start: p(0) [m].
        velocity: ṗ [m/s].
    """

    kind: Literal["line"] = dataclasses.field(default="line", init=False)
    start: tuple[float, float] = (0.0, 0.0)
    velocity: tuple[float, float] = (0.3, 0.0)

    def path(self) -> Path:
        """The planar path p(t)."""
        return line(self.start, self.velocity)

    def reach(self, duration: float) -> float:
        """Largest |X| or |Y| [m] of the path during ``[0, duration]`` [s]."""
        end = [p + v * duration for p, v in zip(self.start, self.velocity, strict=True)]
        return max(map(abs, (*self.start, *end)))


@dataclasses.dataclass(frozen=True, kw_only=True)
class SquareReference(_Reference):
    """``kind = "square"``: the square of side ``size`` around ``center`` at constant
    ``speed``, its velocity stepping by 90° at each corner (:func:`~omni_mj.sim.references.
    square`).

    Attributes:
        kind: ``"square"``, the tag (not an argument).
        size: Its side [m] (> 0).
        speed: Its constant speed [m/s] (> 0).
        center: Its centre [m].
    """

    kind: Literal["square"] = dataclasses.field(default="square", init=False)
    size: float = 1.0
    speed: float = 0.5
    center: tuple[float, float] = (0.0, 0.0)

    def path(self) -> Path:
        """The planar path p(t)."""
        return square(self.size, self.speed, self.center)

    def reach(self, duration: float) -> float:
        """Largest |X| or |Y| [m] of the path during ``[0, duration]`` [s]."""
        del duration  # a closed path: the same for any duration
        return max(map(abs, self.center)) + self.size / 2


ReferenceConfig = CircleReference | Figure8Reference | LineReference | SquareReference
"""``[reference]``: the path q_d(t) and its heading law, one class per ``kind``."""

REFERENCE_TYPES: dict[PathKind, type[ReferenceConfig]] = {
    "circle": CircleReference,
    "figure8": Figure8Reference,
    "line": LineReference,
    "square": SquareReference,
}
"""The reference class of each ``kind``."""


@dataclasses.dataclass(frozen=True)
class ControllerConfig:
    """One controller of the experiment: its type, a unique label, and gain overrides."""

    type: str
    label: str
    gains: Mapping[str, object]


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
