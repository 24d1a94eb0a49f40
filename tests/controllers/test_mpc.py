"""MPC on the feedback-linearised error dynamics with the ±Vs constraints (OSQP).

Checked against hand-derived facts: without active constraints the QP's first move is the LQR
move of the same weights at the prediction step (the terminal cost is the Riccati solution);
with active constraints every predicted voltage stays within ±(Vs − margin) up to the solver's
tolerance, the k = 0 prediction is the voltage actually requested, and nothing is clipped;
the body-frame QP (fixed matrices) and the world-frame QP (matrices updated) are the same QP;
an infeasible QP falls back to the LQR move.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from test_controllers import DT, NOM, QD, QDDREF, QDREF, QREF, WS, FakeNominal, Q, meas, ref

from omni_mj.controllers import MPC, Measurement, MPCGains, Reference, make_controller
from omni_mj.controllers.lqr import lqr_gain
from omni_mj.controllers.mpc import MAX_HORIZON, rotation_invariant
from omni_mj.errors import ConfigError
from omni_mj.robot import kinematics as kin
from omni_mj.robot.dynamics import make_nominal
from omni_mj.robot.params import Params

P = Params.table1()
BIG = P.replace(Vs=1e6)  # a supply no request reaches: no constraint is active
TIGHT = {"eps": 1e-9, "max_iter": 20000}


class FakeBigSupply(FakeNominal):
    params = BIG


def x0_of(m: Measurement, r: Reference) -> np.ndarray:
    return np.concatenate([r.q - m.q, r.qdot - m.qdot])


def no_slip(q, qdot) -> np.ndarray:
    return kin.g(q[2], l=P.l, alpha=P.alpha) @ np.asarray(qdot) / P.r


@pytest.mark.parametrize("nominal", ["derived", "fake"])
@pytest.mark.parametrize("h", [DT, 0.01])
def test_unconstrained_first_move_is_the_lqr_move(nominal: str, h: float) -> None:
    model = make_nominal("derived", BIG) if nominal == "derived" else FakeBigSupply()
    gains = MPCGains(prediction_step=h, horizon=15, **TIGHT)
    ctl = MPC(model, DT, gains)
    assert bool(ctl.law.body_frame[0]) is (nominal == "derived")
    m, r = meas(), ref()
    d = ctl.compute(0.0, m, r).diagnostics
    K, _ = lqr_gain(gains, h)
    lqr_u = -K @ x0_of(m, r)
    assert d["qp_status"] == 1.0
    np.testing.assert_allclose(d["u"], lqr_u, rtol=1e-6, atol=1e-9 * np.abs(lqr_u).max())
    # and the whole predicted input sequence is the LQR closed loop's
    x, u, _ = ctl.law.predicted(0)
    np.testing.assert_allclose(x[0], x0_of(m, r), atol=1e-9)
    np.testing.assert_allclose(u, -x[:-1] @ K.T, atol=1e-6 * np.abs(lqr_u).max())


def test_active_voltage_constraints_hold_over_the_horizon() -> None:
    model = make_nominal("derived", P)
    gains = MPCGains(eps=1e-6, max_iter=20000)
    ctl = MPC(model, DT, gains)
    far = np.array([QREF[0] - 0.5, QREF[1] + 0.5, QREF[2] + 0.3])  # the paper's 0.5 m, 0.3 rad
    m = Measurement(far, np.array(QD), no_slip(far, QD))
    out = ctl.compute(0.0, m, ref())
    d = out.diagnostics
    assert d["qp_status"] == 1.0
    vmax = P.Vs - gains.voltage_margin
    _, _, v = ctl.law.predicted(0)
    tol = 1e-3  # V: the solver's tolerance on these rows
    assert np.abs(v).max() <= vmax + tol
    assert np.abs(v).max() >= vmax - tol  # a constraint is active
    assert np.abs(v[0]).max() >= vmax - tol  # already at k = 0
    # the k = 0 prediction is the voltage requested (exact at the measured state)
    np.testing.assert_allclose(v[0], d["voltage_request"], atol=1e-9)
    assert not d["saturated"].any() and np.array_equal(out.voltage, d["voltage_request"])
    # the LQR move of the same weights would have been clipped
    lqr = make_controller("lqr", model, DT, {"Q_e": gains.Q_e, "Q_edot": gains.Q_edot})
    assert lqr.compute(0.0, m, ref()).diagnostics["saturated"].any()


def test_body_frame_and_world_frame_qps_are_the_same_qp() -> None:
    model = make_nominal("derived", P)
    far = np.array([QREF[0] - 0.4, QREF[1] + 0.3, 0.7])
    qdot = np.array([0.2, -0.1, 0.4])
    m = Measurement(far, qdot, no_slip(far, qdot))
    body = MPC(model, DT, MPCGains(**TIGHT))
    world = MPC(model, DT, MPCGains(**TIGHT))
    world.law.body_frame[:] = False
    world.law.reset()
    a, b = body.compute(0.0, m, ref()), world.compute(0.0, m, ref())
    assert a.diagnostics["saturated"].sum() == 0 and np.abs(a.voltage).max() > 23.0
    np.testing.assert_allclose(a.diagnostics["u"], b.diagnostics["u"], rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(a.voltage, b.voltage, atol=1e-5)
    Gb, Hb, _, Rb, _ = body.law.constraints(0)
    Gw, Hw, _, Rw, _ = world.law.constraints(0)
    np.testing.assert_allclose(Gw @ Rb, Gb, rtol=1e-12, atol=1e-12)  # G(θ) R(θ) = G(0)
    np.testing.assert_allclose(Hw @ Rb, Hb, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(Rw, np.eye(3))


def test_an_infeasible_qp_falls_back_to_the_lqr_move() -> None:
    model = make_nominal("derived", P)
    ctl = MPC(model, DT)
    B = model.B(np.array(Q))
    null = np.linalg.svd(B)[2][-1]  # B null = 0: a wheel-speed pattern no motion makes
    wheel = no_slip(Q, QD) + 100.0 * null / np.abs(null).max()  # its back-EMF alone ≫ 24 V
    m, r = Measurement(np.array(Q), np.array(QD), wheel), ref()
    d = ctl.compute(0.0, m, r).diagnostics
    assert d["qp_status"] not in (1.0, 2.0, 7.0)
    K, _ = lqr_gain(ctl.gains, ctl.gains.prediction_step)
    np.testing.assert_allclose(d["u"], -K @ x0_of(m, r), rtol=1e-12)
    assert d["saturated"].any()  # and the allocation clips


def test_the_qp_is_solved_every_solve_every_periods_and_u_held_between() -> None:
    ctl = MPC(make_nominal("derived", P), DT, MPCGains(solve_every=3))
    us, statuses = [], []
    for k in range(7):
        qk = [Q[0] + 0.01 * k, Q[1], Q[2]]
        d = ctl.compute(k * DT, meas(q=qk), ref()).diagnostics
        us.append(d["u"])
        statuses.append(d["qp_status"])
    for k in (1, 2, 4, 5):
        np.testing.assert_array_equal(us[k], us[k - 1])
    assert not np.array_equal(us[3], us[2]) and not np.array_equal(us[6], us[5])
    assert all(s == 1.0 for s in statuses)


def test_which_models_get_the_fixed_body_frame_qp() -> None:
    assert rotation_invariant(make_nominal("derived", P))
    assert rotation_invariant(make_nominal("derived", P, back_emf=True))
    assert not rotation_invariant(make_nominal("paper", P))  # constant D with m_x ≠ m_y terms
    assert not rotation_invariant(NOM)
    derived = make_nominal("derived", P)
    assert MPC(derived, DT).law.body_frame[0]
    assert not MPC(derived, DT, MPCGains(Q_e=(1e4, 2e4, 1e4))).law.body_frame[0]


def test_solver_diagnostics_and_timing_are_exposed() -> None:
    ctl = MPC(make_nominal("derived", P), DT)
    d = ctl.compute(0.0, meas(q=Q, qd=QD, ws=WS), ref(QREF, QDREF, QDDREF)).diagnostics
    assert {"u", "qp_status", "qp_iter"} <= set(d)
    assert isinstance(d["qp_status"], float) and d["qp_iter"] >= 1
    assert ctl.solve_us > 0.0


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"horizon": 0}, "MPCGains.horizon must be a whole number ≥ 1, got 0"),
        ({"horizon": 2.0}, "MPCGains.horizon must be a whole number ≥ 1, got 2.0"),
        (
            {"horizon": MAX_HORIZON + 1},
            f"MPCGains.horizon must be a whole number ≤ {MAX_HORIZON}, got {MAX_HORIZON + 1}",
        ),
        ({"prediction_step": 0.0}, "MPCGains.prediction_step must be a finite number > 0, got 0.0"),
        ({"prediction_step": 2.0}, "MPCGains.prediction_step must be ≤ 1 s, got 2.0"),
        ({"solve_every": 0}, "MPCGains.solve_every must be a whole number ≥ 1, got 0"),
        ({"voltage_margin": -0.1}, "MPCGains.voltage_margin must be a finite number ≥ 0, got -0.1"),
        ({"eps": math.inf}, "MPCGains.eps must be a finite number > 0, got inf"),
        ({"max_iter": True}, "MPCGains.max_iter must be a whole number ≥ 1, got True"),
        ({"Q_e": -1.0}, "MPCGains.Q_e must be a scalar or 3 finite numbers > 0, got -1.0"),
    ],
)
def test_bad_gains_raise_clear_errors(kwargs, message: str) -> None:
    with pytest.raises(ValueError, match="^" + re.escape(message) + "$"):
        MPCGains(**kwargs)


def test_a_margin_beyond_the_supply_is_refused_when_built() -> None:
    with pytest.raises(ConfigError, match=r"^MPCGains.voltage_margin must be below the supply "):
        make_controller("mpc", make_nominal("derived", P), DT, {"voltage_margin": 24.0})


def test_an_unlimited_supply_leaves_the_lqr_move() -> None:
    ctl = MPC(make_nominal("derived", P.replace(Vs=math.inf)), DT, MPCGains(**TIGHT))
    far = Measurement(np.array([0.5, 0.5, 0.5]), np.zeros(3), np.zeros(4))
    r = Reference(np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.5, 0.0]), np.zeros(3))
    d = ctl.compute(0.0, far, r).diagnostics
    K, _ = lqr_gain(ctl.gains, ctl.gains.prediction_step)
    assert d["qp_status"] == 1.0 and np.abs(d["voltage_request"]).max() > 24.0
    np.testing.assert_allclose(d["u"], -K @ x0_of(far, r), rtol=1e-6)
