"""Choosing the super-twisting bound L for a reference: the rate of a model-error perturbation.

If the plant's dynamics are the nominal ones scaled by (1 + δ) (D = (1+δ) D̂, C = (1+δ) Ĉ; the
paper's scenario B is δ = 0.5), then on the reference (e = ė = 0) the closed loop of
:class:`omni_mj_sta.SuperTwisting` is

    ṡ = b [−k1 |s|^½ sgn(s) − v] + ρ,   b = 1/(1 + δ),   ρ = b δ (q̈_d + D̂⁻¹ Ĉ q̇_d)

so, per unit of control gain b, the perturbation is ρ/b = δ (q̈_d + D̂⁻¹(q_d) Ĉ(q_d, q̇_d) q̇_d)
and L must bound its time derivative. :func:`perturbation_rate` evaluates that bound along a
reference (finite differences at a fine step; no simulation).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

Trajectory = Callable[[float], tuple[np.ndarray, np.ndarray, np.ndarray]]
"""q_d, q̇_d, q̈_d at time t, each shape (3,) (``omni_mj.sim.references.Trajectory``)."""


def perturbation_rate(
    nominal: Any,
    reference: Trajectory,
    duration: float,
    relative_error: float = 0.5,
    step: float = 1e-3,
) -> np.ndarray:
    """Max over [0, duration] of |d/dt [δ (q̈_d + D̂⁻¹ Ĉ q̇_d)]| per axis.

    Args:
        nominal: Nominal model (``D(q)``, ``C(q, qdot)``).
        reference: The trajectory q_d(t).
        duration: Time span to scan [s], > 0.
        relative_error: δ, the relative error of D and C (0.5 ⇒ the paper's F → 1.5 F).
        step: Finite-difference step [s], > 0.

    Returns:
        The per-axis bound [m/s³, m/s³, rad/s³], shape (3,).
    """
    if not (duration > 0.0 and step > 0.0):
        raise ValueError(f"duration and step must be > 0, got {duration!r}, {step!r}")
    times = np.arange(0.0, duration + step / 2, step)
    rho = np.empty((times.size, 3))
    for k, t in enumerate(times):
        q, qdot, qddot = reference(float(t))
        D, C = nominal.D(q), nominal.C(q, qdot)
        rho[k] = relative_error * (qddot + np.linalg.solve(D, C @ qdot))
    return np.abs(np.diff(rho, axis=0)).max(axis=0) / step
