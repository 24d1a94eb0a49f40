"""Model validation against the MuJoCo plant: omni_mj.paper.validation.models."""

from __future__ import annotations

import json
import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from omni_mj.errors import ConfigError
from omni_mj.paper.validation import models as validation
from omni_mj.robot import kinematics as kin
from omni_mj.robot.dynamics import DerivedModel
from omni_mj.robot.motor import motor_voltage
from omni_mj.sim import plant
from omni_mj.sim.model_params import params_from_model
from omni_mj.sim.physics import OmniPhysics

pytestmark = pytest.mark.slow  # model validation excites the plant for seconds


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, Path]:
    out = tmp_path_factory.mktemp("validation")
    return validation.run_validation(out=out, seed=0, duration=6.0), out


def test_derived_model_predicts_qddot_within_10_percent(run: tuple[dict, Path]) -> None:
    report, _ = run
    assert report["config"]["physics_step"] == 0.001
    derived = report["models"]["derived/mjcf"]
    for axis in validation.AXES:
        assert derived["nrmse"][axis] < 0.10, (axis, derived["nrmse"])
        assert derived["correlation"][axis] > 0.99
    # Comparing the period mean with a prediction at the period start only is biased (yaw time
    # constant ≈ 15 ms): that is what the prototype's 20–35 % came from.
    assert report["comparison"]["period_start"]["theta"] > 2 * derived["nrmse"]["theta"]


def test_excitation_stays_below_the_friction_limit(run: tuple[dict, Path]) -> None:
    slip = run[0]["slip"]
    assert slip["ok"] and slip["max"] < validation.SLIP_LIMIT  # 30 mm/s; gross slip is > 100
    assert slip["rms"] < 0.005
    assert slip["rim_force_use_max"] < 1.0


def test_paper_model_is_reported(run: tuple[dict, Path]) -> None:
    models = run[0]["models"]
    for name in ("paper/mjcf", "paper/table1", "derived/table1"):
        assert all(math.isfinite(v) for v in models[name]["nrmse"].values()), name
    # the paper's C lacks Fv/r²: its q̈ prediction is far off even with the plant's parameters
    assert models["paper/mjcf"]["nrmse"]["overall"] > 0.3


def test_skew_residuals(run: tuple[dict, Path]) -> None:
    derived, paper = (run[0]["models"][k]["skew"] for k in ("derived/mjcf", "paper/mjcf"))
    assert derived["max_positive"] < 0.0  # −2 (Fv/r²)|g s|² < 0: the proof's step holds
    assert derived["coriolis_skewness"] < 1e-6  # Ḋ − 2 (Jw/r²) gᵀġ is skew
    assert paper["max_positive"] > 0.0  # indefinite: sᵀ(Ḋ − 2C)s ≤ 0 fails
    assert paper["coriolis_skewness"] > 0.5


def test_kinetic_energy_of_the_validation_drive(run: tuple[dict, Path]) -> None:
    energy = run[0]["energy"]
    assert abs(energy["ratio"] - 1.0) < 0.02
    assert abs(energy["ratio_without_roller_spin"] - 1.0) < 0.005


@pytest.mark.parametrize(
    ("body_velocity", "tolerance"),
    [
        ((0.2, 0.2, 0.5), 0.02),
        ((0.0, 0.3, 0.0), 0.02),
        ((0.0, 0.0, 1.0), 0.02),
        # along x every wheel moves sideways (|cos α| ≥ 0.71): the most roller spin
        pytest.param((0.3, 0.0, 0.0), 0.02, id="x-most-roller-spin"),
    ],
)
def test_kinetic_energy_while_driving(
    body_velocity: tuple[float, float, float], tolerance: float
) -> None:
    """½ q̇ᵀ D q̇ (mjcf parameters) against MuJoCo's energy[1] at constant velocity.

    The deficit is the rollers' spin (they turn when a wheel moves sideways), which the 3-DOF
    model has no place for: without it the two agree to 0.5 %. (With the roller armature once
    at 1e-5 kg m², 12× a roller's own inertia, the spin was 2.2 % of the KE along x; the MJCF
    now uses 1e-6.)
    """
    model = plant.load_model("nominal")
    model.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_ENERGY
    p = params_from_model(model)
    rollers = [model.jnt_dofadr[j] for j in range(model.njnt) if "roller" in model.joint(j).name]
    physics = OmniPhysics.from_mj_model(model)
    with physics.reset_context():
        mujoco.mj_resetDataKeyframe(physics.model.ptr, physics.data.ptr, 0)
    w = kin.g(0.0, l=p.l, alpha=p.alpha) @ np.array(body_velocity) / p.r
    physics.data.ctrl[:] = motor_voltage(p.Fv * w, w, p)
    physics.step(800)
    d_model, e, mv = DerivedModel(p), [], np.zeros(model.nv)
    for _ in range(1000):
        physics.step()
        qd, v = physics.velocity(), physics.data.qvel.copy()
        v[rollers] = 0.0
        mujoco.mj_mulM(model, physics.data.ptr, mv, v)
        e.append([0.5 * qd @ d_model.D(physics.pose()) @ qd, physics.data.energy[1], 0.5 * v @ mv])
    e = np.array(e).sum(axis=0)
    assert abs(e[0] / e[1] - 1.0) < tolerance
    assert abs(e[0] / e[2] - 1.0) < 0.005


def test_outputs_written(run: tuple[dict, Path]) -> None:
    report, out = run
    data = json.loads((out / "validation.json").read_text())
    assert data["models"]["derived/mjcf"]["nrmse"] == report["models"]["derived/mjcf"]["nrmse"]
    assert (out / "validation.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(out.glob(".*.tmp"))
    text = validation.summary(data)
    assert "derived/mjcf" in text and "paper/table1" in text and "wheel slip" in text


def test_same_seed_same_report(tmp_path: Path) -> None:
    for name in ("a", "b"):
        validation.run_validation(out=tmp_path / name, seed=3, duration=2.0)
    a, b = ((tmp_path / n / "validation.json").read_bytes() for n in ("a", "b"))
    assert a == b


@pytest.mark.parametrize(
    "kwargs", [{"duration": 0.5}, {"physics_step": 0.003}, {"control_period": 0.0105}]
)
def test_bad_arguments(kwargs: dict) -> None:
    with pytest.raises(ConfigError):
        validation.run_validation(**kwargs)
