"""The ode plant (omni_mj.sim.ode_plant): what it writes into mjData, its battery, and how closely
it tracks the MuJoCo plant when no wheel slips (DESIGN §8)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from omni_mj.experiment.feasibility import static_wheel_loads
from omni_mj.robot import kinematics as kin
from omni_mj.robot.dynamics import DerivedModel
from omni_mj.robot.motor import motor_torque
from omni_mj.sim import plant
from omni_mj.sim.model_params import params_from_model
from omni_mj.sim.ode_plant import OdePlant
from omni_mj.sim.physics import (
    motor_torque_and_current,
    wheel_contact_sensors,
    wheel_ids,
    wheel_slip_series,
)
from omni_mj.sim.plant_step import PlantStep, forward_unactuated, place

CLAIMS = Path(__file__).resolve().parents[2] / "docs" / "reproduction" / "claims.json"
Q0 = (0.3, -0.2, 0.4)


def _placed(model: mujoco.MjModel) -> mujoco.MjData:
    data = mujoco.MjData(model)
    place(model, data, Q0)
    forward_unactuated(model, data)
    return data


def _ode(model: mujoco.MjModel, supply: float = 24.0, **kw) -> tuple[mujoco.MjData, OdePlant]:
    data = _placed(model)
    return data, OdePlant(model, data, DerivedModel(params_from_model(model)), supply=supply, **kw)


def _pose(data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """q, q̇ (world) and the base rotation of ``data``."""
    qw, qx, qy, qz = data.qpos[3:7]
    theta = math.atan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))
    rot = np.empty(9)
    mujoco.mju_quat2Mat(rot, data.qpos[3:7])
    rot = rot.reshape(3, 3)
    omega = rot @ data.qvel[3:6]
    return np.r_[data.qpos[0:2], theta], np.r_[data.qvel[0:2], omega[2]], rot


def test_it_starts_from_the_placed_pose_at_rest(nominal_model):
    _, ode_plant = _ode(nominal_model)
    assert ode_plant.state[0:3] == pytest.approx(Q0, abs=1e-12)
    assert not ode_plant.state[3:].any()


def test_a_period_writes_a_consistent_mjdata(nominal_model):
    data, ode_plant = _ode(nominal_model)
    volts = np.array([6.0, -3.0, 4.0, -5.0])
    for _ in range(50):
        ode_plant(volts, 2)
    x, p = ode_plant.state, ode_plant.dynamics.params
    q, qdot, rot = _pose(data)
    assert q == pytest.approx(x[0:3], abs=1e-12) and qdot == pytest.approx(x[3:6], abs=1e-12)
    assert rot[:, 2] == pytest.approx([0.0, 0.0, 1.0])  # upright, by construction
    assert data.qpos[2] == nominal_model.key("home").qpos[2]
    assert data.time == pytest.approx(100 * nominal_model.opt.timestep, rel=1e-12)
    ids = wheel_ids(nominal_model)
    phid = kin.wheel_speeds(x[0:3], x[3:6], l=p.l, alpha=p.alpha, r=p.r)
    assert data.sensordata[ids["sensor"]] == pytest.approx(phid, rel=1e-12)
    assert data.qvel[ids["dof"]] == pytest.approx(phid, rel=1e-12)
    assert data.qpos[ids["qpos"]] == pytest.approx(x[6:10], abs=1e-12)
    assert data.sensordata[wheel_contact_sensors(nominal_model)] == pytest.approx(np.ones(4))
    torque, current = motor_torque_and_current(nominal_model, data.actuator_force[None, :4])
    assert torque[0] == pytest.approx(motor_torque(volts, phid, p), rel=1e-12)
    assert current[0] == pytest.approx(torque[0] / (p.Kt * p.n), rel=1e-9)
    assert data.xpos[nominal_model.body("base").id][0:2] == pytest.approx(x[0:2], abs=1e-12)


def test_the_battery_clips_and_an_unlimited_supply_does_not(nominal_model):
    data, limited = _ode(nominal_model, 24.0, supply_changes=[(0.01, 12.0)])
    limited(np.full(4, 100.0), 5)
    assert data.ctrl == pytest.approx(np.full(4, 24.0))
    for _ in range(2):
        limited(np.full(4, -100.0), 5)
    assert data.ctrl == pytest.approx(np.full(4, -12.0))
    data, unlimited = _ode(nominal_model, math.inf)
    unlimited(np.full(4, 100.0), 1)
    assert data.ctrl == pytest.approx(np.full(4, 100.0))
    assert np.isinf(unlimited.applied_supply).all()


def test_it_reports_no_mujoco_warnings(nominal_model):
    _, ode_plant = _ode(nominal_model)
    ode_plant.mark_warnings()
    ode_plant(np.full(4, 24.0), 10)
    assert ode_plant.new_warnings() == ""


def _voltages(params, n: int, dt: float, seed: int = 0) -> np.ndarray:
    """A translation drive plus per-wheel sines whose stall torque is half the torque at which
    the least-loaded wheel slips (``paper/validation.py``'s margin), faded in over 0.25 s."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * dt
    grip = params.r * 1.0 * static_wheel_loads(params).min()  # μ = 1
    v_peak = 0.5 * grip * params.Ra / (params.Kt * params.n)
    G = kin.g(0.0, l=params.l, alpha=params.alpha)
    body = np.column_stack([0.3 * np.sin(np.pi * t), 0.2 * np.sin(1.6 * np.pi * t + 1), 0 * t])
    drive = params.Kb * params.n * (body @ G.T) / params.r
    freqs, phases = rng.uniform(1.0, 5.0, 4), rng.uniform(0.0, 2 * np.pi, 4)
    wobble = v_peak * np.sin(2 * np.pi * freqs * t[:, None] + phases)
    return (drive + wobble) * np.minimum(1.0, t / 0.25)[:, None]


def _drive(model, step, volts) -> dict[str, np.ndarray]:
    data = _placed(model)
    plant_step = step(model, data)
    ids = wheel_ids(model)
    rec: dict[str, list] = {"q": [], "qdot": [], "rot": [], "qvel": [], "omega": [], "w": []}
    for v in volts:
        plant_step(v, 1)
        q, qdot, rot = _pose(data)
        rec["q"].append(q), rec["qdot"].append(qdot), rec["rot"].append(rot)
        rec["qvel"].append(data.qvel[0:6].copy()), rec["omega"].append(rot @ data.qvel[3:6])
        rec["w"].append(data.sensordata[ids["sensor"]].copy())
    return {k: np.asarray(v) for k, v in rec.items()}


def test_with_the_plants_own_parameters_it_tracks_mujoco_while_no_wheel_slips():
    """Same open-loop voltages on both plants for 2 s at a 1 ms step. The derived model's q̈
    misses MuJoCo's by the committed validation NRMSE ε (≈ 5 / 5 / 7.5 % on x / y / θ; the
    rest is roller contact); an acceleration error of relative size ε integrates into a
    displacement error of about ε of the displacement, so each axis may differ by 1.5 ε of its
    largest displacement (and the velocities by 1.5 ε of their RMS)."""
    nrmse = json.loads(CLAIMS.read_text())["validation"]["models"]["derived/mjcf"]["nrmse"]
    eps = 1.5 * np.array([nrmse["x"], nrmse["y"], nrmse["theta"]])
    model = plant.load_model("nominal")
    params = params_from_model(model)
    volts = _voltages(params, 2000, model.opt.timestep)
    mj = _drive(model, PlantStep, volts)
    od = _drive(model, lambda m, d: OdePlant(m, d, DerivedModel(params), supply=24.0), volts)
    slip = wheel_slip_series(model, mj["rot"], mj["qvel"], mj["omega"], mj["w"])
    assert np.abs(slip).max() < 0.03  # rolling (validation.SLIP_LIMIT): the no-slip premise
    displacement = np.abs(mj["q"] - np.asarray(Q0)).max(axis=0)
    assert (np.abs(od["q"] - mj["q"]).max(axis=0) <= eps * displacement).all()
    rms = np.sqrt((mj["qdot"] ** 2).mean(axis=0))
    assert (np.sqrt(((od["qdot"] - mj["qdot"]) ** 2).mean(axis=0)) <= eps * rms).all()
