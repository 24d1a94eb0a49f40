"""The bundled laws compiled, each written once over N rows (:mod:`omni_mj.controllers.batch`
wraps them): SPAC (eq. 9, 10, 13, 15, 20, 21), the integral sliding-mode TSMC, the full-weight
RBF-SMC (eq. 14, 16) and computed torque. The control laws, their discretization and their
variants are documented on the controllers' classes (:mod:`omni_mj.controllers.spac`, …); the
code here is that arithmetic, in the same order.

Every kernel reads ``inp`` and the packed ``model``/``given`` (:mod:`~omni_mj.controllers.
kernels.layout`), the law's own per-row constants ``k`` (its gains, columns listed with each
kernel) and state, and writes ``out`` (the common outputs, then its diagnostics) and
``saturated``.
"""

from __future__ import annotations

import numpy as np

from omni_mj.controllers.kernels import layout as lay
from omni_mj.controllers.kernels.common import allocate, errors, inverse, jit, rbf_norm2, switch

# SPAC's constants: K (3), Λ (3), ε_N + b_d (3), γ dt / 2, 1 − σ γ dt, Φ, feed-forward (0/1)
SPAC_K, SPAC_LAM, SPAC_KSW, SPAC_HGDT, SPAC_DECAY, SPAC_LAYER, SPAC_FF, N_SPAC = (
    0, 3, 6, 9, 10, 11, 12, 13,
)  # fmt: skip
# SPAC's diagnostics after the common outputs: φ̂ used, ‖h_i‖² (3)
SPAC_PHI, SPAC_HN2, N_SPAC_OUT = lay.N_OUT, lay.N_OUT + 1, lay.N_OUT + 4


@jit
def spac(
    inp: np.ndarray,
    model: np.ndarray,
    given: np.ndarray,
    k: np.ndarray,
    centres: np.ndarray,
    neg_inv_2b2: np.ndarray,
    phi_hat: np.ndarray,
    out: np.ndarray,
    saturated: np.ndarray,
) -> None:
    """SPAC over the rows: T of eq. (20) with φ̂_k, then φ̂_{k+1} by forward Euler of eq. (21)
    (with the σ-leakage variant: ``φ̂_{k+1} = (1 − σγ dt) φ̂_k + (γ dt/2) Σ s_i² ‖h_i‖²``)."""
    x, h, T = np.empty(5), np.empty(centres.shape[1]), np.empty(3)
    acc, vel, res = np.empty(3), np.empty(3), np.empty(3)
    for i in range(inp.shape[0]):
        errors(i, inp, out)
        phi = phi_hat[i]
        out[i, SPAC_PHI] = phi
        update = 0.0
        for a in range(3):
            e, ed = out[i, lay.E + a], out[i, lay.ED + a]
            s = ed + k[i, SPAC_LAM + a] * e  # (10)
            out[i, lay.S + a] = s
            x[0], x[1] = e, ed
            x[2], x[3], x[4] = inp[i, lay.R + a], inp[i, lay.RD + a], inp[i, lay.RDD + a]
            hn2 = rbf_norm2(x, centres, neg_inv_2b2, h)  # (13), (15)
            out[i, SPAC_HN2 + a] = hn2
            T[a] = (0.5 * phi * hn2 + k[i, SPAC_K + a]) * s
            T[a] += k[i, SPAC_KSW + a] * switch(s, k[i, SPAC_LAYER])  # (20)
            update += s * s * hn2
        if k[i, SPAC_FF] != 0.0:  # T += D̂(q̈_d + Λė) + Ĉ(q̇_d + Λe) at the measured q, q̇
            for a in range(3):
                lam = k[i, SPAC_LAM + a]
                acc[a] = inp[i, lay.RDD + a] + lam * out[i, lay.ED + a]
                vel[a] = inp[i, lay.RD + a] + lam * out[i, lay.E + a]
            inverse(i, inp[i, lay.Q + 2], inp[i, lay.QD + 2], model, given, acc, vel, res)
            for a in range(3):
                T[a] += res[a]
        phi_hat[i] = k[i, SPAC_HGDT] * update + k[i, SPAC_DECAY] * phi  # (21)
        _finish(i, T, inp, model, given, out, saturated)


