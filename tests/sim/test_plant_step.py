"""One plant step, two front doors: the runner and the dm_control Environment step the plant alike.

The runner drives ``mjData`` directly; the Environment goes through dm_control. Both hand each
control period to :class:`omni_mj.sim.plant_step.PlantStep` (battery clipping, disturbance
wrench, substeps), so the same voltages must give the same trajectory bit for bit. The signals the
runner derives after the run (slip) must equal what MuJoCo's kinematics give at the same states.
"""

from __future__ import annotations

import mujoco
import numpy as np

from omni_mj.controllers import ControlOutput
from omni_mj.experiment import config
from omni_mj.experiment.runner import prepare, run_controller
from omni_mj.sim import plant
from omni_mj.sim.physics import OmniPhysics, wheel_slip_series
from omni_mj.sim.plant_step import PlantStep, forward_unactuated, place
from omni_mj.sim.task import TrackingTask, make_environment

EXPERIMENT = """
name = "replay"
[reference]
kind = "circle"
[initial]
q = [0.2, -0.1, 0.3]
[timing]
physics_step = 0.001
control_period = 0.002
duration = 0.6
[metrics]
settle_time = 0.3
[[disturbances.forces]]
kind = "sinusoid"
value = [15.0, -10.0, 3.0]
start = 0.1
frequency = 3.0
[[disturbances.supply_voltage]]
time = 0.3
value = 8.0
[[controllers]]
type = "ctc"
[outputs]
frame_rate = 500.0
"""


class Replay:
    """Open loop: voltage row k at step k, whatever is measured."""

    def __init__(self, voltages: np.ndarray) -> None:
        self.voltages, self.k = voltages, 0

    def compute(self, t, meas, ref) -> ControlOutput:
        self.k += 1
        return ControlOutput(voltage=self.voltages[self.k - 1], diagnostics={})


def test_runner_and_environment_give_bitwise_identical_trajectories(tmp_path):
    path = tmp_path / "replay.toml"
    path.write_text(EXPERIMENT)
    cfg = config.load(path)
    prepared = prepare(cfg)
    n = len(prepared.samples.time)
    # ±30 V against a 24 V battery that drops to 8 V: the clipping is exercised both ways.
    voltages = np.random.default_rng(5).uniform(-30.0, 30.0, (n, 4))
    run = run_controller(prepared, cfg.controllers[0], controller=Replay(voltages))
    assert run.status == "completed" and run.n_steps == n
    assert len(run.qpos) == n  # a frame at every step (frame rate = control rate)

    task = TrackingTask(prepared.reference, cfg.initial.q, cfg.disturbances)
    env = make_environment(prepared.model, task, cfg.timing.control_period)
    ts = env.reset()
    for k in range(n):
        obs = ts.observation
        np.testing.assert_array_equal(env.physics.data.qpos, run.qpos[k])
        np.testing.assert_array_equal(obs["q"], run.q[k])  # θ unwrapped alike
        np.testing.assert_array_equal(obs["qdot"], run.qdot[k])
        np.testing.assert_array_equal(obs["wheel_speed"], run.wheel_speed[k])
        ts = env.step(voltages[k])
        np.testing.assert_array_equal(env.physics.data.ctrl, run.voltage[k])
        np.testing.assert_array_equal(env.physics.motor_torques(), run.torque[k])
    assert np.abs(run.voltage[run.t >= 0.3]).max() == 8.0  # the battery clipped inside the step
    np.testing.assert_array_equal(env.action_spec().maximum, 24.0)  # the nominal range stays


def test_slip_derived_after_the_run_matches_mujoco_kinematics():
    """``wheel_slip_series`` from the base state equals ``OmniPhysics.wheel_slip`` from xpos/xmat.

    Hard random voltages make the wheels slip by up to metres per second; the two differ by the
    order of their operations only: a few ulps of the terms (≤ 10 m/s) they sum, well below 1e-12.
    """
    model = plant.load_model()
    physics = OmniPhysics.from_mj_model(model)
    m, d = physics.model.ptr, physics.data.ptr
    place(m, d, (0.0, 0.0, 0.7))
    forward_unactuated(m, d)
    step = PlantStep(m, d)
    rng = np.random.default_rng(2)
    rows = {"rot": [], "qvel": [], "omega": [], "wheel": [], "slip": []}
    for _ in range(400):
        step(rng.uniform(-24.0, 24.0, 4), 2)
        rot = np.empty(9)
        mujoco.mju_quat2Mat(rot, d.qpos[3:7])
        rows["rot"].append(rot.reshape(3, 3))
        rows["qvel"].append(d.qvel[0:6].copy())
        rows["omega"].append(physics.angular_velocity_world())
        rows["wheel"].append(physics.wheel_speeds())
        rows["slip"].append(physics.wheel_slip())
    arr = {k: np.array(v) for k, v in rows.items()}
    assert np.abs(arr["slip"]).max() > 0.1  # the wheels really slip
    slip = wheel_slip_series(m, arr["rot"], arr["qvel"], arr["omega"], arr["wheel"])
    np.testing.assert_allclose(slip, arr["slip"], rtol=0, atol=1e-12)


def test_battery_schedule_clips_in_the_step_and_leaves_the_control_range():
    """A drop clips to the new battery; a rise above the nominal one is felt (MuJoCo's clamp to
    the nominal ``ctrlrange`` is off); ``ctrlrange`` itself never changes."""
    model = plant.load_model()
    data = mujoco.MjData(model)
    place(model, data, (0.0, 0.0, 0.0))
    forward_unactuated(model, data)
    step = PlantStep(model, data, supply_changes=((0.0105, 6.0), (0.0205, 30.0)))
    request = np.array([40.0, -40.0, 10.0, -3.0])
    seen = []
    for _ in range(30):
        step(request, 1)
        seen.append(data.ctrl.copy())
    np.testing.assert_array_equal(seen[0], [24.0, -24.0, 10.0, -3.0])  # t = 0: nominal 24 V
    np.testing.assert_array_equal(seen[15], [6.0, -6.0, 6.0, -3.0])  # t = 0.015 s
    np.testing.assert_array_equal(seen[25], [30.0, -30.0, 10.0, -3.0])  # t = 0.025 s
    np.testing.assert_array_equal(model.actuator_ctrlrange, [[-24.0, 24.0]] * 4)
    # dcmotor: force = (K/Ra)·V − (K²/Ra)·φ̇ (before the gear); at 30 V it is that of 30 V.
    ra, k = model.actuator_gainprm[0, 0], model.actuator_gainprm[0, 1]
    speed = data.qvel[model.jnt_dofadr[model.actuator_trnid[0, 0]]]
    mujoco.mj_forward(model, data)
    expected = k / ra * 30.0 - k * k / ra * speed * model.actuator_gear[0, 0]
    assert abs(data.actuator_force[0] - expected) < 1e-9 * abs(expected)
