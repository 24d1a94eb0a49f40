"""Contact as a signal: wheels on the floor and the chassis tilt per step (RunResult, the npz and
its read-back), their metrics, and what the two plants record at rest."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from omni_mj import resources
from omni_mj.experiment import config, runner, storage
from omni_mj.experiment.metrics import compute_metrics
from omni_mj.experiment.results import RunResult
from omni_mj.experiment.tables import read_toml
from omni_mj.experiment.trace import base_tilt


def _run(n: int = 100, dt: float = 0.1) -> RunResult:
    """10 s; wheel 3 off the floor for t ∈ [2, 3) and wheels 1 and 2 for t ∈ [6, 6.5); the
    chassis tilts 2° at t = 2.5 s and 1° at t = 6.2 s, 0 elsewhere."""
    t = np.arange(n) * dt
    contact = np.ones((n, 4))
    contact[20:30, 2] = 0.0
    contact[60:65, 0:2] = 0.0
    tilt = np.zeros(n)
    tilt[25], tilt[62] = math.radians(2.0), math.radians(1.0)
    z3, z4 = np.zeros((n, 3)), np.zeros((n, 4))
    return RunResult(
        controller="x", t=t, q=z3, qdot=z3, q_ref=z3, qdot_ref=z3, qddot_ref=z3,
        wheel_speed=z4, voltage=z4, torque=z4, current=z4, slip=z4, qpos=np.zeros((1, 7)),
        qpos_t=np.zeros(1), diagnostics={}, compute_us=np.ones(n), control_period=dt,
        wheel_contact=contact, tilt=tilt,
    )  # fmt: skip


def test_contact_metrics_by_hand():
    m = compute_metrics(_run(), settle_time=5.0, slip_threshold=0.05)
    assert m.wheel_off_floor_fraction == pytest.approx(15 / 100)  # 10 + 5 steps
    assert m.wheel_off_floor_fraction_after_settle == pytest.approx(5 / 50)
    assert m.max_tilt_deg == pytest.approx(2.0)
    assert m.max_tilt_after_settle_deg == pytest.approx(1.0)
    assert _run().wheels_down[[0, 25, 62]] == pytest.approx([4, 3, 2])


def test_unknown_contact_gives_nan_metrics_not_zero():
    run = dataclasses.replace(_run(), wheel_contact=None, tilt=None)
    m = compute_metrics(run, settle_time=5.0, slip_threshold=0.05)
    assert math.isnan(m.wheel_off_floor_fraction) and math.isnan(m.max_tilt_deg)


def test_contact_and_tilt_survive_the_npz_and_older_files_read_as_unknown(tmp_path):
    run = _run()
    storage.save_timeseries(tmp_path / "r.npz", run)
    back = storage.load_timeseries(tmp_path / "r.npz")
    np.testing.assert_array_equal(back.wheel_contact, run.wheel_contact)
    np.testing.assert_array_equal(back.tilt, run.tilt)
    with np.load(tmp_path / "r.npz") as data:  # as written before contact was recorded
        old = {k: data[k] for k in data.files if k not in ("wheel_contact", "tilt")}
    np.savez(tmp_path / "old.npz", **old)
    back = storage.load_timeseries(tmp_path / "old.npz")
    assert np.isnan(back.wheel_contact).all() and np.isnan(back.tilt).all()


def test_tilt_of_a_quaternion_is_the_angle_of_the_base_z_axis():
    angles = np.array([0.0, 0.1, 0.7])
    about_x = np.column_stack([np.cos(angles / 2), np.sin(angles / 2), 0 * angles, 0 * angles])
    yawed = np.array([[math.cos(0.5), 0.0, 0.0, math.sin(0.5)]])  # yaw alone: no tilt
    assert base_tilt(about_x) == pytest.approx(angles, abs=1e-7)
    assert base_tilt(yawed) == pytest.approx([0.0], abs=1e-12)


def _resting(plant: dict) -> config.ExperimentConfig:
    """A 0.3 s run holding the start pose (the reference is the start pose, no motion)."""
    doc = read_toml(resources.experiments_dir() / "paper_a_exact.toml", "experiment file")
    doc.update(plant=plant, controllers=[{"type": "ctc"}])
    doc["reference"] = {"kind": "line", "start": [0.5, 0.5], "velocity": [0.0, 0.0],
                        "heading": 0.5}  # fmt: skip
    doc["timing"]["duration"], doc["metrics"]["settle_time"] = 0.3, 0.1
    return config.parse(doc)


@pytest.mark.parametrize("backend", ["mujoco", "ode"])
def test_at_rest_all_four_wheels_are_down_and_the_chassis_is_level(backend):
    cfg = _resting({"backend": backend})
    prepared = runner.prepare(cfg)
    run = runner.run_controller(prepared, cfg.controllers[0])
    assert run.status == "completed"
    assert (run.wheels_down == 4).all()
    # MuJoCo's soft contact settles the robot within ~0.01° of level; the ode plant is level.
    assert np.degrees(run.tilt).max() < (0.05 if backend == "mujoco" else 1e-12)
