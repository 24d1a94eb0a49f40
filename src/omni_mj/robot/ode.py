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
:class:`BatchRK4` steps N states (N, 10) of N models at once, row by row; the one-state
functions (:func:`rk4_step`, :func:`derivative`, …) are its N = 1 case, so a run alone and in a
batch give the same bits. No MuJoCo here (the robot layer); :mod:`omni_mj.sim.ode_plant` writes
the state into ``mjData``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from omni_mj.robot import kinematics as kin
from omni_mj.robot.batch_dynamics import BatchTerms
from omni_mj.robot.dynamics import DerivedModel, NominalModel
from omni_mj.robot.motor import back_emf_damping

__all__ = [
    "STATE_SIZE",
    "BatchRK4",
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


class BatchRK4:
    """RK4 of N plants at once, one nominal model per row (the arithmetic of every ode run).

    Every operation is row by row (elementwise ufuncs, stacked ``matmul`` and
    ``np.linalg.solve``, :class:`~omni_mj.robot.batch_dynamics.BatchTerms`), so a row's
    result is the same bits whatever N and whatever the other rows hold: a run alone (N = 1,
    :func:`rk4_step`) and the same run in a batch agree bit for bit.

    Args:
        models: One model per row, each taking the axle torque as its input.

    Raises:
        ValueError: A model folds the back-EMF in (see the module docstring).
    """

    def __init__(self, models: Sequence[NominalModel]) -> None:
        for model in models:
            _check_model(model)
        self.n = len(models)
        self.terms = BatchTerms(models)
        ps = [m.params for m in models]
        self._ktn = np.array([[p.Kt * p.n] * 4 for p in ps])
        self._kbn = np.array([[p.Kb * p.n] * 4 for p in ps])
        self._ra = np.array([[float(p.Ra)] * 4 for p in ps])
        self._zeros = np.zeros(self.n)

    def wheel_speeds(self, x: np.ndarray) -> np.ndarray:
        """No-slip wheel speeds ``φ̇ = Bᵀ(θ) q̇`` (eq. 2) [rad/s] of states ``x`` (N, 10): (N, 4)."""
        B = self.terms(x[:, 2], self._zeros)[2]
        return np.matmul(B.transpose(0, 2, 1), x[:, 3:6, None])[:, :, 0]

    def motor_torques(self, voltage: np.ndarray, phid: np.ndarray) -> np.ndarray:
        """Axle torques ``τ = (Kt n / Ra)(V − Kb n φ̇)`` of eq. (5) [N m], (N, 4)."""
        return self._ktn * ((voltage - self._kbn * phid) / self._ra)

    def derivative(self, x: np.ndarray, voltage: np.ndarray, wrench: np.ndarray) -> np.ndarray:
        """``ẋ = [q̇, q̈, φ̇]`` (N, 10) of states (N, 10), voltages (N, 4) [V], wrenches (N, 3)."""
        qdot = x[:, 3:6, None]
        D, C, B = self.terms(x[:, 2], x[:, 5])
        phid = np.matmul(B.transpose(0, 2, 1), qdot)[:, :, 0]
        tau = self.motor_torques(voltage, phid)
        force = np.matmul(B, tau[:, :, None])[:, :, 0] + wrench - np.matmul(C, qdot)[:, :, 0]
        qddot = np.linalg.solve(D, force[:, :, None])[:, :, 0]
        return np.concatenate([x[:, 3:6], qddot, phid], axis=1)

    def step(self, x: np.ndarray, voltage: np.ndarray, wrench: np.ndarray, h: float) -> np.ndarray:
        """One classical RK4 step of length ``h`` [s] of every row, inputs held.

        Args:
            x: States ``[q, q̇, φ]``, (N, 10).
            voltage: Terminal voltages [V], (N, 4) (already clipped to the supply, if any).
            wrench: External generalized forces [Fx, Fy, Mz] [N, N, N m], (N, 3).
            h: Step [s] (> 0).

        Returns:
            The states after the step, (N, 10) (a new array).
        """
        k1 = self.derivative(x, voltage, wrench)
        k2 = self.derivative(x + 0.5 * h * k1, voltage, wrench)
        k3 = self.derivative(x + 0.5 * h * k2, voltage, wrench)
        k4 = self.derivative(x + h * k3, voltage, wrench)
        return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def _row(x: ArrayLike, size: int, name: str) -> np.ndarray:
    arr = np.asarray(x, dtype=float)
    if arr.shape != (size,):
        raise ValueError(f"{name} must have shape ({size},), got {arr.shape}")
    return arr[None, :]


def wheel_speeds(model: NominalModel, x: np.ndarray) -> np.ndarray:
    """No-slip wheel speeds ``φ̇ = g(θ) q̇ / r = Bᵀ(θ) q̇`` (eq. 2) of state ``x`` [rad/s], (4,)."""
    return BatchRK4([model]).wheel_speeds(_row(x, STATE_SIZE, "x"))[0]


def wheel_torques(model: NominalModel, x: np.ndarray, voltage: ArrayLike) -> np.ndarray:
    """Axle torques ``τ`` of eq. (5) [N m], shape (4,), at state ``x`` for ``voltage`` [V]."""
    rk4 = BatchRK4([model])
    phid = rk4.wheel_speeds(_row(x, STATE_SIZE, "x"))
    return rk4.motor_torques(_row(voltage, 4, "voltage"), phid)[0]


def derivative(
    model: NominalModel, x: np.ndarray, voltage: ArrayLike, wrench: ArrayLike
) -> np.ndarray:
    """``ẋ = [q̇, q̈, φ̇]`` of the state ``x`` (10,) for voltages (4,) [V] and a wrench (3,)."""
    rows = (_row(x, STATE_SIZE, "x"), _row(voltage, 4, "voltage"), _row(wrench, 3, "wrench"))
    return BatchRK4([model]).derivative(*rows)[0]


def rk4_step(
    model: NominalModel, x: ArrayLike, voltage: ArrayLike, wrench: ArrayLike, h: float
) -> np.ndarray:
    """One classical RK4 step of length ``h`` [s] with ``voltage`` and ``wrench`` held: the
    one-row case of :class:`BatchRK4` (same bits as that state's row in any batch).

    Args:
        model: The plant's model (input = axle torque; see the module docstring).
        x: State ``[q, q̇, φ]``, shape (10,).
        voltage: Terminal voltages [V], shape (4,) (already clipped to the supply, if any).
        wrench: External generalized force [Fx, Fy, Mz] [N, N, N m], shape (3,).
        h: Step [s] (> 0).

    Returns:
        The state after the step, shape (10,) (a new array).
    """
    rows = (_row(x, STATE_SIZE, "x"), _row(voltage, 4, "voltage"), _row(wrench, 3, "wrench"))
    return BatchRK4([model]).step(*rows, h)[0]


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
