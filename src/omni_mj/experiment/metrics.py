"""Metrics of a run, computed from its :class:`~omni_mj.experiment.results.RunResult` alone.

:func:`compute_metrics` returns a :class:`RunMetrics` (units in each field's docstring); its
:meth:`~RunMetrics.as_dict` is the run's entry of ``metrics.json``, and consumers that pick metrics
by name check the names with :func:`metric_names`. Deterministic metrics (same config + seed ⇒
identical numbers) are kept apart from timing metrics (wall-clock), which go to ``timing.json``.
Integrals use the rectangle rule over the logged control steps (the inputs are piecewise
constant over each period).

Definitions: IAE, ISE, ITAE integrate the position error ‖e_xy‖ [m]; ``chattering_v_per_s`` is
the total variation of the four wheel voltages, summed over the wheels, per second after the
settling time [V/s]; ``chattering_T_per_s`` the same per axis of the generalized force T
[N/s, N/s, N m/s] (the paper's Figs. 3 and 5 show T). Its amplitude counterparts
``chattering_T_hp_rms`` and ``chattering_v_hp_rms`` are the RMS after settling of the
*applied* T (B(θ) times the motors' recorded torques) and of the applied wheel voltages,
high-passed at ``chattering_cutoff_hz`` (:mod:`omni_mj.experiment.signals`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from omni_mj.errors import ConfigError
from omni_mj.experiment import metric_parts as parts
from omni_mj.experiment.metric_fields import field_values
from omni_mj.experiment.results import RunResult, Status
from omni_mj.experiment.signals import (
    CONVERGENCE_BAND,
    SETTLE_BANDS,
    chattering_amplitudes,
    convergence_time,
    position_iae,
    settle_times,
)


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x**2))) if x.size else float("nan")


def _max(x: np.ndarray) -> float:
    return float(np.max(x)) if x.size else float("nan")


def position_rmse(t: np.ndarray, e: np.ndarray, t_from: float = -np.inf) -> float:
    """RMS of the position error ‖e_xy‖ [m] over the samples with ``t ≥ t_from`` (NaN if none).

    Args:
        t: Sample times [s], shape (N,).
        e: Tracking errors ``q_d − q``, shape (N, 3).
        t_from: Start of the window [s].
    """
    e = np.asarray(e)
    return _rms(np.linalg.norm(e[np.asarray(t) >= t_from, :2], axis=1))


def sliding_bound(K: ArrayLike, n: int = 3) -> float:
    """The paper's ultimate bound ‖s‖ ≤ √(n / (2 K_min)) (eq. 31; DESIGN §4)."""
    return math.sqrt(n / (2.0 * float(np.min(K))))


