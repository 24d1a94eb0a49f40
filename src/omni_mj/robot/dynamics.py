"""Nominal dynamic models ``D(q) q̈ + C(q, q̇) q̇ = T``, ``T = B(q) τ`` (paper eq. 7–8).

Two models share the :class:`NominalModel` interface (DESIGN §3):

* :class:`DerivedModel`, derived from eq. (2), (3), (6) with no slip:
  ``D = M + (Jw/r²) gᵀg``, ``C = (Jw/r²) gᵀġ + (Fv/r²) gᵀg``, ``ġ = θ̇ ∂g/∂θ``. Optionally the
  motor's back-EMF (eq. 5) is folded into ``C``.
* :class:`PaperModel`, the ``D`` and ``C`` printed under eq. (7), verbatim.

Both use ``B(q) = gᵀ(θ)/r`` (3×4, physical units: T in [N, N, N m] for τ in [N m]).
Shapes: ``q``, ``q̇``, ``q̈``, ``T`` (3,); ``τ``, voltages and wheel speeds (4,).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import Literal, get_args

import numpy as np
from numpy.typing import ArrayLike

from omni_mj import checks
from omni_mj.errors import ConfigError
from omni_mj.robot import constants as c
from omni_mj.robot import kinematics as kin
from omni_mj.robot.motor import back_emf_damping, motor_torque, voltage_drive_torque
from omni_mj.robot.params import Params

__all__ = [
    "MODEL_NAMES",
    "DerivedModel",
    "ModelName",
    "NominalModel",
    "PaperModel",
    "make_nominal",
    "skew_residual",
]

ModelName = Literal["derived", "paper"]
"""A nominal model's name."""
MODEL_NAMES: tuple[ModelName, ...] = get_args(ModelName)
"""Names accepted by :func:`make_nominal`."""

_q = checks.array


