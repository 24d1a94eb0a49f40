"""Gaussian RBF layer of the paper, eq. (13) and (15), shared by SPAC and the full-weight RBF-SMC.

For each axis i = 1..3 the input is ``x_i = [e_i, ė_i, q_d,i, q̇_d,i, q̈_d,i]`` (eq. 15; 5 inputs;
eq. 13's text lists only 4, eq. 15 and the 5-row centre matrix of §IV give 5). The paper's
centres (§IV) are the same 7 values in every input: column j of the 5×7 centre matrix is
``c_j = 0.1·[-1.5, -1, -0.5, 0, 0.5, 1, 1.5][j] · [1, 1, 1, 1, 1]``, width ``b = 0.5``.

Activation (DESIGN §4: eq. 13 as printed, ``exp(‖x−c‖/σ²)``, grows without bound; the standard
Gaussian is used)::

    h_ij = exp(−‖x_i − c_j‖² / (2 b_j²)),   j = 1..7

so ``h`` has shape (3, 7) and ``‖h_i‖² = Σ_j h_ij²``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from omni_mj.controllers.kernels.common import rbf_rows

PAPER_CENTRES_1D: tuple[float, ...] = tuple(0.1 * c for c in (-1.5, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5))
"""The 7 centre values of §IV, repeated in every one of the 5 inputs."""

PAPER_WIDTH: float = 0.5
"""Gaussian width b of §IV (``b_i = 0.5``)."""

N_INPUTS: int = 5


def rbf_inputs(
    e: np.ndarray, edot: np.ndarray, qd: np.ndarray, qd_dot: np.ndarray, qd_ddot: np.ndarray
) -> np.ndarray:
    """Stack the per-axis RBF inputs of eq. (15).

    Args:
        e, edot, qd, qd_dot, qd_ddot: Each shape (3,).

    Returns:
        x, shape (3, 5): row i is ``[e_i, ė_i, q_d,i, q̇_d,i, q̈_d,i]``.
    """
    return np.array((e, edot, qd, qd_dot, qd_ddot)).T


class RBFLayer:
    """Gaussian RBF features ``h_ij = exp(−‖x_i − c_j‖²/(2 b_j²))`` (eq. 13, corrected).

    Args:
        centres: Either m centre values used in every input (shape (m,), default the paper's 7),
            or a full centre matrix of shape (5, m) whose column j is ``c_j``.
        width: Width b, scalar or per-centre (m,); default 0.5. Must be > 0.
    """

    def __init__(
        self,
        centres: Sequence[float] | np.ndarray = PAPER_CENTRES_1D,
        width: float | Sequence[float] = PAPER_WIDTH,
    ) -> None:
        c = np.array(centres, dtype=float)
        if c.ndim == 1:
            c = np.tile(c, (N_INPUTS, 1))
        if c.ndim != 2 or c.shape[0] != N_INPUTS or c.shape[1] < 1 or not np.all(np.isfinite(c)):
            raise ValueError(
                f"RBFLayer.centres must have shape (m,) or ({N_INPUTS}, m) and be finite, "
                f"got shape {np.shape(centres)}"
            )
        m = c.shape[1]
        b = np.broadcast_to(np.array(width, dtype=float), (m,)).copy()
        if not (np.all(np.isfinite(b)) and np.all(b > 0.0)):
            raise ValueError(f"RBFLayer.width must be finite and > 0, got {width!r}")
        self.centres = c
        self.width = b
        self.n_centres = m
        self.neg_inv_2b2 = -1.0 / (2.0 * b * b)
        """``−1/(2 b_j²)`` (m,): what the compiled layer multiplies ‖x − c_j‖² by."""

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Evaluate the layer (the compiled :func:`~omni_mj.controllers.kernels.common.
        rbf_norm2` the laws use, row by row).

        Args:
            x: Inputs, shape (3, 5) (see :func:`rbf_inputs`), or (N, 3, 5) for N rows.

        Returns:
            h, shape (3, m) (or (N, 3, m)) with m = 7 for the paper's centres, entries in (0, 1].
        """
        x = np.asarray(x, dtype=float)
        flat = np.ascontiguousarray(x.reshape(-1, N_INPUTS))
        h = np.zeros((len(flat), self.n_centres))
        rbf_rows(flat, np.ascontiguousarray(self.centres), self.neg_inv_2b2, h)
        return h.reshape(*x.shape[:-1], self.n_centres)

    def features(
        self,
        e: np.ndarray,
        edot: np.ndarray,
        qd: np.ndarray,
        qd_dot: np.ndarray,
        qd_ddot: np.ndarray,
    ) -> np.ndarray:
        """``h`` (3, m) from the eq. (15) inputs, each of shape (3,)."""
        return self(rbf_inputs(e, edot, qd, qd_dot, qd_ddot))
