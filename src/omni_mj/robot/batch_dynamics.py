"""The nominal models of N rows evaluated at once: ``D``, ``C``, ``B`` over a leading dimension.

The batched engine (:mod:`omni_mj.controllers.batch`, the ``ode`` plant) evaluates one nominal
model per row and per step; evaluating them one by one costs ~20 µs a row in numpy's per-call
overhead. :class:`BatchTerms` evaluates every row in one pass when the rows are all
:class:`~omni_mj.robot.dynamics.DerivedModel` (each with its own parameters: masses, inertia,
wheel geometry, damping), with the formulas of DESIGN §3::

    g_k(θ) = [−sin(α_k + θ), cos(α_k + θ), l],   ∂g_k/∂θ = [−cos(α_k + θ), −sin(α_k + θ), 0]
    D = M + (Jw/r²) gᵀg,   C = (Jw/r²) θ̇ gᵀ ∂g/∂θ + (Fv'/r²) gᵀg,   B = gᵀ / r

(``Fv'`` includes the back-EMF damping when the model folds it in); otherwise (a
:class:`~omni_mj.robot.dynamics.PaperModel`, a mix) it stacks each row's own ``terms`` (and
``inverse``). Every
operation is row by row (elementwise ufuncs, stacked ``matmul``), so a row's numbers are the same
bits whatever N and whatever the other rows hold. The arrays returned are work arrays of the
object, overwritten by the next call.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from omni_mj.robot.dynamics import DerivedModel, NominalModel
from omni_mj.robot.motor import back_emf_damping

__all__ = ["BatchTerms"]


class BatchTerms:
    """``D``, ``C``, ``B`` of N nominal models (one per row) at N states.

    Args:
        models: One nominal model per row (all with four wheels).

    Attributes:
        n: Rows.
        vectorised: Whether the rows are evaluated in one pass (all ``DerivedModel``).
        D, C: (N, 3, 3) work arrays of the last evaluation; ``B`` (N, 3, 4).
    """

    def __init__(self, models: Sequence[NominalModel]) -> None:
        self.models, self.n = tuple(models), len(models)
        n = self.n
        self.vectorised = all(type(m) is DerivedModel for m in self.models)
        self.D, self.C, self.B = np.zeros((n, 3, 3)), np.zeros((n, 3, 3)), np.zeros((n, 3, 4))
        self._vec = np.zeros((n, 3, 1))
        self._out3 = np.zeros((n, 3, 1))
        if not self.vectorised:
            return
        ps = [m.params for m in self.models]
        self._alpha = np.array([np.asarray(p.alpha, dtype=float) for p in ps])
        self._l = np.array([[float(p.l)] * 4 for p in ps])
        self._r = np.array([[[float(p.r)] * 4] * 3 for p in ps])
        self._M = np.array([np.asarray(p.M, dtype=float) for p in ps])
        kw = [p.Jw / p.r**2 for p in ps]
        kd = [(p.Fv + (back_emf_damping(p) if m.back_emf else 0.0)) / p.r**2
              for p, m in zip(ps, self.models, strict=True)]  # fmt: skip
        self._kw = np.array([[[k] * 3] * 3 for k in kw])
        self._kd = np.array([[[k] * 3] * 3 for k in kd])
        self._angle, self._sin, self._cos = (np.zeros((n, 4)) for _ in range(3))
        self._G, self._dG = np.zeros((n, 4, 3)), np.zeros((n, 4, 3))
        self._GtG, self._GtdG = np.zeros((n, 3, 3)), np.zeros((n, 3, 3))
        self._rate = np.zeros((n, 3, 3))

    def __call__(self, theta: np.ndarray, thetadot: np.ndarray) -> tuple[np.ndarray, ...]:
        """``(D, C, B)`` at headings ``theta`` (N,) [rad] and yaw rates ``thetadot`` (N,)
        [rad/s]."""
        if not self.vectorised:
            for i, m in enumerate(self.models):
                self.D[i], self.C[i], self.B[i] = m.terms(float(theta[i]), float(thetadot[i]))
            return self.D, self.C, self.B
        G, dG, s, c = self._G, self._dG, self._sin, self._cos
        np.add(self._alpha, theta[:, None], out=self._angle)
        np.sin(self._angle, out=s)
        np.cos(self._angle, out=c)
        np.negative(s, out=G[:, :, 0])
        G[:, :, 1] = c
        G[:, :, 2] = self._l
        np.negative(c, out=dG[:, :, 0])
        dG[:, :, 1] = G[:, :, 0]
        Gt = G.transpose(0, 2, 1)
        np.matmul(Gt, G, out=self._GtG)
        np.matmul(Gt, dG, out=self._GtdG)
        np.multiply(self._kw, self._GtG, out=self.D)
        np.add(self._M, self.D, out=self.D)
        np.multiply(self._kw, thetadot[:, None, None], out=self._rate)
        np.multiply(self._rate, self._GtdG, out=self.C)
        np.multiply(self._kd, self._GtG, out=self._rate)
        np.add(self.C, self._rate, out=self.C)
        np.divide(Gt, self._r, out=self.B)
        return self.D, self.C, self.B

    def inverse(self, q: np.ndarray, qdot: np.ndarray, qddot: np.ndarray, out: np.ndarray) -> None:
        """``out = D(q) q̈ + C(q, q̇) q̇`` (eq. 7) [N, N, N m] for every row; all (N, 3).

        Rows that are not evaluated in one pass use their model's own ``inverse``."""
        if not self.vectorised:
            for i, m in enumerate(self.models):
                out[i] = m.inverse(q[i], qdot[i], qddot[i])
            return
        D, C, _ = self(q[:, 2], qdot[:, 2])
        np.copyto(self._vec[:, :, 0], qddot)
        np.matmul(D, self._vec, out=self._out3)
        np.copyto(self._vec[:, :, 0], qdot)
        np.matmul(C, self._vec, out=self._vec)
        np.add(self._out3[:, :, 0], self._vec[:, :, 0], out=out)
