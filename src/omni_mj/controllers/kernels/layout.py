"""Where each number sits in the packed arrays the compiled laws read and write.

A compiled law (:mod:`omni_mj.controllers.kernels.laws`) is called with a handful of 2-D float
arrays, one row per batch row, instead of dozens of small ones: a call into compiled code costs
~0.2 µs per argument, and a law runs once per control period. The columns are fixed here, once,
as the first column of each field (an ``int``, which the compiler folds in); every array a law
exposes (``e``, ``s``, ``T``, ``tau``, its diagnostics) is a view of its columns
(:func:`cols`).

- ``inp`` (N, 19): the measurement and the reference of one step.
- ``model`` (N, 35): each row's nominal model as the allocation and the inverse dynamics use it.
- ``given`` (N, 30): per step, what Python supplies for a row whose nominal model has no
  compiled form (its ``D``, ``C``, its ``B⁺(q)``); the kernels evaluate the other rows' own.
- ``out`` (N, 24 + the law's own): the common outputs, then the law's diagnostics.
"""

from __future__ import annotations

import numpy as np

# inp: the measurement q, q̇ [m, m, rad; /s], φ̇ [rad/s] and the reference q_d, q̇_d, q̈_d
Q, QD, W, R, RD, RDD, N_INP = 0, 3, 6, 10, 13, 16, 19

# model: the allocation (DESIGN §5: B⁺(0) row-major 4×3, Ra/(Kt n) [V/(N m)], Kb n [V s/rad],
# Vs [V], 1 if the back-EMF is compensated, 1 if B(q) = R(θ) B(0)), then the derived model's
# terms (DESIGN §3: 1 if derived, α_k [rad], l [m], r [m], M row-major 3×3, Jw/r², F'v/r²)
B0PINV, KV, KB, VS, BEMF, ROT = 0, 12, 13, 14, 15, 16
DERIVED, ALPHA, L, RADIUS, M, KW, KD, N_MODEL = 17, 18, 22, 23, 24, 33, 34, 35

# given: D, C (row-major 3×3) and B⁺(q) (row-major 4×3) of a row the kernels cannot evaluate
G_D, G_C, G_BPINV, N_GIVEN = 0, 9, 18, 30

# out: e, ė, s, T, τ, V requested, V applied [V]; the law's diagnostics follow
E, ED, S, T, TAU, VREQ, V, N_OUT = 0, 3, 6, 9, 12, 16, 20, 24


def cols(arr: np.ndarray, start: int, width: int) -> np.ndarray:
    """The view ``arr[:, start:start + width]`` (a field of a packed array)."""
    return arr[:, start : start + width]


def split(inp: np.ndarray) -> tuple[np.ndarray, ...]:
    """The packed inputs ``inp`` (N, 19) as the views q, q̇, φ̇, q_d, q̇_d, q̈_d that
    ``BatchLaw.step`` takes."""
    return tuple(cols(inp, a, w) for a, w in ((Q, 3), (QD, 3), (W, 4), (R, 3), (RD, 3), (RDD, 3)))
