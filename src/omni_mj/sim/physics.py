"""A thin, read-only accessor layer over the MuJoCo plant (dm_control ``Physics``).

Controllers never see this class: the runner reads the measurable state from it and hands the
controller plain arrays. Conventions (DESIGN §1, §7):

* ``q = [X, Y, θ]``: base position in the world plane [m] and yaw [rad], θ in (-π, π].
* ``q̇`` in the world frame. MuJoCo's free-joint ``qvel[0:3]`` is the world-frame linear velocity
  and ``qvel[3:6]`` the angular velocity *in the body frame*; the yaw rate is the world z
  component of the latter rotated to the world frame.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # headless: never try to open an X display

import mujoco
import numpy as np
from dm_control import mujoco as dm_mujoco

from omni_mj.robot.constants import WHEEL_RADIUS
from omni_mj.sim import heading
from omni_mj.sim.frames import angular_velocity_world
from omni_mj.sim.plant import WHEEL_NAMES
from omni_mj.sim.plant_step import substeps


class OmniPhysics(dm_mujoco.Physics):
    """dm_control ``Physics`` of the omni4 scene with named, read-only accessors.

    Build it with :meth:`from_mj_model` (``OmniPhysics.from_mj_model(plant.load_model(...))``).
    Every accessor returns a new array (never a view into ``mjData``).
    """

    @classmethod
    def from_mj_model(cls, model: mujoco.MjModel) -> OmniPhysics:
        """Wrap a compiled ``mujoco.MjModel`` (dm_control's ``from_model`` wants its wrapper)."""
        return cls.from_model(dm_mujoco.wrapper.MjModel(model))

    _ids_cache: dict[str, np.ndarray] | None = None

    def step(self, nstep: int = 1) -> None:
        """Advance ``nstep`` physics steps: :func:`omni_mj.sim.plant_step.substeps`, the same
        as the runner's (dm_control's legacy step); a new MuJoCo warning raises PhysicsError."""
        with self.check_invalid_state():
            substeps(self.model.ptr, self.data.ptr, nstep)

    def _ids(self) -> dict[str, np.ndarray]:
        if self._ids_cache is None:
            m = self.model.ptr
            joints = [
                mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"{w}_joint") for w in WHEEL_NAMES
            ]
            self._ids_cache = {
                "base": np.array([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "base")]),
                "wheel_body": np.array(
                    [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, w) for w in WHEEL_NAMES]
                ),
                "wheel_qpos": np.array([m.jnt_qposadr[j] for j in joints]),
                "wheel_dof": np.array([m.jnt_dofadr[j] for j in joints]),
                "actuator": np.array(
                    [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, w) for w in WHEEL_NAMES]
                ),
            }
        return self._ids_cache

    # --- base -------------------------------------------------------------------------------
    def base_quat(self) -> np.ndarray:
        """Base orientation quaternion [w, x, y, z], shape (4,)."""
        return self.data.qpos[3:7].copy()

    def yaw(self) -> float:
        """Heading θ [rad] in (-π, π]: the angle of the base x axis projected on the floor."""
        return heading.yaw(*self.data.qpos[3:7])

    def pose(self) -> np.ndarray:
        """q = [X, Y, θ] [m, m, rad], shape (3,)."""
        return np.array([self.data.qpos[0], self.data.qpos[1], self.yaw()])

    def height(self) -> float:
        """Height of the base origin (wheel-axle height) above the floor [m]."""
        return float(self.data.qpos[2])

    def tilt(self) -> float:
        """Angle between the base z axis and the world vertical [rad]."""
        _, x, y, _ = self.data.qpos[3:7]
        return float(np.arccos(np.clip(1.0 - 2.0 * (x * x + y * y), -1.0, 1.0)))

    def angular_velocity_world(self) -> np.ndarray:
        """Base angular velocity in the world frame [rad/s], shape (3,)."""
        out = np.empty(3)
        angular_velocity_world(self.data.qpos[3:7], self.data.qvel[3:6], out)
        return out

    def velocity(self) -> np.ndarray:
        """q̇ = [Ẋ, Ẏ, θ̇] in the world frame [m/s, m/s, rad/s], shape (3,)."""
        return np.array([self.data.qvel[0], self.data.qvel[1], self.angular_velocity_world()[2]])

    # --- wheels and motors ------------------------------------------------------------------
    def wheel_angles(self) -> np.ndarray:
        """Wheel angles φ [rad], shape (4,)."""
        return self.data.qpos[self._ids()["wheel_qpos"]].copy()

    def wheel_speeds(self) -> np.ndarray:
        """Wheel speeds φ̇ [rad/s] (the encoders), shape (4,)."""
        return self.data.qvel[self._ids()["wheel_dof"]].copy()

    def voltages(self) -> np.ndarray:
        """Terminal voltages currently applied (the controls) [V], shape (4,)."""
        return self.data.ctrl[self._ids()["actuator"]].copy()

    def motor_torques(self) -> np.ndarray:
        """Torque each motor applies to its wheel axle, after the gear [N m], shape (4,)."""
        a = self._ids()["actuator"]
        return self.data.actuator_force[a] * self.model.actuator_gear[a, 0]

    def currents(self) -> np.ndarray:
        """Armature currents i_a [A] (eq. 4–5: motor torque before the gear / Kt), shape (4,).

        MuJoCo's dcmotor stores ``gainprm = [Ra, K]`` with ``K = sqrt(Kt·Kb)``; for Table I
        (Kt = Kb) that is Kt.
        """
        a = self._ids()["actuator"]
        return self.data.actuator_force[a] / self.model.actuator_gainprm[a, 1]

    def wheel_tangents(self) -> np.ndarray:
        """World-frame rolling direction of each wheel (CCW tangent), shape (4, 3).

        The wheel frame's z axis ``a`` is the axle pointing to the centre; a positive wheel speed
        rolls the wheel centre along ``ẑ × (−a) = (a_y, −a_x, 0)``.
        """
        axles = self.data.xmat[self._ids()["wheel_body"]][:, [2, 5, 8]]
        return np.stack([axles[:, 1], -axles[:, 0], np.zeros(len(axles))], axis=1)

    def wheel_slip(self) -> np.ndarray:
        """Slip speed of each wheel along its rolling direction [m/s], shape (4,).

        ``r φ̇ − v_c·t``: rim speed minus the ground speed of the wheel centre along the rolling
        direction ``t``. Zero when the wheel rolls without slipping (the rollers make the
        axial direction free, so only this component is constrained). The wheel-centre velocity
        is that of a point of the base: ``v_c = v + ω × (p_c − p)``.
        """
        ids = self._ids()
        base = ids["base"][0]
        offsets = self.data.xpos[ids["wheel_body"]] - self.data.xpos[base]
        w = self.angular_velocity_world()
        vx = self.data.qvel[0] + w[1] * offsets[:, 2] - w[2] * offsets[:, 1]  # v + ω × Δp
        vy = self.data.qvel[1] + w[2] * offsets[:, 0] - w[0] * offsets[:, 2]
        axles = self.data.xmat[ids["wheel_body"]][:, [2, 5]]
        ground = vx * axles[:, 1] - vy * axles[:, 0]  # along the tangent (a_y, −a_x, 0)
        return WHEEL_RADIUS * self.wheel_speeds() - ground

    def robot_com(self) -> np.ndarray:
        """Centre of mass of the whole robot (base subtree) in the world frame [m], shape (3,)."""
        return self.data.subtree_com[self._ids()["base"][0]].copy()


