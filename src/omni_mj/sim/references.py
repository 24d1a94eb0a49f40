"""Reference trajectories q_d(t) with analytic first and second derivatives.

Each reference returns ``(q_d, q̇_d, q̈_d)`` (each shape (3,)) at time ``t``. Heading modes:

* ``"fixed"``: θ_d = ``heading`` (constant), the paper's circle (DESIGN §6);
* ``"tangent"``: θ_d follows the path direction (the robot faces where it goes);
* ``"spin"``: θ_d = ``heading`` + ``spin_rate``·t.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from omni_mj.errors import ConfigError

HEADING_MODES = ("fixed", "tangent", "spin")
State = tuple[np.ndarray, np.ndarray, np.ndarray]


@dataclasses.dataclass(frozen=True)
class Trajectory:
    """A planar path p(t) with a heading law.

    Attributes:
        kind: ``"circle"``, ``"figure8"`` or ``"line"``.
        path: ``t -> (p, ṗ, p̈)`` with each of shape (2,) [m, m/s, m/s²].
        heading_mode: One of :data:`HEADING_MODES`.
        heading: θ_d for ``"fixed"``, offset for ``"spin"`` [rad].
        spin_rate: θ̇_d for ``"spin"`` [rad/s].
    """

    kind: str
    path: Callable[[float], State]
    heading_mode: str = "fixed"
    heading: float = 0.0
    spin_rate: float = 0.0

    def __call__(self, t: float) -> State:
        """q_d, q̇_d, q̈_d at time t [s]."""
        p, v, a = self.path(t)
        if self.heading_mode == "fixed":
            th, thd, thdd = self.heading, 0.0, 0.0
        elif self.heading_mode == "spin":
            th, thd, thdd = self.heading + self.spin_rate * t, self.spin_rate, 0.0
        else:  # tangent: θ = atan2(ẏ, ẋ), θ̇ = (ẋÿ − ẏẍ)/|v|², θ̈ by differentiating that
            speed2 = float(v @ v)
            if speed2 < 1e-12:
                raise ConfigError("reference.heading_mode 'tangent' needs a path that never stops")
            th = float(np.arctan2(v[1], v[0]))
            cross = v[0] * a[1] - v[1] * a[0]
            thd = cross / speed2
            eps = 1e-5
            _, v2, a2 = self.path(t + eps)
            _, v1, a1 = self.path(t - eps)
            f2 = (v2[0] * a2[1] - v2[1] * a2[0]) / float(v2 @ v2)
            f1 = (v1[0] * a1[1] - v1[1] * a1[0]) / float(v1 @ v1)
            thdd = (f2 - f1) / (2 * eps)
        return (
            np.array([p[0], p[1], th]),
            np.array([v[0], v[1], thd]),
            np.array([a[0], a[1], thdd]),
        )

    def sample(self, times: np.ndarray) -> State:
        """q_d, q̇_d, q̈_d at many times, each of shape (len(times), 3)."""
        rows = [self(float(t)) for t in times]
        return tuple(np.array([r[i] for r in rows]) for i in range(3))  # type: ignore[return-value]


def circle(
    radius: float, rate: float, center: tuple[float, float] = (0.0, 0.0), phase: float = 0.0
):
    """p(t) = c + R [cos(ωt + φ), sin(ωt + φ)] (DESIGN §6: R = 1 m, ω = 0.5 rad/s)."""
    cx, cy = center

    def path(t: float) -> State:
        a = rate * t + phase
        ca, sa = np.cos(a), np.sin(a)
        p = np.array([cx + radius * ca, cy + radius * sa])
        v = radius * rate * np.array([-sa, ca])
        acc = -radius * rate**2 * np.array([ca, sa])
        return p, v, acc

    return path


def figure8(size: float, rate: float, center: tuple[float, float] = (0.0, 0.0)):
    """Lemniscate of Gerono: p(t) = c + A [sin(ωt), sin(ωt) cos(ωt)]."""
    cx, cy = center

    def path(t: float) -> State:
        a = rate * t
        s, co = np.sin(a), np.cos(a)
        s2, c2 = np.sin(2 * a), np.cos(2 * a)
        p = np.array([cx + size * s, cy + 0.5 * size * s2])
        v = size * rate * np.array([co, c2])
        acc = size * rate**2 * np.array([-s, -2 * s2])
        return p, v, acc

    return path


def line(start: tuple[float, float], velocity: tuple[float, float]):
    """p(t) = p0 + v t (constant velocity)."""
    p0, vel = np.asarray(start, float), np.asarray(velocity, float)

    def path(t: float) -> State:
        return p0 + vel * t, vel.copy(), np.zeros(2)

    return path
