"""Mathematical properties of the nominal models (paper eq. 3–8, DESIGN §3)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from omni_mj.robot import kinematics as kin
from omni_mj.robot.dynamics import (
    DerivedModel,
    NominalModel,
    PaperModel,
    make_nominal,
    skew_residual,
)
from omni_mj.robot.motor import motor_torque
from omni_mj.robot.params import Params

TABLE1 = Params.table1()
PLAUSIBLE = TABLE1.replace(J=0.6, Jw=0.01)
PARAM_SETS = [TABLE1, PLAUSIBLE]


def _states(seed: int, n: int = 40):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield rng.uniform(-4, 4, 3), rng.uniform(-2, 2, 3), rng.uniform(-5, 5, 3)


@pytest.mark.parametrize("params", PARAM_SETS)
def test_paper_d_is_derived_d_at_zero_heading(params: Params) -> None:
    D_derived = DerivedModel(params).D([0.0, 0.0, 0.0])
    atol = 1e-15 * np.abs(D_derived).max()  # roundoff of g(0): sin/cos of 45°, 150°, ...
    np.testing.assert_allclose(
        PaperModel(params).D([1.0, 2.0, 0.0]), D_derived, rtol=1e-14, atol=atol
    )


def test_paper_d_differs_from_derived_d_away_from_zero() -> None:
    q = [0.0, 0.0, math.pi / 2]
    gap = DerivedModel(PLAUSIBLE).D(q) - PaperModel(PLAUSIBLE).D(q)
    assert abs(gap[0, 0]) == pytest.approx(PLAUSIBLE.Jw / PLAUSIBLE.r**2, rel=1e-12)


@pytest.mark.parametrize("params", PARAM_SETS)
def test_derived_d_symmetric_positive_definite_and_rotating(params: Params) -> None:
    model = DerivedModel(params)
    D0 = model.D([0, 0, 0])
    lam_min_M = min(params.m, params.J)
    for t in np.linspace(-np.pi, np.pi, 73):
        D = model.D([0.3, -0.2, t])
        np.testing.assert_allclose(D, D.T, atol=1e-15)
        assert np.linalg.eigvalsh(D).min() >= lam_min_M * (1 - 1e-12)
        R = kin.rotation(t)  # M is rotation invariant, so D(θ) = R D(0) Rᵀ
        np.testing.assert_allclose(D, R @ D0 @ R.T, rtol=1e-12, atol=1e-15 * np.abs(D).max())


def test_derived_d_dot_analytic_matches_finite_difference() -> None:
    model = DerivedModel(PLAUSIBLE)
    for q, qdot, _ in _states(3):
        fd = NominalModel.D_dot(model, q, qdot)
        np.testing.assert_allclose(model.D_dot(q, qdot), fd, atol=1e-8)


@pytest.mark.parametrize("back_emf", [False, True])
def test_derived_skew_structure(back_emf: bool) -> None:
    p = PLAUSIBLE
    model = DerivedModel(p, back_emf=back_emf)
    damping = p.Fv + (p.Kt * p.Kb * p.n**2 / p.Ra if back_emf else 0.0)
    rng = np.random.default_rng(4)
    for q, qdot, _ in _states(4):
        N = model.D_dot(q, qdot) - 2 * model.C(q, qdot)
        G = kin.g(q[2])
        np.testing.assert_allclose(N + N.T, -4 * damping / p.r**2 * G.T @ G, atol=1e-9)
        s = rng.normal(size=3)
        expected = -2 * damping / p.r**2 * np.sum((G @ s) ** 2)
        assert skew_residual(model, q, qdot, s) == pytest.approx(expected, rel=1e-10)
    frictionless = DerivedModel(p.replace(Fv=0.0))
    for q, qdot, _ in _states(5, 10):
        N = frictionless.D_dot(q, qdot) - 2 * frictionless.C(q, qdot)
        np.testing.assert_allclose(N, -N.T, atol=1e-12)


def _power(p: Params, q, qdot, voltage):
    phidot = kin.wheel_speeds(q, qdot, r=p.r)
    tau = motor_torque(voltage, phidot, p)
    return phidot, float(tau @ phidot - p.Fv * phidot @ phidot)


def test_energy_rate_identity_pointwise() -> None:
    """q̇ᵀD q̈ + ½ q̇ᵀ Ḋ q̇ = Σ τ φ̇ − Fv Σ φ̇², with Ḋ from finite differences of D only.

    This checks q̇ᵀ C q̇ (the Ḋ/2 part and the dissipation), not C's antisymmetric part.
    """
    p = PLAUSIBLE
    model = DerivedModel(p)
    rng = np.random.default_rng(6)
    h = 1e-6
    for q, qdot, _ in _states(6):
        voltage = rng.uniform(-24, 24, 4)
        phidot, power = _power(p, q, qdot, voltage)
        qddot = model.forward_voltage(q, qdot, voltage, phidot)
        dq = np.array([0, 0, h])
        D_dot = qdot[2] * (model.D(q + dq) - model.D(q - dq)) / (2 * h)
        rate = qdot @ model.D(q) @ qddot + 0.5 * qdot @ D_dot @ qdot
        assert rate == pytest.approx(power, rel=1e-7, abs=1e-7)


def _rk4_energy_run(model: DerivedModel, dt: float, duration: float = 1.0):
    """RK4 of x = [q, q̇, W] with Ẇ = Σ τ φ̇ − Fv Σ φ̇²; voltages held for 50 ms each."""
    p = model.params
    rng = np.random.default_rng(7)

    def rhs(x, voltage):
        q, qdot = x[:3], x[3:6]
        phidot, power = _power(p, q, qdot, voltage)
        return np.r_[qdot, model.forward_voltage(q, qdot, voltage, phidot), power]

    def energy(x):
        return 0.5 * x[3:6] @ model.D(x[:3]) @ x[3:6]

    x = np.r_[0.0, 0.0, 0.4, 0.2, -0.1, 1.5, 0.0]
    e0, work_abs, thetas = energy(x), 0.0, []
    hold = round(0.05 / dt)
    for _ in range(round(duration / 0.05)):
        voltage = rng.uniform(-8, 8, 4) + 12.0  # the common part spins the robot
        for _ in range(hold):
            k1 = rhs(x, voltage)
            k2 = rhs(x + dt / 2 * k1, voltage)
            k3 = rhs(x + dt / 2 * k2, voltage)
            k4 = rhs(x + dt * k3, voltage)
            x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            work_abs += abs(k1[6]) * dt
            thetas.append(x[2])
    return energy(x) - e0 - x[6], work_abs, np.ptp(thetas)


def test_energy_balance_along_rk4_trajectory() -> None:
    """E(t) − E(0) = ∫ (Σ τ φ̇ − Fv Σ φ̇²) dt along a trajectory driven by random voltages.

    The mismatch is RK4's own error: it shrinks as dt⁴ (ratio ≈ 16 per halving of dt).
    """
    model = DerivedModel(PLAUSIBLE)
    err_coarse, _, _ = _rk4_energy_run(model, 1e-3)
    err_fine, work_abs, heading_range = _rk4_energy_run(model, 5e-4)
    assert heading_range > 1.0  # the heading really varied, so gᵀġ mattered
    assert abs(err_fine) < 1e-7 * work_abs
    assert 10 < err_coarse / err_fine < 24


def test_reduced_model_matches_constrained_multibody() -> None:
    """The full C (not only its quadratic form q̇ᵀCq̇, which is all an energy test sees).

    Independent model: coordinates x = [q, φ] (7), mass diag(m, m, J, Jw·I₄), wheel torques
    τ − Fv φ̇ on φ, and the no-slip constraint A(θ) ẋ = 0 with A = [g(θ), −r I₄] enforced by a
    Lagrange multiplier (the wheel forces f): [[M₇, −Aᵀ], [A, 0]] [ẍ; f] = [F; −Ȧ ẋ].
    """
    p = PLAUSIBLE
    model = DerivedModel(p)
    rng = np.random.default_rng(12)
    M7 = np.diag([p.m, p.m, p.J, *([p.Jw] * 4)])
    for q, qdot, _ in _states(12):
        G, Gd = kin.g(q[2]), qdot[2] * kin.dg_dtheta(q[2])
        phidot = G @ qdot / p.r
        tau = rng.normal(scale=5, size=4)
        A = np.hstack([G, -p.r * np.eye(4)])
        Ad_xd = Gd @ qdot
        kkt = np.block([[M7, -A.T], [A, np.zeros((4, 4))]])
        rhs = np.r_[0, 0, 0, tau - p.Fv * phidot, -Ad_xd]
        qddot_kkt = np.linalg.solve(kkt, rhs)[:3]
        qddot = model.forward(q, qdot, model.B(q) @ tau)
        np.testing.assert_allclose(qddot, qddot_kkt, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("name", ["derived", "paper"])
@pytest.mark.parametrize("params", PARAM_SETS)
def test_forward_inverts_inverse(name: str, params: Params) -> None:
    model = make_nominal(name, params)
    for q, qdot, qddot in _states(8):
        T = model.inverse(q, qdot, qddot)
        np.testing.assert_allclose(model.forward(q, qdot, T), qddot, rtol=1e-8, atol=1e-8)
        np.testing.assert_allclose(model.inverse(q, qdot, model.forward(q, qdot, T)), T, rtol=1e-8)


@pytest.mark.parametrize("name", ["derived", "paper"])
def test_b_physical_units(name: str) -> None:
    model = make_nominal(name, PLAUSIBLE)
    for t in np.linspace(-3, 3, 13):
        np.testing.assert_allclose(model.B([0, 0, t]), kin.g(t).T / PLAUSIBLE.r, atol=1e-14)


def test_back_emf_folding_does_not_double_count() -> None:
    plain, folded = DerivedModel(PLAUSIBLE), DerivedModel(PLAUSIBLE, back_emf=True)
    rng = np.random.default_rng(9)
    for q, qdot, _ in _states(9):
        voltage = rng.uniform(-24, 24, 4)
        phidot = kin.wheel_speeds(q, qdot, r=PLAUSIBLE.r)
        np.testing.assert_allclose(
            folded.forward_voltage(q, qdot, voltage, rng.normal(size=4)),
            plain.forward_voltage(q, qdot, voltage, phidot),
            rtol=1e-9,
            atol=1e-9,
        )


def test_paper_c_terms_against_derived() -> None:
    """Which printed C terms agree with (Jw/r²) gᵀġ + (Fv/r²) gᵀg (DESIGN §3 observations)."""
    p = PLAUSIBLE
    paper, kw = PaperModel(p), p.Jw / p.r**2
    s32 = math.sqrt(3) - math.sqrt(2)
    for t in np.linspace(-3, 3, 13):
        at_rest = paper.C([0, 0, t], [0, 0, 0])
        expected = np.array([[1.5, 0, 0], [0, 2.5, s32 * p.l], [0, s32 * p.l, 4 * p.l**2]])
        np.testing.assert_allclose(at_rest, expected, atol=1e-15)
        slope = paper.C([0, 0, t], [0, 0, 1.0]) - at_rest  # coefficient of θ̇
        derived = kw * kin.g(t).T @ kin.dg_dtheta(t)
        np.testing.assert_allclose(slope[2, :2], derived[2, :2], atol=1e-12)  # third row agrees
        np.testing.assert_allclose(np.diag(slope)[:2], -np.diag(derived)[:2], atol=1e-12)
    g0 = kin.g(0.0)
    np.testing.assert_allclose((g0.T @ g0)[1, 2], -s32 * p.l, atol=1e-15)  # opposite sign


def test_paper_c_is_the_printed_matrix() -> None:
    """C(q̇) under eq. (7), transcribed here entry by entry from the paper (δ1 = 45°, δ2 = 30°)."""
    p = PLAUSIBLE
    m, jw, r, arm = p.m, p.Jw, p.r, p.l
    s32 = math.sqrt(3) - math.sqrt(2)
    rng = np.random.default_rng(7)
    for th, thd in rng.uniform([-math.pi, -2.0], [math.pi, 2.0], size=(20, 2)):
        k = jw * thd / (2 * r**2)
        printed = np.array(
            [
                [1.5 - k * math.sin(2 * th), thd * (m + 4 * jw / r**2), 0.0],
                [thd * (m + 4 * jw / r**2), 2.5 + k * math.sin(2 * th), s32 * arm],
                [
                    jw * thd / r**2 * s32 * arm * math.cos(th),
                    s32 * arm * (jw * thd / r**2 * math.sin(th) + 1.0),
                    4 * arm**2,
                ],
            ]
        )
        np.testing.assert_allclose(PaperModel(p).C([0.3, -0.2, th], [0.1, 0.4, thd]), printed,
                                   rtol=1e-14, atol=1e-14)  # fmt: skip


def _worst_skew(model: PaperModel, theta_dot: float) -> float:
    """max over θ and unit s of sᵀ(Ḋ − 2C)s = −2 sᵀCs (the paper's D is constant)."""
    worst = -math.inf
    for t in np.linspace(-math.pi, math.pi, 73):
        c_mat = model.C([0.0, 0.0, t], [0.0, 0.0, theta_dot])
        worst = max(worst, float(np.linalg.eigvalsh(-(c_mat + c_mat.T)).max()))
    return worst


@pytest.mark.parametrize("params", PARAM_SETS, ids=["table1", "plausible"])
def test_paper_c_breaks_the_proofs_inequality_once_it_turns(params: Params) -> None:
    """The proof's step sᵀ(Ḋ − 2C)s ≤ 0 holds for the paper's C at rest, fails at 0.1 rad/s.

    At θ̇ = 0 the paper's C is the positive-definite gᵀ(0)g(0) (no Fv/r², but positive), so
    −2 sᵀCs < 0; its θ̇ terms are symmetric (not skew), and at |θ̇| = 0.1 rad/s — a fifth of the
    paper circle's 0.5 rad/s — they outweigh it for some heading and direction s.
    """
    model = PaperModel(params)
    assert _worst_skew(model, 0.0) < 0.0
    assert _worst_skew(model, 0.1) > 0.0 and _worst_skew(model, -0.1) > 0.0


def test_make_nominal_names() -> None:
    assert isinstance(make_nominal("derived", TABLE1), DerivedModel)
    assert make_nominal("derived", TABLE1, back_emf=True).back_emf
    assert make_nominal("paper", TABLE1).name == "paper"
    with pytest.raises(ValueError, match=r"one of 'derived', 'paper', got 'exact'"):
        make_nominal("exact", TABLE1)
    with pytest.raises(ValueError, match=r"back_emf=True is only available for the 'derived'"):
        make_nominal("paper", TABLE1, back_emf=True)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda m: m.D([0, 0]), r"q must be a finite array of shape \(3,\), got shape \(2,\)"),
        (lambda m: m.C([0, 0, 0], [0, np.nan, 0]), r"qdot must be a finite array of shape \(3,\)"),
        (lambda m: m.forward([0, 0, 0], [0, 0, 0], [1, 2]), r"T must be a finite array"),
        (lambda m: m.inverse([0, 0, 0], [0, 0, 0], "abc"), r"qddot must be a finite array"),
        (
            lambda m: m.forward_voltage([0, 0, 0], [0, 0, 0], [1, 2, 3], [0, 0, 0, 0]),
            r"voltage must be a finite array of shape \(4,\)",
        ),
        (
            lambda m: m.forward_voltage([0, 0, 0], [0, 0, 0], [1, 2, 3, 4], [0, 0, np.inf, 0]),
            r"wheel_speed must be a finite array of shape \(4,\)",
        ),
        (lambda m: skew_residual(m, [0, 0, 0], [0, 0, 0], [1]), r"s must be a finite array"),
    ],
)
@pytest.mark.parametrize("name", ["derived", "paper"])
def test_bad_inputs_raise(name: str, call, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        call(make_nominal(name, PLAUSIBLE))


def test_params_type_checked() -> None:
    with pytest.raises(TypeError, match=r"params must be an omni_mj\.robot\.params\.Params"):
        DerivedModel({"m": 23})  # type: ignore[arg-type]
