"""What ``omni-mj reproduce`` runs and keeps: scenarios, variants, tolerances, kept numbers.

Read by :mod:`omni_mj.paper.reproduce` (which runs them) and :mod:`omni_mj.paper.report`
(which describes them), so neither imports the other for them.
"""

from __future__ import annotations

from typing import Any

from omni_mj.experiment.metrics import metric_names

SCENARIOS = {"A": "paper_a_exact.toml", "B": "paper_b_uncertain.toml"}
"""The paper's two scenarios: experiment files in ``experiments/``."""
VARIANTS: dict[str, tuple[str, dict[str, Any]]] = {
    # Named improvements, reported beside the paper's controllers (never replacing them).
    "spac_bl_leak": ("spac", {"boundary_layer": 0.05, "leakage": 0.01}),
    "tsmc_aw": ("tsmc", {"anti_windup": True}),
}
"""label → (controller type, gains) run beside each scenario's controllers."""
FAST = {"A": ("spac", "tsmc")}
"""``--check --fast``: the scenarios and controller labels recomputed."""
KEYS = metric_names(
    (
        "position_rmse_after_settle",
        "position_max_error_after_settle",
        "heading_rmse_after_settle",
        "convergence_time",
        "chattering_v_per_s",
        "chattering_T_per_s",
        "saturation_fraction_after_settle",
        "slip_threshold",
        "slip_fraction_before_settle",
        "slip_fraction_after_settle",
        "wheel_off_floor_fraction_after_settle",
        "max_tilt_after_settle_deg",
        "s_norm_max_after_settle",
        "s_bound_fraction_after_settle",
        "s_norm_bound",
        "control_effort_v2s",
        "phi_hat_final",
        "status",
    ),
    field="KEYS",
)
"""The metrics of each controller kept in ``claims.json``."""
COST_VARIANTS: tuple[tuple[str, str, dict[str, Any]], ...] = (
    ("spac", "spac", {}),
    ("rbf_smc", "rbf_smc", {}),
)
"""Timed for the real-time claim (§III.B): SPAC against the full-weight RBF-NN SMC."""
