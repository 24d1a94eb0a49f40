"""Allocation T → τ → V (DESIGN §5), checked against the equations, not against itself."""

from __future__ import annotations

import math

import numpy as np
import pytest

from omni_mj.controllers.allocation import Allocator, allocate, wheel_torque
from omni_mj.controllers.kernels.pack import min_norm_pinv
from omni_mj.robot.dynamics import make_nominal
from omni_mj.robot.params import Params

P = Params.table1()
ALPHA = np.deg2rad([45.0, 150.0, 210.0, 315.0])  # DESIGN §1


def g_hand(theta: float) -> np.ndarray:
    """Eq. (2) via DESIGN §1: row k = [-sin(α_k+θ), cos(α_k+θ), l]."""
    return np.array([[-math.sin(a + theta), math.cos(a + theta), P.l] for a in ALPHA])


def b_hand(theta: float) -> np.ndarray:
    return g_hand(theta).T / P.r


def b_sources() -> list:
    """The hand-written B and, once it exists, the kinematics module's."""
    out = [b_hand]
    try:
        from omni_mj.robot import kinematics
    except ImportError:
        return out
    out.append(lambda th: np.asarray(kinematics.B(th, l=P.l, alpha=P.alpha, r=P.r), dtype=float))
    return out


@pytest.mark.parametrize("Bfun", b_sources(), ids=lambda f: getattr(f, "__name__", "kin"))
def test_right_inverse_for_random_theta(Bfun) -> None:
    rng = np.random.default_rng(0)
    for theta in rng.uniform(-10.0, 10.0, 50):
        B = Bfun(theta)
        Bp = min_norm_pinv(B)
        assert Bp.shape == (4, 3)
        np.testing.assert_allclose(B @ Bp, np.eye(3), atol=1e-12)


def test_min_norm_torque_matches_closed_form_and_is_orthogonal_to_null_space() -> None:
    rng = np.random.default_rng(1)
    for theta in rng.uniform(-4.0, 4.0, 20):
        T = rng.normal(0.0, 50.0, 3)
        g = g_hand(theta)
        B = g.T / P.r
        tau = wheel_torque(B, T)
        # B⁺ = r g (gᵀg)⁻¹ for B = gᵀ/r
        np.testing.assert_allclose(tau, P.r * g @ np.linalg.inv(g.T @ g) @ T, atol=1e-10)
        np.testing.assert_allclose(B @ tau, T, atol=1e-10)
        # minimum norm ⇔ τ ⊥ null(B): the 4th singular vector
        null = np.linalg.svd(B)[2][-1]
        assert abs(null @ B.T @ np.ones(3)) < 1e-9  # it is indeed in the null space
        assert abs(float(tau @ null)) < 1e-9 * max(1.0, float(np.linalg.norm(tau)))


