"""The robot's :class:`~omni_mj.robot.params.Params` read from a compiled MuJoCo model.

The robot layer knows the parameters on paper; this module measures them on the MJCF: masses
and inertias from the compiled bodies at the ``home`` keyframe, axle friction and armature from
the wheel joints, geometry from the wheel bodies' positions, and the motor constants from the
``<dcmotor>`` actuators (DESIGN §2–3).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterable
from typing import Any, Literal, TypedDict

import mujoco
import numpy as np

from omni_mj.errors import ConfigError
from omni_mj.robot import constants as c
from omni_mj.robot.params import Params

__all__ = ["params_from_model", "read_dcmotor"]

_OWNER = "params_from_model"


class _Wheel(TypedDict):
    """What :func:`_read_wheel` measures of one wheel (SI units, :class:`Params`' names)."""

    Jw: float
    Fv: float
    l: float  # noqa: E741 (paper symbol)
    alpha: float
    motor: dict[str, float] | None


_PER_WHEEL: tuple[Literal["Jw", "Fv", "l"], ...] = ("Jw", "Fv", "l")
"""The parameters averaged over the wheels (the nominal models assume identical wheels)."""


def params_from_model(model: mujoco.MjModel, r: float | None = None) -> Params:
    """Parameters read from a compiled MuJoCo model, at its ``home`` keyframe if any.

    ``m``: the robot subtree's total mass. ``J``: yaw inertia of all its bodies about the
    base's vertical axis through the base origin. ``Jw``: inertia of one wheel body and its
    roller subtree about the axle, plus the joint ``armature``. ``Fv``: the wheel joints'
    ``damping``. ``l``, ``alpha``: wheel-body positions in the base frame. Motor constants:
    :func:`read_dcmotor`, or Table I (with a warning) if the actuators are not ``<dcmotor>``.
    Per-wheel values that differ are averaged, with a warning.

    Args:
        model: Compiled model with a free-joint body ``base``, wheel bodies
            ``wheel1``..``wheel4`` with hinges ``wheel1_joint``..``wheel4_joint`` and
            ``<dcmotor>`` actuators ``wheel1``..``wheel4``.
        r: Wheel radius [m]; default: the model's numeric ``wheel_radius`` if it has one,
            else ``constants.WHEEL_RADIUS``.

    Returns:
        Params with ``source="mjcf"``.

    Raises:
        ConfigError: A required element is missing, or the wheel geometry is inconsistent
            with eq. (2) (axle not radial, or positive wheel rotation not counter-clockwise).
    """
    base = _find(model, mujoco.mjtObj.mjOBJ_BODY, "base", "body")
    data = _at_home(model)
    robot = _subtree(model, base)
    R_base, origin = data.xmat[base].reshape(3, 3), data.xpos[base]
    wheels = [_read_wheel(model, data, k, R_base, origin) for k in range(1, c.N_WHEELS + 1)]
    values: dict[str, Any] = {
        "m": float(sum(model.body_mass[b] for b in robot)),
        "J": _axis_inertia(model, data, robot, origin, R_base[:, 2]),
        "r": _wheel_radius(model) if r is None else r,
        "alpha": np.array([w["alpha"] for w in wheels]),
    }
    for name in _PER_WHEEL:
        values[name] = _mean_of_wheels(name, [w[name] for w in wheels])
    values.update(_motor_constants([w["motor"] for w in wheels]))
    return Params(**values, source="mjcf")


def read_dcmotor(model: mujoco.MjModel, name: str, joint_id: int) -> dict[str, float] | None:
    """Eq. (5) constants of the MuJoCo ``<dcmotor>`` actuator ``name`` driving ``joint_id``.

    MuJoCo stores ``gainprm = [Ra, K, ...]`` with a single motor constant ``K = √(Kt Kb)``
    (``motorconst="Kt Kb"`` compiles to it; in SI units Kt = Kb), so ``Kt = Kb = K``; ``n`` is
    ``gear[0]`` and ``Vs`` the upper ``ctrlrange`` (the control is the terminal voltage).
    Inductance (eq. 4) is allowed; saturation, cogging, thermal or LuGre terms are not part of
    eq. (5) and only draw a warning.

    Returns:
        ``{"Kt", "Kb", "n", "Ra", "Vs"}``, or None if there is no such ``<dcmotor>``.

    Raises:
        ConfigError: The actuator drives another joint, or has no ``ctrlrange``.
    """
    act = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
    if act < 0 or model.actuator_gaintype[act] != mujoco.mjtGain.mjGAIN_DCMOTOR:
        return None
    if model.actuator_trnid[act, 0] != joint_id:
        raise ConfigError(f"actuator {name!r} must drive joint id {joint_id}")
    extras = np.r_[
        model.actuator_gainprm[act, 2:], model.actuator_biasprm[act], model.actuator_dynprm[act, 1:]
    ]
    if np.any(extras != 0):
        warnings.warn(
            f"dcmotor {name!r} uses features beyond eq. (5) (saturation, cogging, thermal, "
            "LuGre); they are ignored by the nominal motor model",
            stacklevel=3,
        )
    if not model.actuator_ctrllimited[act]:
        raise ConfigError(f"actuator {name!r} needs a ctrlrange: its upper limit is Vs")
    k = float(model.actuator_gainprm[act, 1])
    return {
        "Kt": k,
        "Kb": k,
        "n": float(model.actuator_gear[act, 0]),
        "Ra": float(model.actuator_gainprm[act, 0]),
        "Vs": float(model.actuator_ctrlrange[act, 1]),
    }


def _find(model: mujoco.MjModel, objtype: mujoco.mjtObj, name: str, what: str) -> int:
    i = mujoco.mj_name2id(model, objtype, name)
    if i < 0:
        raise ConfigError(f"{_OWNER}: the model has no {what} named {name!r}")
    return i


def _at_home(model: mujoco.MjModel) -> mujoco.MjData:
    """A fresh mjData at the ``home`` keyframe (if the model has one), positions computed."""
    data = mujoco.MjData(model)
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home")
    if key >= 0:
        mujoco.mj_resetDataKeyframe(model, data, key)
    mujoco.mj_forward(model, data)
    return data


def _subtree(model: mujoco.MjModel, root: int) -> list[int]:
    """Body ``root`` and every body below it."""
    parent, out = model.body_parentid, []
    for b in range(model.nbody):
        a = b
        while a not in (0, root):
            a = parent[a]
        if a == root:
            out.append(b)
    return out


def _axis_inertia(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    bodies: Iterable[int],
    point: np.ndarray,
    axis: np.ndarray,
) -> float:
    """Moment of inertia [kg m²] of ``bodies`` about the line through ``point`` along unit
    ``axis`` (world frame): Σ aᵀ I_i a + m_i (|d_i|² − (a·d_i)²), d_i = xipos_i − point."""
    total = 0.0
    for b in bodies:
        R = data.ximat[b].reshape(3, 3)
        a_local = R.T @ axis
        d = data.xipos[b] - point
        total += float(a_local @ (model.body_inertia[b] * a_local))
        total += float(model.body_mass[b] * (d @ d - (axis @ d) ** 2))
    return total


def _read_wheel(
    model: mujoco.MjModel, data: mujoco.MjData, k: int, R_base: np.ndarray, origin: np.ndarray
) -> _Wheel:
    """Wheel ``k``'s inertia about its axle, friction, position and motor; its axle checked."""
    wheel = _find(model, mujoco.mjtObj.mjOBJ_BODY, f"wheel{k}", "body")
    jid = _find(model, mujoco.mjtObj.mjOBJ_JOINT, f"wheel{k}_joint", "joint")
    if model.jnt_type[jid] != mujoco.mjtJoint.mjJNT_HINGE or model.jnt_bodyid[jid] != wheel:
        raise ConfigError(f"{_OWNER}: wheel{k}_joint must be a hinge of body wheel{k}")
    dof, axis = model.jnt_dofadr[jid], data.xaxis[jid]
    p = R_base.T @ (data.xpos[wheel] - origin)
    alpha = math.atan2(p[1], p[0]) % (2 * math.pi)
    inward = -np.array([math.cos(alpha), math.sin(alpha), 0.0])
    a_base = R_base.T @ axis
    if np.linalg.norm(a_base - inward) > 1e-3:
        raise ConfigError(
            f"{_OWNER}: wheel{k}_joint axis {np.round(a_base, 4).tolist()} (base frame) must "
            f"point from the wheel to the body centre, {np.round(inward, 4).tolist()}, so that "
            "positive wheel speed drives the robot counter-clockwise at that wheel (eq. 2)"
        )
    inertia = _axis_inertia(model, data, _subtree(model, wheel), data.xanchor[jid], axis)
    return {
        "Jw": inertia + float(model.dof_armature[dof]),
        "Fv": float(model.dof_damping[dof]),
        "l": math.hypot(p[0], p[1]),
        "alpha": alpha,
        "motor": read_dcmotor(model, f"wheel{k}", jid),
    }


def _wheel_radius(model: mujoco.MjModel) -> float:
    """The model's numeric ``wheel_radius`` if it has one, else Table I's."""
    rid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, "wheel_radius")
    return float(model.numeric_data[model.numeric_adr[rid]]) if rid >= 0 else c.WHEEL_RADIUS


