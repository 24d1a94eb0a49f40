"""What the figures state: the saturation definition, commanded vs applied T, units, log ‖e‖."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from omni_mj.experiment.metrics import compute_metrics
from omni_mj.experiment.results import RunResult
from omni_mj.robot import constants
from omni_mj.robot.params import Params
from omni_mj.viz import figures

N, DT = 400, 0.01


def _run() -> RunResult:
    """4 s; wheel 1 clipped at +24 V for t ∈ [1, 3) (200 of the 1600 wheel-steps) and pushing
    τ = 1 N·m at θ = 0, the other motors idle."""
    t = np.arange(N) * DT
    volts = np.zeros((N, 4))
    volts[100:300, 0] = 24.0
    z3 = np.zeros((N, 3))
    T = np.tile([30000.0, 0.0, 0.0], (N, 1))  # a commanded T no motor can deliver
    return RunResult(
        controller="spac", t=t, q=z3, qdot=z3, q_ref=z3 + 0.001, qdot_ref=z3,
        qddot_ref=z3, wheel_speed=np.zeros((N, 4)), voltage=volts,
        torque=np.tile([1.0, 0, 0, 0], (N, 1)),
        current=np.zeros((N, 4)), slip=np.zeros((N, 4)), qpos=np.zeros((1, 7)),
        qpos_t=np.zeros(1), diagnostics={"T": T, "phi_hat": t, "s": z3 + 0.1},
        compute_us=np.ones(N), control_period=DT, supply_voltage=np.full(N, 24.0),
    )  # fmt: skip


@pytest.fixture()
def drawn(monkeypatch):
    """The figures drawn, not saved: name → Figure."""
    made = {}
    monkeypatch.setattr(figures, "_save", lambda fig, out, name: made.setdefault(name, fig))
    return made


def test_voltage_titles_state_the_metrics_saturation(drawn, tmp_path):
    run = _run()
    figures.plot_voltages([run], tmp_path, vs=24.0, settle_time=2.0)
    m = compute_metrics(run, settle_time=2.0, slip_threshold=0.02)
    # t ≥ 2 s: wheel 1 clipped for t ∈ [2, 3): 100 of the 4 × 200 wheel-steps = 12.5 %
    assert m.saturation_fraction_after_settle == pytest.approx(0.125)
    assert figures.saturation_after_settling(run, 2.0) == m.saturation_fraction_after_settle
    title = drawn["voltages.png"].axes[0].get_title(loc="left")
    assert "clipped at ±Vs in 12 % of the wheel-steps for t ≥ 2 s" in title  # 12.5 rounds to even
    assert "wheel-steps clipped" in drawn["voltages.png"]._suptitle.get_text()


def test_applied_force_is_b_tau_and_the_commanded_force_is_named(drawn, tmp_path):
    run, p = _run(), Params.table1()
    applied = figures.applied_generalized_force(run, p)
    a1 = constants.WHEEL_ANGLES[0]  # [rad]
    # θ = 0, τ = (1, 0, 0, 0) N·m: T = gᵀ(0)τ/r = row 1 of g(0) / r = [−sin α1, cos α1, l] / r
    expect = np.array([-np.sin(a1), np.cos(a1), p.l]) / p.r
    assert applied == pytest.approx(np.tile(expect, (N, 1)), abs=1e-9)
    figures.plot_generalized_forces([run], tmp_path, params=p)
    fig = drawn["generalized_forces.png"]
    assert "commanded T and applied T = B(θ)τ" in fig._suptitle.get_text()
    labels = fig.axes[0].get_legend_handles_labels()[1]
    assert labels == ["commanded T", "applied T = B(θ)τ"]
    lo, hi = fig.axes[0].get_ylim()  # the y range follows the applied T, not the 30 kN request
    assert (lo, hi) == pytest.approx((-1.6 * abs(expect[0]), 1.6 * abs(expect[0])))


def test_errors_have_a_log_panel_and_every_axis_a_unit(drawn, tmp_path):
    run = _run()
    figures.plot_errors([run], tmp_path, settle_time=2.0)
    figures.plot_sliding([run], tmp_path)
    err, sliding = drawn["errors.png"], drawn["sliding.png"]
    assert err.axes[3].get_yscale() == "log" and "‖e_xy‖ [m]" in err.axes[3].get_ylabel()
    for fig in (err, sliding):
        for ax in fig.axes:
            assert "[" in ax.get_ylabel(), ax.get_ylabel()
    assert sliding.axes[1].get_ylabel() == f"φ̂ [{figures.PHI_UNIT}]"
    assert not math.isnan(figures.saturation_after_settling(run, None))


def test_force_range_shows_the_late_behaviour_not_a_start_up_spike(drawn, tmp_path):
    """An 8 kN applied spike in the first second (the motors at stall) would flatten the
    t ≥ 2 s behaviour: the y range is 1.6 × the applied T after settling, and says so."""
    run, p = _run(), Params.table1()
    torque = run.torque.copy()
    torque[:100, 0] = 1000.0  # t < 1 s: |T_x| ≈ 1000 · |sin α1| / r ≫ the 1 N·m after
    run = dataclasses.replace(run, torque=torque)
    figures.plot_generalized_forces([run], tmp_path, params=p, settle_time=2.0)
    ax = drawn["generalized_forces.png"].axes[0]
    late = abs(figures.applied_generalized_force(run, p)[-1, 0])
    assert ax.get_ylim() == pytest.approx((-1.6 * late, 1.6 * late))
    assert any("for t ≥ 2 s" in t.get_text() and "off scale" in t.get_text() for t in ax.texts)


def test_the_sliding_title_is_true_for_each_controller(drawn, tmp_path):
    spac, tsmc = _run(), dataclasses.replace(_run(), controller="tsmc_aw")
    figures.plot_sliding([spac, tsmc], tmp_path)
    title = drawn["sliding.png"]._suptitle.get_text()
    assert "SPAC s = ė + Λe (eq. 10)" in title and "TSMC σ = ė + Λe + Λ_I∫e" in title
    drawn.clear()
    figures.plot_sliding([dataclasses.replace(_run(), controller="mine")], tmp_path)
    assert "as each controller defines it" in drawn["sliding.png"]._suptitle.get_text()