@dataclasses.dataclass(frozen=True)
class RunMetrics:
    """The deterministic metrics of one controller's run: one entry of ``metrics.json``.

    NaN where a quantity is undefined (e.g. a run that stopped before the settling time);
    ``None`` where the controller has no such signal (no sliding variable, no φ̂): those fields
    are left out of :meth:`as_dict`. "After settling" means t ≥ ``settle_time``.
    """

    type: str
    """Controller type (its registry name, e.g. ``"spac"``; ``""`` if not given)."""
    status: Status
    """``"completed"``, ``"diverged"``, ``"failed"`` or ``"interrupted"``."""
    reason: str
    """Why the run stopped early (``""`` when completed)."""
    t_end: float
    """End of the last control period run [s]."""
    settle_time: float
    """Start of the "after settling" window [s]."""
    position_rmse: float
    """RMS of ‖e_xy‖ over the whole run [m]."""
    position_rmse_after_settle: float
    """RMS of ‖e_xy‖ after settling [m]."""
    position_rmse_last_half: float
    """RMS of ‖e_xy‖ over the second half of the run, t ≥ t_end / 2 [m] (the steady state)."""
    heading_rmse: float
    """RMS of |e_θ| over the whole run [rad]."""
    heading_rmse_after_settle: float
    """RMS of |e_θ| after settling [rad]."""
    position_max_error_after_settle: float
    """Max ‖e_xy‖ after settling [m]."""
    heading_max_error_after_settle: float
    """Max |e_θ| after settling [rad]."""
    convergence_time: float
    """First time after which ‖e_xy‖ stays below ``convergence_band`` [s] (NaN: never)."""
    convergence_band: float
    """‖e_xy‖ band of ``convergence_time`` [m]."""
    convergence_time_bands: tuple[float, ...]
    """``convergence_time`` for each band of ``convergence_bands`` [s] (NaN: never)."""
    convergence_bands: tuple[float, ...]
    """The bands of ``convergence_time_bands`` [m] (``signals.SETTLE_BANDS``)."""
    iae: float
    """∫‖e_xy‖ dt [m s]."""
    ise: float
    """∫‖e_xy‖² dt [m² s]."""
    itae: float
    """∫t ‖e_xy‖ dt [m s²]."""
    control_effort_v2s: float
    """∫Σ_k V_k² dt over the four wheels [V² s]."""
    electrical_energy_j: float
    """∫Σ_k V_k I_k dt over the four wheels [J]."""
    chattering_v_per_s: float
    """Total variation of the wheel voltages, summed over the wheels, per second after
    settling [V/s]."""
    chattering_T_per_s: tuple[float, float, float]  # noqa: N815 - T is the paper's symbol
    """Total variation per second after settling of each axis of the generalized force T
    [N/s, N/s, N m/s] (NaN if the controller logs no T)."""
    chattering_T_hp_rms: tuple[float, float, float]  # noqa: N815 - T is the paper's symbol
    """RMS after settling of each axis of the *applied* generalized force B(θ) τ (τ: the motors'
    recorded axle torques), high-passed at ``chattering_cutoff_hz`` [N, N, N m] (NaN: a torque
    not recorded in the filtered span)."""
    chattering_v_hp_rms: float
    """RMS after settling of the applied wheel voltages high-passed at ``chattering_cutoff_hz``,
    over the four wheels [V]."""
    chattering_cutoff_hz: float
    """Cutoff of the 2nd-order Butterworth high-pass of the two amplitudes above [Hz]."""
    saturation_fraction: float
    """Fraction of wheel-steps whose voltage was clipped to the battery [-]."""
    saturation_fraction_after_settle: float
    """The same after settling [-]."""
    slip_threshold: float
    """Slip speed counted as slipping [m/s]."""
    slip_rms_per_wheel: tuple[float, ...]
    """RMS slip speed per wheel [m/s], shape (4,)."""
    slip_fraction_per_wheel: tuple[float, ...]
    """Fraction of steps with |slip| > ``slip_threshold`` per wheel [-], shape (4,)."""
    slip_fraction_before_settle: float
    """Fraction of wheel-steps with |slip| > ``slip_threshold`` before settling, t < settle_time
    (the first seconds, where the transient asks most of the contact) [-] (NaN if none)."""
    slip_fraction_after_settle: float
    """The same after settling, t ≥ settle_time [-] (NaN if none)."""
    wheel_off_floor_fraction: float
    """Fraction of steps with at least one wheel off the floor (its contact sensor reads no
    contact) over the whole run [-] (NaN: contact not recorded; 0 for the ode plant)."""
    wheel_off_floor_fraction_after_settle: float
    """The same after settling [-]."""
    max_tilt_deg: float
    """Max chassis tilt (base z axis against the vertical) over the whole run [deg]
    (NaN: not recorded; 0 for the ode plant)."""
    max_tilt_after_settle_deg: float
    """The same after settling [deg]."""
    s_norm_max_after_settle: float | None = None
    """Max ‖s‖ of the sliding variable after settling (None: no ``s``)."""
    s_norm_rms_after_settle: float | None = None
    """RMS ‖s‖ after settling (None: no ``s``)."""
    s_norm_bound: float | None = None
    """The ultimate bound √(n / (2 K_min)) of eq. (31) (None: no ``s`` or no gain ``K``)."""
    s_bound_fraction_after_settle: float | None = None
    """Fraction of steps after settling with ‖s‖ within ``s_norm_bound`` [-] (None: no bound)."""
    phi_hat_final: float | None = None
    """φ̂ at the end of the run (None: the controller has no φ̂)."""
    phi_hat_growth_last_half: float | None = None
    """Growth of φ̂ over the second half of the run relative to φ̂ at its middle,
    (φ̂(end) − φ̂(t_end/2)) / max(φ̂(t_end/2), 1) [-]; ≤ 0.01 means levelled off (None: no φ̂)."""

    def as_dict(self) -> dict[str, Any]:
        """The ``metrics.json`` entry: every field, without those that are None."""
        return {
            f.name: list(v) if isinstance(v, tuple) else v
            for f in dataclasses.fields(self)
            if (v := getattr(self, f.name)) is not None
        }

    @classmethod
    def from_dict(cls, entry: Mapping[str, object]) -> RunMetrics:
        """The inverse of :meth:`as_dict`, also for an entry that keeps some fields
        (``claims.json``): :func:`~omni_mj.experiment.metric_fields.field_values` (null or left
        out reads as NaN, or None where optional; a key or a value that does not fit raises
        ConfigError)."""
        return cls(**field_values(cls, entry))


