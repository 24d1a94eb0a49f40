"""Metrics of a run, computed from its :class:`~omni_mj.experiment.results.RunResult` alone.

Deterministic metrics (same config + seed ⇒ identical numbers) are kept apart from timing
metrics (wall-clock), which go to ``timing.json``. Integrals use the rectangle rule over the
logged control steps (the inputs are piecewise constant over each period).

Definitions: IAE, ISE, ITAE integrate the position error ‖e_xy‖ [m]; ``chattering_v_per_s`` is
the total variation of the four wheel voltages, summed over the wheels, per second after the
settling time [V/s]; ``chattering_T_per_s`` the same per axis of the generalized force T
[N/s, N/s, N m/s] (the paper's Figs. 3 and 5 show T).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from omni_mj.experiment.results import RunResult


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


CONVERGENCE_BAND = 0.05
"""‖e_xy‖ band [m] for the convergence time: 5 cm, half the wheel radius."""


def convergence_time(t: np.ndarray, pos_error: np.ndarray, band: float = CONVERGENCE_BAND) -> float:
    """First time after which ‖e_xy‖ stays below ``band`` to the end of the run (NaN if never)."""
    outside = np.nonzero(pos_error >= band)[0]
    if outside.size == 0:
        return float(t[0]) if t.size else float("nan")
    last = outside[-1]
    return float(t[last + 1]) if last + 1 < t.size else float("nan")


def sliding_bound(K: Any, n: int = 3) -> float:
    """The paper's ultimate bound ‖s‖ ≤ √(n / (2 K_min)) (eq. 31; DESIGN §4)."""
    return math.sqrt(n / (2.0 * float(np.min(K))))


def compute_metrics(
    run: RunResult,
    *,
    settle_time: float,
    slip_threshold: float,
    gains: Any = None,
) -> dict[str, Any]:
    """Tracking, effort, smoothness, saturation, slip and adaptation metrics of one run.

    Args:
        run: The run.
        settle_time: Metrics "after settling" use t ≥ settle_time [s].
        slip_threshold: Slip speed counted as slipping [m/s].
        gains: The controller's gains (for the ‖s‖ bound when it has ``K``).

    Returns:
        A JSON-serialisable dict (NaN where a quantity is undefined, e.g. a run that stopped
        before ``settle_time``).
    """
    dt = run.control_period
    e = run.e
    pos = np.linalg.norm(e[:, :2], axis=1)
    head = np.abs(e[:, 2])
    after = run.t >= settle_time
    t_after = run.t[after]
    span = float(t_after[-1] - t_after[0] + dt) if t_after.size else float("nan")
    volts = run.voltage
    chatter = (
        float(np.abs(np.diff(volts[after], axis=0)).sum() / span)
        if t_after.size > 1
        else float("nan")
    )
    T = run.diagnostics.get("T")
    t_chatter = (
        [float(np.abs(np.diff(T[after][:, i])).sum() / span) for i in range(3)]
        if T is not None and t_after.size > 1
        else [float("nan")] * 3
    )
    vs = np.asarray(run.supply_voltage, dtype=float)
    if run.n_steps and np.all(np.isfinite(vs)):  # clipped by the battery during the period
        saturated = np.abs(volts) >= vs[:, None] * (1.0 - 1e-12)
    else:  # a run made by hand without the battery voltage: the controller's own flags
        saturated = np.asarray(run.diagnostics.get("saturated", np.zeros_like(volts, dtype=bool)))
    s_norm = np.linalg.norm(run.diagnostics["s"], axis=1) if "s" in run.diagnostics else None
    m: dict[str, Any] = {
        "status": run.status,
        "reason": run.reason,
        "t_end": float(run.t[-1] + dt) if run.n_steps else 0.0,
        "settle_time": settle_time,
        "position_rmse": position_rmse(run.t, e),
        "position_rmse_after_settle": position_rmse(run.t, e, settle_time),
        "heading_rmse": _rms(head),
        "heading_rmse_after_settle": _rms(head[after]),
        "position_max_error_after_settle": _max(pos[after]),
        "heading_max_error_after_settle": _max(head[after]),
        "convergence_time": convergence_time(run.t, pos),
        "convergence_band": CONVERGENCE_BAND,
        "iae": float(np.sum(pos) * dt),
        "ise": float(np.sum(pos**2) * dt),
        "itae": float(np.sum(run.t * pos) * dt),
        "control_effort_v2s": float(np.sum(volts**2) * dt),
        "electrical_energy_j": float(np.sum(volts * run.current) * dt),
        "chattering_v_per_s": chatter,
        "chattering_T_per_s": t_chatter,
        "saturation_fraction": float(saturated.mean()) if saturated.size else 0.0,
        "saturation_fraction_after_settle": float(saturated[after].mean())
        if t_after.size
        else float("nan"),
        "slip_threshold": slip_threshold,
        "slip_rms_per_wheel": [_rms(run.slip[:, k]) for k in range(run.slip.shape[1])],
        "slip_fraction_per_wheel": [
            float(np.mean(np.abs(run.slip[:, k]) > slip_threshold))
            for k in range(run.slip.shape[1])
        ],
    }
    if s_norm is not None:
        m["s_norm_max_after_settle"] = _max(s_norm[after])
        m["s_norm_rms_after_settle"] = _rms(s_norm[after])
        K = getattr(gains, "K", None)
        if K is not None:
            bound = sliding_bound(K)
            m["s_norm_bound"] = bound
            m["s_bound_fraction_after_settle"] = (
                float(np.mean(s_norm[after] <= bound)) if t_after.size else float("nan")
            )
    if "phi_hat" in run.diagnostics:
        m["phi_hat_final"] = float(np.asarray(run.diagnostics["phi_hat"])[-1])
    return m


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
