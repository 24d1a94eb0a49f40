"""PID + FF: PID on the tracking error plus the nominal model's inverse dynamics along the
reference as feed-forward (a model-based baseline, not in the paper).

No linearisation: the model enters only through the feed-forward, evaluated on the reference
(``q_d, q̇_d, q̈_d``), never on the measured state, and the feedback is a fixed-gain PID in force
units. This is the classic "PD plus feedforward" of robot control (Paden & Panja, "Globally
asymptotically stable 'PD+' controller for robot manipulators", Int. J. Control 47(6), 1988;
Spong, Hutchinson & Vidyasagar, *Robot Modeling and Control*, §9.2), with an integral term::

    e = q_d − q,   I_k = Σ_{j<k} e_j dt
    T = D̂(q_d) q̈_d + Ĉ(q_d, q̇_d) q̇_d + K_p e + K_d ė + K_i I

With constant D, C and a perfect model the error obeys
``D ë + (C + K_d) ė + K_p e + K_i ∫e = 0``. Unlike CTC (:mod:`omni_mj.controllers.ctc`), the
feedback is not shaped by D̂(q), so the gains are per axis in N/m, N·s/m, N/(m·s) (N·m/rad,
… for θ).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from omni_mj import checks
from omni_mj.controllers.batch import BatchedController, BatchLaw, gain_rows
from omni_mj.robot.dynamics import NominalModel

_OWNER = "PIDFFGains"

DEFAULT_OMEGA: float = 10.0
"""ω [rad/s] of the default gains of :class:`PIDFFGains` (a triple pole at −ω)."""
DEFAULT_INERTIA: tuple[float, float, float] = (25.0, 25.0, 0.72)
"""The inertia the default gains are placed on [kg, kg, kg m²]: the diagonal of D̂(0) of the
nominal MJCF robot (24.7, 25.9, 0.722), rounded."""


def _default(power: int, factor: float) -> tuple[float, float, float]:
    """``factor``·ω^``power``·m per axis, m = :data:`DEFAULT_INERTIA`."""
    k, (mx, my, mt) = factor * DEFAULT_OMEGA**power, DEFAULT_INERTIA
    return (k * mx, k * my, k * mt)


@dataclass(frozen=True)
class PIDFFGains:
    """Gains of :class:`PIDFF`.

    Defaults: the characteristic polynomial of ``m s³ + K_d s² + K_p s + K_i`` (the error
    dynamics per axis without friction, m = :data:`DEFAULT_INERTIA`) is ``m (s + ω)³`` with
    ω = 10 rad/s (CTC's ω_n): ``K_p = 3ω² m``, ``K_d = 3ω m``, ``K_i = ω³ m``, i.e.
    K_p = (7500, 7500, 216), K_d = (750, 750, 21.6), K_i = (25000, 25000, 720). The axle
    friction (Ĉ ≈ 279 / 465 N s/m on x / y at θ = 0; the allocation compensates the back-EMF)
    only adds damping.

    Attributes:
        Kp: Diagonal of K_p [N/m, N/m, N m/rad] (scalar or 3 entries, > 0).
        Kd: Diagonal of K_d [N s/m, N s/m, N m s/rad] (scalar or 3 entries, ≥ 0).
        Ki: Diagonal of K_i [N/(m s), N/(m s), N m/(rad s)] (scalar or 3 entries, ≥ 0;
            0 gives PD + FF).
        anti_windup: bool, default ``True``: conditional integration, the step's error is not
            added to the integral when the voltage request of that step saturated any wheel
            (as :class:`~omni_mj.controllers.tsmc.TSMCGains`' option). ``False``: integrate
            every step.
    """

    Kp: float | Sequence[float] = _default(2, 3.0)
    Kd: float | Sequence[float] = _default(1, 3.0)
    Ki: float | Sequence[float] = _default(3, 1.0)
    anti_windup: bool = True

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "Kp", checks.positive_diag(f"{_OWNER}.Kp", self.Kp))
        set_(self, "Kd", checks.nonnegative_diag(f"{_OWNER}.Kd", self.Kd))
        set_(self, "Ki", checks.nonnegative_diag(f"{_OWNER}.Ki", self.Ki))
        set_(
            self,
            "anti_windup",
            checks.boolean(f"{_OWNER}.anti_windup", self.anti_windup, what="a bool"),
        )


class PIDFFLaw(BatchLaw[PIDFFGains]):
    """The PID + FF law of :class:`PIDFF` over N rows, each with its own gains and integral.

    Args:
        nominals: One nominal model per row.
        dt: Control period [s] (the integral's step).
        gains: One :class:`PIDFFGains` per row.

    Attributes:
        e_int: The integral I per row, (N, 3): the value the next step uses.
    """

    name = "pid_ff"
    gains_type = PIDFFGains

    def __init__(
        self, nominals: Sequence[NominalModel], dt: float, gains: Sequence[PIDFFGains]
    ) -> None:
        super().__init__(nominals, dt, gains)
        gs, n = self.gains, self.n
        self._Kp, self._Kd, self._Ki = (gain_rows(gs, f) for f in ("Kp", "Kd", "Ki"))
        self._anti_windup = np.array([g.anti_windup for g in gs])
        self.e_int = np.zeros((n, 3))
        self._e_int_used = np.zeros((n, 3))
        self.feedforward = np.zeros((n, 3))
        self._ref = np.zeros((3, n, 3))  # q_d, q̇_d, q̈_d at (N, 3)
        self._tmp = np.zeros((n, 3))
        self._integrate = np.ones((n, 1), dtype=bool)
        self.diagnostics["e_int"] = self._e_int_used
        self.diagnostics["feedforward"] = self.feedforward

    def reset(self) -> None:
        """Restore ∫e dt = 0."""
        self.e_int[:] = 0.0

    def step(
        self,
        t: float,
        q: np.ndarray,
        qdot: np.ndarray,
        wheel: np.ndarray,
        q_d: np.ndarray,
        qdot_d: np.ndarray,
        qddot_d: np.ndarray,
    ) -> np.ndarray:
        """One control step of the PID + FF law."""
        e, edot, T, tmp, ref = self.e, self.edot, self.T, self._tmp, self._ref
        self._errors(q, qdot, q_d, qdot_d)
        ref[0], ref[1], ref[2] = q_d, qdot_d, qddot_d  # a shared (3,) reference to every row
        self._inverse(ref[0], ref[1], ref[2], self.feedforward)  # D̂(q_d) q̈_d + Ĉ(q_d, q̇_d) q̇_d
        np.copyto(self._e_int_used, self.e_int)
        np.multiply(self._Kp, e, out=T)
        np.multiply(self._Kd, edot, out=tmp)
        np.add(T, tmp, out=T)
        np.multiply(self._Ki, self.e_int, out=tmp)
        np.add(T, tmp, out=T)  # the PID term
        np.divide(T, self._Kp, out=self.s)  # e + (K_d ė + K_i I)/K_p
        np.add(self.feedforward, T, out=T)
        voltage = self.allocation(T, q, wheel)
        np.any(self.allocation.saturated, axis=1, out=self._integrate[:, 0])
        np.logical_and(self._integrate[:, 0], self._anti_windup, out=self._integrate[:, 0])
        np.logical_not(self._integrate, out=self._integrate)  # clamp only under anti_windup
        np.multiply(self.dt, e, out=tmp)
        np.add(self.e_int, tmp, out=self.e_int, where=self._integrate)
        return voltage


class PIDFF(BatchedController):
    """PID on the tracking error with the nominal inverse dynamics along the reference as
    feed-forward (see the module docstring)::

        e = q_d − q,   T_k = D̂(q_d) q̈_d + Ĉ(q_d, q̇_d) q̇_d + K_p e_k + K_d ė_k + K_i I_k
        I_0 = 0,   I_{k+1} = I_k + e_k dt   (not added when step k saturated a wheel, under
                                            ``anti_windup``, the default)

    Diagnostics: the common ones; ``s`` is the PID term divided by K_p (e + (K_d ė + K_i I)/K_p,
    a length [m, m, rad]), ``e_int`` (3,) = I_k, ``feedforward`` (3,) the feed-forward force.

    The law is :class:`PIDFFLaw` (over a batch of rows); this class runs it with one row.

    Args:
        nominal: Nominal model.
        dt: Control period [s].
        gains: :class:`PIDFFGains`.
    """

    name = "pid_ff"
    gains_type = PIDFFGains
    law_type = PIDFFLaw
    law: PIDFFLaw

    def __init__(self, nominal: NominalModel, dt: float, gains: PIDFFGains | None = None) -> None:
        super().__init__(nominal, dt, gains)

    @property
    def e_int(self) -> np.ndarray:
        """Current error integral ∫e dt [m s, m s, rad s], shape (3,) (a copy)."""
        return self.law.e_int[0].copy()
