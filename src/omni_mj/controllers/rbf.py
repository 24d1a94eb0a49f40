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
        # ‖x − c_j‖² = Σ_k x_k² − 2 Σ_k x_k c_kj + Σ_k c_kj²; fold −1/(2b²) in once.
        self._neg_inv_2b2 = -1.0 / (2.0 * b * b)  # (m,)
        self._c_sq = np.sum(c * c, axis=0)  # (m,)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Evaluate the layer.

        Args:
            x: Inputs, shape (3, 5) (see :func:`rbf_inputs`), or (N, 3, 5) for N rows.

        Returns:
            h, shape (3, m) (or (N, 3, m)) with m = 7 for the paper's centres, entries in (0, 1].
        """
        x = np.asarray(x, dtype=float)
        work = RBFWork(self, x.shape[:-1])
        return self.into(x, work).copy()

    def into(self, x: np.ndarray, work: RBFWork) -> np.ndarray:
        """``h`` of inputs ``x`` (…, 3, 5) into ``work.h`` (…, 3, m), allocating nothing."""
        d2 = work.d2
        np.multiply(x, x, out=work.x2)
        np.sum(work.x2, axis=-1, out=work.xx)
        # ‖x − c_j‖² = Σ_k x_k² − 2 Σ_k x_k c_kj + Σ_k c_kj² (stacked matmul: same bits per row)
        np.matmul(x, self.centres, out=d2)
        np.multiply(d2, 2.0, out=d2)
        np.subtract(work.xx[..., None], d2, out=d2)
        np.add(d2, self._c_sq, out=d2)
        np.maximum(d2, 0.0, out=d2)  # guard the expansion against round-off below 0
        np.multiply(d2, self._neg_inv_2b2, out=d2)
        return np.exp(d2, out=work.h)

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


class RBFWork:
    """Preallocated work arrays of :meth:`RBFLayer.into` for inputs of shape ``(*lead, 5)``.

    Attributes:
        x: The inputs (…, 3, 5), to fill before :meth:`RBFLayer.into` (``x[..., 0]`` = e, …).
        h: The features (…, 3, m).
    """

    def __init__(self, layer: RBFLayer, lead: tuple[int, ...]) -> None:
        self.x = np.zeros((*lead, N_INPUTS))
        self.x2 = np.zeros((*lead, N_INPUTS))
        self.xx = np.zeros(lead)
        self.d2 = np.zeros((*lead, layer.n_centres))
        self.h = np.zeros((*lead, layer.n_centres))
