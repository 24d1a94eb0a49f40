"""Physical parameter sets of the robot: Table I of the paper, or read from a compiled MJCF.

A :class:`Params` is immutable and validated at construction. It feeds the nominal models of
:mod:`omni_mj.robot.dynamics` (``m``, ``J``, ``Jw``, ``Fv``, ``r``, ``l``, ``alpha``) and the
motor model of :mod:`omni_mj.robot.motor` (``Kt``, ``Kb``, ``n``, ``Ra``, ``Vs``). DESIGN §3
explains why two sets exist: Table I's ``J`` and ``Jw`` are implausibly small, the MJCF's follow
from its geometry.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Literal, TypedDict, Unpack, get_args

import numpy as np

from omni_mj import checks
from omni_mj.errors import ConfigError
from omni_mj.robot import constants as c

__all__ = ["SOURCES", "ParamChanges", "Params", "Source"]

Source = Literal["table1", "mjcf", "custom"]
"""Where a parameter set's numbers come from."""
SOURCES: tuple[Source, ...] = get_args(Source)
"""Allowed values of :attr:`Params.source`."""


class ParamChanges(TypedDict, total=False):
    """The fields :meth:`Params.replace` may change, with their types (any subset)."""

    m: float
    J: float
    Jw: float
    Fv: float
    r: float
    l: float  # noqa: E741 (paper symbol)
    alpha: np.ndarray
    Kt: float
    Kb: float
    n: float
    Ra: float
    Vs: float
    source: Source


_POSITIVE = ("m", "J", "r", "l", "Kt", "Kb", "n", "Ra", "Vs")
_NON_NEGATIVE = ("Jw", "Fv")


@dataclass(frozen=True)
class Params:
    """Robot parameters (paper Table I symbols).

    Attributes:
        m: Total mass [kg] (> 0).
        J: Yaw inertia of the whole robot about the vertical axis through the centre [kg m²] (> 0).
        Jw: Effective inertia of one wheel about its axle [kg m²] (≥ 0), eq. (6).
        Fv: Viscous friction of one drive axis [N m s/rad] (≥ 0), eq. (6).
        r: Wheel radius [m] (> 0).
        l: Distance centre–wheel centre [m] (> 0).
        alpha: Body-frame wheel angles α_k [rad], read-only array of shape (4,) (DESIGN §1).
        Kt: Torque constant [N m/A] (> 0), eq. (5).
        Kb: Back-EMF constant [V s/rad] (> 0), eq. (4).
        n: Gear ratio (> 0).
        Ra: Armature resistance [Ω] (> 0).
        Vs: Supply (battery) voltage [V] (> 0); terminal voltage is ``Vs·u``, ``u ∈ [-1, 1]``.
            ``math.inf`` is an unlimited supply (the ode plant's; nothing clips the voltage).
        source: Where the numbers come from, one of :data:`SOURCES`.

    Equality and hashing use every field (``alpha`` through a hidden tuple copy).
    """

    m: float
    J: float
    Jw: float
    Fv: float
    r: float
    l: float  # noqa: E741 (paper symbol)
    alpha: np.ndarray = field(compare=False)
    Kt: float
    Kb: float
    n: float
    Ra: float
    Vs: float
    source: Source = "custom"
    _alpha_key: tuple[float, ...] = field(init=False, repr=False, compare=True)

    def __post_init__(self) -> None:
        for name in _POSITIVE + _NON_NEGATIVE:
            value = getattr(self, name)
            if name == "Vs" and isinstance(value, (int, float)) and value == math.inf:
                continue  # an unlimited supply
            x = checks.positive(f"Params.{name}", value, allow_zero=name in _NON_NEGATIVE)
            object.__setattr__(self, name, x)
        try:
            alpha = np.array(self.alpha, dtype=float)
        except (TypeError, ValueError):
            alpha = np.full(0, np.nan)
        if alpha.shape != (c.N_WHEELS,) or not np.all(np.isfinite(alpha)):
            raise ConfigError(
                f"Params.alpha must be a finite array of shape ({c.N_WHEELS},) [rad], "
                f"got {self.alpha!r}"
            )
        alpha.flags.writeable = False
        object.__setattr__(self, "alpha", alpha)
        object.__setattr__(self, "_alpha_key", tuple(float(a) for a in alpha))
        if self.source not in SOURCES:
            raise ConfigError(
                f"Params.source must be one of {', '.join(map(repr, SOURCES))}, got {self.source!r}"
            )

    # --- constructors ----------------------------------------------------------------------
    @classmethod
    def table1(cls) -> Params:
        """Table I of the paper verbatim (``J``, ``Jw`` included, see DESIGN §3)."""
        return cls(
            m=c.TABLE1_MASS,
            J=c.TABLE1_J,
            Jw=c.TABLE1_JW,
            Fv=c.TABLE1_FV,
            r=c.WHEEL_RADIUS,
            l=c.WHEEL_DISTANCE,
            alpha=c.WHEEL_ANGLES,
            Kt=c.MOTOR_KT,
            Kb=c.MOTOR_KB,
            n=c.GEAR_RATIO,
            Ra=c.MOTOR_RA,
            Vs=c.SUPPLY_VOLTAGE,
            source="table1",
        )

    # --- derived quantities -----------------------------------------------------------------
    @property
    def M(self) -> np.ndarray:  # noqa: N802 (paper symbol)
        """``diag(m, m, J)`` of eq. (3) [kg, kg, kg m²], shape (3, 3)."""
        return np.diag([self.m, self.m, self.J])

    def replace(self, **changes: Unpack[ParamChanges]) -> Params:
        """Copy with some fields changed (validated again); ``source`` becomes ``"custom"``
        unless given."""
        changes.setdefault("source", "custom")
        return dataclasses.replace(self, **changes)

    def scaled(
        self,
        factor: float = 1.0,
        *,
        mass: float | None = None,
        inertia: float | None = None,
        wheel_inertia: float | None = None,
        friction: float | None = None,
    ) -> Params:
        """Copy with the dynamic parameters multiplied (DESIGN §6 B: "F → 1.5F" is ``scaled(1.5)``).

        Args:
            factor: Default multiplier of all four groups.
            mass: Multiplier of ``m`` (default ``factor``).
            inertia: Multiplier of ``J`` (default ``factor``).
            wheel_inertia: Multiplier of ``Jw`` (default ``factor``).
            friction: Multiplier of ``Fv`` (default ``factor``).

        Returns:
            Params with ``source="custom"``; geometry and motor constants unchanged.
        """
        k = {
            "mass": factor if mass is None else mass,
            "inertia": factor if inertia is None else inertia,
            "wheel_inertia": factor if wheel_inertia is None else wheel_inertia,
            "friction": factor if friction is None else friction,
        }
        for name, value in k.items():
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ConfigError(
                    f"Params.scaled {name} must be a finite number > 0, got {value!r}"
                )
        return self.replace(
            m=self.m * k["mass"],
            J=self.J * k["inertia"],
            Jw=self.Jw * k["wheel_inertia"],
            Fv=self.Fv * k["friction"],
        )

    def to_dict(self) -> dict[str, float | str | list[float]]:
        """Plain-Python dict (``alpha`` as a list) for logging and JSON."""
        d: dict[str, float | str | list[float]] = {
            f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.init
        }
        d["alpha"] = [float(a) for a in self.alpha]
        return d
