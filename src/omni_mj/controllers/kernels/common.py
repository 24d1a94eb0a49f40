"""The compiled pieces every law shares, per row: errors, switching, RBF features, the nominal
model's inverse dynamics and the allocation T → τ → V (DESIGN §3, §5).

Each function works on one row ``i`` of the packed arrays (:mod:`~omni_mj.controllers.kernels.
layout`) and is inlined into the laws that call it. Loops are written out in a fixed order, so a
row's numbers do not depend on N or on the other rows. ``fastmath`` is off: IEEE arithmetic,
with LLVM's ``sin``, ``cos``, ``exp`` (which may differ from numpy's SIMD ones in the last bit;
the reproducibility check's noise floors are what absorbs that, never a bit-equality test).
"""

from __future__ import annotations

import math

import numpy as np

from omni_mj.compiled import jit
from omni_mj.controllers.kernels import layout as lay


@jit
def errors(i: int, inp: np.ndarray, out: np.ndarray) -> None:
    """``e = q_d − q``, ``ė = q̇_d − q̇`` (eq. 9) of row ``i`` into ``out``."""
    for a in range(3):
        out[i, lay.E + a] = inp[i, lay.R + a] - inp[i, lay.Q + a]
        out[i, lay.ED + a] = inp[i, lay.RD + a] - inp[i, lay.QD + a]


@jit
def switch(s: float, layer: float) -> float:
    """``sgn(s)`` (sgn(0) = 0) when the boundary layer Φ is 0, else ``sat(s/Φ)``."""
    if layer > 0.0:
        return min(1.0, max(-1.0, s / layer))
    if s > 0.0:
        return 1.0
    if s < 0.0:
        return -1.0
    return s  # 0, or NaN (which the engine reports)


@jit
def rbf_norm2(x: np.ndarray, centres: np.ndarray, neg_inv_2b2: np.ndarray, h: np.ndarray) -> float:
    """``h_j = exp(−‖x − c_j‖² / (2 b_j²))`` of one axis' inputs ``x`` (5,) into ``h`` (m,)
    (eq. 13, 15); returns ``‖h‖²``."""
    total = 0.0
    for j in range(centres.shape[1]):
        d2 = 0.0
        for k in range(5):
            d = x[k] - centres[k, j]
            d2 += d * d
        h[j] = math.exp(d2 * neg_inv_2b2[j])
        total += h[j] * h[j]
    return total


@jit
def terms(
    i: int, theta: float, rate: float, model: np.ndarray, given: np.ndarray, dc: np.ndarray
) -> None:
    """``D``, ``C`` of row ``i`` at heading θ [rad] and yaw rate θ̇ [rad/s] into ``dc`` (18,)
    (row-major 3×3 each).

    A derived model's (DESIGN §3)::

        g_k = [−sin(α_k + θ), cos(α_k + θ), l],  ∂g_k/∂θ = [−cos(α_k + θ), −sin(α_k + θ), 0]
        D = M + (Jw/r²) gᵀg,   C = (Jw/r²) θ̇ gᵀ ∂g/∂θ + (F'v/r²) gᵀg

    any other model's from ``given`` (filled by Python before the call).
    """
    if model[i, lay.DERIVED] == 0.0:
        for k in range(18):
            dc[k] = given[i, lay.G_D + k]
        return
    kw, kd, ell = model[i, lay.KW], model[i, lay.KD], model[i, lay.L]
    g = np.empty((4, 3))
    dg = np.empty((4, 3))
    for k in range(4):
        sn, cs = (
            math.sin(model[i, lay.ALPHA + k] + theta),
            math.cos(model[i, lay.ALPHA + k] + theta),
        )
        g[k, 0], g[k, 1], g[k, 2] = -sn, cs, ell
        dg[k, 0], dg[k, 1], dg[k, 2] = -cs, -sn, 0.0
    kw_rate = kw * rate
    for a in range(3):
        for b in range(3):
            gg = 0.0
            gdg = 0.0
            for k in range(4):
                gg += g[k, a] * g[k, b]
                gdg += g[k, a] * dg[k, b]
            dc[3 * a + b] = model[i, lay.M + 3 * a + b] + kw * gg
            dc[9 + 3 * a + b] = kw_rate * gdg + kd * gg


@jit
def inverse(
    i: int,
    theta: float,
    rate: float,
    model: np.ndarray,
    given: np.ndarray,
    acc: np.ndarray,
    vel: np.ndarray,
    out: np.ndarray,
) -> None:
    """``out = D(θ) acc + C(θ, θ̇) vel`` of row ``i`` (eq. 7 with q̈ = acc, q̇ = vel), (3,)."""
    dc = np.empty(18)
    terms(i, theta, rate, model, given, dc)
    for a in range(3):
        out[a] = (
            dc[3 * a] * acc[0] + dc[3 * a + 1] * acc[1] + dc[3 * a + 2] * acc[2]
            + dc[9 + 3 * a] * vel[0] + dc[9 + 3 * a + 1] * vel[1] + dc[9 + 3 * a + 2] * vel[2]
        )  # fmt: skip


