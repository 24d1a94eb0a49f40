"""Signal measures behind the metrics: settling per band, IAE, chattering amplitude.

- :data:`SETTLE_BANDS`: the bands of ``convergence_time_bands`` (2–10 cm around the 5 cm of the
  map's "faster" claim), so that a verdict can be shown per band.
- :func:`position_iae`: ∫‖e_xy‖ dt over a window (the whole run by default) [m s].
- :func:`applied_generalized_force`: the generalized force the motors actually exerted,
  T = B(θ) τ with τ the recorded axle torques (after the battery's clip, the delay and the
  motor's own dynamics), not the T a controller requested.
- :func:`highpass_rms`: a chattering **amplitude**: the RMS, over t ≥ ``t_from``, of the
  signal passed through a 2nd-order Butterworth high-pass at :data:`CHATTER_CUTOFF_HZ`
  (causal, scipy's second-order sections). Its gain is |H(f)|² = 1 / (1 + (f_c/f)⁴): a
  component at the reference's 0.08 Hz (the 0.5 rad/s circle) is kept with the factor
  (0.08/5)² = 2.6·10⁻⁴, a switching component at ≥ 50 Hz with ≥ 0.99995; so the measure is the
  amplitude of what the input does beyond following the reference. Total variation per second
  (the map's present measure) grows with the sample rate for the same amplitude; this does
  not. Caveat: Λ = 45 1/s puts the sliding surface's pole at 7.2 Hz, above the cutoff, so a
  correction still decaying after settling counts as chattering.
"""

# ruff: noqa: E741  (``l`` is the paper's symbol for the wheel distance)
from __future__ import annotations

import math
from typing import TypedDict

import numpy as np
from scipy import signal

from omni_mj.experiment.results import RunResult
from omni_mj.robot import constants as c

__all__ = [
    "CHATTER_CUTOFF_HZ",
    "CONVERGENCE_BAND",
    "SETTLE_BANDS",
    "WARM_UP_S",
    "applied_generalized_force",
    "chattering_amplitudes",
    "convergence_time",
    "highpass_rms",
    "position_iae",
    "settle_times",
]

SETTLE_BANDS = (0.02, 0.03, 0.05, 0.07, 0.10)
"""‖e_xy‖ bands [m] of the settling time per band (the map's claim uses 0.05)."""
CHATTER_CUTOFF_HZ = 5.0
"""High-pass cutoff of the chattering amplitude [Hz]: 63× the reference's 0.0796 Hz and below
the Nyquist frequency of the slowest control period of the map (5 ms: 100 Hz)."""
WARM_UP_S = 1.0
"""The filter starts this long before the window [s] (≥ 20 of its time constants,
1 / (ζ ω_c) = 45 ms at 5 Hz), so its start-up transient has died out inside the window."""


def position_iae(
    t: np.ndarray, e: np.ndarray, dt: float, t_from: float = -math.inf, t_to: float = math.inf
) -> float:
    """Integral of the absolute position error ∫‖e_xy‖ dt over ``t_from ≤ t < t_to`` [m s]
    (rectangle rule: each sample holds for its control period ``dt`` [s]; NaN if no sample).

    Args:
        t: Sample times [s], shape (N,).
        e: Tracking errors q_d − q, shape (N, 3) (x, y used).
        dt: Control period [s].
    """
    t, e = np.asarray(t, dtype=float), np.asarray(e, dtype=float)
    keep = (t >= t_from) & (t < t_to)
    if not np.any(keep):
        return math.nan
    return float(np.sum(np.linalg.norm(e[keep, :2], axis=1)) * dt)


def applied_generalized_force(
    theta: np.ndarray,
    torque: np.ndarray,
    *,
    l: float = c.WHEEL_DISTANCE,
    alpha: np.ndarray = c.WHEEL_ANGLES,
    r: float = c.WHEEL_RADIUS,
) -> np.ndarray:
    """T = B(θ) τ = gᵀ(θ) τ / r per sample, B as :func:`omni_mj.robot.kinematics.B`.

    Args:
        theta: Heading [rad], shape (N,).
        torque: Axle torques the motors produced [N m], shape (N, k).
        l, alpha, r: Wheel distance [m], wheel angles [rad] (k,), wheel radius [m].

    Returns:
        [T_x, T_y, M] [N, N, N m], shape (N, 3) (NaN rows where a torque is NaN).
    """
    theta = np.asarray(theta, dtype=float)[:, None]
    tau = np.asarray(torque, dtype=float)
    ang = np.asarray(alpha, dtype=float)[None, :] + theta
    return np.stack(
        [
            np.sum(-np.sin(ang) * tau, axis=1) / r,
            np.sum(np.cos(ang) * tau, axis=1) / r,
            float(l) * np.sum(tau, axis=1) / r,
        ],
        axis=1,
    )