METRIC_NAMES = tuple(f.name for f in dataclasses.fields(RunMetrics))
"""Names of the :class:`RunMetrics` fields (the keys of a ``metrics.json`` entry)."""


def metric_names(names: Iterable[str], *, field: str = "metrics") -> tuple[str, ...]:
    """``names`` as a tuple, each checked to be a :class:`RunMetrics` field.

    Every consumer that selects metrics by name (sweep tables and figures, the report's numbers)
    checks them here.

    Raises:
        ConfigError: A name that is not a metric, naming ``field`` and the allowed names.
    """
    names = tuple(names)
    unknown = [n for n in names if n not in METRIC_NAMES]
    if unknown:
        raise ConfigError(f"{field} must be names from {list(METRIC_NAMES)}, got {unknown!r}")
    return names


def _t_end(run: RunResult) -> float:
    """End of the last control period run [s] (0 for a run without steps)."""
    return float(run.t[-1] + run.control_period) if run.n_steps else 0.0


def _after_settle_window(run: RunResult, settle_time: float) -> tuple[np.ndarray, float]:
    """Mask of the samples after settling, and the window's span [s] (NaN if empty)."""
    after = run.t >= settle_time
    t_after = run.t[after]
    span = float(t_after[-1] - t_after[0] + run.control_period) if t_after.size else math.nan
    return after, span


def _tracking(run: RunResult, settle_time: float, after: np.ndarray) -> parts.Tracking:
    """Errors, convergence time and the error integrals (IAE, ISE, ITAE)."""
    dt, e = run.control_period, run.e
    pos = np.linalg.norm(e[:, :2], axis=1)
    head = np.abs(e[:, 2])
    return {
        "position_rmse": position_rmse(run.t, e),
        "position_rmse_after_settle": position_rmse(run.t, e, settle_time),
        "position_rmse_last_half": position_rmse(run.t, e, _t_end(run) / 2),
        "heading_rmse": _rms(head),
        "heading_rmse_after_settle": _rms(head[after]),
        "position_max_error_after_settle": _max(pos[after]),
        "heading_max_error_after_settle": _max(head[after]),
        "convergence_time": convergence_time(run.t, pos),
        "convergence_band": CONVERGENCE_BAND,
        "convergence_time_bands": settle_times(run.t, pos),
        "convergence_bands": SETTLE_BANDS,
        "iae": position_iae(run.t, e, dt) if run.n_steps else 0.0,
        "ise": float(np.sum(pos**2) * dt),
        "itae": float(np.sum(run.t * pos) * dt),
    }


def saturated_wheel_steps(run: RunResult) -> np.ndarray:
    """Per wheel-step: was the voltage clipped to the battery? Shape (N, 4).

    The one saturation definition of the testbed: ``saturation_fraction_after_settle`` is the
    mean of this over t ≥ settle_time (the fraction of wheel-steps after settling), and the
    figures and report tables quote that same fraction.
    """
    vs = np.asarray(run.supply_voltage, dtype=float)
    if run.n_steps and np.all(np.isfinite(vs)):  # clipped by the battery during the period
        return np.abs(run.voltage) >= vs[:, None] * (1.0 - 1e-12)
    # a run made by hand without the battery voltage: the controller's own flags
    return np.asarray(run.diagnostics.get("saturated", np.zeros_like(run.voltage, dtype=bool)))


def _effort(run: RunResult, after: np.ndarray, span: float) -> parts.Effort:
    """Control effort, energy, chattering (of V and of T) and saturation."""
    dt, volts = run.control_period, run.voltage
    several = int(np.count_nonzero(after)) > 1
    T = run.diagnostics.get("T")
    saturated = saturated_wheel_steps(run)

    def chattering_T(i: int) -> float:  # noqa: N802 - T is the paper's symbol
        return (
            float(np.abs(np.diff(T[after][:, i])).sum() / span)
            if T is not None and several
            else math.nan
        )

    return {
        "control_effort_v2s": float(np.sum(volts**2) * dt),
        "electrical_energy_j": float(np.sum(volts * run.current) * dt),
        "chattering_v_per_s": float(np.abs(np.diff(volts[after], axis=0)).sum() / span)
        if several
        else math.nan,
        "chattering_T_per_s": (chattering_T(0), chattering_T(1), chattering_T(2)),
        "saturation_fraction": float(saturated.mean()) if saturated.size else 0.0,
        "saturation_fraction_after_settle": float(saturated[after].mean())
        if np.any(after)
        else math.nan,
    }


