"""Disturbances of the plant and of its sensing, as the task and the runner apply them.

Parsed from an experiment file's ``[disturbances]`` table by :mod:`omni_mj.experiment.config`;
applied by :class:`omni_mj.sim.task.TrackingTask` (forces, supply voltage) and by the runner
(noise, delay). They live in the sim layer because the task, below the experiment layer, needs
them.
"""

from __future__ import annotations

import dataclasses
from typing import Literal

import numpy as np

__all__ = ["DisturbanceConfig", "ForceConfig"]


ForceKind = Literal["constant", "step", "impulse", "sinusoid"]
"""How a disturbance wrench varies in time (see :class:`ForceConfig`)."""


@dataclasses.dataclass(frozen=True)
class ForceConfig:
    """External wrench [Fx, Fy, Mz] (world frame, N and N m) at the robot's centre of mass.

    ``constant``: always; ``step``: from ``start`` on; ``impulse``: during ``[start, start +
    width)``; ``sinusoid``: value·sin(2π·frequency·(t − start)) from ``start`` on.
    """

    kind: ForceKind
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

    def noise_std(self) -> np.ndarray:
        """Standard deviations of the measurement noise [q (3), q̇ (3), φ̇ (4)], shape (10,)."""
        return np.r_[self.noise_q, self.noise_qdot, np.full(4, self.noise_wheel_speed)]
