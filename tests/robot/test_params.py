"""Params (Table I / MJCF) and the motor model of eq. (4)–(5) (DESIGN §2)."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import mujoco
import numpy as np
import pytest

from omni_mj.robot import constants as c
from omni_mj.robot import motor
from omni_mj.robot.params import Params

SCENE = Path(__file__).resolve().parents[2] / "models" / "omni4" / "scene.xml"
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


def test_motor_matches_mujoco_dcmotor() -> None:
    xml = """<mujoco><worldbody><body><joint name="j" type="hinge"/><geom size="0.1"/></body>
    </worldbody><actuator><dcmotor joint="j" gear="22" motorconst="0.0259 0.0259"
    resistance="0.611" ctrlrange="-24 24"/></actuator></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    for v, w in [(24.0, 0.0), (24.0, 10.0), (-7.5, 3.0), (5.0, -20.0)]:
        data.ctrl[:] = v
        data.qvel[:] = w
        mujoco.mj_forward(model, data)
        assert data.qfrc_actuator[0] == pytest.approx(motor.motor_torque(v, w, TABLE1), rel=1e-12)


def test_read_dcmotor_single_motor_constant() -> None:
    """MuJoCo compiles motorconst="Kt Kb" to one K = √(Kt Kb); eq. (5) with Kt = Kb = K."""
    xml = """<mujoco><worldbody><body><joint name="j" type="hinge"/><geom size="0.1"/></body>
    </worldbody><actuator><dcmotor name="m" joint="j" gear="10" motorconst="0.03 0.05"
    resistance="0.7" ctrlrange="-12 12"/></actuator></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    dc = motor.read_dcmotor(model, "m", 0)
    assert dc == pytest.approx({"Kt": 0.0015**0.5, "Kb": 0.0015**0.5, "n": 10, "Ra": 0.7, "Vs": 12})
    p = TABLE1.replace(**dc)
    data = mujoco.MjData(model)
    data.ctrl[:], data.qvel[:] = 9.0, 4.0
    mujoco.mj_forward(model, data)
    assert data.qfrc_actuator[0] == pytest.approx(motor.motor_torque(9.0, 4.0, p), rel=1e-12)
    assert motor.read_dcmotor(model, "missing", 0) is None


# --- from_model ----------------------------------------------------------------------------
L_S, RHO = 0.2, 0.05  # stand-in geometry: wheel distance, roller offset from the axle
ALPHA_S = np.deg2rad([40.0, 140.0, 220.0, 320.0])


def _set_inertial(body: mujoco.MjsBody, mass: float, **inertia: object) -> None:
    """Explicit inertial at the body origin: ``inertia=`` (diagonal) or ``fullinertia=``."""
    body.explicitinertial, body.ipos, body.mass = True, [0, 0, 0], mass
    for name, value in inertia.items():
        setattr(body, name, value)


def _stand_in(axis_sign: float = 1.0, dcmotor: bool = True) -> mujoco.MjModel:
    """Base 20 kg + 4 wheels (0.5 kg, axial 1.5e-3, transverse 1e-3) with 2 rollers each
    (0.05 kg, isotropic 1e-5) at ±RHO above/below the axle; explicit inertias."""
    spec = mujoco.MjSpec()
    spec.add_numeric(name="wheel_radius", data=[0.08])
    base = spec.worldbody.add_body(name="base", pos=[0, 0, 0.1])
    base.add_freejoint()
    _set_inertial(base, 20.0, inertia=[0.3, 0.3, 0.5])
    hinge = mujoco.mjtJoint.mjJNT_HINGE
    for k, a in enumerate(ALPHA_S, start=1):
        er = np.array([math.cos(a), math.sin(a), 0.0])
        full = 1.5e-3 * np.outer(er, er) + 1e-3 * (np.eye(3) - np.outer(er, er))
        wheel = base.add_body(name=f"wheel{k}", pos=L_S * er)
        wheel.add_joint(
            name=f"wheel{k}_joint", type=hinge, axis=-axis_sign * er, damping=1.5, armature=0.004
        )
        _set_inertial(wheel, 0.5, fullinertia=full[[0, 1, 2, 0, 0, 1], [0, 1, 2, 1, 2, 2]])
        for j, z in enumerate((RHO, -RHO)):
            roller = wheel.add_body(name=f"w{k}r{j}", pos=[0, 0, z])
            roller.add_joint(type=hinge, axis=[-er[1], er[0], 0])
            _set_inertial(roller, 0.05, inertia=[1e-5, 1e-5, 1e-5])
        act = spec.add_actuator(name=f"wheel{k}", target=f"wheel{k}_joint", ctrlrange=[-12, 12])
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        act.gear[0] = 15.0
        if dcmotor:
            act.set_to_dcmotor(motorconst=[0.03, 0.03], resistance=0.5)
    return spec.compile()


def _mass_matrix(model: mujoco.MjModel) -> np.ndarray:
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    return M


def test_from_model_stand_in_analytic() -> None:
    p = Params.from_model(_stand_in())
    roller = 0.05
    assert p.source == "mjcf"
    assert p.m == pytest.approx(20 + 4 * (0.5 + 2 * roller), rel=1e-12)
    yaw = 0.5 + 4 * (1e-3 + 0.5 * L_S**2 + 2 * (1e-5 + roller * L_S**2))
    assert pytest.approx(yaw, rel=1e-9) == p.J
    assert p.Jw == pytest.approx(1.5e-3 + 2 * (1e-5 + roller * RHO**2) + 0.004, rel=1e-9)
    assert (p.Fv, p.r, p.n, p.Vs) == pytest.approx((1.5, 0.08, 15.0, 12.0))
    assert (p.Kt, p.Kb, p.Ra) == pytest.approx((0.03, 0.03, 0.5))
    assert p.l == pytest.approx(L_S, rel=1e-12)
    np.testing.assert_allclose(p.alpha, ALPHA_S, atol=1e-12)


def test_from_model_agrees_with_mujoco_mass_matrix() -> None:
    model = _stand_in()
    p, M = Params.from_model(model), _mass_matrix(model)
    assert (p.m, p.J) == pytest.approx((M[0, 0], M[5, 5]), rel=1e-9)
    dof = model.jnt_dofadr[model.joint("wheel1_joint").id]
    assert p.Jw == pytest.approx(M[dof, dof], rel=1e-9)


def test_from_model_rejects_outward_axles_and_missing_bodies() -> None:
    with pytest.raises(ValueError, match=r"wheel1_joint axis .* must point from the wheel to"):
        Params.from_model(_stand_in(axis_sign=-1.0))
    empty = mujoco.MjModel.from_xml_string("<mujoco><worldbody/></mujoco>")
    with pytest.raises(ValueError, match=r"the model has no body named 'base'"):
        Params.from_model(empty)


def test_from_model_falls_back_to_table1_motor() -> None:
    with pytest.warns(UserWarning, match="not all <dcmotor>"):
        p = Params.from_model(_stand_in(dcmotor=False))
    assert (p.Kt, p.n, p.Ra, p.Vs) == (c.MOTOR_KT, c.GEAR_RATIO, c.MOTOR_RA, c.SUPPLY_VOLTAGE)


def test_from_model_real_scene() -> None:
    model = mujoco.MjModel.from_xml_path(str(SCENE))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # identical wheels, plain dcmotors: no warning
        p = Params.from_model(model)
    assert p.m == pytest.approx(c.TABLE1_MASS, rel=1e-9)  # DESIGN §3: total mass 23 kg
    assert p.l == pytest.approx(c.WHEEL_DISTANCE, rel=1e-5)
    np.testing.assert_allclose(p.alpha, c.WHEEL_ANGLES, atol=1e-5)
    assert (p.Kt, p.Kb, p.n, p.Ra, p.Vs, p.Fv) == pytest.approx(
        (c.MOTOR_KT, c.MOTOR_KB, c.GEAR_RATIO, c.MOTOR_RA, c.SUPPLY_VOLTAGE, c.TABLE1_FV)
    )
    M = _mass_matrix(model)
    assert pytest.approx(M[5, 5], rel=1e-9) == p.J
    dofs = model.jnt_dofadr[[model.joint(f"wheel{k}_joint").id for k in range(1, 5)]]
    assert p.Jw == pytest.approx(np.mean(M[dofs, dofs]), rel=1e-9)