def _slip(run: RunResult, slip_threshold: float, after: np.ndarray) -> parts.Slip:
    """RMS slip speed and the fraction of steps slipping, per wheel; the fraction of
    wheel-steps slipping before and after settling."""
    wheels = range(run.slip.shape[1])
    slipping = np.abs(run.slip) > slip_threshold

    def fraction(mask: np.ndarray) -> float:
        return float(slipping[mask].mean()) if slipping[mask].size else math.nan

    return {
        "slip_fraction_before_settle": fraction(~after),
        "slip_fraction_after_settle": fraction(after),
        "slip_threshold": slip_threshold,
        "slip_rms_per_wheel": tuple(_rms(run.slip[:, k]) for k in wheels),
        "slip_fraction_per_wheel": tuple(
            float(np.mean(slipping[:, k])) if run.n_steps else math.nan for k in wheels
        ),
    }


def _contact(run: RunResult, after: np.ndarray) -> parts.Contact:
    """How often a wheel left the floor, and how far the chassis tilted."""
    contact = np.asarray(run.wheel_contact, dtype=float)
    known = run.n_steps > 0 and bool(np.all(np.isfinite(contact)))
    off = np.asarray((contact < 0.5).any(axis=1))
    tilt = np.degrees(np.asarray(run.tilt, dtype=float))

    def fraction(mask: np.ndarray) -> float:
        return float(off[mask].mean()) if known and np.any(mask) else math.nan

    return {
        "wheel_off_floor_fraction": fraction(np.ones(run.n_steps, dtype=bool)),
        "wheel_off_floor_fraction_after_settle": fraction(after),
        "max_tilt_deg": _max(tilt),
        "max_tilt_after_settle_deg": _max(tilt[after]),
    }


def _adaptation(run: RunResult, after: np.ndarray, gains: object) -> parts.Adaptation:
    """‖s‖ after settling against the eq. (31) bound, and the final φ̂ (what the law logs)."""
    m: parts.Adaptation = {}
    if "s" in run.diagnostics:
        s_norm = np.linalg.norm(run.diagnostics["s"], axis=1)
        m["s_norm_max_after_settle"] = _max(s_norm[after])
        m["s_norm_rms_after_settle"] = _rms(s_norm[after])
        K = getattr(gains, "K", None)
        if K is not None:
            bound = sliding_bound(K)
            m["s_norm_bound"] = bound
            m["s_bound_fraction_after_settle"] = (
                float(np.mean(s_norm[after] <= bound)) if np.any(after) else math.nan
            )
    if "phi_hat" in run.diagnostics:
        phi = np.asarray(run.diagnostics["phi_hat"], dtype=float)
        m["phi_hat_final"] = float(phi[-1])
        half = min(int(np.searchsorted(run.t, _t_end(run) / 2)), phi.size - 1)
        mid = float(phi[half]) if phi.size else math.nan
        m["phi_hat_growth_last_half"] = (float(phi[-1]) - mid) / max(mid, 1.0)
    return m


def compute_metrics(
    run: RunResult,
    *,
    settle_time: float,
    slip_threshold: float,
    gains: object = None,
    controller_type: str = "",
) -> RunMetrics:
    """Tracking, effort, smoothness, saturation, slip, contact and adaptation metrics of a run.

    Args:
        run: The run.
        settle_time: Metrics "after settling" use t ≥ settle_time [s].
        slip_threshold: Slip speed counted as slipping [m/s].
        gains: The controller's gains (for the ‖s‖ bound when it has ``K``).
        controller_type: The controller's type, kept in :attr:`RunMetrics.type`.

    Returns:
        The metrics (NaN where a quantity is undefined, e.g. a run that stopped before
        ``settle_time``).
    """
    after, span = _after_settle_window(run, settle_time)
    return RunMetrics(
        type=controller_type,
        status=run.status,
        reason=run.reason,
        t_end=_t_end(run),
        settle_time=settle_time,
        **_tracking(run, settle_time, after),
        **_effort(run, after, span),
        **chattering_amplitudes(run, settle_time),
        **_slip(run, slip_threshold, after),
        **_contact(run, after),
        **_adaptation(run, after, gains),
    )


def timing_metrics(run: RunResult) -> dict[str, float]:
    """Wall-clock metrics (they vary from run to run; kept out of ``metrics.json``)."""
    sim = float(run.n_steps * run.control_period)
    return {
        "controller_compute_us_mean": float(np.mean(run.compute_us))
        if run.n_steps
        else float("nan"),
        "controller_compute_us_median": float(np.median(run.compute_us))
        if run.n_steps
        else float("nan"),
        "wall_time_s": run.wall_time,
        "sim_time_s": sim,
        "sim_to_wall_ratio": sim / run.wall_time if run.wall_time > 0 else float("nan"),
    }
