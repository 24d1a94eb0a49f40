"""Measurement noise [q (3), q̇ (3), φ̇ (4)], drawn in blocks from each run's own generator.

The stream is the same as one draw per step: ``standard_normal`` fills a block of
:data:`NOISE_BLOCK` steps × 10 at a time, scaled by the standard deviations. A run without noise
(all standard deviations 0) draws nothing, and its block stays zeros.
"""

from __future__ import annotations

import numpy as np

NOISE_BLOCK = 1024
"""Control steps of measurement noise drawn at a time (the stream is the same as per step)."""


class MeasurementNoise:
    """One run's measurement noise, :data:`NOISE_BLOCK` steps at a time.

    Args:
        rng: The run's generator.
        std: Standard deviations of [q (3), q̇ (3), φ̇ (4)], shape (10,).

    Attributes:
        block: The current block of scaled draws, (NOISE_BLOCK, 10): step ``k``'s noise is
            ``block[k % NOISE_BLOCK]`` after the refill at ``k − k % NOISE_BLOCK``.
        active: Whether any standard deviation is nonzero.
    """

    def __init__(self, rng: np.random.Generator, std: np.ndarray) -> None:
        self.rng, self.std = rng, np.asarray(std, dtype=float)
        self.active = bool(np.any(self.std))
        self.block = np.zeros((NOISE_BLOCK, len(self.std)))

    def refill(self) -> np.ndarray:
        """The next block of scaled draws (:attr:`block`, overwritten)."""
        if self.active:
            self.rng.standard_normal(out=self.block)
            self.block *= self.std
        return self.block