class NominalModel(ABC):
    """Interface of a nominal model ``D q̈ + C q̇ = T = B τ``.

    Subclasses implement :meth:`_terms`; the public methods validate their arguments and
    evaluate ``D``, ``C``, ``B`` once per call.

    Attributes:
        params: Parameters the model is evaluated with.
        name: Short label (one of :data:`MODEL_NAMES`).
    """

    name: str = ""
    back_emf: bool = False
    """Whether the model's C carries the motors' back-EMF damping (only ``derived`` can)."""

    def __init__(self, params: Params) -> None:
        if not isinstance(params, Params):
            raise TypeError(f"params must be an omni_mj.robot.params.Params, got {type(params)!r}")
        self.params = params
        self._l, self._alpha = params.l, params.alpha

    def __repr__(self) -> str:
        return f"{type(self).__name__}(params.source={self.params.source!r})"

    @abstractmethod
    def _terms(self, theta: float, thetadot: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(D, C, B)`` at heading θ [rad] and yaw rate θ̇ [rad/s]; shapes (3,3), (3,3), (3,4)."""

    def terms(self, theta: float, thetadot: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(D, C, B)`` at heading θ [rad] and yaw rate θ̇ [rad/s], unvalidated (for integrators
        that call it many times per step); shapes (3, 3), (3, 3), (3, 4)."""
        return self._terms(theta, thetadot)

    def D(self, q: ArrayLike) -> np.ndarray:  # noqa: N802 (paper symbol)
        """Inertia matrix [kg, kg m, kg m²], shape (3, 3)."""
        return self._terms(_q(q, "q", c.N_DOF)[2], 0.0)[0]

    def C(self, q: ArrayLike, qdot: ArrayLike) -> np.ndarray:  # noqa: N802 (paper symbol)
        """Velocity (Coriolis + damping) matrix, shape (3, 3); the force is ``C q̇``."""
        theta, thetadot = _q(q, "q", c.N_DOF)[2], _q(qdot, "qdot", c.N_DOF)[2]
        return self._terms(theta, thetadot)[1]

    def B(self, q: ArrayLike) -> np.ndarray:  # noqa: N802 (paper symbol)
        """Input matrix ``gᵀ(θ)/r`` [1/m, 1/m, 1], shape (3, 4): ``T = B τ``."""
        return self._terms(_q(q, "q", c.N_DOF)[2], 0.0)[2]

    def D_dot(self, q: ArrayLike, qdot: ArrayLike) -> np.ndarray:  # noqa: N802
        """``Ḋ = θ̇ ∂D/∂θ``, shape (3, 3); here by central differences (step 1e-6 rad)."""
        theta, thetadot = _q(q, "q", c.N_DOF)[2], _q(qdot, "qdot", c.N_DOF)[2]
        h = 1e-6
        d_plus, d_minus = self._terms(theta + h, 0.0)[0], self._terms(theta - h, 0.0)[0]
        return thetadot * (d_plus - d_minus) / (2 * h)

    def inverse(self, q: ArrayLike, qdot: ArrayLike, qddot: ArrayLike) -> np.ndarray:
        """Inverse dynamics ``T = D q̈ + C q̇`` (eq. 7) [N, N, N m], shape (3,)."""
        q, qdot = _q(q, "q", c.N_DOF), _q(qdot, "qdot", c.N_DOF)
        qddot = _q(qddot, "qddot", c.N_DOF)
        D, C, _ = self._terms(q[2], qdot[2])
        return D @ qddot + C @ qdot

    def forward(self, q: ArrayLike, qdot: ArrayLike, T: ArrayLike) -> np.ndarray:
        """Forward dynamics ``q̈ = D⁻¹ (T − C q̇)`` [m/s², m/s², rad/s²], shape (3,)."""
        q, qdot = _q(q, "q", c.N_DOF), _q(qdot, "qdot", c.N_DOF)
        T = _q(T, "T", c.N_DOF)
        D, C, _ = self._terms(q[2], qdot[2])
        return np.linalg.solve(D, T - C @ qdot)

    def input_torque(self, voltage: ArrayLike, wheel_speed: ArrayLike) -> np.ndarray:
        """Wheel torques τ [N m], shape (4,), that enter ``T = B τ`` for terminal voltages
        ``voltage`` [V] at measured ``wheel_speed`` [rad/s]: eq. (5), back-EMF included."""
        v = _q(voltage, "voltage", c.N_WHEELS)
        w = _q(wheel_speed, "wheel_speed", c.N_WHEELS)
        return motor_torque(v, w, self.params)

    def forward_voltage(
        self, q: ArrayLike, qdot: ArrayLike, voltage: ArrayLike, wheel_speed: ArrayLike
    ) -> np.ndarray:
        """``q̈`` for terminal voltages (4,) [V] and measured wheel speeds (4,) [rad/s]:
        ``τ`` = :meth:`input_torque`, ``q̈ = D⁻¹ (B τ − C q̇)``."""
        q, qdot = _q(q, "q", c.N_DOF), _q(qdot, "qdot", c.N_DOF)
        tau = self.input_torque(voltage, wheel_speed)
        D, C, B = self._terms(q[2], qdot[2])
        return np.linalg.solve(D, B @ tau - C @ qdot)


class DerivedModel(NominalModel):
    """The model derived in DESIGN §3 from eq. (2), (3), (6) with no slip.

    ``D(θ) = M + (Jw/r²) gᵀg`` (symmetric positive definite),
    ``C(θ, θ̇) = (Jw/r²) gᵀġ + (Fv/r²) gᵀg``, ``B(θ) = gᵀ/r``.

    Args:
        params: Parameters.
        back_emf: Fold the back-EMF of eq. (5) into the damping: ``C`` gains
            ``(Kt Kb n²/(Ra r²)) gᵀg``, and the input becomes the voltage-driven torque
            ``τ_V = (Kt n/Ra) V``: then ``T = B τ_V`` in :meth:`inverse` / :meth:`forward` and
            :meth:`forward_voltage` ignores ``wheel_speed`` (back-EMF counted once, through
            the no-slip wheel speeds ``g q̇/r``). With ``back_emf=False`` (default) ``T = B τ``
            with the actual axle torques τ of eq. (5).
    """

    name = "derived"

    def __init__(self, params: Params, back_emf: bool = False) -> None:
        super().__init__(params)
        self.back_emf = bool(back_emf)
        r2 = params.r**2
        self._kw = params.Jw / r2
        self._kd = (params.Fv + (back_emf_damping(params) if self.back_emf else 0.0)) / r2
        self._M = params.M

    def __repr__(self) -> str:
        return f"DerivedModel(params.source={self.params.source!r}, back_emf={self.back_emf})"

    def _terms(self, theta: float, thetadot: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        G, dG = kin.g_and_dg(theta, l=self._l, alpha=self._alpha)
        GtG = G.T @ G
        D = self._M + self._kw * GtG
        C = (self._kw * thetadot) * (G.T @ dG) + self._kd * GtG
        return D, C, G.T / self.params.r

    def D_dot(self, q: ArrayLike, qdot: ArrayLike) -> np.ndarray:  # noqa: N802
        """Analytic ``Ḋ = (Jw/r²)(ġᵀg + gᵀġ)``, shape (3, 3)."""
        theta, thetadot = _q(q, "q", c.N_DOF)[2], _q(qdot, "qdot", c.N_DOF)[2]
        G, dG = kin.g_and_dg(theta, l=self._l, alpha=self._alpha)
        X = (self._kw * thetadot) * (G.T @ dG)
        return X + X.T

    def input_torque(self, voltage: ArrayLike, wheel_speed: ArrayLike) -> np.ndarray:
        """τ of eq. (5) (``back_emf=False``), or ``(Kt n/Ra) V`` (``back_emf=True``), (4,)."""
        if not self.back_emf:
            return super().input_torque(voltage, wheel_speed)
        _q(wheel_speed, "wheel_speed", c.N_WHEELS)
        return voltage_drive_torque(_q(voltage, "voltage", c.N_WHEELS), self.params)


class PaperModel(NominalModel):
    """``D`` and ``C`` printed under eq. (7), verbatim, with ``B = R(θ) gᵀ(0) / r``.

    The printed formulas hard-code δ1 = 45°, δ2 = 30° (``params.alpha`` is used only by ``B``).
    ``D`` is constant (it is the derived ``D`` at θ = 0), so ``Ḋ = 0``. ``C``'s constant terms
    ``3/2, 5/2, (√3−√2) l, 4 l²`` are taken as printed (no ``Fv/r²`` factor, DESIGN §3).
    """

    name = "paper"

    def __init__(self, params: Params) -> None:
        super().__init__(params)
        p = params
        kw = p.Jw / p.r**2
        s = math.sqrt(2.0) - math.sqrt(3.0)
        self._D = np.array(
            [
                [3 * p.Jw / (2 * p.r**2) + p.m, 0.0, 0.0],
                [0.0, 5 * p.Jw / (2 * p.r**2) + p.m, kw * s * p.l],
                [0.0, kw * s * p.l, 4 * p.Jw * p.l**2 / p.r**2 + p.J],
            ]
        )
        self._g0T = kin.g(0.0, l=self._l, alpha=self._alpha).T

    def _terms(self, theta: float, thetadot: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        p = self.params
        r2, d, jw, th, thd = p.r**2, p.l, p.Jw, theta, thetadot
        s32 = math.sqrt(3.0) - math.sqrt(2.0)
        cross = thd * (p.m + 4 * jw / r2)
        C = np.array(  # printed C(q̇), all three rows
            [
                [1.5 - jw * thd / (2 * r2) * math.sin(2 * th), cross, 0.0],
                [cross, 2.5 + jw * thd / (2 * r2) * math.sin(2 * th), s32 * d],
                [
                    jw * thd / r2 * s32 * d * math.cos(th),
                    s32 * d * (jw * thd / r2 * math.sin(th) + 1.0),
                    4 * d**2,
                ],
            ]
        )
        B = kin.rotation(th) @ self._g0T / p.r
        return self._D.copy(), C, B

    def D_dot(self, q: ArrayLike, qdot: ArrayLike) -> np.ndarray:  # noqa: N802
        """``Ḋ = 0``: the printed ``D`` does not depend on θ."""
        _q(q, "q", c.N_DOF)
        _q(qdot, "qdot", c.N_DOF)
        return np.zeros((c.N_DOF, c.N_DOF))


def make_nominal(name: ModelName, params: Params, *, back_emf: bool = False) -> NominalModel:
    """Nominal model by name.

    Args:
        name: ``"derived"`` or ``"paper"``.
        params: Parameters.
        back_emf: Only for ``"derived"``: see :class:`DerivedModel`.

    Raises:
        ConfigError: (a ValueError) Unknown ``name``, or ``back_emf`` with the paper model.
    """
    if name == "derived":
        return DerivedModel(params, back_emf=back_emf)
    if name == "paper":
        if back_emf:
            raise ConfigError("back_emf=True is only available for the 'derived' nominal model")
        return PaperModel(params)
    raise ConfigError(
        f"nominal model name must be one of {', '.join(map(repr, MODEL_NAMES))}, got {name!r}"
    )


def skew_residual(model: NominalModel, q: ArrayLike, qdot: ArrayLike, s: ArrayLike) -> float:
    """``sᵀ (Ḋ − 2C) s`` at ``(q, q̇)`` for a vector ``s`` (3,).

    The paper's stability proof (eq. 23–31) needs this to be ≤ 0 (zero for skew ``Ḋ − 2C``).
    For :class:`DerivedModel` it equals ``−2 (Fv/r²) |g s|²`` (analytic Ḋ; ``Fv`` plus
    ``Kt Kb n²/Ra`` with ``back_emf=True``), so it is never positive; for :class:`PaperModel`
    ``Ḋ = 0`` and it is ``−2 sᵀ C s``, which is indefinite once ``|θ̇|`` exceeds ≈ 0.07 rad/s
    (mjcf parameters; 0.084 with Table I's).
    """
    s = _q(s, "s", c.N_DOF)
    return float(s @ (model.D_dot(q, qdot) - 2.0 * model.C(q, qdot)) @ s)