def highpass_rms(
    t: np.ndarray,
    x: np.ndarray,
    dt: float,
    t_from: float = -math.inf,
    cutoff_hz: float = CHATTER_CUTOFF_HZ,
) -> float:
    """RMS over t ≥ ``t_from`` of ``x`` high-passed (2nd-order Butterworth, causal).

    The filter runs from :data:`WARM_UP_S` before the window (or the first sample), started in
    its steady state for the first sample's value, so a constant signal gives exactly 0.

    Args:
        t: Sample times [s], shape (N,), uniform with spacing ``dt``.
        x: The signal, shape (N,) or (N, m); for m columns the RMS is over every sample of every
            column (the four wheel voltages: the RMS per wheel, averaged in the square).
        dt: Sample spacing [s] (the control period).
        t_from: Start of the window [s].
        cutoff_hz: The cutoff [Hz]; it must lie below the Nyquist frequency 1/(2 dt).

    Returns:
        The RMS in x's units; NaN if the window is empty or a sample in the filtered span is
        not finite (e.g. a torque MuJoCo could not report).

    Example: ±a switching at ≥ f₀ has its power at f ≥ f₀, kept with |H|² ≥ 1 − (f_c/f₀)⁴
    (the digital filter keeps at least as much: the bilinear map raises every frequency), so
    its RMS lies in [a √(1 − (f_c/f₀)⁴), a]; a sinusoid of amplitude A at f ≪ f_c gives
    A/√2 · (f/f_c)² / √(1 + (f/f_c)⁴).
    """
    fs = 1.0 / float(dt)
    if not 0 < cutoff_hz < fs / 2:
        raise ValueError(f"cutoff {cutoff_hz} Hz must lie in (0, {fs / 2:g}) Hz at dt = {dt} s")
    t, x = np.asarray(t, dtype=float), np.asarray(x, dtype=float)
    x2 = x.reshape(x.shape[0], -1)
    start = t >= t_from - WARM_UP_S
    window = t[start] >= t_from
    seg = x2[start]
    if not np.any(window) or not np.all(np.isfinite(seg)):
        return math.nan
    sos = signal.butter(2, cutoff_hz, btype="highpass", fs=fs, output="sos")
    zi = signal.sosfilt_zi(sos)[:, :, None] * seg[0][None, None, :]
    y, _ = signal.sosfilt(sos, seg, axis=0, zi=zi)
    return float(np.sqrt(np.mean(y[window] ** 2)))


CONVERGENCE_BAND = 0.05
"""‖e_xy‖ band [m] for the convergence time: 5 cm, half the wheel radius."""


def convergence_time(t: np.ndarray, pos_error: np.ndarray, band: float = CONVERGENCE_BAND) -> float:
    """First time after which ‖e_xy‖ stays below ``band`` to the end of the run (NaN if never)."""
    outside = np.nonzero(pos_error >= band)[0]
    if outside.size == 0:
        return float(t[0]) if t.size else float("nan")
    last = outside[-1]
    return float(t[last + 1]) if last + 1 < t.size else float("nan")


def settle_times(
    t: np.ndarray, pos_error: np.ndarray, bands: tuple[float, ...] = SETTLE_BANDS
) -> tuple[float, ...]:
    """:func:`convergence_time` for each band [s] (NaN: never within the run, a censored time).

    Args:
        t: Sample times [s], shape (N,).
        pos_error: ‖e_xy‖ [m], shape (N,).
        bands: Bands [m].
    """
    return tuple(convergence_time(t, pos_error, band) for band in bands)


class ChatteringAmplitudes(TypedDict):
    """The chattering fields of :class:`~omni_mj.experiment.metrics.RunMetrics`."""

    chattering_T_hp_rms: tuple[float, float, float]
    chattering_v_hp_rms: float
    chattering_cutoff_hz: float


def chattering_amplitudes(run: RunResult, settle_time: float) -> ChatteringAmplitudes:
    """The run's chattering amplitudes after ``settle_time`` [s]: ``chattering_T_hp_rms`` (the
    applied T's axes [N, N, N m]), ``chattering_v_hp_rms`` (the wheel voltages [V]) and the
    cutoff; NaN where the run is too short or the cutoff above its Nyquist frequency."""
    dt = run.control_period
    ok = run.n_steps > 1 and 0 < CHATTER_CUTOFF_HZ < 0.5 / dt
    T = applied_generalized_force(run.q[:, 2], run.torque) if ok else None

    def rms(x: np.ndarray | None) -> float:
        return highpass_rms(run.t, x, dt, settle_time) if x is not None else math.nan

    tx, ty, tt = (rms(T[:, i] if T is not None else None) for i in range(3))
    return {
        "chattering_T_hp_rms": (tx, ty, tt),
        "chattering_v_hp_rms": rms(run.voltage if ok else None),
        "chattering_cutoff_hz": CHATTER_CUTOFF_HZ,
    }
