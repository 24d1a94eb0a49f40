"""LQR: discrete-time LQR on the feedback-linearised error dynamics (a model-based baseline,
not in the paper).

Linearisation: exact feedback linearisation through the nominal model (computed torque), not a
time-varying linearisation along the path. With the error ``e = q_d − q`` (eq. 9) and a new
input ``u`` [m/s², m/s², rad/s²] defined by

    T = D̂(q) (q̈_d − u) + Ĉ(q, q̇) q̇                          (= nominal.inverse(q, q̇, q̈_d − u))

a perfect model gives ``q̈ = q̈_d − u``, i.e. three decoupled double integrators ``ë = u``: the
error model is linear and time-invariant whatever the path. Its state is ``x = [e, ė]`` (6,), and
with ``u`` held over a period ``h`` (zero-order hold) it is exactly

    x_{k+1} = A x_k + B u_k,   A = [[I, h I], [0, I]],   B = [[h²/2 I], [h I]]

(:func:`error_model`).

The gain minimises ``Σ_k x_kᵀ Q x_k + u_kᵀ R u_k`` with ``Q = diag(Q_e, Q_ė)``, ``R = diag(R)``:
``K = (R + BᵀPB)⁻¹ BᵀPA`` with ``P`` the stabilising solution of the discrete algebraic Riccati
equation (scipy's ``solve_discrete_are``; :func:`dlqr`), ``h`` = the control period. The law is

    u = −K x   ⇒   T = D̂(q) (q̈_d + K [e; ė]) + Ĉ(q, q̇) q̇

Diagonal weights decouple the axes, so ``K = [diag(k_p) diag(k_d)]``: the law is computed torque
(:class:`~omni_mj.controllers.ctc.CTC`) with gains from the Riccati equation instead of by pole
placement. The voltage limits are not part of the design: the allocation clips the request at
±Vs (DESIGN §5), which is where this law departs from the LQ optimum (the MPC,
:mod:`omni_mj.controllers.mpc`, takes them into the optimisation). Source: Kalman (1960); the
discrete-time form e.g. Franklin, Powell & Workman, *Digital Control of Dynamic Systems*, §9.2;
computed torque: Spong, Hutchinson & Vidyasagar, *Robot Modeling and Control*, §9.3.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import scipy.linalg

from omni_mj import checks
from omni_mj.controllers.batch import BatchedController, BatchLaw
from omni_mj.errors import ConfigError
from omni_mj.robot.dynamics import NominalModel


class Weighted(Protocol):
    """Gains that carry the LQR cost's diagonal weights (:class:`LQRGains`, MPC's gains)."""

    @property
    def Q_e(self) -> float | Sequence[float]:  # noqa: N802 - the control texts' symbol
        """Diagonal weight of e."""

    @property
    def Q_edot(self) -> float | Sequence[float]:  # noqa: N802 - the control texts' symbol
        """Diagonal weight of ė."""

    @property
    def R(self) -> float | Sequence[float]:  # noqa: N802 - the control texts' symbol
        """Diagonal weight of u."""


_OWNER = "LQRGains"

DEFAULT_OMEGA: float = 10.0
"""ω [rad/s] of the default weights of :class:`LQRGains` (and of the MPC's)."""


def error_model(h: float) -> tuple[np.ndarray, np.ndarray]:
    """``(A, B)`` of the error model ``x_{k+1} = A x_k + B u_k``, ``x = [e, ė]`` (6,),
    ``u`` (3,) held over ``h`` [s] (exact zero-order-hold discretisation of ``ë = u``)."""
    h = checks.positive("error_model: h", h)
    eye, zero = np.eye(3), np.zeros((3, 3))
    A = np.block([[eye, h * eye], [zero, eye]])
    B = np.vstack([0.5 * h * h * eye, h * eye])
    return A, B


def dlqr(
    A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The discrete-time LQR gain ``K = (R + BᵀPB)⁻¹BᵀPA`` and the Riccati solution ``P`` of
    ``P = AᵀPA − AᵀPB(R + BᵀPB)⁻¹BᵀPA + Q`` (``scipy.linalg.solve_discrete_are``)."""
    P = scipy.linalg.solve_discrete_are(A, B, Q, R)
    P = 0.5 * (P + P.T)
    K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    return K, P


def riccati_residual(
    A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, P: np.ndarray
) -> np.ndarray:
    """``AᵀPA − P − AᵀPB(R + BᵀPB)⁻¹BᵀPA + Q`` (zero at the Riccati solution)."""
    BtPA = B.T @ P @ A
    return A.T @ P @ A - P - BtPA.T @ np.linalg.solve(R + B.T @ P @ B, BtPA) + Q


def weights(gains: Weighted) -> tuple[np.ndarray, np.ndarray]:
    """``(Q, R)`` of gains with ``Q_e``, ``Q_edot``, ``R`` (diagonals): (6, 6) and (3, 3)."""
    return np.diag(np.r_[gains.Q_e, gains.Q_edot]), np.diag(gains.R)


@dataclass(frozen=True)
class LQRGains:
    """Weights of :class:`LQR` (the cost ``Σ eᵀQ_e e + ėᵀQ_ė ė + uᵀRu`` per control period).

    Defaults: ``Q_e = ω⁴``, ``Q_edot = 2ω²``, ``R = 1`` per axis with ω = 10 rad/s. For the
    continuous-time double integrator these weights give exactly ``k_p = ω²``, ``k_d = 2ω``
    (``k_p = √(Q_e/R)``, ``k_d = √(Q_ė/R + 2 k_p)``): CTC's critically damped default, so that
    the two differ only by the discrete-time design (at 1 kHz, ``k_p`` = 99.0, ``k_d`` = 19.9).

    Attributes:
        Q_e: Diagonal weight of e [per m², m², rad²] (scalar or 3 entries, > 0).
        Q_edot: Diagonal weight of ė (scalar or 3 entries, ≥ 0).
        R: Diagonal weight of u [per (m/s²)², (m/s²)², (rad/s²)²] (scalar or 3 entries, > 0).
    """

    Q_e: float | Sequence[float] = (DEFAULT_OMEGA**4,) * 3
    Q_edot: float | Sequence[float] = (2.0 * DEFAULT_OMEGA**2,) * 3
    R: float | Sequence[float] = (1.0,) * 3

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "Q_e", checks.positive_diag(f"{_OWNER}.Q_e", self.Q_e))
        set_(self, "Q_edot", checks.nonnegative_diag(f"{_OWNER}.Q_edot", self.Q_edot))
        set_(self, "R", checks.positive_diag(f"{_OWNER}.R", self.R))


RICCATI_TOLERANCE = 1e-8
"""Largest Riccati residual accepted, relative to max |P| (the defaults leave ~1e-15)."""


def lqr_gain(gains: Weighted, h: float) -> tuple[np.ndarray, np.ndarray]:
    """``(K, P)`` of the error model held over ``h`` [s] with the weights of ``gains``:
    K (3, 6), P (6, 6).

    Raises:
        ConfigError: The weights (or ``h``) are so extreme that no accurate stabilising
            solution comes out (finite, residual ≤ :data:`RICCATI_TOLERANCE` relative,
            closed-loop spectral radius < 1).
    """
    Q, R = weights(gains)
    what = f"{type(gains).__name__}: the Riccati equation of these weights at h = {h:g} s"
    try:
        with np.errstate(all="ignore"):
            A, B = error_model(h)
            K, P = dlqr(A, B, Q, R)
            residual = np.abs(riccati_residual(A, B, Q, R, P)).max()
            radius = np.abs(np.linalg.eigvals(A - B @ K)).max()
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise ConfigError(f"{what} has no solution ({exc})") from None
    scale = np.abs(P).max()
    if not (np.isfinite(K).all() and np.isfinite(scale) and scale > 0):
        raise ConfigError(f"{what} has no finite solution")
    if not (residual <= RICCATI_TOLERANCE * scale and radius < 1.0):
        raise ConfigError(
            f"{what} is solved only inaccurately (relative residual {residual / scale:.1e}, "
            f"closed-loop spectral radius {radius:.12g}); bring Q_e, Q_edot and R closer together"
        )
    return K, P


class LQRLaw(BatchLaw[LQRGains]):
    """The LQR law of :class:`LQR` over N rows, each with its own weights.

    Args:
        nominals: One nominal model per row.
        dt: Control period [s]: the discretisation step of the error model.
        gains: One :class:`LQRGains` per row.

    Attributes:
        K: Each row's gain, (N, 3, 6).
        P: Each row's Riccati solution, (N, 6, 6).
    """

    name = "lqr"
    gains_type = LQRGains

    def __init__(
        self, nominals: Sequence[NominalModel], dt: float, gains: Sequence[LQRGains]
    ) -> None:
        super().__init__(nominals, dt, gains)
        solved = [lqr_gain(g, self.dt) for g in self.gains]
        self.K = np.array([k for k, _ in solved])
        self.P = np.array([p for _, p in solved])
        n = self.n
        self._kd = np.array([np.diag(k[:, 3:]) for k in self.K])
        self._x = np.zeros((n, 6, 1))
        self._fb = np.zeros((n, 3, 1))
        self._a = np.zeros((n, 3))
        self.u = np.zeros((n, 3))
        self.diagnostics["u"] = self.u  # k_d > 0: Q_e > 0 makes the closed loop stable

    def reset(self) -> None:
        """Nothing to reset (stateless)."""

    def step(
        self,
        t: float,
        q: np.ndarray,
        qdot: np.ndarray,
        wheel: np.ndarray,
        q_d: np.ndarray,
        qdot_d: np.ndarray,
        qddot_d: np.ndarray,
    ) -> np.ndarray:
        """One control step of the LQR law."""
        x, fb = self._x, self._fb
        self._errors(q, qdot, q_d, qdot_d)
        np.copyto(x[:, :3, 0], self.e)
        np.copyto(x[:, 3:, 0], self.edot)
        np.matmul(self.K, x, out=fb)  # K x = −u
        np.negative(fb[:, :, 0], out=self.u)
        np.divide(fb[:, :, 0], self._kd, out=self.s)  # ė + (k_p/k_d) e for diagonal weights
        np.add(qddot_d, fb[:, :, 0], out=self._a)  # q̈_d − u
        self._inverse(q, qdot, self._a, self.T)
        return self.allocation(self.T, q, wheel)


class LQR(BatchedController):
    """Discrete-time LQR on the feedback-linearised error dynamics (see the module docstring)::

        e = q_d − q,   x = [e; ė],   u = −K x                      (K: dlqr of ë = u at dt)
        T = D̂(q) (q̈_d − u) + Ĉ(q, q̇) q̇,   V = clip(allocation(T), ±Vs)

    Stateless. Diagnostics: the common ones; ``u`` (3,) the error acceleration commanded (so
    ``T = D̂(q̈_d − u) + Ĉq̇``), and ``s`` = K x / k_d (= ė + (k_p/k_d) e for diagonal weights,
    CTC's convention).

    The law is :class:`LQRLaw` (over a batch of rows); this class runs it with one row.

    Args:
        nominal: Nominal model.
        dt: Control period [s] (the error model's discretisation step).
        gains: :class:`LQRGains`.
    """

    name = "lqr"
    gains_type = LQRGains
    law_type = LQRLaw
    law: LQRLaw

    def __init__(self, nominal: NominalModel, dt: float, gains: LQRGains | None = None) -> None:
        super().__init__(nominal, dt, gains)

    @property
    def K(self) -> np.ndarray:  # noqa: N802 (the gain's symbol)
        """The LQR gain, (3, 6) (a copy)."""
        return self.law.K[0].copy()

    @property
    def P(self) -> np.ndarray:  # noqa: N802
        """The Riccati solution, (6, 6) (a copy)."""
        return self.law.P[0].copy()
