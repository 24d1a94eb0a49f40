"""CTC: computed-torque PD on the nominal model (a model-based reference, not in the paper)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from omni_mj import checks
from omni_mj.controllers.batch import BatchedController, CompiledLaw, gain_rows
from omni_mj.controllers.kernels import laws
from omni_mj.robot.dynamics import NominalModel

_OWNER = "CTCGains"

DEFAULT_OMEGA_N: float = 10.0
"""Default closed-loop natural frequency ω_n [rad/s] of :class:`CTCGains`."""


@dataclass(frozen=True)
class CTCGains:
    """Gains of :class:`CTC`.

    Defaults: critically damped (ζ = 1), ω_n = 10 rad/s ⇒ K_p = ω_n² = 100 [1/s²],
    K_d = 2ω_n = 20 [1/s]. Why 10 rad/s: 2 % settling ≈ 5.8/ω_n ≈ 0.6 s, 20× the default circle's
    0.5 rad/s so the reference is tracked with small phase lag; ω_n·dt = 0.01 at 1 kHz, far from
    sampling effects; and the acceleration it demands per metre of error, ω_n² = 100 m/s², is
    already far above the traction limit (≈ 10 m/s², DESIGN §7), so a faster loop would only
    saturate more.

    Attributes:
        Kp: Diagonal of K_p [1/s²] (scalar or 3 entries, > 0).
        Kd: Diagonal of K_d [1/s] (scalar or 3 entries, > 0).
    """

    Kp: float | Sequence[float] = (DEFAULT_OMEGA_N**2,) * 3
    Kd: float | Sequence[float] = (2.0 * DEFAULT_OMEGA_N,) * 3

    def __post_init__(self) -> None:
        object.__setattr__(self, "Kp", checks.positive_diag(f"{_OWNER}.Kp", self.Kp))
        object.__setattr__(self, "Kd", checks.positive_diag(f"{_OWNER}.Kd", self.Kd))


class CTCLaw(CompiledLaw[CTCGains]):
    """The computed-torque law of :class:`CTC` over N rows, each with its own gains.

    Args:
        nominals: One nominal model per row.
        dt: Control period [s] (unused by the law).
        gains: One :class:`CTCGains` per row.
    """

    name = "ctc"
    code = laws.LAW_CTC
    gains_type = CTCGains

    def __init__(
        self, nominals: Sequence[NominalModel], dt: float, gains: Sequence[CTCGains]
    ) -> None:
        super().__init__(nominals, dt, gains)
        k = self._k = np.zeros((self.n, laws.N_CTC))
        k[:, laws.CTC_KP : laws.CTC_KP + 3] = gain_rows(self.gains, "Kp")
        k[:, laws.CTC_KD : laws.CTC_KD + 3] = gain_rows(self.gains, "Kd")

    def reset(self) -> None:
        """Nothing to reset (stateless)."""


class CTC(BatchedController):
    """Computed-torque PD on the nominal model::

        e = q_d − q
        T = D̂(q) (q̈_d + K_d ė + K_p e) + Ĉ(q, q̇) q̇        (= nominal.inverse(q, q̇, ·))

    With a perfect model the error obeys ë + K_d ė + K_p e = 0. Stateless.

    Diagnostics: the common ones; ``s`` = ė + (K_p/K_d) e, i.e. the PD feedback divided by K_d
    (``T = D̂(q̈_d + K_d s) + Ĉq̇``), which for the critically damped default is ė + (ω_n/2) e.

    The law is :class:`CTCLaw` (over a batch of rows); this class runs it with one row.

    Args:
        nominal: Nominal model.
        dt: Control period [s] (unused by the law; kept for a uniform interface).
        gains: :class:`CTCGains`.
    """

    name = "ctc"
    gains_type = CTCGains
    law_type = CTCLaw
    law: CTCLaw

    def __init__(self, nominal: NominalModel, dt: float, gains: CTCGains | None = None) -> None:
        super().__init__(nominal, dt, gains)
