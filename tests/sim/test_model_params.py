"""omni_mj.sim.model_params: the parameters read from a compiled MJCF (masses, inertias,
geometry, the dcmotor constants of eq. 5), on stand-in models built with MjSpec and on the robot."""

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
from omni_mj.sim.model_params import params_from_model, read_dcmotor

SCENE = Path(__file__).resolve().parents[2] / "models" / "omni4" / "scene.xml"
TABLE1 = Params.table1()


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
    dc = read_dcmotor(model, "m", 0)
    assert dc == pytest.approx({"Kt": 0.0015**0.5, "Kb": 0.0015**0.5, "n": 10, "Ra": 0.7, "Vs": 12})
    p = TABLE1.replace(**dc)
    data = mujoco.MjData(model)
    data.ctrl[:], data.qvel[:] = 9.0, 4.0
    mujoco.mj_forward(model, data)
    assert data.qfrc_actuator[0] == pytest.approx(motor.motor_torque(9.0, 4.0, p), rel=1e-12)
    assert read_dcmotor(model, "missing", 0) is None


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
    p = params_from_model(_stand_in())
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
    p, M = params_from_model(model), _mass_matrix(model)
    assert (p.m, p.J) == pytest.approx((M[0, 0], M[5, 5]), rel=1e-9)
    dof = model.jnt_dofadr[model.joint("wheel1_joint").id]
    assert p.Jw == pytest.approx(M[dof, dof], rel=1e-9)


def test_from_model_rejects_outward_axles_and_missing_bodies() -> None:
    with pytest.raises(ValueError, match=r"wheel1_joint axis .* must point from the wheel to"):
        params_from_model(_stand_in(axis_sign=-1.0))
    empty = mujoco.MjModel.from_xml_string("<mujoco><worldbody/></mujoco>")
    with pytest.raises(ValueError, match=r"the model has no body named 'base'"):
        params_from_model(empty)


def test_from_model_falls_back_to_table1_motor() -> None:
    with pytest.warns(UserWarning, match="not all <dcmotor>"):
        p = params_from_model(_stand_in(dcmotor=False))
    assert (p.Kt, p.n, p.Ra, p.Vs) == (c.MOTOR_KT, c.GEAR_RATIO, c.MOTOR_RA, c.SUPPLY_VOLTAGE)


def test_from_model_real_scene() -> None:
    model = mujoco.MjModel.from_xml_path(str(SCENE))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # identical wheels, plain dcmotors: no warning
        p = params_from_model(model)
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
