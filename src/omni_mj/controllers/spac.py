"""SPAC: adaptive sliding-mode control with single-parameter approximation (paper §III.B).

As printed (DESIGN §4) the law uses no model: the nominal model enters only through the
allocation ``T → τ → V``. Variants (feed-forward, boundary layer, σ-leakage) are separate named
options, all off by default, so that ``SPAC(nominal, dt)`` is the paper's controller verbatim.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from omni_mj import checks
from omni_mj.controllers.batch import BatchedController, CompiledLaw, gain_rows
from omni_mj.controllers.kernels import laws
from omni_mj.controllers.kernels import layout as lay
from omni_mj.controllers.rbf import RBFLayer
from omni_mj.errors import ConfigError
from omni_mj.robot.dynamics import NominalModel

_OWNER = "SPACGains"


@dataclass(frozen=True)
class SPACGains:
    """Gains of :class:`SPAC`; defaults are the paper's (§IV).

    Attributes:
        K: Diagonal of K [N s/m, N s/m, N m s/rad] (scalar or 3 entries, > 0). Paper: 100.
        Lambda: Diagonal of Λ [1/s] (scalar or 3 entries, > 0). Paper: 45.
        gamma: Adaptation gain γ > 0 of eq. (21). Paper: 300.
        eps_N: NN approximation-error bound ε_N ≥ 0. Paper: 0.5.
        b_d: Disturbance bound b_d ≥ 0 (‖T_d‖ ≤ b_d). Paper: 0.2.
        phi0: Initial estimate φ̂(0) ≥ 0. The paper does not print it; 0 is used.
        feedforward: Variant: add the nominal-model term F̂ = D̂(q̈_d + Λė) + Ĉ(q̇_d + Λe).
        boundary_layer: Variant: Φ ≥ 0; 0 ⇒ sgn(s) (paper), > 0 ⇒ sat(s/Φ) [same units as s].
        leakage: Variant: σ ≥ 0 of the σ-modification
            dφ̂/dt = (γ/2) Σ s_i² ‖h_i‖² − σ γ φ̂ (0 ⇒ the paper's eq. 21).
    """

    K: float | Sequence[float] = (100.0, 100.0, 100.0)
    Lambda: float | Sequence[float] = (45.0, 45.0, 45.0)
    gamma: float = 300.0
    eps_N: float = 0.5  # noqa: N815  (the paper's ε_N)
    b_d: float = 0.2
    phi0: float = 0.0
    feedforward: bool = False
    boundary_layer: float = 0.0
    leakage: float = 0.0

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "K", checks.positive_diag(f"{_OWNER}.K", self.K))
        set_(self, "Lambda", checks.positive_diag(f"{_OWNER}.Lambda", self.Lambda))
        set_(self, "gamma", checks.positive(f"{_OWNER}.gamma", self.gamma))
        set_(self, "eps_N", checks.nonnegative(f"{_OWNER}.eps_N", self.eps_N))
        set_(self, "b_d", checks.nonnegative(f"{_OWNER}.b_d", self.b_d))
        set_(self, "phi0", checks.nonnegative(f"{_OWNER}.phi0", self.phi0))
        set_(
            self,
            "feedforward",
            checks.boolean(f"{_OWNER}.feedforward", self.feedforward, what="a bool"),
        )
        set_(
            self,
            "boundary_layer",
            checks.nonnegative(f"{_OWNER}.boundary_layer", self.boundary_layer),
        )
        set_(self, "leakage", checks.nonnegative(f"{_OWNER}.leakage", self.leakage))


class SPACLaw(CompiledLaw[SPACGains]):
    """The SPAC law of :class:`SPAC` over N rows, each with its own gains and φ̂.

    Args:
        nominals: One nominal model per row (the allocation; the feed-forward variant).
        dt: Control period [s].
        gains: One :class:`SPACGains` per row.
        rbf: RBF layer shared by the rows; default the paper's 7 centres, width 0.5.

    Attributes:
        phi_hat: φ̂ per row, (N,): the value the next step uses.
    """

    name = "spac"
    code = laws.LAW_SPAC
    gains_type = SPACGains
    scalar_diagnostics = ("phi_hat",)
    n_diagnostics = laws.N_SPAC_OUT - lay.N_OUT

    def __init__(
        self,
        nominals: Sequence[NominalModel],
        dt: float,
        gains: Sequence[SPACGains],
        rbf: RBFLayer | None = None,
    ) -> None:
        super().__init__(nominals, dt, gains)
        for g in self.gains:
            a = g.leakage * g.gamma * self.dt
            if a > 1.0:
                raise ConfigError(
                    f"SPACGains.leakage: sigma*gamma*dt must be <= 1 for the forward-Euler "
                    f"update, got {g.leakage}*{g.gamma}*{self.dt} = {a}"
                )
        gs = self.gains
        self.rbf = RBFLayer() if rbf is None else rbf
        k = self._k = np.zeros((self.n, laws.N_SPAC))
        k[:, laws.SPAC_K : laws.SPAC_K + 3] = gain_rows(gs, "K")
        k[:, laws.SPAC_LAM : laws.SPAC_LAM + 3] = gain_rows(gs, "Lambda")
        k[:, laws.SPAC_KSW : laws.SPAC_KSW + 3] = [[g.eps_N + g.b_d] * 3 for g in gs]
        k[:, laws.SPAC_HGDT] = [0.5 * g.gamma * self.dt for g in gs]
        k[:, laws.SPAC_DECAY] = [1.0 - g.leakage * g.gamma * self.dt for g in gs]
        k[:, laws.SPAC_LAYER] = [g.boundary_layer for g in gs]
        k[:, laws.SPAC_FF] = [float(g.feedforward) for g in gs]
        # the nominal model's D̂, Ĉ are read in the feed-forward rows only (SPAC as printed
        # uses no model: DESIGN §4)
        self._given_terms = np.intersect1d(self._given_terms, np.flatnonzero(k[:, laws.SPAC_FF]))
        self._needs_given = bool(len(self._given_terms) or len(self._given_pinv))
        self._phi0 = np.array([float(g.phi0) for g in gs])
        self.phi_hat = self._phi0.copy()
        self._centres = np.ascontiguousarray(self.rbf.centres)
        self._neg_inv_2b2 = self.rbf.neg_inv_2b2
        self.diagnostics.update(
            phi_hat=self.out[:, laws.SPAC_PHI], h_norm2=lay.cols(self.out, laws.SPAC_HN2, 3)
        )

    def reset(self) -> None:
        """Restore φ̂ = φ̂(0) = ``gains.phi0`` in every row."""
        np.copyto(self.phi_hat, self._phi0)

    def adaptive_state(self) -> np.ndarray:
        """φ̂ as (N, 1, 1)."""
        return self.phi_hat.reshape(self.n, 1, 1)


class SPAC(BatchedController):
    """Single-parameter adaptive sliding-mode controller, eq. (9), (10), (13), (15), (20), (21).

    Control law, per axis i = 1..3 (eq. 20)::

        e = q_d − q                    (9)        s = ė + Λ e                (10)
        h_i = RBF(x_i),  x_i = [e_i, ė_i, q_d,i, q̇_d,i, q̈_d,i]        (13), (15), corrected
        T_i = ½ φ̂ s_i ‖h_i‖² + K_i s_i + (ε_N + b_d) sgn(s_i)          (20)

    Adaptive law (eq. 21; with the optional σ-leakage variant)::

        dφ̂/dt = (γ/2) Σ_i s_i² ‖h_i‖²  −  σ γ φ̂

    Discretization: forward Euler over the control period, updated *after* T is computed, so
    the T of step k uses φ̂_k and ``φ̂_{k+1} = φ̂_k + dt·[(γ/2) Σ s_i,k² ‖h_i,k‖² − σγ φ̂_k]``.
    Without leakage φ̂ is non-decreasing. With leakage, ``φ̂_{k+1} = (1−a) φ̂_k + a S_k/(2σ)``
    (a = σγ dt, S = Σ s_i² ‖h_i‖²), a convex combination when a ≤ 1 (enforced), hence
    ``0 ≤ φ̂ ≤ max(φ̂_0, sup_k S_k / (2σ))``. φ̂(0) = ``gains.phi0`` (default 0).

    Variants (off by default): ``feedforward`` adds F̂ = D̂(q)(q̈_d + Λė) + Ĉ(q, q̇)(q̇_d + Λe)
    (the F of eq. 12 evaluated on the nominal model, at the measured q, q̇); ``boundary_layer``
    Φ > 0 replaces sgn(s_i) by sat(s_i/Φ). sgn(0) = 0.

    The θ error is the plain difference θ_d − θ (θ is unwrapped, no angle wrapping).

    Diagnostics: the common ones, plus ``phi_hat`` (float, the φ̂_k used in this step's T) and
    ``h_norm2`` (3,) = ‖h_i‖².

    The law is :class:`SPACLaw` (over a batch of rows); this class runs it with one row.

    Args:
        nominal: Nominal model (for the allocation and the feed-forward variant).
        dt: Control period [s].
        gains: :class:`SPACGains`; default the paper's.
        rbf: RBF layer; default the paper's 7 centres, width 0.5.
    """

    name = "spac"
    code = laws.LAW_SPAC
    gains_type = SPACGains
    law_type = SPACLaw
    law: SPACLaw

    def __init__(
        self,
        nominal: NominalModel,
        dt: float,
        gains: SPACGains | None = None,
        rbf: RBFLayer | None = None,
    ) -> None:
        super().__init__(nominal, dt, gains, rbf=rbf)
        self.rbf = self.law.rbf

    @property
    def phi_hat(self) -> float:
        """Current adaptive estimate φ̂ (the value the next ``compute`` will use)."""
        return float(self.law.phi_hat[0])
