"""TSMC: the paper's baseline, integral sliding-mode control on the nominal model (paper ref. [10]).

The paper does not print this law (DESIGN §4); the standard integral-sliding-mode form on the
nominal inverse dynamics is used, with the same K and Λ as SPAC so the comparison is fair.

Two named options, both off by default, separate the sliding-mode law from its integrator:
``reaching_free`` (Utkin & Shi's initialisation of the integral, σ(0) = 0) and ``anti_windup``
(conditional integration while the motors saturate). With both off the law is exactly the
standard one above.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from omni_mj import checks
from omni_mj.controllers.batch import BatchedController, CompiledLaw, gain_rows
from omni_mj.controllers.kernels import laws
from omni_mj.controllers.kernels import layout as lay
from omni_mj.robot.dynamics import NominalModel

_OWNER = "TSMCGains"


@dataclass(frozen=True)
class TSMCGains:
    """Gains of :class:`TSMC`.

    Attributes:
        K: Diagonal of K (scalar or 3 entries, > 0); default 100 as SPAC.
        Lambda: Diagonal of Λ [1/s] (> 0); default 45 as SPAC.
        Lambda_I: Diagonal of the integral gain Λ_I [1/s²] (> 0). ``None`` (default) ⇒ Λ²/4,
            which makes the sliding-surface dynamics ë + Λė + Λ_I e = 0 critically damped
            (double pole at −Λ/2 = −22.5 1/s for Λ = 45): no overshoot, fastest non-oscillatory
            decay for the given Λ.
        k_sw: Switching gain k ≥ 0 [N, N, N m]; default 0.7 = ε_N + b_d of SPAC, so both
            controllers carry the same discontinuous amplitude (the chattering comparison of
            §IV is then about the laws, not about a larger switching gain).
        boundary_layer: Φ ≥ 0; 0 ⇒ sgn(σ) (default), > 0 ⇒ sat(σ/Φ).
        reaching_free: bool, default ``False`` (the standard law: I_0 = 0, with a reaching
            phase). ``True`` ⇒ integral sliding mode of Utkin & Shi: at the first step after
            construction or :meth:`TSMC.reset` the integral is initialised, per axis, to
            I_0 = −(ė(0) + Λ e(0)) / Λ_I, so σ(0) = 0 and there is no reaching phase.
        anti_windup: bool, default ``False`` (the standard law: integrate every step).
            ``True`` ⇒ conditional integration (clamping): the step's error is not added to
            the integral when the voltage request of that same step saturated any wheel
            (``|v_request| > Vs`` for at least one of the four motors).

    Both options off (the defaults) give exactly the standard law documented in :class:`TSMC`.
    """

    K: float | Sequence[float] = (100.0, 100.0, 100.0)
    Lambda: float | Sequence[float] = (45.0, 45.0, 45.0)
    Lambda_I: float | Sequence[float] | None = None
    k_sw: float = 0.7
    boundary_layer: float = 0.0
    reaching_free: bool = False
    anti_windup: bool = False

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "K", checks.positive_diag(f"{_OWNER}.K", self.K))
        lam = checks.positive_diag(f"{_OWNER}.Lambda", self.Lambda)
        set_(self, "Lambda", lam)
        lam_i = tuple(v * v / 4.0 for v in lam) if self.Lambda_I is None else self.Lambda_I
        set_(self, "Lambda_I", checks.positive_diag(f"{_OWNER}.Lambda_I", lam_i))
        set_(self, "k_sw", checks.nonnegative(f"{_OWNER}.k_sw", self.k_sw))
        set_(
            self,
            "boundary_layer",
            checks.nonnegative(f"{_OWNER}.boundary_layer", self.boundary_layer),
        )
        set_(
            self,
            "reaching_free",
            checks.boolean(f"{_OWNER}.reaching_free", self.reaching_free, what="a bool"),
        )
        set_(
            self,
            "anti_windup",
            checks.boolean(f"{_OWNER}.anti_windup", self.anti_windup, what="a bool"),
        )


class TSMCLaw(CompiledLaw[TSMCGains]):
    """The integral sliding-mode law of :class:`TSMC` over N rows, each with its own gains and
    integral.

    Args:
        nominals: One nominal model per row.
        dt: Control period [s].
        gains: One :class:`TSMCGains` per row.

    Attributes:
        e_int: The integral I per row, (N, 3): the value the next step uses.
    """

    name = "tsmc"
    code = laws.LAW_TSMC
    gains_type = TSMCGains
    n_diagnostics = laws.N_TSMC_OUT - lay.N_OUT

    def __init__(
        self, nominals: Sequence[NominalModel], dt: float, gains: Sequence[TSMCGains]
    ) -> None:
        super().__init__(nominals, dt, gains)
        gs, n = self.gains, self.n
        k = self._k = np.zeros((n, laws.N_TSMC))
        k[:, laws.TS_K : laws.TS_K + 3] = gain_rows(gs, "K")
        k[:, laws.TS_LAM : laws.TS_LAM + 3] = gain_rows(gs, "Lambda")
        k[:, laws.TS_LAMI : laws.TS_LAMI + 3] = gain_rows(gs, "Lambda_I")
        k[:, laws.TS_KSW : laws.TS_KSW + 3] = [[g.k_sw] * 3 for g in gs]
        k[:, laws.TS_LAYER] = [g.boundary_layer for g in gs]
        k[:, laws.TS_RF] = [float(g.reaching_free) for g in gs]
        k[:, laws.TS_AW] = [float(g.anti_windup) for g in gs]
        k[:, laws.TS_DT] = self.dt
        self.e_int = np.zeros((n, 3))
        self._first = np.ones(n, dtype=bool)
        self.diagnostics["e_int"] = lay.cols(self.out, laws.TS_EINT, 3)
        self.reset()

    def reset(self) -> None:
        """Restore ∫e dt = 0 (and, with ``reaching_free``, re-arm the step-0 initialisation)."""
        self.e_int[:] = 0.0
        self._first[:] = True

    def adaptive_state(self) -> np.ndarray:
        """I as (N, 3, 1)."""
        return self.e_int.reshape(self.n, 3, 1)


class TSMC(BatchedController):
    """Integral sliding-mode controller on the nominal model (baseline, paper ref. [10]).

    Law (per axis i, k = step index, I = the integral state)::

        e = q_d − q,   σ_k = ė_k + Λ e_k + Λ_I I_k
        T_k = D̂(q) (q̈_d + Λ ė_k + Λ_I e_k) + Ĉ(q, q̇) q̇ + K σ_k + k_sw sgn(σ_k)

    With a perfect model (D̂ = D, Ĉ = C) the closed loop is D σ̇ = −K σ − k_sw sgn(σ) + T_d, and on
    σ = 0 the error obeys ë + Λė + Λ_I e = 0. The term D̂(·) + Ĉ q̇ is ``nominal.inverse``.

    Integral: forward Euler, updated after T_k is computed (and allocated), so T_k uses I_k::

        I_0     = 0                                   (default, reaching_free=False)
        I_0     = −(ė_0 + Λ e_0) / Λ_I                 (reaching_free=True ⇒ σ_0 = 0)
        I_{k+1} = I_k + e_k dt                        (default, anti_windup=False)
        I_{k+1} = I_k + e_k dt   if no wheel saturated at step k,
                  I_k            otherwise            (anti_windup=True)

    "Saturated at step k" is the allocation's ``saturated`` flag of step k (``|v_request| > Vs``
    for any of the four wheels, computed from T_k), so the clamping is causal. The clamping
    freezes all three axes together. The reaching-free initialisation is not an integration
    step: it is applied at step 0 whatever the saturation, and step 0's e_0 dt is then added
    (or not, under anti_windup) like any other step's. Default (both off): I_0 = 0, so σ(0) =
    ė(0) + Λ e(0) (a reaching phase), and no anti-windup (the standard law has none).
    sgn(0) = 0.

    Diagnostics: the common ones (``s`` is σ, the sliding variable used), plus ``e_int`` (3,)
    = I_k (the integral used at step k).

    The law is :class:`TSMCLaw` (over a batch of rows); this class runs it with one row.

    Args:
        nominal: Nominal model.
        dt: Control period [s].
        gains: :class:`TSMCGains`.
    """

    name = "tsmc"
    gains_type = TSMCGains
    law_type = TSMCLaw
    law: TSMCLaw

    def __init__(self, nominal: NominalModel, dt: float, gains: TSMCGains | None = None) -> None:
        super().__init__(nominal, dt, gains)

    @property
    def e_int(self) -> np.ndarray:
        """Current error integral ∫e dt [m s, m s, rad s], shape (3,) (a copy)."""
        return self.law.e_int[0].copy()
