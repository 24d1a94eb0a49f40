"""Each row's nominal model packed into the ``model`` columns the kernels read, and, per step,
the ``given`` columns of the rows the kernels cannot evaluate (:mod:`~omni_mj.controllers.
kernels.layout`). Python; runs at construction (and per step only for such rows).

A :class:`~omni_mj.robot.dynamics.DerivedModel` is evaluated by the kernels from its parameters
(DESIGN §3). Any other nominal model (the paper's printed model, a plugin's) keeps its own
``terms``: Python writes its ``D``, ``C`` into ``given`` before the kernel runs. Likewise the
allocation uses ``B⁺(θ) = B⁺(0) Rᵀ(θ)`` where ``B(q) = R(θ) B(0)`` holds (both bundled
models), else Python solves ``B⁺(q)`` per step.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from omni_mj.controllers.kernels import layout as lay
from omni_mj.robot.dynamics import DerivedModel, NominalModel
from omni_mj.robot.motor import back_emf_damping, motor_voltage


def pack_model(nominals: Sequence[NominalModel]) -> np.ndarray:
    """The ``model`` array (N, N_MODEL) of the rows' nominal models."""
    out = np.zeros((len(nominals), lay.N_MODEL))
    for i, m in enumerate(nominals):
        p, row = m.params, out[i]
        b0 = np.asarray(m.B(np.zeros(3)), dtype=float)
        row[lay.B0PINV : lay.B0PINV + 12] = min_norm_pinv(b0).reshape(12)
        row[lay.KV] = float(motor_voltage(1.0, 0.0, p))  # Ra/(Kt n)
        row[lay.KB] = float(motor_voltage(0.0, 1.0, p))  # Kb n
        row[lay.VS] = float(p.Vs)
        row[lay.BEMF] = 0.0 if getattr(m, "back_emf", False) else 1.0
        row[lay.ROT] = 1.0 if is_rotational(m) else 0.0
        if type(m) is DerivedModel:
            row[lay.DERIVED] = 1.0
            row[lay.ALPHA : lay.ALPHA + 4] = np.asarray(p.alpha, dtype=float)
            row[lay.L], row[lay.RADIUS] = float(p.l), float(p.r)
            row[lay.M : lay.M + 9] = np.asarray(p.M, dtype=float).reshape(9)
            row[lay.KW] = p.Jw / p.r**2
            row[lay.KD] = (p.Fv + (back_emf_damping(p) if m.back_emf else 0.0)) / p.r**2
    return out


def needs_given(model: np.ndarray) -> np.ndarray:
    """The rows whose ``given`` Python fills per step (no compiled terms or allocation)."""
    return np.flatnonzero((model[:, lay.DERIVED] == 0.0) | (model[:, lay.ROT] == 0.0))


def fill_terms(
    nominals: Sequence[NominalModel],
    rows: np.ndarray,
    model: np.ndarray,
    q: np.ndarray,
    qdot: np.ndarray,
    given: np.ndarray,
) -> None:
    """Row by row (``rows``), ``D``, ``C`` of the models without compiled terms, at the poses
    ``q`` and velocities ``qdot`` (N, 3), into ``given``."""
    for i in rows.tolist():
        if model[i, lay.DERIVED] == 0.0:
            D, C = nominals[i].D(q[i]), nominals[i].C(q[i], qdot[i])
            given[i, lay.G_D : lay.G_D + 9] = np.asarray(D, dtype=float).reshape(9)
            given[i, lay.G_C : lay.G_C + 9] = np.asarray(C, dtype=float).reshape(9)


def fill_pinv(
    nominals: Sequence[NominalModel],
    rows: np.ndarray,
    model: np.ndarray,
    q: np.ndarray,
    given: np.ndarray,
) -> None:
    """Row by row (``rows``), ``B⁺(q)`` of the models for which ``B(q) ≠ R(θ) B(0)``, at the
    poses ``q`` (N, 3), into ``given``."""
    for i in rows.tolist():
        if model[i, lay.ROT] == 0.0:
            pinv = min_norm_pinv(np.asarray(nominals[i].B(q[i]), dtype=float))
            given[i, lay.G_BPINV : lay.G_BPINV + 12] = pinv.reshape(12)


def min_norm_pinv(B: np.ndarray) -> np.ndarray:
    """Right pseudo-inverse ``B⁺ = Bᵀ(BBᵀ)⁻¹`` of a full-row-rank 3×4 ``B``; shape (4, 3)."""
    return np.linalg.solve(B @ B.T, B).T


def _rotation(theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def is_rotational(nominal: NominalModel) -> bool:
    """Whether ``nominal.B(q) = R(θ) B(0)`` (checked at 8 headings and 2 positions, to 1e-12
    relative): then ``B⁺(θ) = B⁺(0) Rᵀ(θ)`` and no per-step solve is needed."""
    B0 = np.asarray(nominal.B(np.zeros(3)), dtype=float)
    return all(
        np.allclose(
            np.asarray(nominal.B(np.array([x, -x, th])), dtype=float),
            _rotation(th) @ B0,
            rtol=1e-12,
            atol=1e-12 * float(np.abs(B0).max()),
        )
        for th in np.linspace(-3.0, 9.0, 8)
        for x in (0.0, 1.7)
    )
