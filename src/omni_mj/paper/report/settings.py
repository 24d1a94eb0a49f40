"""What ``omni-mj reproduce`` runs and keeps: scenarios, variants, tolerances, kept numbers.

Read by :mod:`omni_mj.paper.report.reproduce` (which runs them) and
:mod:`omni_mj.paper.report.render`
(which describes them), so neither imports the other for them.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from omni_mj.controllers import make_gains
from omni_mj.errors import ConfigError
from omni_mj.experiment.metrics import metric_names

SCENARIOS = {"A": "paper_a_exact.toml", "B": "paper_b_uncertain.toml"}
"""The paper's two scenarios: experiment files in ``experiments/``."""


@dataclasses.dataclass(frozen=True)
class Variant:
    """A named variant: one of the paper's controllers with exactly one gain field changed.

    One field and one value by construction, so that what a variant shows is due to that one
    change. Variants run beside the paper's controllers in both scenarios; they explain the
    verdicts and never decide one (:func:`omni_mj.paper.report.claims.verdicts` does not see them).

    Attributes:
        kind: The controller type (``"spac"`` or ``"tsmc"``).
        field: The gain field changed (a field of that controller's gains dataclass).
        value: Its value, not the default.
        name: Short name for tables (``"TSMC + anti-windup"``).
        change: The change in words, for the report.

    Raises:
        ConfigError: (a ValueError) ``kind`` is no controller, ``field`` none of its gains or
            ``value`` an invalid one (the gains dataclass's message), or ``value`` is the
            default: ``"Variant <kind>.<field> = <value> is the default: a variant changes one
            gain"``.
    """

    kind: str
    field: str
    value: float | bool
    name: str
    change: str

    def __post_init__(self) -> None:
        built = make_gains(self.kind, self.gains)  # the gains dataclass validates the value
        if getattr(built, self.field) == getattr(make_gains(self.kind), self.field):
            raise ConfigError(
                f"Variant {self.kind}.{self.field} = {self.value!r} is the default: "
                "a variant changes one gain"
            )

    @property
    def gains(self) -> dict[str, float | bool]:
        """The gain overrides of this variant: ``{field: value}``."""
        return {self.field: self.value}


TSMC_KSW = 117.0
"""``tsmc_ksw``'s switching gain [N]: :func:`omni_mj.paper.report.switching_bound.switching_gain` of
the uncertainty bound that F → 1.5F creates along the paper's circle for the nominal MJCF robot
(Δ̄ = 69.8 N, 116.3 N, 3.33 N m on x, y, θ: the axle friction 0.5 Fv/r² gᵀg q̇_d dominates), the
largest plus the printed 0.7, rounded up to 0.1 N; ``tests/paper/test_switching_bound.py``
recomputes it from the scenario."""

VARIANTS: dict[str, Variant] = {
    "spac_bl": Variant(
        "spac", "boundary_layer", 0.05, "SPAC + boundary layer",
        "a boundary layer Φ = 0.05 (sat(s/Φ) in place of sgn(s))",
    ),
    "spac_leak": Variant(
        "spac", "leakage", 0.01, "SPAC + σ-leakage",
        "σ-leakage σ = 0.01 in eq. (21): dφ̂/dt = (γ/2) Σ s_i² ‖h_i‖² − σγφ̂",
    ),
    "spac_ff": Variant(
        "spac", "feedforward", True, "SPAC + feed-forward",
        "the nominal model's feed-forward F̂ = D̂(q̈_d + Λė) + Ĉ(q̇_d + Λe) added to eq. (20), "
        "the model TSMC has",
    ),
    "spac_k10": Variant(
        "spac", "K", 1000.0, "SPAC, K × 10",
        "K × 10 = 1000: the paper's B = R(θ) gᵀ(0) has no 1/r (r = 0.1 m), so its K = 100 "
        "may be 1000 in physical units",
    ),
    "tsmc_aw": Variant(
        "tsmc", "anti_windup", True, "TSMC + anti-windup",
        "conditional integration (anti-windup): the integral frozen while a wheel saturates",
    ),
    "tsmc_rf": Variant(
        "tsmc", "reaching_free", True, "TSMC, reaching-free",
        "the reaching-free integral of Utkin & Shi: I(0) = −(ė(0) + Λe(0))/Λ_I, so σ(0) = 0",
    ),
    "tsmc_ksw": Variant(
        "tsmc", "k_sw", TSMC_KSW, f"TSMC, k_sw = {TSMC_KSW:g} N",
        f"k_sw = {TSMC_KSW:g} N in place of 0.7 N, sized to the uncertainty bound of F → 1.5F",
    ),
}  # fmt: skip
"""label → the variant, run beside each scenario's controllers."""
FAST = {"A": ("spac", "tsmc")}
"""``--check --fast``: the scenarios and controller labels recomputed."""
KEYS = metric_names(
    (
        "position_rmse_after_settle",
        "position_max_error_after_settle",
        "heading_rmse_after_settle",
        "convergence_time",
        "convergence_time_bands",
        "convergence_bands",
        "iae",
        "chattering_v_per_s",
        "chattering_T_per_s",
        "chattering_T_hp_rms",
        "chattering_v_hp_rms",
        "chattering_cutoff_hz",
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
