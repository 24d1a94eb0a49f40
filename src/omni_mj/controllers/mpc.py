"""MPC: linear model-predictive control of the feedback-linearised error dynamics with the
±Vs wheel-voltage limits as constraints, solved by OSQP (a model-based baseline, not in the
paper).

Model: the error model of :mod:`omni_mj.controllers.lqr` (exact feedback linearisation through
the nominal model, not a linearisation along the path): ``x = [e, ė]``, ``e = q_d − q``, and the
input ``u`` enters through ``T = D̂(q)(q̈_d − u) + Ĉ(q, q̇) q̇``, so ``ë = u``; held over the
prediction step ``h`` it is ``x_{k+1} = A x_k + B u_k`` (:func:`~omni_mj.controllers.lqr.
error_model`).

Voltage constraints (DESIGN §5): ``V = (Ra/(Kt n)) B̂⁺(θ) T + Kb n φ̇`` is affine in T at the
measured state, hence affine in u and in the predicted velocity error. With the nominal model
evaluated at the measured ``q, q̇`` (θ, θ̇ frozen over the horizon) and the no-slip wheel speed
``φ̇ = B̂ᵀ q̇``, ``q̇ = q̇_d − ė``, the voltage at prediction step k is

    V_k = c − G u_k − H (ė_k − ė_0)
    G = k_v B̂⁺ D̂,   H = k_v B̂⁺ Ĉ|_{θ̇=0} + k_b B̂ᵀ,   c = k_v B̂⁺ (D̂ q̈_d + Ĉ q̇) + k_b φ̇

(``k_v = Ra/(Kt n)``, ``k_b = Kb n``, or 0 when the nominal model folds the back-EMF in; ``φ̇``
the measured wheel speeds), and each step has 4 two-sided rows ``|V_k| ≤ Vs − margin``. The
k = 0 rows are exact (ė_0 and φ̇ measured, c with the whole Ĉ); later ones hold q̈_d, θ and θ̇
at their present values, and their H keeps only the velocity-proportional part of Ĉ (axle
friction, back-EMF), not the Coriolis term θ̇ (Jw/r²) gᵀ∂g/∂θ. The constraint set of every k is
non-empty whenever that of k = 0 is (G's range is B̂⁺'s), so the constraints cannot make the QP
infeasible on their own.

Frame: for the derived model with equal x and y weights the QP is written in axes rotated by
the measured θ (``ũ = Rᵀ(θ) u``, likewise e and ė): the same QP, but then ``G R = G(0)`` and
``H R = H(0)`` (``D̂(θ) = R D̂(0) Rᵀ``, ``B̂(θ) = R B̂(0)``), so its matrices are constant and OSQP
keeps its factorisation; other models are solved in world axes with G, H updated in A at every
solve (:class:`MPCLaw`).

QP (sparse form, variables ``z = [x_0 … x_N, u_0 … u_{N−1}]``)::

    min  Σ_{k<N} (x_kᵀ Q x_k + u_kᵀ R u_k) + x_Nᵀ P x_N
    s.t. x_0 = [e, ė] (measured),   x_{k+1} = A x_k + B u_k,   −Vs + m ≤ V_k ≤ Vs − m

with ``P`` the discrete Riccati solution of (A, B, Q, R): without active constraints the first
move is exactly the LQR's, ``u_0 = −K x_0`` (at the prediction step h). Its sparsity is fixed at
construction (:mod:`omni_mj.controllers.mpc_qp`); each solve updates only ``l``, ``u`` (the
measured state, the voltage bounds) and, in world axes, the values of G and H in ``A`` (OSQP's
``update(l=, u=[, Ax=])``), warm-started from the previous solution (OSQP's ``warm_starting``;
residuals checked every 5 iterations).
The first move ``u_0`` is applied (and held, through the feedback linearisation, for
``solve_every`` control periods). Should OSQP fail (status other than solved, solved inaccurate
or iteration limit), the LQR move ``−K x_0`` is applied instead; the allocation clips at ±Vs in
every case.

Source: the receding-horizon formulation of Rawlings, Mayne & Diehl, *Model Predictive Control:
Theory, Computation, and Design* (2nd ed.), §1.3 and §2.2 (terminal cost = the unconstrained
LQR cost-to-go); the solver: Stellato et al., "OSQP: an operator splitting solver for quadratic
programs", Math. Prog. Comp. 12, 2020 (OSQP 1.x Python interface).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from omni_mj import checks
from omni_mj.controllers.batch import BatchedController, BatchLaw
from omni_mj.controllers.kernels.pack import min_norm_pinv
from omni_mj.controllers.lqr import DEFAULT_OMEGA
from omni_mj.controllers.mpc_qp import ACCEPTED, QP, rotation, rotation_invariant
from omni_mj.errors import ConfigError
from omni_mj.robot.batch_dynamics import BatchTerms
from omni_mj.robot.dynamics import NominalModel
from omni_mj.robot.motor import motor_voltage

_OWNER = "MPCGains"

MAX_HORIZON = 200
"""Longest horizon accepted [steps] (the QP grows as 9 N variables, 10 N rows)."""

MAX_PREDICTION_STEP = 1.0
"""Longest prediction step accepted [s]: 10× the slowest time constant of the robot's error
loop at the default weights (1/ω = 0.1 s)."""


@dataclass(frozen=True)
class MPCGains:
    """Weights and settings of :class:`MPC`.

    The weights are :class:`~omni_mj.controllers.lqr.LQRGains`' (same defaults, same meaning),
    per prediction step.

    Attributes:
        Q_e: Diagonal weight of e (scalar or 3 entries, > 0); default ω⁴, ω = 10 rad/s.
        Q_edot: Diagonal weight of ė (≥ 0); default 2ω².
        R: Diagonal weight of u (> 0); default 1.
        horizon: Prediction steps N (whole number, 1 … 200); default 20.
        prediction_step: h [s] (> 0, ≤ 1), the step of the prediction model; default 0.01 s, so that
            the default horizon looks 0.2 s ahead (2/ω) at 9·20 + 6 = 186 variables.
        solve_every: The QP is solved every this many control periods (whole number ≥ 1),
            its u held in between; default 1 (every period).
        voltage_margin: m [V] (≥ 0, < Vs): the constraints are ``|V| ≤ Vs − m``, so that a
            solution within the solver's tolerance is not clipped; default 0.1 V.
        eps: OSQP's absolute and relative tolerance (> 0); default 1e-4.
        max_iter: OSQP's iteration limit per solve (whole number ≥ 1); default 200.
    """

    Q_e: float | Sequence[float] = (DEFAULT_OMEGA**4,) * 3
    Q_edot: float | Sequence[float] = (2.0 * DEFAULT_OMEGA**2,) * 3
    R: float | Sequence[float] = (1.0,) * 3
    horizon: int = 20
    prediction_step: float = 0.01
    solve_every: int = 1
    voltage_margin: float = 0.1
    eps: float = 1e-4
    max_iter: int = 200

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "Q_e", checks.positive_diag(f"{_OWNER}.Q_e", self.Q_e))
        set_(self, "Q_edot", checks.nonnegative_diag(f"{_OWNER}.Q_edot", self.Q_edot))
        set_(self, "R", checks.positive_diag(f"{_OWNER}.R", self.R))
        horizon = checks.whole(f"{_OWNER}.horizon", self.horizon, minimum=1)
        if horizon > MAX_HORIZON:
            raise ConfigError(
                f"{_OWNER}.horizon must be a whole number ≤ {MAX_HORIZON}, got {horizon}"
            )
        set_(self, "horizon", horizon)
        step = checks.positive(f"{_OWNER}.prediction_step", self.prediction_step)
        if step > MAX_PREDICTION_STEP:
            raise ConfigError(
                f"{_OWNER}.prediction_step must be ≤ {MAX_PREDICTION_STEP:g} s, got {step!r}"
            )
        set_(self, "prediction_step", step)
        set_(
            self, "solve_every", checks.whole(f"{_OWNER}.solve_every", self.solve_every, minimum=1)
        )
        set_(
            self,
            "voltage_margin",
            checks.nonnegative(f"{_OWNER}.voltage_margin", self.voltage_margin),
        )
        set_(self, "eps", checks.positive(f"{_OWNER}.eps", self.eps))
        set_(self, "max_iter", checks.whole(f"{_OWNER}.max_iter", self.max_iter, minimum=1))


def _isotropic(gains: MPCGains) -> bool:
    """Equal x and y weights: the cost is invariant under a rotation about z."""
    weights = (gains.Q_e, gains.Q_edot, gains.R)  # 3 entries each once validated
    return all(w[0] == w[1] for w in weights if isinstance(w, (tuple, list)))


class MPCLaw(BatchLaw[MPCGains]):
    """The MPC law of :class:`MPC` over N rows: one QP and one OSQP solver per row, solved row
    by row (a row's numbers do not depend on the other rows).

    The QP of a row is written in the frame rotated by the measured heading θ (body-frame
    axes: ``x̃ = [Rᵀe, Rᵀė]``, ``ũ = Rᵀu``) when its nominal model is rotation invariant
    (:func:`rotation_invariant`) and its weights are equal in x and y: the same QP, whose G and
    H are then constant (``G(θ) R(θ) = G(0)``), so the solver's matrices never change and its
    factorisation is kept. Otherwise it is written in world axes, and G, H are updated in A at
    every solve (OSQP refactorises). In both, H uses ``Ĉ`` at θ̇ = 0 (the velocity-proportional
    friction and back-EMF; the Coriolis term is left out of the predicted voltages, c keeps it).

    Args:
        nominals: One nominal model per row.
        dt: Control period [s].
        gains: One :class:`MPCGains` per row.

    Attributes:
        u_applied: The error acceleration u held (N, 3), world axes.
        body_frame: Whether each row's QP is in the rotated frame (fixed matrices), (N,).
        solve_us: Wall-clock time of each row's last ``update`` + ``solve`` [µs], (N,) (not a
            diagnostic: diagnostics are deterministic, a clock is not).
        status, iterations: Each row's last OSQP status value and iteration count, (N,).
    """

    name = "mpc"
    gains_type = MPCGains
    scalar_diagnostics = ("qp_status", "qp_iter")

    def __init__(
        self, nominals: Sequence[NominalModel], dt: float, gains: Sequence[MPCGains]
    ) -> None:
        super().__init__(nominals, dt, gains)
        n = self.n
        self._terms = BatchTerms(self.nominals)
        ps = [m.params for m in self.nominals]
        self._kv = np.array([float(motor_voltage(1.0, 0.0, p)) for p in ps])
        self._kb = np.array(
            [
                float(motor_voltage(0.0, 1.0, p)) if comp else 0.0
                for p, comp in zip(ps, self.allocation.back_emf, strict=True)
            ]
        )
        self._vmax = np.zeros(n)
        for i, (p, g) in enumerate(zip(ps, self.gains, strict=True)):
            vs = float(p.Vs)
            if not g.voltage_margin < vs:
                raise ConfigError(
                    f"{_OWNER}.voltage_margin must be below the supply voltage Vs = {vs:g} V, "
                    f"got {g.voltage_margin:g}"
                )
            self._vmax[i] = vs - g.voltage_margin
        self.body_frame = np.array(
            [_isotropic(g) and rotation_invariant(m) for g, m in zip(gains, nominals, strict=True)]
        )
        self.G, self.H, self.c = np.zeros((n, 4, 3)), np.zeros((n, 4, 3)), np.zeros((n, 4))
        self.frame = np.tile(np.eye(3), (n, 1, 1))  # R(θ) of each row's last QP (I: world)
        z = np.zeros(3)
        for i, m in enumerate(self.nominals):  # G(0), H(0): constant in the body frame
            self._voltage_terms(i, m.D(z), m.C(z, z), m.B(z))
        self.qps = [QP(g) for g in self.gains]
        for i, qp in enumerate(self.qps):  # the values the solver is set up (and scaled) with
            qp.Ax[qp.g_pos], qp.Ax[qp.h_pos] = self.G[i], self.H[i]
            qp.Ax0 = qp.Ax.copy()
        self._every = [g.solve_every for g in self.gains]
        # B̂⁺(0) of the body-frame rows: there B̂⁺(θ) = B̂⁺(0) Rᵀ(θ), no solve per step
        self._B0_pinv = [min_norm_pinv(np.asarray(m.B(z), dtype=float)) for m in self.nominals]
        self.u_applied = np.zeros((n, 3))
        self.status = np.zeros(n, dtype=np.int64)
        self.iterations = np.zeros(n, dtype=np.int64)
        self.solve_us = np.zeros(n)
        self._a = np.zeros((n, 3))
        self._vec, self._out = np.zeros((n, 3, 1)), np.zeros((n, 3, 1))
        self._x0 = np.zeros((n, 6))
        self._ref = np.zeros((3, n, 3))
        self.diagnostics["u"] = self.u_applied
        self.diagnostics["qp_status"] = self.status
        self.diagnostics["qp_iter"] = self.iterations
        self.reset()

    def reset(self) -> None:
        """Fresh solvers (no warm start from before), no held input, the step count at 0."""
        for qp in self.qps:
            qp.setup()
        self.u_applied[:] = 0.0
        self.status[:] = 0
        self.iterations[:] = 0
        self._k = 0

    def _voltage_terms(self, i: int, D: ArrayLike, C0: ArrayLike, B: ArrayLike) -> None:
        """Row ``i``'s ``G = k_v B̂⁺ D̂`` and ``H = k_v B̂⁺ Ĉ|_{θ̇=0} + k_b B̂ᵀ`` into G, H."""
        Bm = np.asarray(B, dtype=float)
        Bp = min_norm_pinv(Bm)
        np.multiply(self._kv[i], Bp @ np.asarray(D, dtype=float), out=self.G[i])
        np.multiply(self._kv[i], Bp @ np.asarray(C0, dtype=float), out=self.H[i])
        self.H[i] += self._kb[i] * Bm.T

    def _model(self, q: np.ndarray, qdot: np.ndarray) -> tuple[np.ndarray, ...]:
        """D̂, Ĉ, B̂ at the measured states, (N, 3, 3), (N, 3, 3), (N, 3, 4)."""
        terms = self._terms
        assert terms is not None  # built in __init__
        if terms.vectorised:
            return terms(q[:, 2], qdot[:, 2])
        for i, m in enumerate(self.nominals):  # any model with D, C, B
            terms.D[i], terms.C[i], terms.B[i] = m.D(q[i]), m.C(q[i], qdot[i]), m.B(q[i])
        return terms.D, terms.C, terms.B

    def constraints(self, i: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
        """Row ``i``'s last ``(G, H, c, R, Vs − margin)``: ``V_k = c − G ũ_k − H (ẽ̇_k − ẽ̇_0)``
        in the QP's frame, ``R`` its rotation (``u = R ũ``)."""
        i = int(i)
        G, H, c, R = (a[i].copy() for a in (self.G, self.H, self.c, self.frame))
        return G, H, c, R, float(self._vmax[i])

    def predicted(self, i: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Row ``i``'s last solution in world axes: predicted states (N+1, 6), inputs (N, 3),
        and voltages (N, 4) (``V_k`` of the module docstring)."""
        qp, R = self.qps[i], self.frame[i]
        x = qp.x[: 6 * (qp.N + 1)].reshape(qp.N + 1, 6)
        u = qp.x[6 * (qp.N + 1) :].reshape(qp.N, 3)
        v = self.c[i] - u @ self.G[i].T - (x[:-1, 3:] - x[0, 3:]) @ self.H[i].T
        world = np.hstack([x[:, :3] @ R.T, x[:, 3:] @ R.T])
        return world, u @ R.T, v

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
        """One control step: solve the rows' QPs (every ``solve_every`` periods), then apply
        ``T = D̂(q)(q̈_d − u) + Ĉ(q, q̇) q̇``."""
        ref = self._ref
        self._errors(q, qdot, q_d, qdot_d)
        ref[0], ref[1], ref[2] = q_d, qdot_d, qddot_d
        D, C, Bm = self._model(q, qdot)
        for i, every in enumerate(self._every):
            if self._k % every == 0:
                self._solve(i, q[i], qdot[i], wheel[i], ref[2][i], D[i], C[i], Bm[i])
        self._k += 1
        np.subtract(ref[2], self.u_applied, out=self._a)  # q̈_d − u
        np.copyto(self._vec[:, :, 0], self._a)  # T = D̂ (q̈_d − u) + Ĉ q̇, as BatchTerms.inverse
        np.matmul(D, self._vec, out=self._out)
        np.copyto(self._vec[:, :, 0], qdot)
        np.matmul(C, self._vec, out=self._vec)
        np.add(self._out[:, :, 0], self._vec[:, :, 0], out=self.T)
        np.negative(self.u_applied, out=self.s)  # −u: the commanded extra acceleration
        return self.allocation(self.T, q, wheel)

    def _solve(
        self,
        i: int,
        q: np.ndarray,
        qdot: np.ndarray,
        wheel: np.ndarray,
        qddot_d: np.ndarray,
        D: np.ndarray,
        C: np.ndarray,
        Bm: np.ndarray,
    ) -> None:
        qp, R = self.qps[i], self.frame[i]
        if self.body_frame[i]:
            R[:] = rotation(float(q[2]))
            Bp = self._B0_pinv[i] @ R.T
        else:
            Bp = min_norm_pinv(Bm)
        c = self.c[i]  # V at u = 0: k_v B̂⁺ (D̂ q̈_d + Ĉ q̇) + k_b φ̇ at the measured state
        np.multiply(self._kv[i], Bp @ (D @ qddot_d + C @ qdot), out=c)
        c += self._kb[i] * wheel
        if not self.body_frame[i]:
            z = np.array([qdot[0], qdot[1], 0.0])
            self._voltage_terms(i, D, self.nominals[i].C(q, z), Bm)
            qp.Ax[qp.g_pos], qp.Ax[qp.h_pos] = self.G[i], self.H[i]
        x0 = self._x0[i]
        x0[:3], x0[3:] = self.e[i] @ R, self.edot[i] @ R  # Rᵀe, Rᵀė
        centre = c + self.H[i] @ x0[3:]
        vmax, lo, hi, N = self._vmax[i], qp.lo, qp.hi, qp.N
        lo[:6] = x0
        hi[:6] = x0
        lo[qp.n_eq :].reshape(N, 4)[:] = centre - vmax
        hi[qp.n_eq :].reshape(N, 4)[:] = centre + vmax
        solver = qp.solver
        assert solver is not None
        c0 = time.perf_counter()
        if self.body_frame[i]:
            solver.update(l=lo, u=hi)
        else:
            solver.update(l=lo, u=hi, Ax=qp.Ax)
        result = solver.solve(raise_error=False)
        self.solve_us[i] = (time.perf_counter() - c0) * 1e6
        status = result.info.status_val
        self.status[i], self.iterations[i] = int(status), int(result.info.iter)
        if status in ACCEPTED:
            qp.x[:] = result.x
            self.u_applied[i] = R @ qp.x[qp.u0]
        else:
            self.u_applied[i] = R @ -(qp.K @ x0)  # the LQR move, R (−K x̃0)


class MPC(BatchedController):
    """Linear MPC of the feedback-linearised error dynamics under the ±Vs voltage constraints
    (see the module docstring)::

        u_0 = argmin of the QP at the measured state (OSQP, warm-started)
        T = D̂(q) (q̈_d − u_0) + Ĉ(q, q̇) q̇,   V = clip(allocation(T), ±Vs)

    Diagnostics: the common ones; ``u`` (3,) the error acceleration applied, ``s`` = −u,
    ``qp_status`` (OSQP's status value of the last solve: 1 solved, 2 solved inaccurate, 7
    iteration limit; others fell back to the LQR move) and ``qp_iter`` (its iterations).
    :attr:`MPCLaw.solve_us` has the last solve's wall-clock time.

    The law is :class:`MPCLaw` (over a batch of rows); this class runs it with one row.

    Args:
        nominal: Nominal model.
        dt: Control period [s].
        gains: :class:`MPCGains`.
    """

    name = "mpc"
    gains_type = MPCGains
    law_type = MPCLaw
    law: MPCLaw

    def __init__(self, nominal: NominalModel, dt: float, gains: MPCGains | None = None) -> None:
        super().__init__(nominal, dt, gains)

    @property
    def solve_us(self) -> float:
        """Wall-clock time of the last ``update`` + ``solve`` [µs]."""
        return float(self.law.solve_us[0])