# --- the same signals for a whole recorded run (vectorised, after the run) ----------------------


def wheel_ids(model: mujoco.MjModel) -> dict[str, np.ndarray]:
    """Indices of the wheels in ``mjData`` arrays, in wheel order, shape (4,) each.

    Keys: ``body``, ``qpos``, ``dof``, ``actuator`` and ``sensor`` (the address in
    ``sensordata`` of each wheel's ``jointvel`` sensor ``wheel{k}_speed``).
    """
    joints = [model.joint(f"{w}_joint") for w in WHEEL_NAMES]
    return {
        "body": np.array([model.body(w).id for w in WHEEL_NAMES]),
        "qpos": np.array([int(j.qposadr[0]) for j in joints]),
        "dof": np.array([int(j.dofadr[0]) for j in joints]),
        "actuator": np.array([model.actuator(w).id for w in WHEEL_NAMES]),
        "sensor": np.array([int(model.sensor(f"{w}_speed").adr[0]) for w in WHEEL_NAMES]),
    }


def wheel_contact_sensors(model: mujoco.MjModel) -> np.ndarray:
    """Addresses in ``sensordata`` of the ``<contact>`` sensors ``wheel{k}_contact``, shape (4,).

    Each reads the number of contacts between the wheel's subtree (hub and rollers) and the
    floor (``data="found"``): > 0 means the wheel touches the floor (``models/omni4/README.md``).
    """
    return np.array([int(model.sensor(f"{w}_contact").adr[0]) for w in WHEEL_NAMES])