# TSMC's constants: K (3), Λ (3), Λ_I (3), k_sw (3), Φ, reaching-free (0/1), anti-windup (0/1), dt
TS_K, TS_LAM, TS_LAMI, TS_KSW, TS_LAYER, TS_RF, TS_AW, TS_DT, N_TSMC = (
    0, 3, 6, 9, 12, 13, 14, 15, 16,
)  # fmt: skip
# TSMC's diagnostics after the common outputs: the integral I_k used (3)
TS_EINT, N_TSMC_OUT = lay.N_OUT, lay.N_OUT + 3


@jit
def tsmc(
    inp: np.ndarray,
    model: np.ndarray,
    given: np.ndarray,
    k: np.ndarray,
    e_int: np.ndarray,
    first: np.ndarray,
    out: np.ndarray,
    saturated: np.ndarray,
) -> None:
    """TSMC over the rows: σ = ė + Λe + Λ_I I, T = D̂(q̈_d + Λė + Λ_I e) + Ĉq̇ + Kσ +
    k_sw sgn(σ), then I += e dt (not while a wheel saturates, under anti-windup). ``first``
    (N,) marks the rows whose next step is their first (cleared by it)."""
    acc, model_t, T = np.empty(3), np.empty(3), np.empty(3)
    for i in range(inp.shape[0]):
        errors(i, inp, out)
        for a in range(3):
            e, ed = out[i, lay.E + a], out[i, lay.ED + a]
            base = ed + k[i, TS_LAM + a] * e
            if first[i] and k[i, TS_RF] != 0.0:  # I_0 = −(ė_0 + Λe_0)/Λ_I ⇒ σ_0 = 0
                e_int[i, a] = -base / k[i, TS_LAMI + a]
            out[i, TS_EINT + a] = e_int[i, a]
            out[i, lay.S + a] = base + k[i, TS_LAMI + a] * e_int[i, a]
            acc[a] = inp[i, lay.RDD + a] + k[i, TS_LAM + a] * ed + k[i, TS_LAMI + a] * e
        qd = inp[i, lay.QD : lay.QD + 3]
        inverse(i, inp[i, lay.Q + 2], inp[i, lay.QD + 2], model, given, acc, qd, model_t)
        for a in range(3):
            sigma = out[i, lay.S + a]
            T[a] = model_t[a] + k[i, TS_K + a] * sigma
            T[a] += k[i, TS_KSW + a] * switch(sigma, k[i, TS_LAYER])
        clipped = _finish(i, T, inp, model, given, out, saturated)
        if not (clipped and k[i, TS_AW] != 0.0):  # the clamp acts only under anti-windup
            for a in range(3):
                e_int[i, a] += k[i, TS_DT] * out[i, lay.E + a]
        first[i] = False


# RBF-SMC's constants: K (3), Λ (3), ε_N + b_d (3), Γ dt, Φ
RS_K, RS_LAM, RS_KSW, RS_GDT, RS_LAYER, N_RBF_SMC = 0, 3, 6, 9, 10, 11
# RBF-SMC's diagnostics after the common outputs: ‖ŵ_i‖ (3), ‖h_i‖² (3)
RS_WNORM, RS_HN2, N_RBF_SMC_OUT = lay.N_OUT, lay.N_OUT + 3, lay.N_OUT + 6


