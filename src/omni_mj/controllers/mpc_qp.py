"""The MPC's quadratic program (:mod:`omni_mj.controllers.mpc`): its fixed sparse structure
and OSQP solver (:class:`QP`), and the test that lets it be written in body-frame axes with
constant matrices (:func:`rotation_invariant`).

The QP of one row, variables ``z = [x_0 … x_N, u_0 … u_{N−1}]`` (x = [e, ė], u the error
acceleration)::

    min  ½ zᵀ blkdiag(Q, …, Q, P, R, …, R) z
    s.t. x_0 = x̂_0,   x_{k+1} − A x_k − B u_k = 0,   l_V ≤ G u_k + H ė_k ≤ u_V

with (A, B) the error model at the prediction step, P its Riccati solution. The positions of
G's and H's entries in A's CSC data are kept (:attr:`QP.g_pos`, :attr:`QP.h_pos`), so that a
solve updates their values without touching the sparsity.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np
import osqp
import scipy.sparse as sp
from numpy.typing import ArrayLike

from omni_mj.controllers.lqr import Weighted, error_model, lqr_gain, weights
from omni_mj.robot.dynamics import NominalModel


class Horizon(Weighted, Protocol):
    """Gains that carry the QP's horizon, prediction step and solver settings beside the weights
    (MPC's)."""

    @property
    def horizon(self) -> int:
        """Prediction steps."""

    @property
    def prediction_step(self) -> float:
        """Prediction step [s]."""

    @property
    def eps(self) -> float:
        """OSQP's absolute and relative tolerance."""

    @property
    def max_iter(self) -> int:
        """OSQP's iteration limit."""


ACCEPTED = (
    osqp.SolverStatus.OSQP_SOLVED,
    osqp.SolverStatus.OSQP_SOLVED_INACCURATE,
    osqp.SolverStatus.OSQP_MAX_ITER_REACHED,
)
"""OSQP statuses whose iterate is applied; any other falls back to the LQR move."""


class QP:
    """One row's QP: its fixed structure, its OSQP solver and the positions of G, H in A.

    Args:
        gains: The row's :class:`~omni_mj.controllers.mpc.MPCGains` (weights, horizon,
            prediction step, OSQP tolerance and iteration limit).
    """

    def __init__(self, gains: Horizon) -> None:
        N, h = gains.horizon, gains.prediction_step
        self.N = N
        self.A, self.B = error_model(h)
        self.K, self.P = lqr_gain(gains, h)
        self.Q, self.R = weights(gains)
        nx, nu = 6, 3
        self.n_var = nx * (N + 1) + nu * N
        self.u0 = slice(nx * (N + 1), nx * (N + 1) + nu)
        self.n_eq = nx * (N + 1)
        self.n_con = self.n_eq + 4 * N
        hess = sp.block_diag([*([self.Q] * N), self.P, *([self.R] * N)], format="csc")
        self.hess = sp.triu(hess, format="csc")
        # the constraint matrix, entry by entry: (row, col, value); G and H are tagged
        rows: list[int] = []
        cols: list[int] = []
        vals: list[float] = []
        tags: list[tuple[int, int, int, int]] = []  # (kind 0=G 1=H, k, i, j) per tagged entry
        tagged: list[int] = []

        def put(r: int, c: int, v: float, tag: tuple[int, int, int, int] | None = None) -> None:
            if tag is not None:
                tagged.append(len(vals))
                tags.append(tag)
            rows.append(r)
            cols.append(c)
            vals.append(v)

        def x_col(k: int) -> int:
            return nx * k

        def u_col(k: int) -> int:
            return nx * (N + 1) + nu * k

        for i in range(nx):  # x_0 = measured
            put(i, i, 1.0)
        for k in range(N):  # x_{k+1} − A x_k − B u_k = 0
            r0 = nx * (k + 1)
            for i in range(nx):
                put(r0 + i, x_col(k + 1) + i, 1.0)
                for j in range(nx):
                    if self.A[i, j] != 0.0:
                        put(r0 + i, x_col(k) + j, -self.A[i, j])
                for j in range(nu):
                    if self.B[i, j] != 0.0:
                        put(r0 + i, u_col(k) + j, -self.B[i, j])
        for k in range(N):  # G u_k + H ė_k within the voltage bounds
            r0 = self.n_eq + 4 * k
            for i in range(4):
                for j in range(nu):
                    put(r0 + i, u_col(k) + j, 1.0, (0, k, i, j))
                    put(r0 + i, x_col(k) + 3 + j, 1.0, (1, k, i, j))
        order = sp.coo_matrix(
            (np.arange(1, len(vals) + 1, dtype=float), (rows, cols)), shape=(self.n_con, self.n_var)
        ).tocsc()
        perm = order.data.astype(int) - 1  # csc position → entry
        where = np.empty(len(vals), dtype=int)
        where[perm] = np.arange(len(vals))  # entry → csc position
        self.indptr, self.indices = order.indptr, order.indices
        self.Ax = np.asarray(vals, dtype=float)[perm]
        self.g_pos = np.zeros((N, 4, nu), dtype=int)
        self.h_pos = np.zeros((N, 4, nu), dtype=int)
        for entry, (kind, k, i, j) in zip(tagged, tags, strict=True):
            (self.g_pos if kind == 0 else self.h_pos)[k, i, j] = where[entry]
        self.Ax0 = self.Ax.copy()
        self.lo = np.zeros(self.n_con)
        self.hi = np.zeros(self.n_con)
        self.settings = {
            "verbose": False,
            "warm_starting": True,
            "polishing": False,
            "eps_abs": gains.eps,
            "eps_rel": gains.eps,
            "max_iter": gains.max_iter,
            # residuals checked every 5 iterations, not 25: a warm-started solve needs few
            "check_termination": 5,
        }
        self.solver: osqp.OSQP | None = None
        self.x = np.zeros(self.n_var)

    def setup(self) -> None:
        """A fresh solver (cold: no previous solution, OSQP's initial ρ), set up and scaled
        with the constraint values at q = 0 (:attr:`Ax0`)."""
        self.Ax[:] = self.Ax0
        A = sp.csc_matrix((self.Ax, self.indices, self.indptr), shape=(self.n_con, self.n_var))
        self.solver = osqp.OSQP()
        self.solver.setup(self.hess, np.zeros(self.n_var), A, self.lo, self.hi, **self.settings)
        self.x[:] = 0.0


def rotation(theta: float) -> np.ndarray:
    """R(θ): the planar rotation about z, (3, 3)."""
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotation_invariant(nominal: NominalModel) -> bool:
    """Whether ``D̂(q) = R D̂(0) Rᵀ``, ``Ĉ(q, q̇)|_{θ̇=0} = R Ĉ(0, 0) Rᵀ`` and ``B̂(q) = R B̂(0)``
    (R = R(θ)), checked at 8 headings, 2 positions and 2 planar velocities to 1e-12 relative:
    true of the derived model (M = diag(m, m, J) commutes with R, ``g(θ) = g(0) Rᵀ``)."""
    D0, B0 = np.asarray(nominal.D(np.zeros(3))), np.asarray(nominal.B(np.zeros(3)))
    C0 = np.asarray(nominal.C(np.zeros(3), np.zeros(3)))

    def close(a: ArrayLike, b: np.ndarray) -> bool:
        x = np.asarray(a, dtype=float)
        return bool(np.allclose(x, b, rtol=1e-12, atol=1e-12 * float(np.abs(b).max())))

    for th in np.linspace(-3.0, 9.0, 8):
        R = rotation(float(th))
        for x in (0.0, 1.7):
            q = np.array([x, -x, th])
            if not (close(nominal.D(q), R @ D0 @ R.T) and close(nominal.B(q), R @ B0)):
                return False
            if not close(nominal.C(q, np.array([0.3 - x, x, 0.0])), R @ C0 @ R.T):
                return False
    return True