def test_voltage_is_eq5_inverted_and_unclipped_inside_range() -> None:
    theta = 0.7
    B = b_hand(theta)
    T = np.array([3.0, -2.0, 0.5])
    phidot = np.array([1.0, -2.0, 0.5, 3.0])
    out = allocate(T, B, phidot, P)
    tau = wheel_torque(B, T)
    # V = (Ra/(Kt n)) τ + Kb n φ̇ with Table I numbers written out
    v_hand = (0.611 / (0.0259 * 22.0)) * tau + 0.0259 * 22.0 * phidot
    np.testing.assert_allclose(out.voltage_request, v_hand, rtol=1e-12)
    assert np.all(np.abs(v_hand) < 24.0)
    np.testing.assert_array_equal(out.voltage, out.voltage_request)
    assert not out.saturated.any()
    # inverting eq. (5) on the applied voltage gives back the requested torque
    tau_back = (0.0259 * 22.0 / 0.611) * (out.voltage - 0.0259 * 22.0 * phidot)
    np.testing.assert_allclose(tau_back, out.tau, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(B @ tau_back, T, atol=1e-10)


def test_request_beyond_supply_is_clipped_and_flagged() -> None:
    B = b_hand(0.0)
    T = np.array([2000.0, 0.0, 0.0])  # far beyond stall (22.4 N m per wheel)
    phidot = np.array([0.5, 0.0, -0.5, 2.0])
    out = allocate(T, B, phidot, P)
    req = out.voltage_request
    assert np.any(np.abs(req) > 24.0)
    np.testing.assert_array_equal(out.saturated, np.abs(req) > 24.0)
    np.testing.assert_allclose(out.voltage[out.saturated], 24.0 * np.sign(req[out.saturated]))
    assert np.all(np.abs(out.voltage) <= 24.0)
    # where not clipped, eq. (5) on the applied voltage returns the requested torque
    ok = ~out.saturated
    tau_back = (0.0259 * 22.0 / 0.611) * (out.voltage - 0.0259 * 22.0 * phidot)
    np.testing.assert_allclose(tau_back[ok], out.tau[ok], atol=1e-9)
    # where clipped, the applied torque is strictly smaller in magnitude
    assert np.all(np.abs(tau_back[out.saturated]) < np.abs(out.tau[out.saturated]))


def test_exactly_at_supply_is_not_flagged() -> None:
    B = b_hand(0.0)
    phidot = np.full(4, 24.0 / (0.0259 * 22.0))  # back-EMF alone = 24 V
    out = allocate(np.zeros(3), B, phidot, P)
    np.testing.assert_allclose(out.voltage_request, 24.0)
    assert not out.saturated.any()


# --- Allocator: the controllers' fast path ---------------------------------------------------


@pytest.mark.parametrize("name", ["derived", "paper"])
def test_allocator_fast_path_equals_reference_allocation(name: str) -> None:
    nominal = make_nominal(name, P)
    alloc = Allocator(nominal)
    assert alloc.rotational  # both models have B(q) = R(θ) B(0)
    rng = np.random.default_rng(2)
    for _ in range(50):
        q = rng.normal(0.0, 3.0, 3)
        T = rng.normal(0.0, 80.0, 3)
        ws = rng.normal(0.0, 5.0, 4)
        fast = alloc(T, q, ws)
        ref = allocate(T, nominal.B(q), ws, P)
        np.testing.assert_allclose(fast.tau, ref.tau, rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(fast.voltage_request, ref.voltage_request, rtol=1e-10, atol=1e-9)
        np.testing.assert_allclose(fast.voltage, ref.voltage, rtol=1e-10, atol=1e-9)
        np.testing.assert_array_equal(fast.saturated, ref.saturated)


class _ScaledB:
    """A nominal model whose B depends on X too (not a pure rotation): forces the slow path."""

    params = P

    def B(self, q):  # noqa: N802
        return (1.0 + 0.1 * q[0] ** 2) * b_hand(q[2])


def test_allocator_general_path_for_non_rotational_b() -> None:
    nominal = _ScaledB()
    alloc = Allocator(nominal)
    assert not alloc.rotational
    q, T, ws = np.array([1.3, 0.0, 0.4]), np.array([5.0, -3.0, 1.0]), np.zeros(4)
    out = alloc(T, q, ws)
    np.testing.assert_allclose(nominal.B(q) @ out.tau, T, atol=1e-10)


@pytest.mark.parametrize("back_emf", [False, True])
def test_model_input_map_applied_to_voltage_returns_t(back_emf: bool) -> None:
    """Whatever the model's convention for the back-EMF, B·τ(V) = T where unclipped."""
    nominal = make_nominal("derived", P, back_emf=back_emf)
    alloc = Allocator(nominal)
    assert alloc.back_emf is (not back_emf)
    q, T, ws = np.array([0.0, 0.0, 0.9]), np.array([4.0, 2.0, -0.5]), np.array([3.0, -1, 2, 0.5])
    out = alloc(T, q, ws)
    assert not out.saturated.any()
    np.testing.assert_allclose(
        nominal.B(q) @ nominal.input_torque(out.voltage, ws), T, rtol=1e-12, atol=1e-12
    )
    if back_emf:  # the model carries Kt Kb n²/(Ra r²) gᵀg in C: V has no Kb n φ̇ term
        np.testing.assert_allclose(out.voltage, (0.611 / (0.0259 * 22.0)) * out.tau)
