"""LQR on the feedback-linearised error dynamics, checked against hand-derived values.

The error model is the zero-order-hold discretisation of ``ë = u`` (written out by hand); the
gain solves the discrete Riccati equation (residual ≈ 0) and tends, as the period shrinks, to
the continuous double integrator's analytic LQR gain ``k_p = √(q_e/r)``,
``k_d = √(q_ė/r + 2 k_p)``; the law is the computed torque of that gain, evaluated by hand on the
fake nominal model of ``test_controllers``.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
import scipy.linalg
from test_controllers import (
    DT,
    NOM,
    QD,
    QDDREF,
    Q,
    hand_C,
    hand_D,
    hand_e_edot,
    matvec,
    meas,
    ref,
)

from omni_mj.controllers import CTC, LQR, CTCGains, LQRGains, make_controller
from omni_mj.controllers.lqr import dlqr, error_model, lqr_gain, riccati_residual, weights
from omni_mj.errors import ConfigError


def analytic_gain(q_e: float, q_edot: float, r: float) -> tuple[float, float]:
    """The continuous-time LQR of ë = u: P solves AᵀP + PA − PBR⁻¹BᵀP + Q = 0 with
    A = [[0, 1], [0, 0]], B = [0, 1]ᵀ; entry by entry p12² = q_e r, p22² = r (q_ė + 2 p12),
    so K = R⁻¹BᵀP = [p12/r, p22/r] = [√(q_e/r), √(q_ė/r + 2√(q_e/r))]."""
    kp = math.sqrt(q_e / r)
    return kp, math.sqrt(q_edot / r + 2.0 * kp)


def test_error_model_is_the_zero_order_hold_double_integrator() -> None:
    h = 0.004
    A, B = error_model(h)
    for i in range(3):  # per axis: e⁺ = e + h ė + h²/2 u,  ė⁺ = ė + h u
        assert (A[i, i], A[i, i + 3], A[i + 3, i + 3], A[i + 3, i]) == (1.0, h, 1.0, 0.0)
        assert (B[i, i], B[i + 3, i]) == (h * h / 2, h)
    assert np.count_nonzero(A) == 9 and np.count_nonzero(B) == 6
    # the same from the matrix exponential of [[Ac, Bc], [0, 0]] h
    Ac = np.block([[np.zeros((3, 3)), np.eye(3)], [np.zeros((3, 6))]])
    Bc = np.vstack([np.zeros((3, 3)), np.eye(3)])
    M = scipy.linalg.expm(np.block([[Ac, Bc], [np.zeros((3, 9))]]) * h)
    np.testing.assert_allclose(A, M[:6, :6], atol=1e-15)
    np.testing.assert_allclose(B, M[:6, 6:], atol=1e-15)


@pytest.mark.parametrize(
    "gains",
    [LQRGains(), LQRGains(Q_e=(1e4, 400.0, 25.0), Q_edot=(0.0, 10.0, 3.0), R=(1.0, 0.5, 2.0))],
)
@pytest.mark.parametrize("h", [1e-3, 1e-2])
def test_gain_solves_the_riccati_equation_and_stabilises(gains: LQRGains, h: float) -> None:
    A, B = error_model(h)
    Qm, Rm = weights(gains)
    K, P = lqr_gain(gains, h)
    residual = riccati_residual(A, B, Qm, Rm, P)
    assert np.abs(residual).max() <= 1e-9 * np.abs(P).max()
    np.testing.assert_allclose(K, np.linalg.solve(Rm + B.T @ P @ B, B.T @ P @ A), rtol=1e-12)
    assert np.all(np.linalg.eigvalsh(P) > 0)
    assert np.abs(np.linalg.eigvals(A - B @ K)).max() < 1.0
    # diagonal weights: three decoupled axes, K = [diag(k_p) diag(k_d)]
    for block in (K[:, :3], K[:, 3:]):
        off = block - np.diag(np.diag(block))
        assert np.abs(off).max() <= 1e-12 * np.abs(K).max()


def test_gain_tends_to_the_continuous_analytic_one() -> None:
    g = LQRGains(Q_e=(1e4, 400.0, 25.0), Q_edot=(200.0, 0.0, 3.0), R=(1.0, 4.0, 0.5))
    hand = [analytic_gain(g.Q_e[i], g.Q_edot[i], g.R[i]) for i in range(3)]
    # scipy's continuous Riccati solver agrees with the hand solution
    Ac = np.block([[np.zeros((3, 3)), np.eye(3)], [np.zeros((3, 6))]])
    Bc = np.vstack([np.zeros((3, 3)), np.eye(3)])
    Qm, Rm = weights(g)
    Pc = scipy.linalg.solve_continuous_are(Ac, Bc, Qm, Rm)
    Kc = np.linalg.solve(Rm, Bc.T @ Pc)
    np.testing.assert_allclose(np.diag(Kc[:, :3]), [k[0] for k in hand], rtol=1e-9)
    np.testing.assert_allclose(np.diag(Kc[:, 3:]), [k[1] for k in hand], rtol=1e-9)
    # the discrete gain differs from it by O(ω h): 1e-5 s ⇒ within 1e-3 relative
    K, _ = lqr_gain(g, 1e-5)
    np.testing.assert_allclose(np.diag(K[:, :3]), [k[0] for k in hand], rtol=1e-3)
    np.testing.assert_allclose(np.diag(K[:, 3:]), [k[1] for k in hand], rtol=1e-3)


def test_default_weights_are_ctc_critically_damped_gains_in_continuous_time() -> None:
    g = LQRGains()
    assert g.Q_e == (1e4,) * 3 and g.Q_edot == (200.0,) * 3 and g.R == (1.0,) * 3
    assert analytic_gain(1e4, 200.0, 1.0) == (100.0, 20.0)  # ω² and 2ω, ω = 10 rad/s
    K, _ = lqr_gain(g, DT)
    np.testing.assert_allclose(np.diag(K[:, :3]), 99.005, atol=5e-4)  # the docstring's 99.0
    np.testing.assert_allclose(np.diag(K[:, 3:]), 19.851, atol=5e-4)  # and 19.9


def test_law_is_computed_torque_with_the_riccati_gain_by_hand() -> None:
    g = LQRGains(Q_e=(900.0, 1600.0, 2500.0), Q_edot=(10.0, 0.0, 30.0), R=(1.0, 2.0, 0.5))
    ctl = LQR(NOM, DT, g)
    K = ctl.K
    kp, kd = np.diag(K[:, :3]), np.diag(K[:, 3:])
    e, edot = hand_e_edot()
    u = [-(kp[i] * e[i] + kd[i] * edot[i]) for i in range(3)]  # u = −K x
    a = [QDDREF[i] - u[i] for i in range(3)]  # q̈_d − u
    # T = D̂(q)(q̈_d − u) + Ĉ(q, q̇) q̇ at the measured q, q̇
    Da, Cq = matvec(hand_D(Q), a), matvec(hand_C(Q, QD), QD)
    d = ctl.compute(0.0, meas(), ref()).diagnostics
    np.testing.assert_allclose(d["T"], [Da[i] + Cq[i] for i in range(3)], rtol=1e-12)
    np.testing.assert_allclose(d["u"], u, rtol=1e-12)
    np.testing.assert_allclose(d["s"], [edot[i] + kp[i] / kd[i] * e[i] for i in range(3)])


def test_zero_error_gives_the_inverse_dynamics_at_the_measured_state() -> None:
    d = LQR(NOM, DT).compute(0.0, meas(), ref(q=Q, qd=QD)).diagnostics
    hand = [matvec(hand_D(Q), QDDREF)[i] + matvec(hand_C(Q, QD), QD)[i] for i in range(3)]
    np.testing.assert_allclose(d["T"], hand, rtol=1e-12)
    np.testing.assert_array_equal(d["u"], np.zeros(3))


def test_lqr_equals_ctc_with_its_gains() -> None:
    ctl = LQR(NOM, DT)
    K = ctl.K
    ctc = CTC(NOM, DT, CTCGains(Kp=tuple(np.diag(K[:, :3])), Kd=tuple(np.diag(K[:, 3:]))))
    a, b = ctl.compute(0.0, meas(), ref()), ctc.compute(0.0, meas(), ref())
    np.testing.assert_allclose(a.diagnostics["T"], b.diagnostics["T"], rtol=1e-13)
    np.testing.assert_allclose(a.voltage, b.voltage, rtol=1e-13)


def test_dlqr_matches_a_scalar_hand_solution() -> None:
    # x⁺ = x + u, cost x² + u²: P = 1 + P − P²/(1 + P) ⇒ P² = 1 + P ⇒ P = (1 + √5)/2, K = P/(1+P)
    K, P = dlqr(np.eye(1), np.eye(1), np.eye(1), np.eye(1))
    golden = (1 + math.sqrt(5)) / 2
    assert P[0, 0] == pytest.approx(golden, rel=1e-12)
    assert K[0, 0] == pytest.approx(golden / (1 + golden), rel=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"Q_e": 0.0}, "LQRGains.Q_e must be a scalar or 3 finite numbers > 0, got 0.0"),
        (
            {"Q_edot": (1.0, -1.0, 1.0)},
            "LQRGains.Q_edot must be a scalar or 3 finite numbers ≥ 0, got (1.0, -1.0, 1.0)",
        ),
        ({"R": math.inf}, "LQRGains.R must be a scalar or 3 finite numbers > 0, got inf"),
        ({"R": (1.0, 2.0)}, "LQRGains.R must be a scalar or 3 finite numbers > 0, got (1.0, 2.0)"),
    ],
)
def test_bad_weights_raise_clear_errors(kwargs, message: str) -> None:
    with pytest.raises(ValueError, match="^" + re.escape(message) + "$"):
        LQRGains(**kwargs)


def test_make_controller_builds_lqr_by_name() -> None:
    ctl = make_controller("lqr", NOM, DT, {"R": 2.0})
    assert isinstance(ctl, LQR) and ctl.gains == LQRGains(R=2.0)
    assert ctl.P.shape == (6, 6) and ctl.K.shape == (3, 6)


def test_weights_without_an_accurate_riccati_solution_are_refused() -> None:
    with pytest.raises(
        ConfigError, match=r"^LQRGains: the Riccati equation of these weights at h = 0.001 s has no"
    ):
        make_controller("lqr", NOM, DT, {"Q_e": 1e-300})
    with pytest.raises(ConfigError, match=r"^LQRGains: .* at h = 1e\+300 s has no solution"):
        lqr_gain(LQRGains(), 1e300)
