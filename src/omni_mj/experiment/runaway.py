"""When a run is beyond recovery: the thresholds of a runaway and the reason given for one.

The engine screens every row after every control period with a compiled check
(:func:`omni_mj.experiment.engine_kernels.screen`, a hair early); :func:`runaway` decides for
the rows it flags and says why.
"""

from __future__ import annotations

import dataclasses
import math

import mujoco

from omni_mj.sim.plant import WORKSPACE

TILT_LIMIT = math.radians(30.0)
"""Runaway: the robot has tipped over [rad]."""
COS_TILT_LIMIT = math.cos(TILT_LIMIT)
LIFT_LIMIT = 0.05
"""Runaway: the axle is this far above its rest height [m]: the robot left the floor."""
SPEED_FACTOR = 3.0
"""Runaway: a wheel spins faster than this multiple of its no-load speed."""


@dataclasses.dataclass(frozen=True)
class LoopLimits:
    """Runaway thresholds of one plant: axle height [m] and wheel speed [rad/s]."""

    max_height: float
    max_wheel_speed: float

    @classmethod
    def of(cls, model: mujoco.MjModel, no_load_speed: float) -> LoopLimits:
        """The limits for ``model`` (rest height from its ``home`` keyframe)."""
        rest = float(model.key("home").qpos[2])
        return cls(rest + LIFT_LIMIT, SPEED_FACTOR * no_load_speed)


def runaway(state: list[float], wheel: list[float], limits: LoopLimits, rest: float) -> str:
    """Why the state is beyond recovery, or "" if it is not (cheap: runs every control step).

    The voltages are not looked at: they were checked finite before they reached the plant
    (:mod:`omni_mj.controllers.contract`, :func:`omni_mj.checks.voltages`), and any magnitude
    is legal (the plant clips).

    Args:
        state: ``qpos[0:7]`` and ``qvel[0:6]`` of the free joint (and the yaw rate), as floats.
        wheel: Wheel speeds [rad/s].
        limits: The thresholds.
        rest: Rest height of the axle [m] (for the message).
    """
    if not math.isfinite(sum(state) + sum(wheel)):  # NaN/Inf propagate through sums
        return "non-finite state (NaN/Inf)"
    x, y, z, _, qx, qy, _ = state[0:7]
    cos_tilt = 1.0 - 2.0 * (qx * qx + qy * qy)  # cos of the base z axis' tilt
    if cos_tilt < COS_TILT_LIMIT:
        tilt = math.degrees(math.acos(max(-1.0, min(1.0, cos_tilt))))
        return f"robot tipped over (tilt {tilt:.0f}° > {math.degrees(TILT_LIMIT):.0f}°)"
    if z > limits.max_height:
        return f"robot left the floor (axle {z - rest:.3f} m above rest)"
    if max(abs(x), abs(y)) > WORKSPACE:
        return f"robot left the workspace (|X|, |Y| ≤ {WORKSPACE:g} m)"
    if max(map(abs, wheel)) > limits.max_wheel_speed:
        limit = limits.max_wheel_speed
        return f"wheel speed beyond {SPEED_FACTOR:g}× the no-load speed ({limit:.1f} rad/s)"
    return ""


def limits_row(limits: LoopLimits) -> list[float]:
    """The thresholds of one row as the compiled screen reads them: [cos of the tilt limit,
    max axle height [m], workspace half-width [m], max wheel speed [rad/s]]."""
    return [COS_TILT_LIMIT, limits.max_height, WORKSPACE, limits.max_wheel_speed]
