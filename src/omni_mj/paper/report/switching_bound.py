"""The switching gain that TSMC's robustness condition needs against a model mismatch.

TSMC (:class:`omni_mj.controllers.TSMC`) computes ``T = D̂ a + Ĉ q̇ + K σ + k_sw sgn(σ)`` with
``a = q̈_d + Λė + Λ_I e`` and ``σ = ė + Λe + Λ_I ∫e``, so ``σ̇ = a − q̈``. On a plant
``D q̈ + C q̇ = T`` the closed loop is::

    D σ̇ = Δ − K σ − k_sw sgn(σ),    Δ = (D − D̂) a + (C − Ĉ) q̇

With ``V = ½ σᵀ D σ``, ``V̇ = σᵀΔ − σᵀKσ − k_sw ‖σ‖₁ + ½ σᵀ Ḋ σ``. D depends on θ only
(DESIGN §3), and the paper's circle keeps θ_d = 0, so ``Ḋ = 0`` on the reference; then
``V̇ ≤ −σᵀKσ − Σ_i |σ_i| (k_sw − |Δ_i|)`` and σ reaches 0 in finite time (and stays there)
whenever ``k_sw ≥ |Δ_i| + η`` on every axis, η > 0. Near the surface a ≈ q̈_d and q̇ ≈ q̇_d, so
the bound to size ``k_sw`` against is, per axis,

    Δ̄_i = max over the reference of |(D − D̂)(q_d) q̈_d + (C − Ĉ)(q_d, q̇_d) q̇_d|_i.

The derived model is linear in (m, J, Jw, Fv); F → 1.5F scales all four, so there
``D − D̂ = 0.5 D̂`` and ``C − Ĉ = 0.5 Ĉ``. On the paper's circle (radius R, rate ω, θ_d = 0)
it is, with ``g₀ = g(0)``, ``gᵀg = [[1.5, 0, 0], [0, 2.5, (√2−√3) l], [0, (√2−√3) l, 4 l²]]``::

    Δ̄_x = ½ ω R √((ω (m + 1.5 Jw/r²))² + (1.5 Fv/r²)²)
    Δ̄_y = ½ ω R √((ω (m + 2.5 Jw/r²))² + (2.5 Fv/r²)²)
    Δ̄_θ = ½ ω R |√2 − √3| (l / r²) √((ω Jw)² + Fv²)

(q̇_d and q̈_d are in quadrature, so each maximum is the length of a phasor sum). The axle
friction dominates: with the nominal MJCF robot (m 23 kg, Jw 0.0114 kg m², Fv 1.86 N m s/rad,
r 0.1 m, l 0.225 m) and R = 1 m, ω = 0.5 rad/s this is 69.8 N, 116.3 N and 3.33 N m.

TSMC's ``k_sw`` is one scalar on the three axes, so :func:`switching_gain` takes the largest
Δ̄_i and adds the printed 0.7 (the paper's disturbance bound b_d = 0.2 and ε_N = 0.5 as the
reaching margin η, as in the printed law's 0.7 = ε_N + b_d).
"""

from __future__ import annotations

import math

import numpy as np

from omni_mj.robot.batch_dynamics import BatchTerms
from omni_mj.robot.dynamics import NominalModel

__all__ = ["PRINTED_K_SW", "switching_gain", "uncertainty_bound"]

_CHUNK = 4096
"""Reference samples evaluated in one pass (work arrays of a few hundred kB)."""

PRINTED_K_SW = 0.7
"""TSMC's printed switching gain ε_N + b_d [N]: the disturbance bound and the reaching margin."""


def uncertainty_bound(
    plant: NominalModel,
    nominal: NominalModel,
    q_d: np.ndarray,
    qdot_d: np.ndarray,
    qddot_d: np.ndarray,
) -> tuple[float, float, float]:
    """Δ̄_i = max over the samples of |plant.inverse − nominal.inverse| along the reference.

    ``inverse(q, q̇, q̈) = D(q) q̈ + C(q, q̇) q̇``, so the difference is
    ``(D − D̂) q̈_d + (C − Ĉ) q̇_d`` at ``q = q_d``, ``q̇ = q̇_d`` (the sliding surface near the
    reference).

    Args:
        plant: The plant's model (e.g. the derived model with the plant's parameters).
        nominal: The controller's model.
        q_d, qdot_d, qddot_d: The reference [m, m, rad] and its derivatives, shape (N, 3).

    Returns:
        Δ̄ per axis [N, N, N m].

    Raises:
        ValueError: The three arrays are not one shape (N, 3) with N ≥ 1.
    """
    q_d, qdot_d, qddot_d = (np.asarray(x, dtype=float) for x in (q_d, qdot_d, qddot_d))
    n = q_d.shape[0]
    if q_d.shape != (n, 3) or qdot_d.shape != (n, 3) or qddot_d.shape != (n, 3) or n == 0:
        raise ValueError(
            f"q_d, qdot_d, qddot_d must have one shape (N, 3), N ≥ 1, got {q_d.shape}, "
            f"{qdot_d.shape}, {qddot_d.shape}"
        )
    worst = np.zeros(3)
    rows = min(n, _CHUNK)
    terms = (BatchTerms([plant] * rows), BatchTerms([nominal] * rows))
    out = (np.zeros((rows, 3)), np.zeros((rows, 3)))
    for start in range(0, n, rows):
        part = slice(start, min(start + rows, n))
        m = part.stop - part.start
        if m < rows:  # the last, shorter chunk
            terms = (BatchTerms([plant] * m), BatchTerms([nominal] * m))
            out = (np.zeros((m, 3)), np.zeros((m, 3)))
        for model, o in zip(terms, out, strict=True):
            model.inverse(q_d[part], qdot_d[part], qddot_d[part], o)
        np.maximum(worst, np.max(np.abs(out[0] - out[1]), axis=0), out=worst)
    return (float(worst[0]), float(worst[1]), float(worst[2]))


def switching_gain(
    bound: tuple[float, float, float], floor: float = PRINTED_K_SW, decimals: int = 1
) -> float:
    """One scalar k_sw that meets the robustness condition on every axis: max_i Δ̄_i + ``floor``,
    rounded up to ``decimals`` decimal places [N].

    Args:
        bound: Δ̄ per axis (:func:`uncertainty_bound`) [N, N, N m].
        floor: What k_sw needs without a mismatch (disturbance bound plus margin) [N].
        decimals: Decimal places of the result (rounded up, so the condition still holds).
    """
    scale = 10**decimals
    return math.ceil((max(bound) + floor) * scale) / scale
