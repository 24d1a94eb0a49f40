"""The ode plant's integrator (omni_mj.robot.ode): RK4's order, an analytic steady state, the
energy balance and the stability bound, on the derived model with the MJCF's parameters."""

from __future__ import annotations

import numpy as np
import pytest

from omni_mj.robot import ode
from omni_mj.robot.dynamics import DerivedModel, make_nominal
from omni_mj.robot.motor import back_emf_damping, motor_torque
from omni_mj.robot.params import Params
from omni_mj.sim import plant
from omni_mj.sim.model_params import params_from_model


@pytest.fixture(scope="module")
def params() -> Params:
    return params_from_model(plant.load_model("nominal"))


def _integrate(model, x0, voltage, h, t_end, wrench=(0.0, 0.0, 0.0)):
    x = np.asarray(x0, dtype=float)
    for _ in range(round(t_end / h)):
        x = ode.rk4_step(model, x, voltage, wrench, h)
    return x


MOVING = np.array([0.1, -0.2, 0.3, 0.2, -0.1, 1.5, 0.0, 0.0, 0.0, 0.0])
"""A state with translation and yaw (the Coriolis term acts)."""
VOLTS = np.array([6.0, -3.0, 4.0, -5.0])


@pytest.mark.parametrize("name", ["derived", "paper"])
def test_rk4_error_falls_as_the_fourth_power_of_the_step(params, name):
    model = make_nominal(name, params)
    exact = _integrate(model, MOVING, VOLTS, 1e-4, 0.2)
    errors = [np.abs(_integrate(model, MOVING, VOLTS, h, 0.2) - exact).max() for h in (8e-3, 4e-3)]
    # Halving h divides the global error by 2⁴ = 16 (the asymptotic regime: h ≪ 15 ms).
    assert 12.0 < errors[0] / errors[1] < 20.0


def test_equal_voltages_spin_the_robot_at_the_analytic_steady_rate(params):
    # Equal torques are the yaw column of gᵀ; at steady state τ = Fv φ̇ with τ of eq. (5), so
    # φ̇ = (Kt n V / Ra) / (Fv + Kt Kb n² / Ra) and θ̇ = r φ̇ / l, with no translation.
    model, v = DerivedModel(params), 5.0
    phid = (params.Kt * params.n * v / params.Ra) / (params.Fv + back_emf_damping(params))
    x = _integrate(model, np.zeros(10), np.full(4, v), 1e-3, 1.5)  # 100 yaw time constants
    assert x[5] == pytest.approx(params.r * phid / params.l, rel=1e-9)
    assert np.abs(x[3:5]).max() < 1e-9 * abs(x[5])
    assert ode.wheel_speeds(model, x) == pytest.approx(np.full(4, phid), rel=1e-9)


def test_kinetic_energy_changes_by_the_work_of_the_motors_less_the_axle_friction(params):
    # d/dt ½ q̇ᵀDq̇ = τ·φ̇ − Fv|φ̇|² for the derived model (its Ḋ − 2C is −2 Fv/r² gᵀg).
    model, h = DerivedModel(params), 1e-4
    x, energy, power = MOVING.copy(), [], []
    for _ in range(2001):
        D, _, _ = model.terms(x[2], x[5])
        phid = ode.wheel_speeds(model, x)
        energy.append(0.5 * x[3:6] @ D @ x[3:6])
        power.append(motor_torque(VOLTS, phid, params) @ phid - params.Fv * phid @ phid)
        x = ode.rk4_step(model, x, VOLTS, np.zeros(3), h)
    p = np.asarray(power)
    work = h / 3 * (p[0] + p[-1] + 4 * p[1:-1:2].sum() + 2 * p[2:-1:2].sum())  # Simpson
    # Simpson's and RK4's errors are both O(h⁴): ~1e-10 of the energy turned over here.
    assert energy[-1] - energy[0] == pytest.approx(work, rel=1e-6, abs=1e-9)


def test_the_wheel_angles_integrate_the_no_slip_wheel_speeds(params):
    model, h = DerivedModel(params), 1e-4
    x, speeds = MOVING.copy(), []
    for _ in range(201):
        speeds.append(ode.wheel_speeds(model, x))
        x = ode.rk4_step(model, x, VOLTS, np.zeros(3), h)
    s = np.asarray(speeds)
    angle = h / 3 * (s[0] + s[-1] + 4 * s[1:-1:2].sum(0) + 2 * s[2:-1:2].sum(0))  # Simpson
    x_end = _integrate(model, MOVING, VOLTS, h, 0.02)
    assert x_end[6:10] == pytest.approx(angle, rel=1e-8, abs=1e-12)


