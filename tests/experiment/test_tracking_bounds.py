"""Steady-state tracking-error bounds on the paper's scenarios A (exact model) and B (1.5F).

Each controller runs the shipped experiment file unchanged (20 s circle, q(0) = [0.5, 0.5, 0.5]).
"Steady state" is t ≥ 10 s: by then every transient that ends has ended (TSMC's integral wind-up
from the 0.7 m initial error lasts until t ≈ 8 s). Bounds are on max ‖e_xy‖ there.

Where the bound comes from:
* theory (e → 0): CTC and TSMC with an exact model (scenario A) drive e → 0 exponentially once out
  of saturation; what is left is what no analytic model has (rollers, contact compliance, the
  sampled loop). Theory gives the limit 0, not a number for that residual: the 5 mm (5 % of the
  wheel radius) is chosen far above it (≈ 1.5 mm CTC, 0.1 mm TSMC) and far below any failure.
* regression: everything else. The bound is the measured value (commit of this file) with a
  margin of about 2×, labelled REGRESSION; a change of physics or controller that breaks one is
  a change of results to be explained, not a bound to move.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from omni_mj import cli
from omni_mj.experiment import config, pipeline
from omni_mj.experiment.metrics import sliding_bound
from omni_mj.sim.model_params import params_from_model

pytestmark = pytest.mark.slow  # the paper's 20 s scenarios, every controller

STEADY = 10.0


@pytest.fixture(scope="module")
def scenario_runs(tmp_path_factory):
    out = {}
    for name in ("paper_a_exact", "paper_b_uncertain"):
        cfg = config.load(cli.EXPERIMENTS_DIR / f"{name}.toml")
        result = pipeline.run_and_save(cfg, tmp_path_factory.mktemp(name)).result
        out[name] = {run.controller: run for run in result.runs}
    return out


def steady_max_error(run) -> float:
    assert run.status == "completed", run.reason
    w = run.t >= STEADY
    return float(np.linalg.norm(run.e[w, :2], axis=1).max())


BOUNDS = [
    # scenario, controller, bound [m], kind (measured at commit time in the comment)
    ("paper_a_exact", "ctc", 0.005, "theory: e → 0"),  # 1.46 mm
    ("paper_a_exact", "tsmc", 0.005, "theory: e → 0"),  # 0.09 mm
    ("paper_a_exact", "spac", 0.15, "REGRESSION"),  # 69 mm (motors saturated 84 % of the time)
    ("paper_a_exact", "rbf_smc", 0.07, "REGRESSION"),  # 35 mm
    ("paper_b_uncertain", "ctc", 0.10, "REGRESSION"),  # 46 mm (model error, no adaptation)
    ("paper_b_uncertain", "spac", 0.15, "REGRESSION"),  # 67 mm
    ("paper_b_uncertain", "rbf_smc", 0.10, "REGRESSION"),  # 52 mm
]


@pytest.mark.parametrize(("scenario", "label", "bound", "kind"), BOUNDS)
def test_steady_state_error_bound(scenario_runs, scenario, label, bound, kind):
    error = steady_max_error(scenario_runs[scenario][label])
    assert error < bound, f"{kind} bound {bound} m exceeded: {error:.4f} m"


def test_tsmc_loses_the_path_under_1p5f(scenario_runs):
    """Paper §IV.B's claim, and what holds here: TSMC does not track under 1.5F (measured 1.7 m)."""
    assert steady_max_error(scenario_runs["paper_b_uncertain"]["tsmc"]) > 0.5


