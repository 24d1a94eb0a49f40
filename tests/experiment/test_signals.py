"""Settling per band, IAE and the chattering amplitude against hand-derived values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from omni_mj.experiment.metrics import compute_metrics, settle_times
from omni_mj.experiment.signals import (
    CHATTER_CUTOFF_HZ,
    SETTLE_BANDS,
    applied_generalized_force,
    highpass_rms,
    position_iae,
)
from omni_mj.robot.kinematics import B

DT = 0.001
T = np.arange(20_000) * DT  # 20 s at 1 kHz, the map's runs
FC = CHATTER_CUTOFF_HZ


def _gain(f: float) -> float:
    """|H(f)| of the 2nd-order Butterworth high-pass: 1 / √(1 + (f_c/f)⁴)."""
    return 1 / math.sqrt(1 + (FC / f) ** 4)


def test_a_sinusoid_below_the_cutoff_is_attenuated_by_the_filter_gain():
    """A sin(2π f t) + offset: the RMS over whole periods is A/√2 · |H(f)|. At 0.5 Hz
    (a tenth of the cutoff) that is 0.0100 · A/√2; the digital filter and the 15 s window
    (7.5 periods) change it by < 1 %."""
    x = 3.0 * np.sin(2 * np.pi * 0.5 * T) + 1.0
    assert highpass_rms(T, x, DT, 5.0) == pytest.approx(3 / math.sqrt(2) * _gain(0.5), rel=0.01)


def test_the_reference_s_frequency_leaks_below_three_parts_in_ten_thousand():
    """The circle at 0.5 rad/s (0.0796 Hz): |H| = 2.5e-4; an RMS of at most 3e-4 · A/√2."""
    x = 3.0 * np.sin(0.5 * T) + 2.0
    assert highpass_rms(T, x, DT, 5.0) <= 3e-4 * 3 / math.sqrt(2)


@pytest.mark.parametrize("f0", [20.0, 50.0, 250.0, 500.0])
def test_bang_bang_of_amplitude_a_above_the_cutoff_gives_a(f0):
    """±a switching at f₀ (on a slow reference-like offset): its power lies at f ≥ f₀, kept
    with |H|² ≥ 1 − (f_c/f₀)⁴, so the RMS lies in [a √(1 − (f_c/f₀)⁴), a] (the offset adds at
    most 3e-4 of its own RMS in quadrature: the 1e-3 · a slack)."""
    a = 0.7
    square = a * np.where(np.floor(2 * f0 * T + 1e-9) % 2 == 0, 1.0, -1.0)
    x = square + 2.0 * np.sin(0.5 * T)
    got = highpass_rms(T, x, DT, 5.0)
    assert a * math.sqrt(1 - (FC / f0) ** 4) - 1e-3 * a <= got <= a * (1 + 1e-3)


def test_a_constant_gives_zero_and_columns_share_one_rms():
    assert highpass_rms(T, np.full(T.size, 24.0), DT, 5.0) == pytest.approx(0.0, abs=1e-9)
    wheels = np.zeros((T.size, 4))
    wheels[:, 1] = np.where(np.arange(T.size) % 2 == 0, 2.0, -2.0)  # ±2 V at 500 Hz, one wheel
    assert highpass_rms(T, wheels, DT, 5.0) == pytest.approx(math.sqrt(4.0 / 4), rel=1e-3)


def test_highpass_rms_refuses_a_cutoff_above_nyquist_and_reports_nan():
    with pytest.raises(ValueError, match="cutoff"):
        highpass_rms(T[:100], np.zeros(100), 0.005, cutoff_hz=150.0)
    x = np.zeros(T.size)
    x[4500] = math.nan  # t = 4.5 s
    assert math.isnan(highpass_rms(T, x, DT, 5.0))  # inside the filtered span (from 4 s)
    assert highpass_rms(T, x, DT, 10.0) == 0.0  # outside it (warm-up starts at 9 s)
    assert math.isnan(highpass_rms(T, np.zeros(T.size), DT, 30.0))  # empty window


def test_iae_of_a_constant_error_by_hand():
    e = np.tile([0.03, 0.04, 1.0], (10_000, 1))  # ‖e_xy‖ = 5 cm (θ is not counted)
    t = np.arange(10_000) * DT
    assert position_iae(t, e, DT) == pytest.approx(0.05 * 10.0)
    assert position_iae(t, e, DT, t_from=5.0) == pytest.approx(0.05 * 5.0)
    assert math.isnan(position_iae(t, e, DT, t_from=11.0))


def test_applied_generalized_force_is_b_times_the_torques():
    rng = np.random.default_rng(0)
    theta, tau = rng.uniform(-3, 3, 7), rng.normal(size=(7, 4))
    want = np.array([B(th) @ ta for th, ta in zip(theta, tau, strict=True)])
    assert applied_generalized_force(theta, tau) == pytest.approx(want, abs=1e-12)


def test_settle_times_per_band():
    """‖e‖ = 0.2 e^{-t}: it stays below b from t = ln(0.2 / b) on (the next sample)."""
    t = np.arange(10_000) * DT
    got = settle_times(t, 0.2 * np.exp(-t))
    want = [math.log(0.2 / b) for b in SETTLE_BANDS]
    assert got == pytest.approx(want, abs=2 * DT)
    assert math.isnan(settle_times(t, np.full(t.size, 0.5), (0.1,))[0])  # never: censored


def test_run_metrics_carry_the_new_measures():
    from tests.experiment.test_metrics import synthetic

    m = compute_metrics(synthetic(), settle_time=5.0, slip_threshold=0.005)
    assert len(m.convergence_time_bands) == len(m.convergence_bands) == len(SETTLE_BANDS)
    assert m.convergence_time_bands[2] == m.convergence_time  # the 5 cm band
    assert m.chattering_cutoff_hz == FC and m.chattering_v_hp_rms > 0
    assert all(math.isfinite(x) for x in m.chattering_T_hp_rms)