@jit
def rbf_smc(
    inp: np.ndarray,
    model: np.ndarray,
    given: np.ndarray,
    k: np.ndarray,
    centres: np.ndarray,
    neg_inv_2b2: np.ndarray,
    w_hat: np.ndarray,
    out: np.ndarray,
    saturated: np.ndarray,
) -> None:
    """RBF-SMC over the rows: T_i = ŵ_iᵀh_i + K_i s_i + (ε_N + b_d) sgn(s_i) with ŵ_k, then
    ŵ_{k+1} = ŵ_k + Γ dt s h."""
    x, h, T = np.empty(5), np.empty(centres.shape[1]), np.empty(3)
    for i in range(inp.shape[0]):
        errors(i, inp, out)
        for a in range(3):
            e, ed = out[i, lay.E + a], out[i, lay.ED + a]
            s = ed + k[i, RS_LAM + a] * e
            out[i, lay.S + a] = s
            x[0], x[1] = e, ed
            x[2], x[3], x[4] = inp[i, lay.R + a], inp[i, lay.RD + a], inp[i, lay.RDD + a]
            out[i, RS_HN2 + a] = rbf_norm2(x, centres, neg_inv_2b2, h)
            wh, w2 = 0.0, 0.0
            for j in range(h.shape[0]):
                w = w_hat[i, a, j]
                wh += w * h[j]
                w2 += w * w
                w_hat[i, a, j] = w + k[i, RS_GDT] * (s * h[j])
            out[i, RS_WNORM + a] = np.sqrt(w2)
            T[a] = wh + k[i, RS_K + a] * s
            T[a] += k[i, RS_KSW + a] * switch(s, k[i, RS_LAYER])
        _finish(i, T, inp, model, given, out, saturated)


# CTC's constants: K_p (3), K_d (3)
CTC_KP, CTC_KD, N_CTC = 0, 3, 6


@jit
def ctc(
    inp: np.ndarray,
    model: np.ndarray,
    given: np.ndarray,
    k: np.ndarray,
    out: np.ndarray,
    saturated: np.ndarray,
) -> None:
    """Computed torque over the rows: s = ė + (K_p/K_d) e, T = D̂(q̈_d + K_d s) + Ĉq̇."""
    acc, T = np.empty(3), np.empty(3)
    for i in range(inp.shape[0]):
        errors(i, inp, out)
        for a in range(3):
            kd = k[i, CTC_KD + a]
            s = out[i, lay.ED + a] + (k[i, CTC_KP + a] / kd) * out[i, lay.E + a]
            out[i, lay.S + a] = s
            acc[a] = inp[i, lay.RDD + a] + kd * s
        qd = inp[i, lay.QD : lay.QD + 3]
        inverse(i, inp[i, lay.Q + 2], inp[i, lay.QD + 2], model, given, acc, qd, T)
        _finish(i, T, inp, model, given, out, saturated)


LAW_SPAC, LAW_TSMC, LAW_RBF_SMC, LAW_CTC = 0, 1, 2, 3
"""The codes of the compiled laws in :func:`dispatch`."""


@jit
def dispatch(
    code: int,
    inp: np.ndarray,
    model: np.ndarray,
    given: np.ndarray,
    k: np.ndarray,
    centres: np.ndarray,
    neg_inv_2b2: np.ndarray,
    state: np.ndarray,
    first: np.ndarray,
    out: np.ndarray,
    saturated: np.ndarray,
) -> None:
    """One step of the law ``code`` over the rows, from the arguments every compiled law gives
    in one form (:meth:`~omni_mj.controllers.batch.CompiledLaw.kernel_args`): its adaptive
    state ``state`` is φ̂ (N, 1, 1), I (N, 3, 1), ŵ (N, 3, m) or unused; ``first`` (N,) the
    first-step flags; ``centres`` and ``neg_inv_2b2`` the RBF layer's (unused without one)."""
    n = inp.shape[0]
    if code == LAW_SPAC:
        phi_hat = state.reshape(n)
        spac(inp, model, given, k, centres, neg_inv_2b2, phi_hat, out, saturated)
    elif code == LAW_TSMC:
        tsmc(inp, model, given, k, state.reshape(n, 3), first, out, saturated)
    elif code == LAW_RBF_SMC:
        rbf_smc(inp, model, given, k, centres, neg_inv_2b2, state, out, saturated)
    else:
        ctc(inp, model, given, k, out, saturated)


@jit
def _finish(
    i: int,
    T: np.ndarray,
    inp: np.ndarray,
    model: np.ndarray,
    given: np.ndarray,
    out: np.ndarray,
    saturated: np.ndarray,
) -> bool:
    """Row ``i``'s T into ``out`` and allocated (whether a wheel saturated)."""
    for a in range(3):
        out[i, lay.T + a] = T[a]
    wheel = inp[i, lay.W : lay.W + 4]
    return allocate(i, T, inp[i, lay.Q + 2], wheel, model, given, out, saturated)
