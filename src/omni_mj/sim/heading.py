"""A continuous heading θ from the wrapped yaw of each control period.

MuJoCo's pose gives the yaw in (−π, π]; a robot that turns more than half a turn (or starts
near ±π) would see its heading jump by 2π. Every front door reports θ unwrapped instead,
continuous across ±π: the experiment loop (:mod:`omni_mj.experiment.loop`, which inlines the same
two formulas in its hot path), the dm_control Environment (:mod:`omni_mj.sim.task`) and the
Gymnasium env (:mod:`omni_mj.gym`); the batched engine unwraps N rows at once
(:class:`ContinuousHeadings`). The same yaws give the same unwrapped headings, bit for bit.

* The first heading of an episode is put on the 2π-branch nearest a target (the reference's
  heading at t = 0): ``θ + 2π·round((θ_target − θ) / 2π)``.
* Each later one adds the wrapped change since the previous yaw: ``θ_u += remainder(θ − θ_prev,
  2π)``, correct while the yaw turns less than half a turn per period.
"""

from __future__ import annotations

import math

import numpy as np

TWO_PI = 2.0 * math.pi


def yaw(qw: float, qx: float, qy: float, qz: float) -> float:
    """Heading θ [rad] in (−π, π] of the base quaternion [w, x, y, z]: the angle of the base
    x axis projected on the floor.

    ``np.arctan2``, not ``math.atan2``: numpy's result can differ in the last bit, and every
    committed number was made with numpy's.
    """
    return float(np.arctan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz)))


class ContinuousHeading:
    """Unwraps a sequence of wrapped headings, one per control period (see the module doc)."""

    def __init__(self) -> None:
        self.previous = math.nan
        """The last wrapped heading seen [rad]."""
        self.value = math.nan
        """The last unwrapped heading [rad]."""

    def start(self, theta: float, near: float) -> float:
        """The first heading of an episode: ``theta`` on the 2π-branch nearest ``near`` [rad]."""
        self.previous = theta
        self.value = theta + TWO_PI * round((near - theta) / TWO_PI)
        return self.value

    def update(self, theta: float) -> float:
        """The next heading: the last one plus the wrapped change to ``theta`` [rad]."""
        self.value += math.remainder(theta - self.previous, TWO_PI)
        self.previous = theta
        return self.value


class ContinuousHeadings:
    """:class:`ContinuousHeading` for N rows at once (the batched engine), the same bits per row.

    ``remainder(d, 2π)`` is ``d`` itself whenever ``|d| ≤ π`` (IEEE remainder: the nearest
    multiple of 2π is 0, ties to even), which is every step of a robot turning less than half a
    turn per period; the other rows take :func:`math.remainder` one by one.

    Args:
        n: Rows.
    """

    def __init__(self, n: int) -> None:
        self.previous = np.full(n, math.nan)
        """The last wrapped headings seen [rad], (N,)."""
        self.value = np.full(n, math.nan)
        """The last unwrapped headings [rad], (N,)."""
        self._change = np.zeros(n)

    def start(self, theta: np.ndarray, near: np.ndarray) -> np.ndarray:
        """The first headings: each ``theta[i]`` on the 2π-branch nearest ``near[i]`` [rad]."""
        one = ContinuousHeading()
        for i, (t, target) in enumerate(zip(theta.tolist(), near.tolist(), strict=True)):
            self.value[i] = one.start(t, target)
        np.copyto(self.previous, theta)
        return self.value

    def update(self, theta: np.ndarray) -> np.ndarray:
        """The next headings (N,): the last ones plus the wrapped changes to ``theta`` [rad]."""
        d = self._change
        np.subtract(theta, self.previous, out=d)
        for i in np.flatnonzero(np.abs(d) > math.pi).tolist():
            d[i] = math.remainder(d[i], TWO_PI)
        np.add(self.value, d, out=self.value)
        np.copyto(self.previous, theta)
        return self.value
