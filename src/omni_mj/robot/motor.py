"""DC motor model of the paper, eq. (4)–(5), with the inductance neglected.

All functions are vectorised: ``voltage``, ``torque`` and ``wheel_speed`` are array-likes that
broadcast against each other (typically shape (4,) for one sample of the four wheels, or (N, 4)
for a time series) and the result has the broadcast shape. Quantities are at the wheel axle, i.e.
after the gearbox:

* ``voltage`` V: motor terminal voltage [V], ``V = Vs·u`` with ``u ∈ [-1, 1]`` the paper's
  normalized input. This is also the control of MuJoCo's ``<dcmotor>`` actuator (DESIGN §2).
* ``wheel_speed`` φ̇: wheel angular velocity [rad/s].
* ``torque`` τ: wheel-axle torque produced by the motor [N m].

Eq. (5): ``τ = Kt n i_a = (Kt n / Ra)(V − Kb n φ̇)``.
"""

from __future__ import annotations

import warnings
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from omni_mj.errors import ConfigError

if TYPE_CHECKING:
    import mujoco

    from omni_mj.robot.params import Params

__all__ = [
    "back_emf_damping",
    "max_wheel_speed",
    "motor_current",
    "motor_torque",
    "motor_voltage",
    "read_dcmotor",
    "stall_torque",
    "voltage_drive_torque",
]


def motor_current(voltage: ArrayLike, wheel_speed: ArrayLike, params: Params) -> np.ndarray:
    """Armature current, eq. (4) at steady state: ``i_a = (V − Kb n φ̇) / Ra``.

    Args:
        voltage: Terminal voltage V [V], any shape broadcastable with ``wheel_speed``.
        wheel_speed: Wheel speed φ̇ [rad/s].
        params: Motor constants ``Kb``, ``n``, ``Ra``.

    Returns:
        Current [A], broadcast shape.
    """
    v = np.asarray(voltage, dtype=float)
    w = np.asarray(wheel_speed, dtype=float)
    return (v - params.Kb * params.n * w) / params.Ra


def motor_torque(voltage: ArrayLike, wheel_speed: ArrayLike, params: Params) -> np.ndarray:
    """Wheel-axle torque, eq. (5): ``τ = (Kt n / Ra)(V − Kb n φ̇)``.

    Args:
        voltage: Terminal voltage V = Vs·u [V], broadcastable with ``wheel_speed``.
        wheel_speed: Wheel speed φ̇ [rad/s].
        params: Motor constants ``Kt``, ``Kb``, ``n``, ``Ra``.

    Returns:
        Torque τ [N m], broadcast shape.
    """
    return params.Kt * params.n * motor_current(voltage, wheel_speed, params)


def motor_voltage(torque: ArrayLike, wheel_speed: ArrayLike, params: Params) -> np.ndarray:
    """Inverse of eq. (5): the terminal voltage that yields ``torque`` at ``wheel_speed``.

    ``V = (Ra / (Kt n)) τ + Kb n φ̇`` (DESIGN §5). No clipping to ``±Vs`` is done here.

    Args:
        torque: Desired wheel-axle torque τ [N m], broadcastable with ``wheel_speed``.
        wheel_speed: Wheel speed φ̇ [rad/s].
        params: Motor constants.

    Returns:
        Voltage V [V], broadcast shape.
    """
    tau = np.asarray(torque, dtype=float)
    w = np.asarray(wheel_speed, dtype=float)
    return params.Ra / (params.Kt * params.n) * tau + params.Kb * params.n * w


def voltage_drive_torque(voltage: ArrayLike, params: Params) -> np.ndarray:
    """Voltage part of eq. (5) alone: ``(Kt n / Ra) V`` [N m], same shape as ``voltage``.

    This is the input of a model that folds the back-EMF into its damping
    (``DerivedModel(back_emf=True)``): there ``τ = (Kt n/Ra) V − back_emf_damping · φ̇``.
    """
    return params.Kt * params.n / params.Ra * np.asarray(voltage, dtype=float)


def back_emf_damping(params: Params) -> float:
    """Back-EMF viscous damping at the wheel axle, ``Kt Kb n² / Ra`` [N m s/rad] (eq. 5)."""
    return params.Kt * params.Kb * params.n**2 / params.Ra


def stall_torque(params: Params, voltage: float | None = None) -> float:
    """Stall torque ``Kt n V / Ra`` [N m] at ``voltage`` (default ``Vs``), eq. (5) with φ̇ = 0."""
    v = params.Vs if voltage is None else float(voltage)
    return params.Kt * params.n * v / params.Ra


def max_wheel_speed(params: Params, voltage: float | None = None) -> float:
    """Steady wheel speed with no load other than the axle friction ``Fv``, eq. (5)–(6).

    Solves ``(Kt n / Ra)(V − Kb n φ̇) = Fv φ̇`` for φ̇:
    ``φ̇ = (Kt n V / Ra) / (Fv + Kt Kb n² / Ra)`` [rad/s] (DESIGN §2: ≈ 9.36 rad/s with Table I).

    Args:
        params: Motor constants and ``Fv``.
        voltage: Terminal voltage [V]; default ``Vs``.
    """
    return stall_torque(params, voltage) / (params.Fv + back_emf_damping(params))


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
    import mujoco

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
