"""The robot model's physics numbers (its README's physics table), measured as the tests do.

Not a test: it prints the values the tests bound, so that a change of the model shows up as
numbers, not only as pass/fail.
"""

from __future__ import annotations

import sys
from pathlib import Path

import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "sim"))

from test_model import (
    DIRECTIONS,
    RIM_SPEED,
    feedforward_voltage,
    fixed_base_model,
    g_matrix,
)

from omni_mj.robot import constants as c
from omni_mj.sim import plant
from omni_mj.sim.physics import OmniPhysics


def _fresh() -> OmniPhysics:
    physics = OmniPhysics.from_mj_model(plant.load_model())
    with physics.reset_context():
        mujoco.mj_resetDataKeyframe(physics.model.ptr, physics.data.ptr, 0)
    return physics


def directions() -> None:
    scale = np.array([1.0, 1.0, c.WHEEL_DISTANCE])
    worst_heading, worst_mean, worst_inst = 0.0, 0.0, 0.0
    for direction in [*DIRECTIONS, (0.0, 0.0, 1.0)]:
        physics = _fresh()
        physics.data.ctrl[:] = feedforward_voltage(RIM_SPEED * np.asarray(direction) / scale, 0.0)
        physics.step(1500)
        meas, kin = [], []
        for _ in range(1000):
            physics.step()
            meas.append(physics.velocity() * scale)
            wheels = c.WHEEL_RADIUS * physics.wheel_speeds()
            kin.append(np.linalg.pinv(g_matrix(physics.pose()[2])) @ wheels * scale)
        meas, kin = np.array(meas), np.array(kin)
        speed = np.linalg.norm(meas.mean(axis=0))
        mean_err = np.linalg.norm(meas.mean(axis=0) - kin.mean(axis=0)) / speed
        inst_err = np.linalg.norm(meas - kin, axis=1).max() / speed
        label = (
            "rotation"
            if direction[2]
            else f"{np.degrees(np.arctan2(direction[1], direction[0])):5.0f}°"
        )
        if direction[2] == 0.0:
            heading = np.degrees(np.arctan2(meas[:, 1], meas[:, 0]))
            target = np.degrees(np.arctan2(direction[1], direction[0]))
            dev = np.abs((heading - target + 180) % 360 - 180).max()
            worst_heading = max(worst_heading, dev)
            worst_mean, worst_inst = max(worst_mean, mean_err), max(worst_inst, inst_err)
            print(
                f"  {label}: heading error max {dev:.2f}°, kinematics error mean {100 * mean_err:.2f} %, instantaneous max {100 * inst_err:.2f} %"
            )
        else:
            print(
                f"  {label}: kinematics error mean {100 * mean_err:.2f} %, instantaneous max {100 * inst_err:.2f} % (row-offset bound 5.3 %)"
            )
    print(
        f"  translations, worst: heading {worst_heading:.2f}°, mean {100 * worst_mean:.2f} %, instantaneous {100 * worst_inst:.2f} %"
    )


def motor() -> None:
    physics = OmniPhysics.from_mj_model(fixed_base_model())
    physics.data.ctrl[:] = [c.SUPPLY_VOLTAGE, 0, 0, 0]
    physics.forward()
    stall = physics.motor_torques()[0]
    physics.step(5000)
    expected = c.MOTOR_KT * c.GEAR_RATIO * c.SUPPLY_VOLTAGE / c.MOTOR_RA
    no_load = expected / (c.TABLE1_FV + c.MOTOR_KT * c.MOTOR_KB * c.GEAR_RATIO**2 / c.MOTOR_RA)
    print(
        f"  stall torque {stall:.3f} N·m (eq. 5: {expected:.3f}); no-load speed {physics.wheel_speeds()[0]:.3f} rad/s (eq. 5: {no_load:.3f})"
    )


def ripple() -> None:
    physics = _fresh()
    physics.data.ctrl[:] = feedforward_voltage(np.array([0.5, 0.0, 0.0]), 0.0)
    physics.step(2000)
    h, v = [], []
    for _ in range(3000):
        physics.step()
        h.append(physics.height())
        v.append(np.linalg.norm(physics.velocity()[:2]))
    v = np.array(v)
    print(
        f"  0.5 m/s: ride-height ripple {1e3 * np.ptp(h):.3f} mm, speed ripple std/mean {100 * v.std() / v.mean():.2f} %, mean speed {v.mean():.3f} m/s"
    )


def rest() -> None:
    physics = _fresh()
    q0 = physics.pose()
    physics.step(5000)
    q1 = physics.pose()
    print(
        f"  rest 5 s at 0 V: drift {1e6 * np.linalg.norm(q1[:2] - q0[:2]):.1f} µm, {np.degrees(q1[2] - q0[2]):.4f}°"
    )


def main() -> None:
    print("model physics (tests/sim/test_model.py bounds these):")
    rest()
    directions()
    motor()
    ripple()


if __name__ == "__main__":
    main()
