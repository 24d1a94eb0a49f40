"""The thresholds of the verdict rules: where a number turns a claim's verdict.

Shared by the rules (:mod:`omni_mj.paper.report.claims`), the variants' notes
(:mod:`omni_mj.paper.report.variant_notes`) and the README's headline
(:mod:`omni_mj.paper.report.headline`),
so a controller that "loses the path" does so by one definition everywhere.
"""

from __future__ import annotations

__all__ = ["LOST", "MODEL_FITS", "NOT_MEASURED", "SATURATES", "SETTLED", "SLOWING", "TRACKS"]

LOST = 0.5
"""‖e_xy‖ after settling above which a controller has lost the path [m]."""
TRACKS = 0.1
"""‖e_xy‖ after settling below which a controller tracks the path [m]."""
MODEL_FITS = 0.2
"""q̈ prediction NRMSE against MuJoCo below which a nominal model predicts the plant."""
SETTLED = 0.01
"""Growth of φ̂ over the second half of the drift run, relative to φ̂ at its middle, below
which φ̂ has levelled off."""
SLOWING = 0.1
"""… below which φ̂ still grows, but slowly (the claim holds only partly)."""
SATURATES = 0.5
"""Fraction of control steps with a clipped voltage request above which a controller runs
mostly against the voltage limits."""
NOT_MEASURED = "not measured"
"""The verdict of a claim whose numbers are undefined (NaN)."""
