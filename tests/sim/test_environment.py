"""The dm_env interface, disturbances and plant parameters on the real plant."""

from __future__ import annotations

import dataclasses

import dm_env
import numpy as np
import pytest

from omni_mj.controllers.ctc import CTCGains
from omni_mj.experiment import config
from omni_mj.experiment.config import DisturbanceConfig, ForceConfig
from omni_mj.experiment.runner import run_experiment
from omni_mj.robot.dynamics import DerivedModel
from omni_mj.sim import plant
from omni_mj.sim.model_params import params_from_model
from omni_mj.sim.task import TrackingTask, force_at, make_environment


def test_mjcf_params_of_1p5f_are_1p5x_nominal():
    nominal = params_from_model(plant.load_model("nominal"))
    heavy = params_from_model(plant.load_model("1.5F"))
    for name in ("m", "J", "Jw", "Fv"):
        assert getattr(heavy, name) == pytest.approx(1.5 * getattr(nominal, name), rel=1e-12)
    assert (heavy.r, heavy.l, heavy.Kt, heavy.Ra) == (nominal.r, nominal.l, nominal.Kt, nominal.Ra)


def test_a_dm_env_agent_can_drive_the_plant():
    ref = config.CircleReference().build()
    env = make_environment(
        plant.load_model(), TrackingTask(ref, (0.0, 0.0, 0.0)), 0.004, duration=0.2
    )
    spec = env.action_spec()
    assert spec.shape == (4,) and np.all(spec.maximum == 24.0)
    assert set(env.observation_spec()) >= {"q", "qdot", "wheel_speed", "q_ref"}
    rng = np.random.default_rng(0)
    ts = env.reset()
    steps = 0
    while not ts.last():
        ts = env.step(rng.uniform(spec.minimum, spec.maximum))
        steps += 1
        assert ts.reward <= 0.0
    assert steps == 50  # 0.2 s / 4 ms
    assert env.physics.timestep() == 0.001  # 4 substeps per action
    assert isinstance(ts, dm_env.TimeStep)


def test_control_period_must_be_a_multiple_of_the_step():
    ref = config.CircleReference().build()
    with pytest.raises(ValueError, match="integer multiple"):
        make_environment(plant.load_model(), TrackingTask(ref, (0.0, 0.0, 0.0)), 0.0025)


def test_force_profiles():
    step = ForceConfig("step", (1.0, 2.0, 3.0), start=1.0)
    imp = ForceConfig("impulse", (5.0, 0.0, 0.0), start=1.0, width=0.1)
    sine = ForceConfig("sinusoid", (2.0, -1.0, 0.5), start=0.3, frequency=2.0)
    const = ForceConfig("constant", (0.0, 1.0, 0.0))
    np.testing.assert_array_equal(force_at(step, 0.99), 0.0)
    np.testing.assert_array_equal(force_at(step, 1.0), [1, 2, 3])
    np.testing.assert_array_equal(force_at(imp, 1.05), [5, 0, 0])
    np.testing.assert_array_equal(force_at(imp, 1.1), 0.0)
    # value·sin(2πf(t − start)) from start on; exact up to rounding of the phase (1e-12).
    np.testing.assert_array_equal(force_at(sine, 0.3 - 1e-9), 0.0)  # off before start
    np.testing.assert_allclose(force_at(sine, 0.3), 0.0, rtol=0, atol=1e-12)  # phase 0 at start
    quarter, three_quarters = 0.3 + 1 / (4 * 2.0), 0.3 + 3 / (4 * 2.0)
    np.testing.assert_allclose(force_at(sine, quarter), [2.0, -1.0, 0.5], rtol=0, atol=1e-12)
    np.testing.assert_allclose(force_at(sine, three_quarters), [-2, 1, -0.5], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(force_at(const, 0.0), [0, 1, 0])


SHORT = """
name = "d"
[reference]
kind = "line"
start = [0.0, 0.0]
velocity = [0.2, 0.0]
[initial]
q = [0.0, 0.0, 0.0]
[timing]
control_period = 0.002
duration = 1.0
[metrics]
settle_time = 0.5
[[controllers]]
type = "ctc"
"""


def short(tmp_path, extra: str = "") -> config.ExperimentConfig:
    path = tmp_path / "d.toml"
    path.write_text(SHORT + extra)
    return config.load(path)


def test_actuation_delay_shifts_the_applied_voltages(tmp_path):
    base = short(tmp_path)
    delayed = dataclasses.replace(base, disturbances=DisturbanceConfig(delay_steps=3))
    run0, run3 = run_experiment(base).runs[0], run_experiment(delayed).runs[0]
    # The applied voltage at step k is the controller's request from step k − 3 (zeros before).
    np.testing.assert_array_equal(run3.voltage[:3], 0.0)
    request = np.clip(run3.diagnostics["voltage_request"], -24, 24)
    np.testing.assert_allclose(run3.voltage[3:], request[:-3], atol=1e-12)
    np.testing.assert_allclose(
        run0.voltage, np.clip(run0.diagnostics["voltage_request"], -24, 24), atol=1e-12
    )


def test_supply_voltage_drop_clips_the_motors(tmp_path):
    cfg = short(tmp_path, "[[disturbances.supply_voltage]]\ntime = 0.2\nvalue = 3.0\n")
    run = run_experiment(cfg).runs[0]
    after = run.t >= 0.2
    assert np.abs(run.voltage[after]).max() <= 3.0 + 1e-12
    assert np.abs(run.voltage[~after]).max() > 3.0  # the start needs more than 3 V


def test_external_force_pushes_the_robot(tmp_path):
    """CTC with an exact model under a constant body force F.

    Plant D q̈ + C q̇ = T + F, law T = D(q̈_d + K_d ė + K_p e) + C q̇ ⇒ ë + K_d ė + K_p e = −D⁻¹F:
    the error settles at Δe = −D⁻¹F / K_p (per axis, K_p = 100/s²). Compared as pushed minus free
    so the start-up transient common to both runs cancels. The force's transient has decayed:
    the critically damped step response leaves (1 + ω_n t) e^{−ω_n t} = 9 e^{−8} ≈ 0.3 % at
    t = 0.8 s (ω_n = 10 rad/s). Tolerance 10 %: the nominal D is the rigid-body one with no slip;
    the rollers' contacts (finite stiffness, micro-slip, ripple) are not in it.
    """
    free = run_experiment(short(tmp_path)).runs[0]
    pushed = run_experiment(
        short(tmp_path, '[[disturbances.forces]]\nkind = "constant"\nvalue = [0.0, 40.0, 0.0]\n')
    ).runs[0]
    params = params_from_model(plant.load_model())  # the plant the runs simulate
    D = DerivedModel(params).D(pushed.q[-1])
    predicted = -np.linalg.solve(D, [0.0, 40.0, 0.0]) / np.array(CTCGains().Kp)
    late = pushed.t >= 0.8
    de = pushed.e[late] - free.e[late]
    assert de[:, 1].mean() == pytest.approx(predicted[1], rel=0.10)  # pushed +Y ⇒ e_y < 0
    # Steady: over the last 0.2 s e_y moves by less than the 10 % tolerance.
    assert np.ptp(de[:, 1]) < 0.10 * abs(predicted[1])
    # No push along x: D_xy ≈ 1e-3 kg against D_xx ≈ 25 kg, so (D⁻¹F)_x ≈ 0; what remains is
    # contact ripple.
    assert np.abs(de[:, 0]).max() < 0.10 * abs(predicted[1])
