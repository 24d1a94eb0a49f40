"""Mathematical properties of eq. (1)–(2) (DESIGN §1)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from omni_mj.robot import constants as c
from omni_mj.robot import kinematics as kin

L = c.WHEEL_DISTANCE
R_WHEEL = c.WHEEL_RADIUS
THETAS = np.linspace(-2 * np.pi, 2 * np.pi, 37)


def test_rotation_is_planar_rotation_group() -> None:
    for a in THETAS:
        R = kin.rotation(a)
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-15)
        assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-15)
        np.testing.assert_allclose(
            kin.rotation(a) @ kin.rotation(0.3), kin.rotation(a + 0.3), atol=1e-14
        )
    # eq. (1): R(θ) maps the body x axis to (cos θ, sin θ, 0).
    np.testing.assert_allclose(kin.rotation(0.7) @ [1, 0, 0], [math.cos(0.7), math.sin(0.7), 0])


def test_g_matches_printed_eq2_with_deltas() -> None:
    d1, d2 = np.deg2rad(c.DELTA1_DEG), np.deg2rad(c.DELTA2_DEG)
    for t in THETAS:
        printed = np.array(
            [
                [-math.sin(d1 + t), math.cos(d1 + t), L],
                [-math.sin(d2 - t), -math.cos(d2 - t), L],
                [math.sin(d2 + t), -math.cos(d2 + t), L],
                [math.sin(d1 - t), math.cos(d1 - t), L],
            ]
        )
        np.testing.assert_allclose(kin.g(t), printed, atol=1e-15)


def test_g_rotates_with_heading() -> None:
    g0 = kin.g(0.0)
    for t in THETAS:
        np.testing.assert_allclose(kin.g(t), g0 @ kin.rotation(t).T, atol=1e-15)


def test_gram_matrix_at_zero_matches_design() -> None:
    s = math.sqrt(2) - math.sqrt(3)
    expected = np.array([[1.5, 0, 0], [0, 2.5, s * L], [0, s * L, 4 * L**2]])
    g0 = kin.g(0.0)
    np.testing.assert_allclose(g0.T @ g0, expected, atol=1e-15)


def test_gram_matrix_depends_on_heading() -> None:
    g0 = kin.g(0.0)
    for t in THETAS:
        G = kin.g(t)
        R = kin.rotation(t)
        np.testing.assert_allclose(G.T @ G, R @ (g0.T @ g0) @ R.T, atol=1e-14)
        # Closed form of the xy block: 2 I − ½ [[cos 2θ, sin 2θ], [sin 2θ, −cos 2θ]].
        assert (G.T @ G)[0, 0] == pytest.approx(2 - 0.5 * math.cos(2 * t), abs=1e-14)
        assert (G.T @ G)[0, 1] == pytest.approx(-0.5 * math.sin(2 * t), abs=1e-14)


def test_dg_dtheta_matches_central_differences() -> None:
    h = 1e-6
    for t in THETAS:
        fd = (kin.g(t + h) - kin.g(t - h)) / (2 * h)
        np.testing.assert_allclose(kin.dg_dtheta(t), fd, atol=1e-9)


def test_b_is_scaled_transpose_and_paper_form() -> None:
    g0T = kin.g(0.0).T
    for t in THETAS:
        np.testing.assert_allclose(kin.B(t), kin.g(t).T / R_WHEEL, atol=1e-14)
        np.testing.assert_allclose(kin.B(t), kin.rotation(t) @ g0T / R_WHEEL, atol=1e-14)


def test_wheel_speed_round_trip_and_virtual_work() -> None:
    rng = np.random.default_rng(1)
    for _ in range(50):
        q = rng.uniform(-3, 3, 3)
        qdot = rng.uniform(-1, 1, 3)
        phidot = kin.wheel_speeds(q, qdot)
        np.testing.assert_allclose(kin.body_velocity_from_wheels(q[2], phidot), qdot, atol=1e-13)
        # Power balance of T = B τ: q̇ᵀ B τ = Σ τ_k φ̇_k.
        tau = rng.normal(size=4)
        assert qdot @ kin.B(q[2]) @ tau == pytest.approx(tau @ phidot, abs=1e-12)


def test_pure_rotation_and_translation() -> None:
    omega = 1.3
    np.testing.assert_allclose(kin.wheel_speeds([0, 0, 0.4], [0, 0, omega]), L * omega / R_WHEEL)
    # Translation along world x at θ = 0: wheel k's rim speed is −sin α_k·v.
    np.testing.assert_allclose(
        kin.wheel_speeds([0, 0, 0], [0.5, 0, 0]), -np.sin(c.WHEEL_ANGLES) * 0.5 / R_WHEEL
    )


def test_least_squares_residual_is_orthogonal_to_range() -> None:
    rng = np.random.default_rng(2)
    t = 0.8
    phidot = rng.normal(size=4)  # generally inconsistent with any q̇ (4 equations, 3 unknowns)
    qdot = kin.body_velocity_from_wheels(t, phidot)
    residual = kin.g(t) @ qdot - R_WHEEL * phidot
    np.testing.assert_allclose(kin.g(t).T @ residual, 0.0, atol=1e-13)


def test_custom_geometry_keywords() -> None:
    alpha = np.deg2rad([0.0, 120.0, 240.0])
    G = kin.g(0.0, l=0.3, alpha=alpha)
    assert G.shape == (3, 3)
    np.testing.assert_allclose(G[:, 2], 0.3)
    assert kin.B(0.0, l=0.3, alpha=alpha, r=0.05).shape == (3, 3)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: kin.g(float("nan")), r"theta must be a finite number"),
        (lambda: kin.rotation("x"), r"theta must be a finite number"),
        (lambda: kin.wheel_speeds([0, 0], [0, 0, 0]), r"q must be a finite array of shape \(3,\)"),
        (
            lambda: kin.wheel_speeds([0, 0, 0], [0, np.inf, 0]),
            r"qdot must be a finite array of shape \(3,\), got non-finite",
        ),
        (
            lambda: kin.body_velocity_from_wheels(0.0, [1, 2, 3]),
            r"wheel_speed must be a finite array of shape \(4,\), got shape \(3,\)",
        ),
        (lambda: kin.g(0.0, alpha=[[0.0]]), r"alpha must be a finite 1-D array"),
    ],
)
def test_bad_inputs_raise(call, match) -> None:
    with pytest.raises(ValueError, match=match):
        call()