def wheel_frames(model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
    """Each wheel's centre and axle in the base frame: positions [m] and unit axles, (4, 3) each.

    Both are constant: every wheel hangs directly from the base on a hinge along its own z
    axis through its origin (checked here), so spinning moves neither.
    """
    base = model.body("base").id
    ids = wheel_ids(model)
    centres, axles = np.empty((4, 3)), np.empty((4, 3))
    for k, (body, dof) in enumerate(zip(ids["body"], ids["dof"], strict=True)):
        joint = int(model.dof_jntid[dof])
        if model.body_parentid[body] != base or not (
            np.array_equal(model.jnt_axis[joint], [0.0, 0.0, 1.0])
            and not model.jnt_pos[joint].any()
        ):
            raise ValueError(f"{WHEEL_NAMES[k]}: expected a child of the base spinning about z")
        rot = np.empty(9)
        mujoco.mju_quat2Mat(rot, model.body_quat[body])
        centres[k], axles[k] = model.body_pos[body], rot.reshape(3, 3)[:, 2]
    return centres, axles


def wheel_slip_series(
    model: mujoco.MjModel,
    base_rot: np.ndarray,
    base_qvel: np.ndarray,
    omega_world: np.ndarray,
    wheel_speed: np.ndarray,
) -> np.ndarray:
    """:meth:`OmniPhysics.wheel_slip` over a recorded run, from the base state alone.

    Args:
        model: The plant.
        base_rot: Base orientation matrices (world from base), shape (N, 3, 3).
        base_qvel: Free-joint ``qvel[0:6]``, shape (N, 6).
        omega_world: Base angular velocity in the world frame [rad/s], shape (N, 3).
        wheel_speed: Wheel speeds φ̇ [rad/s], shape (N, 4).

    Returns:
        Slip speed ``r φ̇ − v_c·t`` of each wheel [m/s], shape (N, 4).
    """
    centres, axles = wheel_frames(model)
    offsets = np.einsum("nij,wj->nwi", base_rot, centres)  # p_c − p in the world frame
    a = np.einsum("nij,wj->nwi", base_rot, axles)
    w = omega_world[:, None, :]
    vx = base_qvel[:, 0:1] + w[..., 1] * offsets[..., 2] - w[..., 2] * offsets[..., 1]
    vy = base_qvel[:, 1:2] + w[..., 2] * offsets[..., 0] - w[..., 0] * offsets[..., 2]
    ground = vx * a[..., 1] - vy * a[..., 0]  # along the tangent (a_y, −a_x, 0)
    return WHEEL_RADIUS * wheel_speed - ground


def motor_torque_and_current(
    model: mujoco.MjModel, actuator_force: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """:meth:`OmniPhysics.motor_torques` and :meth:`OmniPhysics.currents` over a run.

    Args:
        model: The plant.
        actuator_force: The wheels' ``actuator_force`` (before the gear), shape (N, 4).

    Returns:
        Wheel-axle torque [N m] and armature current [A], shape (N, 4) each.
    """
    a = wheel_ids(model)["actuator"]
    return actuator_force * model.actuator_gear[a, 0], actuator_force / model.actuator_gainprm[a, 1]
