"""Params (Table I) and the motor model of eq. (4)–(5) (DESIGN §2), with no MuJoCo in the loop."""

from __future__ import annotations

import math

import numpy as np
import pytest

from omni_mj.robot import motor
from omni_mj.robot.params import Params

TABLE1 = Params.table1()


# --- Params --------------------------------------------------------------------------------
def test_table1_verbatim() -> None:
    p = TABLE1
    assert (p.m, p.J, p.Jw, p.Fv) == (23.0, 33.3e-7, 0.8e-7, 1.86)
    assert (p.r, p.l, p.Kt, p.Kb, p.n, p.Ra, p.Vs) == (0.1, 0.225, 0.0259, 0.0259, 22, 0.611, 24)
    np.testing.assert_allclose(p.alpha, np.deg2rad([45, 150, 210, 315]), atol=1e-15)
    assert p.source == "table1"
    np.testing.assert_array_equal(p.M, np.diag([23.0, 23.0, 33.3e-7]))


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"m": -1.0}, "Params.m must be a finite number > 0, got -1.0"),
        ({"J": 0.0}, "Params.J must be a finite number > 0, got 0.0"),
        ({"r": float("nan")}, "Params.r must be a finite number > 0, got nan"),
        ({"Ra": math.inf}, "Params.Ra must be a finite number > 0, got inf"),
        ({"n": True}, "Params.n must be a finite number > 0, got True"),
        ({"Vs": "24"}, "Params.Vs must be a finite number > 0, got '24'"),
        ({"Jw": -1e-3}, "Params.Jw must be a finite number ≥ 0, got -0.001"),
        ({"Fv": -1.0}, "Params.Fv must be a finite number ≥ 0, got -1.0"),
        ({"alpha": [0.0, 1.0, 2.0]}, "Params.alpha must be a finite array of shape (4,) [rad]"),
        ({"alpha": [0.0, 1.0, 2.0, np.nan]}, "Params.alpha must be a finite array of shape (4,)"),
        ({"source": "paper"}, "Params.source must be one of 'table1', 'mjcf', 'custom', got"),
    ],
)
def test_validation_messages(change: dict, message: str) -> None:
    with pytest.raises(ValueError) as info:
        TABLE1.replace(**change)
    assert str(info.value).startswith(message)


def test_zero_wheel_inertia_and_friction_allowed() -> None:
    p = TABLE1.replace(Jw=0, Fv=0)
    assert (p.Jw, p.Fv, p.source) == (0.0, 0.0, "custom")


def test_alpha_read_only_equality_and_hash() -> None:
    with pytest.raises(ValueError, match="read-only"):
        TABLE1.alpha[0] = 1.0
    assert Params.table1() == TABLE1
    assert hash(TABLE1) == hash(Params.table1())
    other = TABLE1.replace(alpha=TABLE1.alpha + 0.1, source="table1")
    assert other != TABLE1
    assert len({TABLE1, Params.table1(), other}) == 2


def test_scaled() -> None:
    p = TABLE1.scaled(1.5)
    assert (p.m, p.J, p.Jw, p.Fv) == pytest.approx((34.5, 1.5 * 33.3e-7, 1.2e-7, 2.79))
    assert (p.r, p.Kt, p.source) == (TABLE1.r, TABLE1.Kt, "custom")
    q = TABLE1.scaled(mass=2.0)
    assert (q.m, q.J) == (46.0, TABLE1.J)
    with pytest.raises(ValueError, match=r"Params.scaled friction must be a finite number > 0"):
        TABLE1.scaled(friction=-1.0)


def test_to_dict_round_trip() -> None:
    d = TABLE1.to_dict()
    assert isinstance(d["alpha"], list) and d["source"] == "table1"
    assert Params(**d) == TABLE1


# --- motor (eq. 5) -------------------------------------------------------------------------
def test_stall_torque_and_loaded_torque() -> None:
    p = TABLE1
    stall = p.Kt * p.n * p.Vs / p.Ra
    assert motor.motor_torque(24.0, 0.0, p) == pytest.approx(stall, rel=1e-15)
    assert motor.stall_torque(p) == pytest.approx(stall, rel=1e-15)
    assert stall == pytest.approx(22.38, abs=5e-3)  # DESIGN §2
    at_10 = motor.motor_torque(24.0, 10.0, p)
    assert at_10 == pytest.approx(p.Kt * p.n / p.Ra * (24 - p.Kb * p.n * 10), rel=1e-15)
    assert at_10 == pytest.approx(17.07, abs=5e-3)
    assert motor.back_emf_damping(p) == pytest.approx(0.531, abs=5e-4)
    w = motor.max_wheel_speed(p)
    assert w == pytest.approx(9.36, abs=5e-3)
    assert motor.motor_torque(24.0, w, p) == pytest.approx(p.Fv * w, rel=1e-12)


def test_motor_inverse_round_trip_and_current() -> None:
    rng = np.random.default_rng(11)
    tau = rng.normal(scale=10, size=(50, 4))
    w = rng.normal(scale=5, size=(50, 4))
    v = motor.motor_voltage(tau, w, TABLE1)
    assert v.shape == (50, 4)
    np.testing.assert_allclose(motor.motor_torque(v, w, TABLE1), tau, rtol=1e-12, atol=1e-12)
    current = motor.motor_current(v, w, TABLE1)
    np.testing.assert_allclose(TABLE1.Kt * TABLE1.n * current, tau, rtol=1e-12, atol=1e-12)
    # τ = (Kt n/Ra) V − (Kt Kb n²/Ra) φ̇
    np.testing.assert_allclose(
        motor.voltage_drive_torque(v, TABLE1) - motor.back_emf_damping(TABLE1) * w, tau, atol=1e-12
    )
