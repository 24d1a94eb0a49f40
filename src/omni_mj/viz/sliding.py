"""What each bundled controller logs as its sliding variable ``s``, for the figures' titles."""

from __future__ import annotations

__all__ = ["SLIDING_DEFINITIONS", "sliding_definition"]

SLIDING_DEFINITIONS = {
    "spac": "SPAC s = ė + Λe (eq. 10)",
    "rbf_smc": "RBF-SMC s = ė + Λe",
    "tsmc": "TSMC σ = ė + Λe + Λ_I∫e (its integral included)",
}
"""What the bundled controllers log as ``s``, by label (a variant's label starts with its
controller's, e.g. ``tsmc_aw``)."""


def sliding_definition(label: str) -> str | None:
    """The definition of the sliding variable ``label``'s controller logs (None: unknown)."""
    match = [k for k in SLIDING_DEFINITIONS if label == k or label.startswith(f"{k}_")]
    return SLIDING_DEFINITIONS[max(match, key=len)] if match else None