@jit
def allocate(
    i: int,
    T: np.ndarray,
    theta: float,
    wheel: np.ndarray,
    model: np.ndarray,
    given: np.ndarray,
    out: np.ndarray,
    saturated: np.ndarray,
) -> bool:
    """Row ``i``'s generalized force ``T`` (3,) at heading ``theta`` [rad], with measured wheel
    speeds ``wheel`` (4,) [rad/s], to clipped voltages (DESIGN §5)::

        τ = B⁺(θ) T  (= B⁺(0) Rᵀ(θ) T when B(q) = R(θ) B(0)),   V = (Ra/(Kt n)) τ + Kb n φ̇

    (the back-EMF term only where the nominal model does not contain it), clipped to ±Vs.
    Writes τ, V requested, V into ``out`` and ``|V_request| > Vs`` into ``saturated``; returns
    whether any wheel saturated.
    """
    if model[i, lay.ROT] != 0.0:
        c, s = math.cos(theta), math.sin(theta)
        r0, r1, r2 = c * T[0] + s * T[1], c * T[1] - s * T[0], T[2]
        base, src = lay.B0PINV, model
    else:
        r0, r1, r2 = T[0], T[1], T[2]
        base, src = lay.G_BPINV, given
    vs, any_sat = model[i, lay.VS], False
    for j in range(4):
        tau = (
            src[i, base + 3 * j] * r0
            + src[i, base + 3 * j + 1] * r1
            + src[i, base + 3 * j + 2] * r2
        )
        request = model[i, lay.KV] * tau
        if model[i, lay.BEMF] != 0.0:
            request += model[i, lay.KB] * wheel[j]
        v = min(max(request, -vs), vs)
        out[i, lay.TAU + j], out[i, lay.VREQ + j], out[i, lay.V + j] = tau, request, v
        saturated[i, j] = v != request
        any_sat |= v != request
    return any_sat


@jit
def allocate_rows(
    T: np.ndarray,
    q: np.ndarray,
    wheel: np.ndarray,
    model: np.ndarray,
    given: np.ndarray,
    out: np.ndarray,
    saturated: np.ndarray,
) -> None:
    """:func:`allocate` of every row: ``T``, ``q`` (N, 3), ``wheel`` (N, 4) (the allocation of
    a law written in numpy, e.g. the LQR's)."""
    for i in range(T.shape[0]):
        allocate(i, T[i], q[i, 2], wheel[i], model, given, out, saturated)


@jit
def inverse_rows(
    q: np.ndarray,
    qdot: np.ndarray,
    acc: np.ndarray,
    model: np.ndarray,
    given: np.ndarray,
    out: np.ndarray,
) -> None:
    """``out = D̂(q) acc + Ĉ(q, q̇) q̇`` of every row, all (N, 3) (:func:`inverse`; the inverse
    dynamics of a law written in numpy)."""
    for i in range(q.shape[0]):
        inverse(i, q[i, 2], qdot[i, 2], model, given, acc[i], qdot[i], out[i])


@jit
def load(
    inp: np.ndarray,
    q: np.ndarray,
    qdot: np.ndarray,
    wheel: np.ndarray,
    q_d: np.ndarray,
    qdot_d: np.ndarray,
    qddot_d: np.ndarray,
) -> None:
    """One step's measurement (N, 3), (N, 3), (N, 4) and reference (N, 3), or (1, 3) shared by
    every row, into ``inp``."""
    shared = q_d.shape[0] == 1 and inp.shape[0] > 1
    for i in range(inp.shape[0]):
        r = 0 if shared else i
        for a in range(3):
            inp[i, lay.Q + a] = q[i, a]
            inp[i, lay.QD + a] = qdot[i, a]
            inp[i, lay.R + a] = q_d[r, a]
            inp[i, lay.RD + a] = qdot_d[r, a]
            inp[i, lay.RDD + a] = qddot_d[r, a]
        for j in range(4):
            inp[i, lay.W + j] = wheel[i, j]


@jit
def rbf_rows(x: np.ndarray, centres: np.ndarray, neg_inv_2b2: np.ndarray, h: np.ndarray) -> None:
    """:func:`rbf_norm2` of each row of ``x`` (M, 5) into ``h`` (M, m)."""
    for i in range(x.shape[0]):
        rbf_norm2(x[i], centres, neg_inv_2b2, h[i])


@jit
def all_finite(arr: np.ndarray) -> bool:
    """Whether every entry of the 2-D ``arr`` is finite (a law's voltages, every step)."""
    for i in range(arr.shape[0]):
        for j in range(arr.shape[1]):
            if not math.isfinite(arr[i, j]):
                return False
    return True
