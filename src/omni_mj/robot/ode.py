"""The paper's own simulation world: a nominal model as the plant, integrated by RK4.

The plant is the rigid no-slip robot of DESIGN §3 driven by the motors of eq. (5)::

    D(θ) q̈ + C(θ, θ̇) q̇ = B(θ) τ + w,      τ = (n Kt / Ra)(V − Kb n φ̇),   φ̇ = g(θ) q̇ / r

with the terminal voltages ``V`` [V] held over a step and an external generalized force
``w = [Fx, Fy, Mz]`` [N, N, N m] (also held). The state is one flat array of 10 floats,
``x = [X, Y, θ, Ẋ, Ẏ, θ̇, φ1..φ4]`` (pose [m, m, rad], world-frame velocity [m/s, m/s, rad/s],
wheel angles [rad], which follow from ``φ̇ = g q̇ / r``). The model must take the actual axle
torque as its input (a :class:`~omni_mj.robot.dynamics.DerivedModel` without ``back_emf``, or
the :class:`~omni_mj.robot.dynamics.PaperModel`): the back-EMF enters through ``τ``, once.

Classical fourth-order Runge–Kutta: the global error falls as h⁴, and with a non-stiff step
(``h`` well below the fastest time constant ``D / (Kt Kb n² / (Ra r²) gᵀg)``) it is stable.
No MuJoCo here (the robot layer); :mod:`omni_mj.sim.ode_plant` writes the state into ``mjData``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from omni_mj.robot import kinematics as kin
from omni_mj.robot.dynamics import DerivedModel, NominalModel
from omni_mj.robot.motor import back_emf_damping, motor_torque

__all__ = [
    "STATE_SIZE",
    "derivative",
    "fastest_time_constant",
    "rk4_step",
    "wheel_speeds",
    "wheel_torques",
]

STATE_SIZE = 10
"""Length of the state ``[q (3), q̇ (3), φ (4)]``."""
RK4_STABILITY = 2.785
"""RK4 is stable for a decaying mode ``ẋ = −x/T`` when ``h / T`` ≤ 2.785 (real-axis bound)."""


def _check_model(model: NominalModel) -> None:
    if isinstance(model, DerivedModel) and model.back_emf:
        raise ValueError(
            "the ode plant needs a model whose input is the axle torque τ (back_emf=False): "
            "the back-EMF of eq. (5) enters through τ"
        )


def wheel_speeds(model: NominalModel, x: np.ndarray) -> np.ndarray:
    """No-slip wheel speeds ``φ̇ = g(θ) q̇ / r = Bᵀ(θ) q̇`` (eq. 2) of state ``x`` [rad/s], (4,)."""
    return model.terms(float(x[2]), 0.0)[2].T @ x[3:6]


def wheel_torques(model: NominalModel, x: np.ndarray, voltage: ArrayLike) -> np.ndarray:
    """Axle torques ``τ`` of eq. (5) [N m], shape (4,), at state ``x`` for ``voltage`` [V]."""
    return motor_torque(voltage, wheel_speeds(model, x), model.params)


def derivative(
    model: NominalModel, x: np.ndarray, voltage: ArrayLike, wrench: ArrayLike
) -> np.ndarray:
    """``ẋ = [q̇, q̈, φ̇]`` of the state ``x`` (10,) for voltages (4,) [V] and a wrench (3,)."""
    qdot = x[3:6]
    D, C, B = model.terms(float(x[2]), float(x[5]))
    phid = B.T @ qdot
    tau = motor_torque(voltage, phid, model.params)
    qddot = np.linalg.solve(D, B @ tau + wrench - C @ qdot)
    return np.concatenate([qdot, qddot, phid])


def rk4_step(
    model: NominalModel, x: ArrayLike, voltage: ArrayLike, wrench: ArrayLike, h: float
) -> np.ndarray:
    """One classical RK4 step of length ``h`` [s] with ``voltage`` and ``wrench`` held.

    Args:
        model: The plant's model (input = axle torque; see the module docstring).
        x: State ``[q, q̇, φ]``, shape (10,).
        voltage: Terminal voltages [V], shape (4,) (already clipped to the supply, if any).
        wrench: External generalized force [Fx, Fy, Mz] [N, N, N m], shape (3,).
        h: Step [s] (> 0).

    Returns:
        The state after the step, shape (10,) (a new array).
    """
    _check_model(model)
    x = np.asarray(x, dtype=float)
    if x.shape != (STATE_SIZE,):
        raise ValueError(f"x must have shape ({STATE_SIZE},), got {x.shape}")
    voltage = np.asarray(voltage, dtype=float)
    wrench = np.asarray(wrench, dtype=float)
    k1 = derivative(model, x, voltage, wrench)
    k2 = derivative(model, x + 0.5 * h * k1, voltage, wrench)
    k3 = derivative(model, x + 0.5 * h * k2, voltage, wrench)
    k4 = derivative(model, x + h * k3, voltage, wrench)
    return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def fastest_time_constant(model: NominalModel) -> float:
    """The shortest time constant [s] of the motor-damped robot at rest (θ = θ̇ = 0).

    The linearised dynamics at rest with V = 0 are ``D q̈ = −(C + k gᵀg) q̇``, with
    ``k = Kt Kb n² / (Ra r²)`` the back-EMF damping; the time constants are the inverse
    eigenvalues of ``D⁻¹ (C + k gᵀg)``. An RK4 step ``h`` is stable when
    ``h ≤`` :data:`RK4_STABILITY` times this.
    """
    p = model.params
    zero = np.zeros(3)
    G = kin.g(0.0, l=p.l, alpha=p.alpha)
    damping = model.C(zero, zero) + back_emf_damping(p) / p.r**2 * (G.T @ G)
    rates = np.linalg.eigvals(np.linalg.solve(model.D(zero), damping)).real
    return float(1.0 / rates.max())
