"""The groups of :class:`~omni_mj.experiment.metrics.RunMetrics` fields that each part of
:func:`~omni_mj.experiment.metrics.compute_metrics` computes, typed (field names and types as in
``RunMetrics``), so that the parts unpacked into ``RunMetrics`` are checked field by field."""

from __future__ import annotations

from typing import TypedDict


class Tracking(TypedDict):
    """Tracking errors: :func:`~omni_mj.experiment.metrics.compute_metrics`'s first group."""

    position_rmse: float
    position_rmse_after_settle: float
    position_rmse_last_half: float
    heading_rmse: float
    heading_rmse_after_settle: float
    position_max_error_after_settle: float
    heading_max_error_after_settle: float
    convergence_time: float
    convergence_band: float
    convergence_time_bands: tuple[float, ...]
    convergence_bands: tuple[float, ...]
    iae: float
    ise: float
    itae: float


class Effort(TypedDict):
    """Control effort, energy, chattering and saturation."""

    control_effort_v2s: float
    electrical_energy_j: float
    chattering_v_per_s: float
    chattering_T_per_s: tuple[float, float, float]
    saturation_fraction: float
    saturation_fraction_after_settle: float


class Slip(TypedDict):
    """Wheel slip."""

    slip_fraction_before_settle: float
    slip_fraction_after_settle: float
    slip_threshold: float
    slip_rms_per_wheel: tuple[float, ...]
    slip_fraction_per_wheel: tuple[float, ...]


class Contact(TypedDict):
    """Wheels off the floor and the chassis' tilt."""

    wheel_off_floor_fraction: float
    wheel_off_floor_fraction_after_settle: float
    max_tilt_deg: float
    max_tilt_after_settle_deg: float


class Adaptation(TypedDict, total=False):
    """‖s‖ against the bound of eq. (31), and φ̂ (each only when the law logs it)."""

    s_norm_max_after_settle: float
    s_norm_rms_after_settle: float
    s_norm_bound: float
    s_bound_fraction_after_settle: float
    phi_hat_final: float
    phi_hat_growth_last_half: float
