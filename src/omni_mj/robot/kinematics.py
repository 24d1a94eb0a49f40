"""Kinematics of the four-omniwheel robot, paper eq. (1)–(2) (DESIGN §1).

Generalized coordinates ``q = [X, Y, θ]`` (world frame) [m, m, rad]. Wheel k sits at distance
``l`` from the centre, at body-frame angle ``α_k``; its rim speed along the rolling direction
(tangential, counter-clockwise positive) is ``r φ̇_k``. Every function takes the geometry as
keyword arguments defaulting to :mod:`omni_mj.robot.constants` (``l = 0.225 m``, ``r = 0.1 m``,
``α = [45°, 150°, 210°, 315°]``); pass ``l=params.l, alpha=params.alpha, r=params.r`` to use a
:class:`~omni_mj.robot.params.Params`. ``alpha`` may have any number of wheels (shape (k,)).
"""

# ruff: noqa: E741  (``l`` is the paper's symbol for the wheel distance)

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from omni_mj import checks
from omni_mj.robot import constants as c

__all__ = [
    "B",
    "body_velocity_from_wheels",
    "dg_dtheta",
    "g",
    "g_and_dg",
    "rotation",
    "wheel_speeds",
]


def _angle(theta: float) -> float:
    try:
        t = float(theta)
    except (TypeError, ValueError):
        t = math.nan
    if not math.isfinite(t):
        raise ValueError(f"theta must be a finite number [rad], got {theta!r}")
    return t


def _alpha(alpha: ArrayLike) -> list[float]:
    """Wheel angles as a list of floats (small-array numpy is slower than ``math`` here)."""
    try:
        a = np.asarray(alpha, dtype=float)
    except (TypeError, ValueError):
        a = np.full(0, np.nan)
    if a.ndim != 1 or a.size == 0 or not np.isfinite(a).all():
        raise ValueError(f"alpha must be a finite 1-D array of wheel angles [rad], got {alpha!r}")
    return a.tolist()


def _sin_cos(theta: float, alpha: ArrayLike) -> list[tuple[float, float]]:
    """``[(sin(α_k + θ), cos(α_k + θ))]`` for every wheel."""
    t = _angle(theta)
    return [(math.sin(a + t), math.cos(a + t)) for a in _alpha(alpha)]


def rotation(theta: float) -> np.ndarray:
    """Planar rotation R(θ) of eq. (1), shape (3, 3): ``[[cθ, −sθ, 0], [sθ, cθ, 0], [0, 0, 1]]``.

    ``R(θ)`` maps body-frame vectors to the world frame.
    """
    t = _angle(theta)
    ct, st = math.cos(t), math.sin(t)
    return np.array([[ct, -st, 0.0], [st, ct, 0.0], [0.0, 0.0, 1.0]])


def g(
    theta: float, *, l: float = c.WHEEL_DISTANCE, alpha: ArrayLike = c.WHEEL_ANGLES
) -> np.ndarray:
    """Kinematic matrix g(θ) of eq. (2), shape (k, 3): ``r φ̇ = g(θ) q̇``.

    Row k is ``[−sin(α_k + θ), cos(α_k + θ), l]``; ``g(θ) = g(0) Rᵀ(θ)``.

    Args:
        theta: Heading θ [rad].
        l: Centre–wheel distance [m].
        alpha: Body-frame wheel angles [rad], shape (k,).
    """
    lf = float(l)
    return np.array([[-sb, cb, lf] for sb, cb in _sin_cos(theta, alpha)])


def dg_dtheta(
    theta: float, *, l: float = c.WHEEL_DISTANCE, alpha: ArrayLike = c.WHEEL_ANGLES
) -> np.ndarray:
    """∂g/∂θ, shape (k, 3): row k is ``[−cos(α_k + θ), −sin(α_k + θ), 0]``; ``ġ = θ̇ ∂g/∂θ``.

    ``l`` is accepted for a uniform signature and does not enter.
    """
    del l
    return np.array([[-cb, -sb, 0.0] for sb, cb in _sin_cos(theta, alpha)])


def g_and_dg(
    theta: float, *, l: float = c.WHEEL_DISTANCE, alpha: ArrayLike = c.WHEEL_ANGLES
) -> tuple[np.ndarray, np.ndarray]:
    """``(g(θ), ∂g/∂θ(θ))``, each of shape (k, 3), from one evaluation of the sines and cosines."""
    sc = _sin_cos(theta, alpha)
    lf = float(l)
    G = np.array([[-sb, cb, lf] for sb, cb in sc])
    dG = np.array([[-cb, -sb, 0.0] for sb, cb in sc])
    return G, dG


def B(  # noqa: N802 (paper symbol)
    theta: float,
    *,
    l: float = c.WHEEL_DISTANCE,
    alpha: ArrayLike = c.WHEEL_ANGLES,
    r: float = c.WHEEL_RADIUS,
) -> np.ndarray:
    """Input matrix ``B(θ) = gᵀ(θ) / r``, shape (3, k): generalized force ``T = B τ``.

    ``T`` is [N, N, N m] for wheel torques τ [N m] (DESIGN §3). The paper's eq. (7) prints
    ``B = R(θ) gᵀ(0)``, which equals ``gᵀ(θ)`` but omits the ``1/r``.
    """
    return g(theta, l=l, alpha=alpha).T / float(r)


def wheel_speeds(
    q: ArrayLike,
    qdot: ArrayLike,
    *,
    l: float = c.WHEEL_DISTANCE,
    alpha: ArrayLike = c.WHEEL_ANGLES,
    r: float = c.WHEEL_RADIUS,
) -> np.ndarray:
    """No-slip wheel speeds ``φ̇ = g(θ) q̇ / r`` [rad/s], shape (k,), eq. (2).

    Args:
        q: Pose [X, Y, θ] [m, m, rad], shape (3,) (only θ is used).
        qdot: World-frame velocity [Ẋ, Ẏ, θ̇] [m/s, m/s, rad/s], shape (3,).
    """
    q = checks.array(q, "q", c.N_DOF)
    qdot = checks.array(qdot, "qdot", c.N_DOF)
    return g(q[2], l=l, alpha=alpha) @ qdot / float(r)


def body_velocity_from_wheels(
    theta: float,
    wheel_speed: ArrayLike,
    *,
    l: float = c.WHEEL_DISTANCE,
    alpha: ArrayLike = c.WHEEL_ANGLES,
    r: float = c.WHEEL_RADIUS,
) -> np.ndarray:
    """Least-squares inverse of eq. (2): ``q̇ = g⁺(θ) r φ̇`` [m/s, m/s, rad/s], shape (3,).

    Exact when the wheel speeds are consistent (no slip); otherwise the residual
    ``g q̇ − r φ̇`` is orthogonal to the range of g.

    Args:
        theta: Heading θ [rad].
        wheel_speed: Wheel speeds φ̇ [rad/s], shape (k,) with k = len(alpha).
    """
    G = g(theta, l=l, alpha=alpha)
    w = checks.array(wheel_speed, "wheel_speed", G.shape[0])
    return np.linalg.lstsq(G, float(r) * w, rcond=None)[0]
