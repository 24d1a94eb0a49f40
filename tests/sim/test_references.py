"""References: analytic derivatives against finite differences; feasibility numbers by hand."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from omni_mj.errors import InfeasibleReferenceError
from omni_mj.experiment import config, runner
from omni_mj.experiment.feasibility import check_reference, static_wheel_loads
from omni_mj.robot.params import Params
from omni_mj.sim import plant
from omni_mj.sim.model_params import params_from_model

REFS = [
    config.CircleReference(radius=1.0, rate=0.5),
    config.CircleReference(radius=0.7, rate=-0.3, center=(0.2, -0.1), heading_mode="tangent"),
    config.Figure8Reference(size=1.2, rate=0.4),
    config.Figure8Reference(size=1.0, rate=0.3, heading_mode="spin", spin_rate=0.2, heading=0.3),
    config.LineReference(start=(0.1, 0.2), velocity=(0.3, -0.1), heading_mode="tangent"),
    # corners at t = 1.25, 3.75, 6.25, 8.75 s: the times sampled below stay ≥ 0.3 s from them
    config.SquareReference(
        size=1.0, speed=0.4, center=(0.3, -0.2), heading_mode="spin", spin_rate=0.4
    ),
]


@pytest.mark.parametrize("ref_cfg", REFS, ids=lambda r: f"{r.kind}-{r.heading_mode}")
def test_derivatives_match_finite_differences(ref_cfg):
    ref = ref_cfg.build()
    h = 1e-5
    for t in np.linspace(0.3, 9.7, 7):
        _, qd, qdd = ref(t)
        qp, qdp, _ = ref(t + h)
        qm, qdm, _ = ref(t - h)
        dq = qp - qm
        dq[2] = np.angle(np.exp(1j * dq[2]))  # tangent headings wrap
        np.testing.assert_allclose(dq / (2 * h), qd, atol=1e-6)
        np.testing.assert_allclose((qdp - qdm) / (2 * h), qdd, atol=1e-4)


def test_circle_values():
    q, qd, qdd = config.CircleReference(radius=1.0, rate=0.5).build()(0.0)
    np.testing.assert_allclose(q, [1.0, 0.0, 0.0])
    np.testing.assert_allclose(qd, [0.0, 0.5, 0.0])
    np.testing.assert_allclose(qdd, [-0.25, 0.0, 0.0])


def test_position_and_heading_offsets():
    """q_d = c + R [cos(ωt + φ0), sin(ωt + φ0)] (the config's circle starts at φ0 = 0), the
    figure-8 passes through its centre at t = 0, θ_d = heading + spin_rate·t in spin mode and
    θ_d = heading in fixed mode. Exact closed forms: only rounding (1e-12) separates them."""
    c, R, w = np.array([0.2, -0.1]), 0.7, -0.3
    circ = config.CircleReference(radius=R, rate=w, center=tuple(c)).build()
    np.testing.assert_allclose(
        circ(0.0)[0], [*(c + R * np.array([1.0, 0.0])), 0.0], rtol=0, atol=1e-12
    )
    t = 2.0
    np.testing.assert_allclose(
        circ(t)[0][:2], c + R * np.array([np.cos(w * t), np.sin(w * t)]), rtol=0, atol=1e-12
    )
    fig8 = config.Figure8Reference(
        size=1.0, rate=0.3, center=(-0.4, 0.6), heading_mode="spin",
        spin_rate=0.2, heading=0.3,
    ).build()  # fmt: skip
    q0, qd0, _ = fig8(0.0)
    np.testing.assert_allclose(q0, [-0.4, 0.6, 0.3], rtol=0, atol=1e-12)
    assert qd0[2] == pytest.approx(0.2, abs=1e-12)
    assert fig8(5.0)[0][2] == pytest.approx(0.3 + 0.2 * 5.0, abs=1e-12)
    fixed = config.LineReference(heading=-0.7).build()
    assert fixed(3.0)[0][2] == pytest.approx(-0.7, abs=1e-12)


def test_feasibility_of_the_paper_circle_by_hand():
    """R = 1 m, ω = 0.5 rad/s, fixed heading θ = 0, over one period (4π s).

    Along the reference θ̇ = 0, so C = (Fv/r²) gᵀg and D = M + (Jw/r²) gᵀg; with
    τ = B⁺T = r g (gᵀg)⁻¹ T and q̈_θ = 0 this is exactly
    τ = m r H a_d + Fv φ̇ + Jw φ̈, with H = g (gᵀg)⁻¹ and φ̇ = g q̇_d / r,
    so the traction f = (τ − Jw φ̈ − Fv φ̇)/r = m H a_d and V = (Ra/(Kt n)) τ + Kb n φ̇. With
    v_d = Rω[−sin ωt, cos ωt], a_d = −Rω²[cos ωt, sin ωt], every wheel's V and f are sinusoids
    whose amplitudes follow from H by hand.

    Tolerance rel=1e-5: the sampled peak of a sinusoid (dt = 0.01 s) lies within
    1 − cos(ω dt/2) ≈ (ω dt)²/8 = 3e-6 of the true peak, and the Jw φ̈ term left out of V is
    Jw/(m r²) ≈ 3.5e-7 of the m r a term (the finite-difference φ̈ cancels it from f to the same
    order); 1e-5 covers both, while the m·a term moves the voltage peak by 0.6 % (600×).
    """
    params = Params.table1()
    R, w = 1.0, 0.5
    ref = config.CircleReference(radius=R, rate=w).build()
    feas = check_reference(ref, params, duration=4 * np.pi, friction=1.0, dt=0.01)
    # Every wheel's rim speed is |g_k q̇_d| = Rω |cos(ωt − α_k)| ⇒ peak Rω/r = 5 rad/s.
    assert feas.peak_wheel_speed == pytest.approx(R * w / params.r, rel=1e-5)
    assert feas.wheel_speed_limit == pytest.approx(9.36, abs=0.01)
    a = params.alpha
    g = np.column_stack([-np.sin(a), np.cos(a), np.full(4, params.l)])  # g(θ = 0), eq. (2)
    H = g @ np.linalg.inv(g.T @ g)
    # Coefficients of cos ωt and sin ωt in φ̇ = g v_d / r and in H a_d.
    phid_cs = np.column_stack([g[:, 1], -g[:, 0]]) * R * w / params.r
    acc_cs = -H[:, :2] * R * w**2
    kv = params.Ra / (params.Kt * params.n)
    volts = (kv * params.Fv + params.Kb * params.n) * phid_cs + kv * params.m * params.r * acc_cs
    assert feas.peak_voltage == pytest.approx(np.linalg.norm(volts, axis=1).max(), rel=1e-5)
    # Traction peaks m Rω² ‖H_k,xy‖ against μ N_k: the wheel closest to slipping is the one
    # with the largest ratio (wheels 1 and 4, mirror images about the x axis), not the smallest.
    traction = params.m * np.linalg.norm(acc_cs, axis=1)
    grip = 1.0 * static_wheel_loads(params)
    ratio = traction / grip
    worst = int(np.argmax(ratio))
    assert worst in (0, 3) and ratio[0] == pytest.approx(ratio[3], rel=1e-12)
    assert ratio[worst] > ratio.min() * 1.005  # the pairs differ: argmin would pick wheel 2/3
    assert feas.traction_limit == pytest.approx(grip[worst], rel=1e-12)  # loads: exact algebra
    assert feas.peak_traction == pytest.approx(traction[worst], rel=1e-5)
    assert feas.feasible


def test_too_fast_circle_is_infeasible():
    ref = config.CircleReference(radius=1.0, rate=1.2).build()
    feas = check_reference(ref, Params.table1(), duration=6.0, friction=1.0)
    assert not feas.feasible
    assert feas.peak_wheel_speed == pytest.approx(12.0, rel=1e-3)
    assert "peak wheel speed 12.00 rad/s" in feas.describe()


def test_static_wheel_loads_by_hand_and_in_mujoco():
    """N1 = N4, N2 = N3 (symmetry about x), N1 + N2 = mg/2, N1 x1 + N2 x2 = 0 (moment about y)."""
    params = Params.table1()
    mg = params.m * 9.81
    x1, x2 = params.l * np.cos(np.deg2rad(45)), params.l * np.cos(np.deg2rad(150))
    n1 = 0.5 * mg * -x2 / (x1 - x2)
    np.testing.assert_allclose(static_wheel_loads(params), [n1, mg / 2 - n1, mg / 2 - n1, n1])
    assert n1 / mg == pytest.approx(0.2753, abs=1e-4)
    # MuJoCo at rest: the contact normal forces on each wheel's rollers (robot of 23 kg).
    model = plant.load_model()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_step(model, data, nstep=2000)
    loads = np.zeros(4)
    force = np.zeros(6)
    for i in range(data.ncon):
        body = model.geom_bodyid[data.contact[i].geom2]
        wheel = model.body_parentid[body]
        k = [model.body(f"wheel{j}").id for j in range(1, 5)].index(wheel)
        mujoco.mj_contactForce(model, data, i, force)
        loads[k] += force[0]
    measured = params_from_model(model)
    np.testing.assert_allclose(loads, static_wheel_loads(measured), rtol=0.01)


def test_square_by_hand():
    """Side 2 m at 0.5 m/s from the middle of the right side, counter-clockwise: the corners at
    t = 2, 6, 10, 14 s, the lap 16 s; along a side ṗ is the side's direction × 0.5 and p̈ = 0;
    at a corner's instant ṗ is already the next side's (right-continuous)."""
    ref = config.SquareReference(size=2.0, speed=0.5, center=(0.5, -1.0))
    traj = ref.build()
    c = np.array([0.5, -1.0])
    cases = {  # t: (p - c, ṗ)
        0.0: ([1.0, 0.0], [0.0, 0.5]),
        1.0: ([1.0, 0.5], [0.0, 0.5]),
        2.0: ([1.0, 1.0], [-0.5, 0.0]),
        5.0: ([-0.5, 1.0], [-0.5, 0.0]),
        6.0: ([-1.0, 1.0], [0.0, -0.5]),
        10.0: ([-1.0, -1.0], [0.5, 0.0]),
        15.0: ([1.0, -0.5], [0.0, 0.5]),
        16.0: ([1.0, 0.0], [0.0, 0.5]),
        -1.0: ([1.0, -0.5], [0.0, 0.5]),
    }
    for t, (p, v) in cases.items():
        q, qd, qdd = traj(t)
        np.testing.assert_allclose(q, [*(c + p), 0.0], rtol=0, atol=1e-12, err_msg=f"t = {t}")
        np.testing.assert_allclose(qd, [*v, 0.0], rtol=0, atol=1e-12, err_msg=f"t = {t}")
        np.testing.assert_array_equal(qdd, np.zeros(3))
    assert traj.demand_period == pytest.approx(16.0)
    assert ref.reach(100.0) == pytest.approx(2.0)  # |Y| up to 1 + 1 m


def test_square_velocity_steps_are_refused_as_infeasible():
    """A velocity step is a Dirac acceleration: the feasibility check's finite differences of
    the wheel speeds see a traction force far beyond μN at each corner."""
    cfg = config.parse(
        {"controllers": [{"type": "ctc"}], "reference": {"kind": "square", "size": 2.0}}
    )
    with pytest.raises(InfeasibleReferenceError, match="traction force"):
        runner.prepare(cfg)
