"""Metrics against values computed by hand on synthetic runs."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from omni_mj.controllers.spac import SPACGains
from omni_mj.errors import ConfigError
from omni_mj.experiment import storage
from omni_mj.experiment.metrics import (
    METRIC_NAMES,
    RunMetrics,
    compute_metrics,
    convergence_time,
    metric_names,
    sliding_bound,
)
from omni_mj.experiment.results import RunResult

RA = 0.5  # armature resistance [Ω] of the synthetic motors (a round number: I = 2 V exactly)
KT_N = 0.5698  # Kt·n [N m/A] (Table I: 0.0259 × 22): torque ≠ current, so the two can't mix
VS = 24.0  # battery voltage [V]


def synthetic(n: int = 1000, dt: float = 0.01) -> RunResult:
    """10 s at 100 Hz; settling at t = 5 s splits it into two halves of 500 steps.

    e_x = −0.1 e^{-t}; e_θ = 0.02 sin(2π t) (10 whole periods, 5 after settling); wheel 1 a ±1 V
    square wave, wheel 2 at +24 V for t ∈ [7, 7.5) and −24 V for [7.5, 8) (the battery limit);
    motors at stall (I = V/Ra, τ = Kt n I); T = [t, ±0.5 square wave, 3]; ‖s‖ = 1 before
    settling, 0.3 for t ∈ [5, 8) and 1 for t ∈ [8, 10).
    """
    t = np.arange(n) * dt
    q_ref = np.zeros((n, 3))
    q_ref[:, 2] = 0.02 * np.sin(2 * np.pi * t)
    q = np.zeros((n, 3))
    q[:, 0] = 0.1 * np.exp(-t)  # e_x = -0.1 e^{-t}
    volts = np.zeros((n, 4))
    volts[:, 0] = np.where(np.arange(n) % 2 == 0, 1.0, -1.0)  # ±1 V square wave
    volts[700:750, 1] = VS
    volts[750:800, 1] = -VS
    current = volts / RA
    sat = np.zeros((n, 4), dtype=bool)  # the controller's own flags (used when Vs is unknown)
    sat[: n // 4, :] = True
    T = np.column_stack([t, np.where(np.arange(n) % 2 == 0, 0.5, -0.5), np.full(n, 3.0)])
    s = np.tile([0.6, 0.8, 0.0], (n, 1))  # ‖s‖ = 1
    s[500:800] = [0.18, 0.24, 0.0]  # ‖s‖ = 0.3
    z3, z4 = np.zeros((n, 3)), np.zeros((n, 4))
    return RunResult(
        controller="x", t=t, q=q, qdot=z3, q_ref=q_ref, qdot_ref=z3, qddot_ref=z3,
        wheel_speed=z4, voltage=volts, torque=KT_N * current, current=current, slip=z4 + 0.01,
        qpos=np.zeros((1, 7)), qpos_t=np.zeros(1),
        diagnostics={"s": s, "T": T, "saturated": sat, "phi_hat": np.linspace(0, 5, n)},
        compute_us=np.ones(n), control_period=dt, supply_voltage=np.full(n, VS),
    )  # fmt: skip


def test_metrics_by_hand():
    """Every number below follows from the synthetic signals by hand.

    Tolerances: rel=1e-12 where the metric is a finite sum of exactly known samples (only
    floating-point rounding, ~1e-16 per term over ≤ 4000 terms, separates it from the hand value);
    the integrals IAE/ISE/ITAE are compared with their continuous values with the rectangle rule's
    O(dt) error (dt = 0.01 s ⇒ ~1 %).
    """
    run = synthetic()
    m = compute_metrics(run, settle_time=5.0, slip_threshold=0.005, gains=SPACGains(K=(6, 8, 10)))
    pos = 0.1 * np.exp(-run.t)
    assert m.position_rmse == pytest.approx(np.sqrt(np.mean(pos**2)), rel=1e-12)
    assert m.position_max_error_after_settle == pytest.approx(0.1 * np.exp(-5.0), rel=1e-12)
    assert m.iae == pytest.approx(np.sum(pos) * 0.01, rel=1e-12)  # ≈ ∫0.1e^{-t} = 0.1
    assert m.iae == pytest.approx(0.1, rel=0.01)
    assert m.ise == pytest.approx(0.005, rel=0.02)  # ∫0.01 e^{-2t} = 0.005; rectangle rule +1 %
    assert m.itae == pytest.approx(0.1, rel=0.02)  # ∫0.1 t e^{-t} dt = 0.1 (1 − 11e^{-10})
    # Heading: mean of sin² over whole periods of N > 2 equally spaced samples is exactly 1/2,
    # so the RMS of 0.02 sin(2πt) is 0.02/√2, over the whole run and after settling; its peak
    # |e_θ| = 0.02 is sampled at t = 5.25 s (sin(2π·5.25) = 1 up to rounding).
    assert m.heading_rmse == pytest.approx(0.02 / np.sqrt(2), rel=1e-12)
    assert m.heading_rmse_after_settle == pytest.approx(0.02 / np.sqrt(2), rel=1e-12)
    assert m.heading_max_error_after_settle == pytest.approx(0.02, rel=1e-12)
    # Voltage total variation after settling (span 5 s): the square wave's 499 jumps of 2 V,
    # plus wheel 2's 0 → 24 → −24 → 0 (24 + 48 + 24 = 96 V).
    assert m.chattering_v_per_s == pytest.approx((2.0 * 499 + 96.0) / 5.0, rel=1e-12)
    # T's total variation per axis after settling: the ramp t rises 4.99 over 499 steps, the
    # ±0.5 square wave jumps 1 per step, the constant never moves.
    assert m.chattering_T_per_s == pytest.approx([4.99 / 5.0, 499 / 5.0, 0.0], rel=1e-12)
    # ∫V² dt: 1 V² for 10 s on wheel 1, 24² V² for 1 s on wheel 2.
    assert m.control_effort_v2s == pytest.approx(10.0 + 576.0, rel=1e-12)
    # Electrical energy Σ V I dt with I = V/Ra: the effort above divided by Ra = 0.5 Ω.
    assert m.electrical_energy_j == pytest.approx((10.0 + 576.0) / RA, rel=1e-12)
    # Saturation from the battery voltage: wheel 2 sits at ±Vs for 100 of the 4000 wheel-steps,
    # all of them after settling (100 of 2000); the ±1 V wave is far from the limit.
    assert m.saturation_fraction == pytest.approx(100 / 4000, rel=1e-12)
    assert m.saturation_fraction_after_settle == pytest.approx(100 / 2000, rel=1e-12)
    # Without the battery voltage the controller's own flags count: the first quarter, all wheels.
    flags = compute_metrics(
        dataclasses.replace(run, supply_voltage=None), settle_time=5.0, slip_threshold=0.005
    )
    assert flags.saturation_fraction == pytest.approx(0.25, rel=1e-12)
    assert flags.saturation_fraction_after_settle == 0.0
    assert m.slip_fraction_per_wheel == (1.0,) * 4
    assert m.slip_rms_per_wheel == pytest.approx([0.01] * 4, rel=1e-12)
    # Sliding surface: bound √(3/(2·6)) = 0.5 (K_min = 6); after settling ‖s‖ = 0.3 (inside) for
    # 300 of 500 steps and 1 (outside) for 200; over the whole run only 300 of 1000 are inside.
    assert m.s_norm_bound == pytest.approx(0.5, rel=1e-12)
    assert m.s_bound_fraction_after_settle == pytest.approx(0.6, rel=1e-12)
    assert m.s_norm_max_after_settle == pytest.approx(1.0, rel=1e-12)
    assert m.s_norm_rms_after_settle == pytest.approx(np.sqrt(0.6 * 0.09 + 0.4), rel=1e-12)
    assert m.phi_hat_final == pytest.approx(5.0, rel=1e-12)
    # the second half starts at t_end / 2 = 5 s (sample 500): φ̂ there is 5·500/999
    mid = 5 * 500 / 999
    assert m.phi_hat_growth_last_half == pytest.approx((5 - mid) / mid, rel=1e-12)
    pos_half = 0.1 * np.exp(-run.t[500:])
    assert m.position_rmse_last_half == pytest.approx(np.sqrt(np.mean(pos_half**2)), rel=1e-12)
    assert m.convergence_time == pytest.approx(0.70, abs=0.011)  # 0.1 e^{-t} < 0.05 ⇔ t > ln 2


def test_convergence_time_never_and_always():
    t = np.arange(5.0)
    assert np.isnan(convergence_time(t, np.array([1, 1, 1, 1, 1.0])))
    assert convergence_time(t, np.zeros(5)) == 0.0
    assert convergence_time(t, np.array([1, 0, 1, 0, 0.0])) == 3.0


def test_sliding_bound_value():
    assert sliding_bound([100.0, 200.0, 300.0]) == pytest.approx(np.sqrt(3 / 200))


def test_metrics_serialise_every_defined_field_once():
    """``as_dict`` holds every field but those a controller lacks (None), lists for tuples."""
    run = synthetic()
    full = compute_metrics(run, settle_time=5.0, slip_threshold=0.005, gains=SPACGains())
    assert set(full.as_dict()) == set(METRIC_NAMES)
    assert full.as_dict()["chattering_T_per_s"] == list(full.chattering_T_per_s)
    no_k = compute_metrics(run, settle_time=5.0, slip_threshold=0.005)  # gains without K
    assert set(METRIC_NAMES) - set(no_k.as_dict()) == {
        "s_norm_bound",
        "s_bound_fraction_after_settle",
    }
    bare = dataclasses.replace(run, diagnostics={})  # a law with neither s nor φ̂
    kept = compute_metrics(bare, settle_time=5.0, slip_threshold=0.005).as_dict()
    assert not any(k.startswith("s_") or k == "phi_hat_final" for k in kept)


def test_metrics_read_back_from_their_document():
    """``from_dict`` inverts ``as_dict`` through JSON (NaN written as null, None left out), and
    reads an entry that keeps some fields: the others undefined; a wrong value is named."""
    run = synthetic()
    for gains in (SPACGains(), None):
        doc = storage.jsonable(
            compute_metrics(run, settle_time=5.0, slip_threshold=0.005, gains=gains).as_dict()
        )
        assert None in doc.values()  # the contact metrics are NaN: not recorded
        doc = json.loads(json.dumps(doc))
        assert storage.jsonable(RunMetrics.from_dict(doc).as_dict()) == doc
    part = RunMetrics.from_dict(
        {"status": "diverged", "convergence_time": None, "chattering_T_per_s": [1, None, 3.0]}
    )
    assert part.status == "diverged" and part.reason == "" and part.phi_hat_final is None
    assert math.isnan(part.convergence_time) and math.isnan(part.iae)
    assert part.chattering_T_per_s[::2] == (1.0, 3.0) and math.isnan(part.chattering_T_per_s[1])
    assert part.convergence_bands == () and all(map(math.isnan, part.chattering_T_hp_rms))
    for entry, message in [
        ({"status": "completed", "speed": 1.0}, r"^not fields of RunMetrics: \['speed'\]$"),
        ({"status": "completed", "iae": "0.3"}, r"^iae must be a number or null, got '0.3'$"),
        ({"status": "completed", "iae": True}, r"^iae must be a number or null, got True$"),
        ({"status": "completed", "chattering_T_per_s": [1.0]}, r"must be a list of 3 numbers"),
        ({"status": "done"}, r"^status must be one of \['completed', .*got 'done'$"),
        ({}, r"^status must be one of \['completed', .*\], it is missing$"),
        ({"status": "completed", "reason": 3}, r"^reason must be a string, got 3$"),
    ]:
        with pytest.raises(ConfigError, match=message):
            RunMetrics.from_dict(entry)


def test_metric_names_are_checked_against_the_fields():
    assert metric_names(["iae", "phi_hat_final"], field="f") == ("iae", "phi_hat_final")
    with pytest.raises(ConfigError, match=r"^f must be names from \['type', .*got \['speed'\]$"):
        metric_names(["iae", "speed"], field="f")


def test_slip_fraction_before_and_after_settling_counts_wheel_steps():
    """Wheel 1 slips (20 mm/s > 5 mm/s) for t ∈ [0, 1), wheel 3 for t ∈ [6, 10): before settling
    100 of the 2000 wheel-steps slip, after settling 400 of 2000; the per-wheel fractions of the
    whole run are 100 / 1000 and 400 / 1000."""
    run = synthetic()
    slip = np.zeros((run.n_steps, 4))
    slip[:100, 0] = -0.02  # the sign does not matter: |slip| is compared
    slip[600:, 2] = 0.02
    m = compute_metrics(dataclasses.replace(run, slip=slip), settle_time=5.0, slip_threshold=0.005)
    assert m.slip_fraction_before_settle == pytest.approx(100 / 2000, rel=1e-12)
    assert m.slip_fraction_after_settle == pytest.approx(400 / 2000, rel=1e-12)
    assert m.slip_fraction_per_wheel == pytest.approx([0.1, 0.0, 0.4, 0.0], rel=1e-12)
    late = compute_metrics(run, settle_time=20.0, slip_threshold=0.005)  # nothing after settling
    assert late.slip_fraction_before_settle == 1.0 and np.isnan(late.slip_fraction_after_settle)
