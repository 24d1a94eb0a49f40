"""Full-weight RBF-NN sliding-mode control (paper §III.A): every weight w_i is adapted.

The paper calls this the "not real-time" alternative that SPAC replaces; its per-step cost
against SPAC is measured by ``benchmarks/bench_controllers.py``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from omni_mj import checks
from omni_mj.controllers.base import (
    Controller,
    ControlOutput,
    Measurement,
    Reference,
    switching,
)
from omni_mj.controllers.rbf import RBFLayer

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


class RBFSMC(Controller):
    """RBF-NN sliding-mode controller with all weights adapted (§III.A, eq. 9–16).

    Per axis i = 1..3, with the same e, s (eq. 9, 10) and RBF layer h_i (eq. 13, 15) as SPAC::

        T_i = ŵ_iᵀ h_i + K_i s_i + (ε_N + b_d) sgn(s_i)      (F_i ≈ ŵ_iᵀ h_i, eq. 14, 16)
        dŵ_i/dt = Γ s_i h_i                                   (7 weights per axis)

    Discretization: forward Euler, updated after T is computed (T at step k uses ŵ_k);
    ŵ(0) = 0. sgn(0) = 0.

    Diagnostics: the common ones plus ``w_norm`` (3,) = ‖ŵ_i‖ (of ŵ_k) and ``h_norm2`` (3,).

    Args:
        nominal: Nominal model (used only by the allocation).
        dt: Control period [s].
        gains: :class:`RBFSMCGains`.
        rbf: RBF layer; default the paper's.
    """

    name = "rbf_smc"
    gains_type = RBFSMCGains

    def __init__(
        self,
        nominal: Any,
        dt: float,
        gains: RBFSMCGains | None = None,
        rbf: RBFLayer | None = None,
    ) -> None:
        super().__init__(nominal, dt)
        self.gains = RBFSMCGains() if gains is None else gains
        g = self.gains
        self.rbf = RBFLayer() if rbf is None else rbf
        self._K = np.array(g.K)
        self._Lam = np.array(g.Lambda)
        self._k_sw = g.eps_N + g.b_d
        self._gamma_dt = g.Gamma * self.dt
        self.reset()

    @property
    def w_hat(self) -> np.ndarray:
        """Current weight estimates ŵ, shape (3, m) (row i = ŵ_i; a copy)."""
        return self._w_hat.copy()

    def reset(self) -> None:
        """Restore ŵ = 0."""
        self._w_hat = np.zeros((3, self.rbf.n_centres))

    def compute(self, t: float, meas: Measurement, ref: Reference) -> ControlOutput:
        """One control step: the law with ŵ_k, then the Euler step of the weight law."""
        e = ref.q - meas.q
        edot = ref.qdot - meas.qdot
        s = edot + self._Lam * e
        h = self.rbf.features(e, edot, ref.q, ref.qdot, ref.qddot)
        w = self._w_hat
        T = (w * h).sum(axis=1) + self._K * s + self._k_sw * switching(s, self.gains.boundary_layer)
        self._w_hat = w + self._gamma_dt * (s[:, None] * h)
        extra = {
            "w_norm": np.sqrt((w * w).sum(axis=1)),
            "h_norm2": (h * h).sum(axis=1),
        }
        return self._output(meas, e, edot, s, T, extra)