def test_rk4_is_stable_below_its_bound_and_unstable_above(params):
    model = DerivedModel(params)
    tc = ode.fastest_time_constant(model)
    x0 = np.r_[0.0, 0.0, 0.0, 1e-3, 1e-3, 1e-3, np.zeros(4)]  # slow: Coriolis negligible
    h_ok, h_bad = 0.95 * ode.RK4_STABILITY * tc, 1.05 * ode.RK4_STABILITY * tc
    # 40 steps: RK4's amplification of the fastest mode is 0.81 per step at h_ok, 1.22 at h_bad.
    stable = _integrate(model, x0, np.zeros(4), h_ok, 40 * h_ok)
    unstable = _integrate(model, x0, np.zeros(4), h_bad, 40 * h_bad)
    assert np.abs(stable[3:6]).max() < 1e-3
    assert np.abs(unstable[3:6]).max() > 1e-1


def test_table1_makes_the_yaw_far_too_fast_for_any_accepted_physics_step():
    # DESIGN §3: Table I's J and Jw are unit slips; the yaw time constant is then ~0.1 µs.
    assert ode.fastest_time_constant(DerivedModel(Params.table1())) < 1e-6


def test_a_model_with_the_back_emf_folded_in_is_refused(params):
    with pytest.raises(ValueError, match="back_emf=False"):
        ode.rk4_step(DerivedModel(params, back_emf=True), MOVING, VOLTS, np.zeros(3), 1e-3)


def test_a_wrench_accelerates_the_robot_at_rest_by_d_inverse_w(params):
    model, w = DerivedModel(params), np.array([10.0, -5.0, 2.0])
    x = ode.rk4_step(model, np.zeros(10), np.zeros(4), w, 1e-6)
    expected = np.linalg.solve(model.D(np.zeros(3)), w)
    assert x[3:6] / 1e-6 == pytest.approx(expected, rel=1e-4)


def _rows(params: Params, n: int, seed: int = 3) -> tuple[list, np.ndarray, np.ndarray, np.ndarray]:
    """``n`` plants of scattered mass and friction (derived and paper models, mixed) at
    scattered states, voltages and wrenches."""
    rng = np.random.default_rng(seed)
    models = [
        make_nominal(
            "derived" if i % 3 else "paper",
            params.replace(m=params.m * rng.uniform(0.8, 1.5), Fv=params.Fv * rng.uniform(0.5, 2)),
        )
        for i in range(n)
    ]
    x = np.c_[rng.normal(size=(n, 6)), np.zeros((n, 4))]
    return models, x, rng.uniform(-24, 24, (n, 4)), rng.normal(0, 5, (n, 3))


def test_a_row_of_the_batched_rk4_is_that_state_stepped_alone_bit_for_bit(params):
    # Every operation is row by row: a row's bits depend neither on N nor on the other rows.
    models, x, volts, wrench = _rows(params, 32)
    for picked in (list(range(32)), [i for i in range(32) if i % 3]):  # mixed, all derived
        batch = ode.BatchRK4([models[i] for i in picked]).step(x[picked], volts[picked],
                                                               wrench[picked], 2e-4)  # fmt: skip
        alone = [ode.rk4_step(models[i], x[i], volts[i], wrench[i], 2e-4) for i in picked]
        np.testing.assert_array_equal(batch, np.asarray(alone))


def test_the_batched_derivative_is_the_equation_of_motion_row_by_row(params):
    # q̈ = D⁻¹ (B τ + w − C q̇) with τ of eq. (5) at φ̇ = Bᵀ q̇, from each model's own D, C, B.
    models, x, volts, wrench = _rows(params, 8)
    xdot = ode.BatchRK4(models).derivative(x, volts, wrench)
    for model, xi, v, w, d in zip(models, x, volts, wrench, xdot, strict=True):
        q, qdot = xi[0:3], xi[3:6]
        B = model.B(q)
        tau = motor_torque(v, B.T @ qdot, model.params)
        qddot = np.linalg.solve(model.D(q), B @ tau + w - model.C(q, qdot) @ qdot)
        assert d == pytest.approx(np.r_[qdot, qddot, B.T @ qdot], rel=1e-12, abs=1e-12)
