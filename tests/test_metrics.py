"""Metrics against values computed by hand on synthetic runs."""

from __future__ import annotations

import numpy as np
import pytest

from omni_mj.metrics import compute_metrics, convergence_time, sliding_bound
from omni_mj.results import RunResult


def synthetic(n: int = 1000, dt: float = 0.01) -> RunResult:
    t = np.arange(n) * dt
    q_ref = np.zeros((n, 3))
    q = np.zeros((n, 3))
    q[:, 0] = 0.1 * np.exp(-t)  # e_x = -0.1 e^{-t}
    volts = np.zeros((n, 4))
    volts[:, 0] = np.where(np.arange(n) % 2 == 0, 1.0, -1.0)  # ±1 V square wave
    current = np.full((n, 4), 2.0)
    sat = np.zeros((n, 4), dtype=bool)
    sat[: n // 4, :] = True
    z3, z4 = np.zeros((n, 3)), np.zeros((n, 4))
    return RunResult(
        controller="x", t=t, q=q, qdot=z3, q_ref=q_ref, qdot_ref=z3, qddot_ref=z3,
        wheel_speed=z4, voltage=volts, torque=z4, current=current, slip=z4 + 0.01,
        qpos=np.zeros((1, 7)), qpos_t=np.zeros(1),
        diagnostics={"s": np.tile([0.3, 0.4, 0.0], (n, 1)), "saturated": sat,
                     "phi_hat": np.linspace(0, 5, n)},
        compute_us=np.ones(n), control_period=dt,
    )  # fmt: skip


def test_metrics_by_hand():
    run = synthetic()
    m = compute_metrics(run, settle_time=5.0, slip_threshold=0.005)
    pos = 0.1 * np.exp(-run.t)
    assert m["position_rmse"] == pytest.approx(np.sqrt(np.mean(pos**2)), rel=1e-12)
    assert m["position_max_error_after_settle"] == pytest.approx(0.1 * np.exp(-5.0), rel=1e-12)
    assert m["iae"] == pytest.approx(np.sum(pos) * 0.01, rel=1e-12)  # ≈ ∫0.1e^{-t} = 0.1
    assert m["iae"] == pytest.approx(0.1, rel=0.01)
    assert m["ise"] == pytest.approx(0.005, rel=0.02)  # ∫0.01 e^{-2t} = 0.005; rectangle rule +1 %
    assert m["itae"] == pytest.approx(0.1, rel=0.02)  # ∫0.1 t e^{-t} dt = 0.1 (1 − 11e^{-10})
    # Square wave ±1 V on one wheel: |ΔV| = 2 per step, 100 steps per second after settling.
    assert m["chattering_v_per_s"] == pytest.approx(2.0 * 499 / 5.0, rel=1e-12)
    assert m["control_effort_v2s"] == pytest.approx(1.0 * 10.0, rel=1e-12)  # ∫1 V² over 10 s
    assert m["electrical_energy_j"] == pytest.approx(0.0, abs=1e-9)  # ±1 V · 2 A cancels
    assert m["saturation_fraction"] == pytest.approx(0.25)
    assert m["saturation_fraction_after_settle"] == 0.0
    assert m["slip_fraction_per_wheel"] == [1.0] * 4
    assert m["slip_rms_per_wheel"] == pytest.approx([0.01] * 4)
    assert m["s_norm_max_after_settle"] == pytest.approx(0.5)
    assert m["phi_hat_final"] == pytest.approx(5.0)
    assert m["convergence_time"] == pytest.approx(0.70, abs=0.011)  # 0.1 e^{-t} < 0.05 ⇔ t > ln 2


def test_convergence_time_never_and_always():
    t = np.arange(5.0)
    assert np.isnan(convergence_time(t, np.array([1, 1, 1, 1, 1.0])))
    assert convergence_time(t, np.zeros(5)) == 0.0
    assert convergence_time(t, np.array([1, 0, 1, 0, 0.0])) == 3.0


def test_sliding_bound_value():
    assert sliding_bound([100.0, 200.0, 300.0]) == pytest.approx(np.sqrt(3 / 200))