@pytest.mark.parametrize("scenario", ["paper_a_exact", "paper_b_uncertain"])
def test_spac_sliding_bound_of_the_proof(scenario_runs, scenario):
    """Eq. (31) claims ‖s‖ ≤ √(n/(2K_min)) = 0.122 ultimately. In the physics it does not hold.

    What holds instead, asserted here: ‖s‖ stays bounded, but an order of magnitude above the
    bound (REGRESSION bound 8 on max ‖s‖; measured 3.1 and 3.0), φ̂ only grows (eq. 21 has no
    leakage), and the proof's premise that T is applied fails: the SPAC voltage request is
    clipped in most wheel-steps (≥ 50 % after 10 s). Saturation is not the root cause, though:
    :func:`test_spac_sliding_variable_carries_the_plant_force` shows the bound failing without
    it. See docs/findings.md.
    """
    run = scenario_runs[scenario]["spac"]
    w = run.t >= STEADY
    s_norm = np.linalg.norm(run.diagnostics["s"][w], axis=1)
    bound = sliding_bound((100.0, 100.0, 100.0))
    assert bound == pytest.approx(math.sqrt(3 / 200))
    assert np.mean(s_norm <= bound) < 0.05  # the proof's bound is violated almost always
    assert s_norm.max() < 8.0  # but s is bounded
    assert run.diagnostics["saturated"][w].mean() > 0.5  # the commanded T is not applied
    phi = run.diagnostics["phi_hat"]
    assert np.all(np.diff(phi) >= 0.0)  # eq. (21): φ̂ never decreases


SLOW_CIRCLE = """
name = "slow"
[reference]
kind = "circle"
radius = 1.0
rate = 0.2
[initial]
q = [1.0, 0.0, 0.0]
[timing]
duration = 10.0
[[controllers]]
type = "spac"
"""


def test_spac_sliding_variable_carries_the_plant_force(tmp_path):
    """Why eq. (31)'s bound fails even with no saturation: SPAC as printed has no model term.

    On a slow circle (0.2 rad/s, on the reference from the start) no voltage is clipped, so the
    commanded T is applied. The plant needs the generalized force F = D q̈_d + C q̇_d (≈ 60 N:
    mostly axle friction (Fv/r²) gᵀg q̇_d). Eq. (20) can produce it only as
    (K + ½ φ̂ ‖h_i‖²) s_i + (ε_N + b_d) sgn(s_i), so quasi-statically
    s_i ≈ F_i / (K + ½ φ̂ ‖h_i‖²): ‖s‖ stays above √(n/(2K)) = 0.122 for as long as φ̂‖h‖² has not
    grown to ≈ 2‖F‖/0.122, and φ̂ grows slowly (‖h‖² is small along this reference). Tolerance:
    10 % on 90 % of the steps after 5 s covers what the prediction leaves out — the sgn term
    (0.7 N against ≈ 60 N), the derived model's error against MuJoCo (q̈ NRMSE ≈ 6 %) and the
    roller-row ripple (±5 % in the contact lever arm).
    """
    from omni_mj.robot import dynamics

    path = tmp_path / "slow.toml"
    path.write_text(SLOW_CIRCLE, encoding="utf-8")
    cfg = config.load(path)
    result = pipeline.run_and_save(cfg, tmp_path / "run").result
    run = result.runs[0]
    assert run.status == "completed", run.reason
    w = run.t >= 5.0
    assert not run.diagnostics["saturated"][w].any()  # T is applied: the proof's premise holds
    nominal = dynamics.make_nominal("derived", params_from_model(result.model))
    ref = zip(run.q_ref, run.qdot_ref, run.qddot_ref, strict=True)
    force = np.array([nominal.inverse(q, v, a) for q, v, a in ref])  # D q̈_d + C q̇_d
    gain = 100.0 + 0.5 * run.diagnostics["phi_hat"][:, None] * run.diagnostics["h_norm2"]
    predicted = np.linalg.norm(force[w] / gain[w], axis=1)
    s_norm = np.linalg.norm(run.diagnostics["s"][w], axis=1)
    assert np.mean(np.abs(s_norm / predicted - 1.0) < 0.10) > 0.9
    bound = sliding_bound((100.0, 100.0, 100.0))
    assert np.mean(s_norm <= bound) < 0.5  # the bound of eq. (31) fails, unsaturated