def _mean_of_wheels(name: str, values: list[float]) -> float:
    """Mean of per-wheel ``values``; warn when they differ by more than 1e-5 relative (the
    nominal models assume identical wheels)."""
    arr = np.asarray(values, dtype=float)
    if np.ptp(arr) > 1e-5 * float(np.max(np.abs(arr))):
        warnings.warn(
            f"{_OWNER}: {name} differs between wheels ({arr.tolist()}); using the mean",
            stacklevel=4,
        )
    return float(np.mean(arr))


def _motor_constants(motors: list[dict[str, float] | None]) -> dict[str, float]:
    """Eq. (5) constants common to the four ``<dcmotor>``s, or Table I's (with a warning)."""
    if any(m is None for m in motors):
        warnings.warn(
            f"{_OWNER}: wheel actuators are not all <dcmotor>; motor constants from Table I",
            stacklevel=3,
        )
        return {
            "Kt": c.MOTOR_KT,
            "Kb": c.MOTOR_KB,
            "n": c.GEAR_RATIO,
            "Ra": c.MOTOR_RA,
            "Vs": c.SUPPLY_VOLTAGE,
        }
    names = ("Kt", "Kb", "n", "Ra", "Vs")
    found = [m for m in motors if m is not None]  # all of them: checked above
    return {n: _mean_of_wheels(n, [m[n] for m in found]) for n in names}
