"""The base's rotation and its world angular velocity from ``qpos``/``qvel``: written once,
compiled, and read by every front door (the engine's record of each step, the dm_control
accessors, the ode plant), so that they agree to the bit.
"""

from __future__ import annotations

import numpy as np

from omni_mj.compiled import jit


@jit
def quat2mat(q: np.ndarray, out: np.ndarray) -> None:
    """The rotation matrix (row-major, 9) of the unit quaternion ``q`` = [w, x, y, z] (MuJoCo's
    ``mju_quat2Mat``)."""
    q0, q1, q2, q3 = q[0], q[1], q[2], q[3]
    q00, q01, q02, q03 = q0 * q0, q0 * q1, q0 * q2, q0 * q3
    q11, q12, q13, q22, q23, q33 = q1 * q1, q1 * q2, q1 * q3, q2 * q2, q2 * q3, q3 * q3
    out[0], out[4], out[8] = q00 + q11 - q22 - q33, q00 - q11 + q22 - q33, q00 - q11 - q22 + q33
    out[1], out[2] = 2.0 * (q12 - q03), 2.0 * (q13 + q02)
    out[3], out[5] = 2.0 * (q12 + q03), 2.0 * (q23 - q01)
    out[6], out[7] = 2.0 * (q13 - q02), 2.0 * (q23 + q01)


@jit
def world_rate(rot: np.ndarray, omega_body: np.ndarray, out: np.ndarray) -> None:
    """ω_world = R ω_body [rad/s] (3,), with ``rot`` the row-major rotation (9,)."""
    for a in range(3):
        out[a] = rot[3 * a] * omega_body[0] + rot[3 * a + 1] * omega_body[1]
        out[a] += rot[3 * a + 2] * omega_body[2]


@jit
def angular_velocity_world(quat: np.ndarray, omega_body: np.ndarray, out: np.ndarray) -> None:
    """The base's world angular velocity [rad/s] (3,) from its quaternion and ``qvel[3:6]``."""
    rot = np.empty(9)
    quat2mat(quat, rot)
    world_rate(rot, omega_body, out)
