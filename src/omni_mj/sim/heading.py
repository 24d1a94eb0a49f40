"""A continuous heading θ from the wrapped yaw of each control period.

MuJoCo's pose gives the yaw in (−π, π]; a robot that turns more than half a turn (or starts
near ±π) would see its heading jump by 2π. Every front door reports θ unwrapped instead,
continuous across ±π, with the one compiled :func:`unwrap`: the engine
(:mod:`omni_mj.experiment.engine_kernels`, N rows), the Gymnasium env (through the engine's
kernels) and the dm_control Environment (:mod:`omni_mj.sim.task`, :class:`ContinuousHeading`).

* The first heading of an episode is put on the 2π-branch nearest a target (the reference's
  heading at t = 0): ``θ + 2π·rint((θ_target − θ) / 2π)``.
* Each later one adds the wrapped change since the previous yaw, its IEEE remainder modulo 2π
  (``d`` itself when ``|d| ≤ π``), correct while the yaw turns less than half a turn per period.
"""

from __future__ import annotations

import math

import numpy as np

from omni_mj.compiled import jit

TWO_PI = 2.0 * math.pi


@jit
def yaw(qw: float, qx: float, qy: float, qz: float) -> float:
    """Heading θ [rad] in (−π, π] of the base quaternion [w, x, y, z]: the angle of the base
    x axis projected on the floor."""
    return math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))


@jit
def unwrap(k: int, theta: float, heading: np.ndarray, near: float) -> float:
    """The continuous heading of step ``k`` from the wrapped ``theta`` [rad] (see the module
    doc); ``heading`` = [previous wrapped, previous unwrapped] is updated; ``near`` is the
    target of step 0."""
    if k == 0:
        value = theta + TWO_PI * np.rint((near - theta) / TWO_PI)
    else:
        d = theta - heading[0]
        if abs(d) > math.pi:
            d -= TWO_PI * np.rint(d / TWO_PI)
        value = heading[1] + d
    heading[0], heading[1] = theta, value
    return value


class ContinuousHeading:
    """Unwraps a sequence of wrapped headings, one per control period (:func:`unwrap`)."""

    def __init__(self) -> None:
        self._state = np.full(2, math.nan)

    @property
    def previous(self) -> float:
        """The last wrapped heading seen [rad]."""
        return float(self._state[0])

    @property
    def value(self) -> float:
        """The last unwrapped heading [rad]."""
        return float(self._state[1])

    def start(self, theta: float, near: float) -> float:
        """The first heading of an episode: ``theta`` on the 2π-branch nearest ``near`` [rad]."""
        return unwrap(0, float(theta), self._state, float(near))

    def update(self, theta: float) -> float:
        """The next heading: the last one plus the wrapped change to ``theta`` [rad]."""
        return unwrap(1, float(theta), self._state, 0.0)
