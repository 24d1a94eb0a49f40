"""Reference trajectories q_d(t) with analytic first and second derivatives.

Each reference returns ``(q_d, q̇_d, q̈_d)`` (each shape (3,)) at time ``t``. Heading modes:

* ``"fixed"``: θ_d = ``heading`` (constant), the paper's circle (DESIGN §6);
* ``"tangent"``: θ_d follows the path direction (the robot faces where it goes);
* ``"spin"``: θ_d = ``heading`` + ``spin_rate``·t.

The paths are smooth except :func:`square`, whose velocity steps at its corners (a test of
what a controller does with a reference it cannot follow exactly).

A reference knows after how long the robot's demands along it repeat
(:attr:`Trajectory.demand_period`), so that a feasibility check needs one period, not the whole
duration.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Literal, get_args

import numpy as np

from omni_mj.errors import ConfigError

HeadingMode = Literal["fixed", "tangent", "spin"]
HEADING_MODES: tuple[HeadingMode, ...] = get_args(HeadingMode)
PathKind = Literal["circle", "figure8", "line", "square"]
"""The reference paths (:func:`circle`, :func:`figure8`, :func:`line`, :func:`square`)."""
State = tuple[np.ndarray, np.ndarray, np.ndarray]


@dataclasses.dataclass(frozen=True)
class Path:
    """A planar path ``t -> (p, ṗ, p̈)`` (each shape (2,)) and how its velocity repeats.

    Attributes:
        fn: The path [m, m/s, m/s²].
        period: ṗ and p̈ repeat after this time [s]; 0 if they are constant.
        turn_rate: If ṗ and p̈ turn at a constant rate (ṗ(t+τ) = R(turn_rate·τ) ṗ(t), likewise
            p̈) [rad/s]: a circle's ω, a line's 0; None otherwise.
        many: ``fn`` at many times at once, ``(N,) -> (p, ṗ, p̈)`` each of shape (N, 2), with
            the same numbers bit for bit (the same operations, elementwise); None: ``fn`` is
            called per time.
    """

    fn: Callable[[float], State]
    period: float
    turn_rate: float | None
    many: Callable[[np.ndarray], State] | None = None

    def __call__(self, t: float) -> State:
        """p, ṗ, p̈ at time t [s]."""
        return self.fn(t)


def _period_of(rate: float) -> float:
    """2π/|rate| [s], or 0 for a rate of 0 (nothing changes)."""
    return 2.0 * math.pi / abs(rate) if rate else 0.0


@dataclasses.dataclass(frozen=True)
class Trajectory:
    """A planar path p(t) with a heading law.

    Attributes:
        kind: One of :data:`PathKind`.
        path: ``t -> (p, ṗ, p̈)`` with each of shape (2,) [m, m/s, m/s²].
        heading_mode: One of :data:`HEADING_MODES`.
        heading: θ_d for ``"fixed"``, offset for ``"spin"`` [rad].
        spin_rate: θ̇_d for ``"spin"`` [rad/s].
    """

    kind: PathKind
    path: Callable[[float], State]
    heading_mode: HeadingMode = "fixed"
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

    @property
    def demand_period(self) -> float | None:
        """After how long the robot's demands along the reference repeat [s] (0: constant).

        The demands (voltages, wheel speeds, traction forces) depend on the heading θ and the
        world-frame ṗ, p̈, θ̇, θ̈ only, not on the position (a uniform floor), and are unchanged
        when the whole motion is turned about the vertical (an isotropic floor): they repeat
        when the path's velocity seen from the robot does. None when they never repeat exactly
        (a spin on a path whose velocity does not turn uniformly, e.g. a spinning figure-8), or
        for a path that does not say (a hand-made callable).
        """
        period = getattr(self.path, "period", None)
        turn_rate = getattr(self.path, "turn_rate", None)
        if period is None:
            return None
        if self.heading_mode != "spin" or self.spin_rate == 0.0:
            return period  # θ is constant or a function of the velocity's direction
        if turn_rate is None:
            return None
        return _period_of(turn_rate - self.spin_rate)  # the velocity turns in the body frame

    def sample(self, times: np.ndarray) -> State:
        """q_d, q̇_d, q̈_d at many times, each of shape (len(times), 3).

        The numbers are those of calling the trajectory at each time, bit for bit; a fixed or
        spinning heading on a path with :attr:`Path.many` is evaluated on whole arrays.
        """
        many = getattr(self.path, "many", None)
        if many is None or self.heading_mode == "tangent":
            rows = [self(float(t)) for t in times]
            return (
                np.array([r[0] for r in rows]),
                np.array([r[1] for r in rows]),
                np.array([r[2] for r in rows]),
            )
        t = np.array(times, dtype=float).reshape(-1)
        p, v, a = many(t)
        zeros = np.zeros(len(t))
        if self.heading_mode == "fixed":
            th, thd = np.full(len(t), float(self.heading)), zeros
        else:  # spin
            th, thd = self.heading + self.spin_rate * t, np.full(len(t), float(self.spin_rate))
        return (
            np.column_stack([p, th]),
            np.column_stack([v, thd]),
            np.column_stack([a, zeros]),
        )


def circle(
    radius: float, rate: float, center: tuple[float, float] = (0.0, 0.0), phase: float = 0.0
) -> Path:
    """p(t) = c + R [cos(ωt + φ), sin(ωt + φ)] (DESIGN §6: R = 1 m, ω = 0.5 rad/s)."""
    cx, cy = center

    def path(t: float) -> State:
        a = rate * t + phase
        ca, sa = np.cos(a), np.sin(a)
        p = np.array([cx + radius * ca, cy + radius * sa])
        v = radius * rate * np.array([-sa, ca])
        acc = -radius * rate**2 * np.array([ca, sa])
        return p, v, acc

    def many(t: np.ndarray) -> State:
        a = rate * t + phase
        ca, sa = np.cos(a), np.sin(a)
        p = np.column_stack([cx + radius * ca, cy + radius * sa])
        v = radius * rate * np.column_stack([-sa, ca])
        acc = -radius * rate**2 * np.column_stack([ca, sa])
        return p, v, acc

    return Path(path, _period_of(rate), rate, many)


def figure8(size: float, rate: float, center: tuple[float, float] = (0.0, 0.0)) -> Path:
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

    def many(t: np.ndarray) -> State:
        a = rate * t
        s, co = np.sin(a), np.cos(a)
        s2, c2 = np.sin(2 * a), np.cos(2 * a)
        p = np.column_stack([cx + size * s, cy + 0.5 * size * s2])
        v = size * rate * np.column_stack([co, c2])
        acc = size * rate**2 * np.column_stack([-s, -2 * s2])
        return p, v, acc

    return Path(path, _period_of(rate), 0.0 if rate == 0 else None, many)


def line(start: tuple[float, float], velocity: tuple[float, float]) -> Path:
    """p(t) = p0 + v t (constant velocity)."""
    p0, vel = np.asarray(start, float), np.asarray(velocity, float)

    def path(t: float) -> State:
        return p0 + vel * t, vel.copy(), np.zeros(2)

    def many(t: np.ndarray) -> State:
        n = len(t)
        return p0 + vel * t[:, None], np.tile(vel, (n, 1)), np.zeros((n, 2))

    return Path(path, 0.0, 0.0, many)


_SQUARE_CORNERS = np.array([[0.5, -0.5], [0.5, 0.5], [-0.5, 0.5], [-0.5, -0.5]])
"""The corners of the unit square, counter-clockwise from the bottom right."""
_SQUARE_SIDES = np.array([[0.0, 1.0], [-1.0, 0.0], [0.0, -1.0], [1.0, 0.0]])
"""The direction of travel along the side that leaves each corner."""


def square(size: float, speed: float, center: tuple[float, float] = (0.0, 0.0)) -> Path:
    """The square of side ``size`` [m] centred on ``center``, at constant ``speed`` [m/s].

    It starts in the middle of its right side (like the circle of radius size/2, at
    c + [size/2, 0]) and runs counter-clockwise. Along a side, p is linear, ṗ = speed × the
    side's direction and p̈ = 0; at each corner ṗ turns by 90° in one instant (a velocity
    step of speed·√2, whose Dirac acceleration no sampled q̈_d carries). ṗ is right-continuous:
    at a corner's instant it is the next side's. The demands repeat after the lap, 4·size/speed.
    """
    cx, cy = center
    perimeter = 4.0 * size

    def _at(t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Side index k (0: the right side, from the bottom-right corner) and the distance
        travelled along it [m]; the same operations on a float and on an array."""
        arc = np.mod(speed * np.asarray(t, dtype=float) + 0.5 * size, perimeter)
        k = np.minimum(np.floor(arc / size), 3.0).astype(int)  # arc < 4·size, up to rounding
        return k, arc - k * size

    def path(t: float) -> State:
        k, f = _at(t)
        corner, side = _SQUARE_CORNERS[k], _SQUARE_SIDES[k]
        p = np.array([cx + size * corner[0] + f * side[0], cy + size * corner[1] + f * side[1]])
        return p, speed * side, np.zeros(2)

    def many(t: np.ndarray) -> State:
        k, f = _at(t)
        corner, side = _SQUARE_CORNERS[k], _SQUARE_SIDES[k]
        p = np.column_stack(
            [cx + size * corner[:, 0] + f * side[:, 0], cy + size * corner[:, 1] + f * side[:, 1]]
        )
        return p, speed * side, np.zeros((len(t), 2))

    return Path(path, perimeter / speed, None, many)
