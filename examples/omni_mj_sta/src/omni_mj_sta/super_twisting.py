"""Super-twisting sliding-mode control (Levant's second-order sliding mode) for the omni robot.

A continuous control with sliding-mode robustness: the discontinuity sgn(s) acts on the
*derivative* of the control (through the integral state v), so T itself is continuous, unlike
SPAC's and TSMC's k·sgn(s) terms. The sliding variable, the error and the nominal-model term are
those of the repository's SPAC feed-forward variant (``omni_mj.controllers.spac``), so that the
comparison with SPAC is about the switching law alone.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from omni_mj import checks
from omni_mj.controllers import Controller, ControlOutput, Measurement, Reference

DEFAULT_L: tuple[float, float, float] = (2.5, 2.5, 2.5)
"""Assumed bound L on |ρ̇| per axis [m/s³, m/s³, rad/s³]; why 2.5: see :class:`STAGains`."""


@dataclass(frozen=True)
class STAGains:
    """Gains of :class:`SuperTwisting`, each a scalar or 3 per-axis entries, all finite and > 0.

    The defaults follow Levant's choice k1 = 1.5 √L, k2 = 1.1 L (Levant 1998, the super-twisting
    differentiator; also Levant 2003 and Shtessel et al. 2014, ch. 4) for a perturbation of the
    closed loop ṡ = −k1 |s|^½ sgn(s) − v + ρ whose derivative is bounded, |ρ̇_i| ≤ L_i.

    Why L = 2.5 on every axis: with the plant's D and C off by 50 % (the paper's scenario B,
    F → 1.5 F), the perturbation along the paper's circle (radius 1 m, 0.5 rad/s, heading 0;
    derived model with the plant's parameters, as in ``experiments/paper_a_exact.toml``) changes at
    most at (1.41, 2.24, 2.05) per unit of control gain (:func:`omni_mj_sta.design.
    perturbation_rate`; dominated by the axle friction in Ĉ, D̂⁻¹Ĉ ≈ 11–18 1/s). 2.5 covers
    that with ≈ 10 % to spare on y, so the default is robust to the paper's worst model error,
    not only to the exact model of scenario A (where the residual perturbation is the rollers'
    and contacts' ripple, too fast for any usable L and filtered by the plant). A larger L
    tracks more tightly but makes T vary faster (both k1 and k2 grow with L).

    Attributes:
        Lambda: Diagonal of Λ [1/s]. Default 45, SPAC's paper value, so that both controllers
            slide on the same surface s = ė + Λe.
        L: Assumed bound on |ρ̇| per axis [m/s³, m/s³, rad/s³]; default :data:`DEFAULT_L`. Used
            only to derive the k1, k2 left as ``None``.
        k1: Gain of the |s|^½ sgn(s) term [m^½/s^{3/2}, …, rad^½/s^{3/2}]; ``None`` ⇒ 1.5 √L.
        k2: Gain of v̇ = k2 sgn(s) [m/s³, m/s³, rad/s³]; ``None`` ⇒ 1.1 L.
    """

    Lambda: float | Sequence[float] = (45.0, 45.0, 45.0)
    L: float | Sequence[float] = DEFAULT_L
    k1: float | Sequence[float] | None = None
    k2: float | Sequence[float] | None = None

    def __post_init__(self) -> None:
        # frozen: set the validated values through object.__setattr__; each check's message
        # names the field, e.g. "STAGains.k1 must be a scalar or 3 finite numbers > 0, got -1"
        set_ = object.__setattr__
        set_(self, "Lambda", checks.positive_diag("STAGains.Lambda", self.Lambda))
        bound = checks.positive_diag("STAGains.L", self.L)
        set_(self, "L", bound)
        k1 = tuple(1.5 * math.sqrt(x) for x in bound) if self.k1 is None else self.k1
        k2 = tuple(1.1 * x for x in bound) if self.k2 is None else self.k2
        set_(self, "k1", checks.positive_diag("STAGains.k1", k1))
        set_(self, "k2", checks.positive_diag("STAGains.k2", k2))


class SuperTwisting(Controller):
    """Super-twisting sliding-mode tracking controller on the nominal model.

    Law, per axis i (k = step index, v = the super-twisting integral state)::

        e = q_d − q,   s = ė + Λ e                                  (paper eq. 9, 10)
        F̂ = D̂(q) (q̈_d + Λ ė) + Ĉ(q, q̇) (q̇_d + Λ e)                 (SPAC's feed-forward)
        T_k = F̂ + D̂(q) [k1 |s_k|^½ sgn(s_k) + v_k]
        v_{k+1} = v_k + dt · k2 sgn(s_k),   v_0 = 0                 (forward Euler of v̇)

    Closed loop: with the plant D q̈ + C q̇ = T + T_d and q̇_d + Λe = q̇ + s,
    D ṡ = D(q̈_d + Λė) + C q̇ − T − T_d. With D̂ = D, Ĉ = C this is, per axis,

        ṡ = −k1 |s|^½ sgn(s) + z,   ż = −k2 sgn(s) + ρ̇,   z = ρ − v,
        ρ = −D⁻¹ (C s + T_d)

    i.e. Levant's super-twisting algorithm (Levant 1993) with perturbation ρ, which reaches
    s = ṡ = 0 in finite time if |ρ̇| ≤ L and k1, k2 are large enough (Levant 1998 gives
    k1 = 1.5 √L, k2 = 1.1 L; Moreno & Osorio 2012 give a strict Lyapunov function and a more
    conservative sufficient condition). v then estimates the perturbation ρ. With a sampled
    loop the ideal accuracy is |s| = O(L dt²), |ṡ| = O(L dt) (Levant 1993, 2003); on s = 0 the
    error obeys ė = −Λe. The control is continuous in s: its per-step jump is about
    D̂ (k1 |Δ|s|^½| + k2 dt), never the 2 k_sw of a sgn(s) term. A model error (D̂ ≠ D) enters
    ρ, and the D̂ factor on the switching term is also what scales v's units to [m/s², rad/s²].

    Reaching: from the paper's initial posture s(0) ≈ 22 m/s; the square-root term alone would
    need about 2 √|s(0)| / k1 ≈ 4 s, but ρ's −D⁻¹C s is a linear damping of s (the derived
    model's axle friction makes D̂⁻¹Ĉ ≈ 11–18 1/s on x and y), so the Ĉ (q̇_d + Λe) form of F̂
    matters: with Ĉ q̇ instead, s would reach 0 only through the square-root term.

    sgn(0) = 0. The θ error is the plain difference (θ is unwrapped). No anti-windup: while the
    motors saturate v keeps integrating at the rate k2 (bounded, unlike TSMC's ∫e dt).

    Sources: A. Levant, "Sliding order and sliding accuracy in sliding mode control", Int. J.
    Control 58(6), 1993; A. Levant, "Robust exact differentiation via sliding mode technique",
    Automatica 34(3), 1998; A. Levant, "Higher-order sliding modes, differentiation and
    output-feedback control", Int. J. Control 76(9–10), 2003; J. A. Moreno, M. Osorio, "Strict
    Lyapunov functions for the super-twisting algorithm", IEEE TAC 57(4), 2012; Y. Shtessel et
    al., "Sliding Mode Control and Observation", Birkhäuser 2014, ch. 4. The reference velocity
    q̇_d + Λe in F̂ is Slotine & Li's (IJRR 6(3), 1987).

    Diagnostics: the common ones (``omni_mj.controllers.COMMON_DIAGNOSTICS``), plus ``v`` (3,),
    the integral state v_k used in this step's T [m/s², m/s², rad/s²].

    Args:
        nominal: Nominal model (``D``, ``C``, ``B``, ``params``), used for F̂, the D̂ scaling
            and the allocation.
        dt: Control period [s].
        gains: :class:`STAGains`; default Λ = 45 and k1, k2 from :data:`DEFAULT_L`.
    """

    name: ClassVar[str] = "sta"
    gains_type: ClassVar[type] = STAGains
    """The gains dataclass (for a registry that builds gains from an experiment file)."""

    def __init__(self, nominal: Any, dt: float, gains: STAGains | None = None) -> None:
        super().__init__(nominal, dt)
        self.gains = STAGains() if gains is None else gains
        self._Lam = np.array(self.gains.Lambda)
        self._k1 = np.array(self.gains.k1)
        self._k2_dt = np.array(self.gains.k2) * self.dt
        self.reset()

    @property
    def v(self) -> np.ndarray:
        """The integral state v the next ``compute`` will use, shape (3,) (a copy)."""
        return self._v.copy()

    def reset(self) -> None:
        """Restore v = 0."""
        self._v = np.zeros(3)

    def compute(self, t: float, meas: Measurement, ref: Reference) -> ControlOutput:
        """One control step: T_k with v_k, then the Euler step of v̇ = k2 sgn(s)."""
        e = ref.q - meas.q
        edot = ref.qdot - meas.qdot
        s = edot + self._Lam * e
        sgn = np.sign(s)
        D = self.nominal.D(meas.q)
        F_hat = D @ (ref.qddot + self._Lam * edot) + self.nominal.C(meas.q, meas.qdot) @ (
            ref.qdot + self._Lam * e
        )
        v = self._v
        T = F_hat + D @ (self._k1 * np.sqrt(np.abs(s)) * sgn + v)
        self._v = v + self._k2_dt * sgn
        # the base class turns T into clipped voltages (allocation, motor inversion, clipping)
        # and fills the common diagnostics; {"v": v} adds this controller's own
        return self.output(meas, e, edot, s, T, {"v": v})
