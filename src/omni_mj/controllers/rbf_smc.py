"""Full-weight RBF-NN sliding-mode control (paper §III.A): every weight w_i is adapted.

The paper calls this the "not real-time" alternative that SPAC replaces; its per-step cost
against SPAC is measured by ``benchmarks/bench_controllers.py``.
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
from omni_mj.robot.dynamics import NominalModel

_OWNER = "RBFSMCGains"


@dataclass(frozen=True)
class RBFSMCGains:
    """Gains of :class:`RBFSMC`.

    Attributes:
        K: Diagonal of K (> 0); default 100 as SPAC.
        Lambda: Diagonal of Λ [1/s] (> 0); default 45 as SPAC.
        Gamma: Weight adaptation gain Γ > 0 (scalar, Γ = Γ·I). Default 300 = SPAC's γ: the
            Lyapunov functions V = ½sᵀDs + (1/2Γ) Σ‖w̃_i‖² and ½sᵀDs + (1/2γ) φ̃² then weigh the
            parameter error alike, which is the comparable-rate choice.
        eps_N: ε_N ≥ 0 (default 0.5 as SPAC).
        b_d: b_d ≥ 0 (default 0.2 as SPAC).
        boundary_layer: Φ ≥ 0; 0 ⇒ sgn(s) (default), > 0 ⇒ sat(s/Φ).
    """

    K: float | Sequence[float] = (100.0, 100.0, 100.0)
    Lambda: float | Sequence[float] = (45.0, 45.0, 45.0)
    Gamma: float = 300.0
    eps_N: float = 0.5  # noqa: N815  (the paper's ε_N)
    b_d: float = 0.2
    boundary_layer: float = 0.0

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "K", checks.positive_diag(f"{_OWNER}.K", self.K))
        set_(self, "Lambda", checks.positive_diag(f"{_OWNER}.Lambda", self.Lambda))
        set_(self, "Gamma", checks.positive(f"{_OWNER}.Gamma", self.Gamma))
        set_(self, "eps_N", checks.nonnegative(f"{_OWNER}.eps_N", self.eps_N))
        set_(self, "b_d", checks.nonnegative(f"{_OWNER}.b_d", self.b_d))
        set_(
            self,
            "boundary_layer",
            checks.nonnegative(f"{_OWNER}.boundary_layer", self.boundary_layer),
        )


class RBFSMCLaw(CompiledLaw[RBFSMCGains]):
    """The full-weight RBF-SMC law of :class:`RBFSMC` over N rows, each with its own gains and
    weights.

    Args:
        nominals: One nominal model per row (used only by the allocation).
        dt: Control period [s].
        gains: One :class:`RBFSMCGains` per row.
        rbf: RBF layer shared by the rows; default the paper's.

    Attributes:
        w_hat: ŵ per row, (N, 3, m): the weights the next step uses.
    """

    name = "rbf_smc"
    code = laws.LAW_RBF_SMC
    gains_type = RBFSMCGains
    n_diagnostics = laws.N_RBF_SMC_OUT - lay.N_OUT

    def __init__(
        self,
        nominals: Sequence[NominalModel],
        dt: float,
        gains: Sequence[RBFSMCGains],
        rbf: RBFLayer | None = None,
    ) -> None:
        super().__init__(nominals, dt, gains)
        gs, n = self.gains, self.n
        self.rbf = RBFLayer() if rbf is None else rbf
        k = self._k = np.zeros((n, laws.N_RBF_SMC))
        k[:, laws.RS_K : laws.RS_K + 3] = gain_rows(gs, "K")
        k[:, laws.RS_LAM : laws.RS_LAM + 3] = gain_rows(gs, "Lambda")
        k[:, laws.RS_KSW : laws.RS_KSW + 3] = [[g.eps_N + g.b_d] * 3 for g in gs]
        k[:, laws.RS_GDT] = [g.Gamma * self.dt for g in gs]
        k[:, laws.RS_LAYER] = [g.boundary_layer for g in gs]
        self._centres = np.ascontiguousarray(self.rbf.centres)
        self._neg_inv_2b2 = self.rbf.neg_inv_2b2
        self.w_hat = np.zeros((n, 3, self.rbf.n_centres))
        self.diagnostics.update(
            w_norm=lay.cols(self.out, laws.RS_WNORM, 3), h_norm2=lay.cols(self.out, laws.RS_HN2, 3)
        )

    def reset(self) -> None:
        """Restore ŵ = 0 in every row."""
        self.w_hat[:] = 0.0

    def adaptive_state(self) -> np.ndarray:
        """ŵ, (N, 3, m)."""
        return self.w_hat


class RBFSMC(BatchedController):
    """RBF-NN sliding-mode controller with all weights adapted (§III.A, eq. 9–16).

    Per axis i = 1..3, with the same e, s (eq. 9, 10) and RBF layer h_i (eq. 13, 15) as SPAC::

        T_i = ŵ_iᵀ h_i + K_i s_i + (ε_N + b_d) sgn(s_i)      (F_i ≈ ŵ_iᵀ h_i, eq. 14, 16)
        dŵ_i/dt = Γ s_i h_i                                   (7 weights per axis)

    Discretization: forward Euler, updated after T is computed (T at step k uses ŵ_k);
    ŵ(0) = 0. sgn(0) = 0.

    Diagnostics: the common ones plus ``w_norm`` (3,) = ‖ŵ_i‖ (of ŵ_k) and ``h_norm2`` (3,).

    The law is :class:`RBFSMCLaw` (over a batch of rows); this class runs it with one row.

    Args:
        nominal: Nominal model (used only by the allocation).
        dt: Control period [s].
        gains: :class:`RBFSMCGains`.
        rbf: RBF layer; default the paper's.
    """

    name = "rbf_smc"
    gains_type = RBFSMCGains
    law_type = RBFSMCLaw
    law: RBFSMCLaw

    def __init__(
        self,
        nominal: NominalModel,
        dt: float,
        gains: RBFSMCGains | None = None,
        rbf: RBFLayer | None = None,
    ) -> None:
        super().__init__(nominal, dt, gains, rbf=rbf)
        self.rbf = self.law.rbf

    @property
    def w_hat(self) -> np.ndarray:
        """Current weight estimates ŵ, shape (3, m) (row i = ŵ_i; a copy)."""
        return self.law.w_hat[0].copy()
