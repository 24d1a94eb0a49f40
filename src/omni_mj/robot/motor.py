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

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

if TYPE_CHECKING:
    from omni_mj.robot.params import Params

__all__ = [
    "back_emf_damping",
    "max_wheel_speed",
    "motor_current",
    "motor_torque",
    "motor_voltage",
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
