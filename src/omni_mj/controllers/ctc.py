"""CTC: computed-torque PD on the nominal model (a model-based reference, not in the paper)."""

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
)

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


class CTC(Controller):
    """Computed-torque PD on the nominal model::

        e = q_d − q
        T = D̂(q) (q̈_d + K_d ė + K_p e) + Ĉ(q, q̇) q̇        (= nominal.inverse(q, q̇, ·))

    With a perfect model the error obeys ë + K_d ė + K_p e = 0. Stateless.

    Diagnostics: the common ones; ``s`` = ė + (K_p/K_d) e, i.e. the PD feedback divided by K_d
    (``T = D̂(q̈_d + K_d s) + Ĉq̇``), which for the critically damped default is ė + (ω_n/2) e.

    Args:
        nominal: Nominal model.
        dt: Control period [s] (unused by the law; kept for a uniform interface).
        gains: :class:`CTCGains`.
    """

    name = "ctc"
    gains_type = CTCGains

    def __init__(self, nominal: Any, dt: float, gains: CTCGains | None = None) -> None:
        super().__init__(nominal, dt)
        self.gains = CTCGains() if gains is None else gains
        self._Kp = np.array(self.gains.Kp)
        self._Kd = np.array(self.gains.Kd)
        self._lam = self._Kp / self._Kd

    def reset(self) -> None:
        """Nothing to reset (stateless)."""

    def compute(self, t: float, meas: Measurement, ref: Reference) -> ControlOutput:
        """One control step of the computed-torque law."""
        e = ref.q - meas.q
        edot = ref.qdot - meas.qdot
        s = edot + self._lam * e
        a = ref.qddot + self._Kd * s
        T = np.asarray(self.nominal.inverse(meas.q, meas.qdot, a), dtype=float)
        return self._output(meas, e, edot, s, T)
