"""The Gymnasium env is the runner's closed loop with the agent as the controller.

The same voltages and seed give the runner's trajectory bit for bit — measurements (noise
included, heading unwrapped across ±π), reference, the voltage that reached the motors (delay,
battery drop), the true state — because both step one PlantStep and draw one noise stream.
Then: the reward, seeding, truncation at the experiment's duration, termination on a runaway.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from omni_mj.controllers import ControlOutput
from omni_mj.experiment.runner import prepare, run_controller
from omni_mj.gym import OBSERVATION_FIELDS, TrackingEnv
from omni_mj.robot.kinematics import wheel_speeds
from omni_mj.sim import native

Q, QR = OBSERVATION_FIELDS["q"], OBSERVATION_FIELDS["q_ref"]
QDR, QDDR = OBSERVATION_FIELDS["qdot_ref"], OBSERVATION_FIELDS["qddot_ref"]


class Replay:
    """Open loop: voltage row k at step k; records what the runner measured and referenced."""

    def __init__(self, voltages: np.ndarray) -> None:
        self.voltages, self.seen = voltages, []

    def compute(self, t, meas, ref) -> ControlOutput:
        self.seen.append(np.concatenate([meas.q, meas.qdot, meas.wheel_speed, ref.q]))
        return ControlOutput(voltage=self.voltages[len(self.seen) - 1], diagnostics={})


def _voltages(n: int) -> np.ndarray:
    """±30 V around +12 V on every wheel (the robot spins: its heading crosses π) against a
    24 V battery that drops to 8 V: the clipping is exercised both ways."""
    return np.random.default_rng(5).uniform(-18.0, 42.0, (n, 4))


def _env_is_the_runner(prepared) -> tuple:
    """Step the env with the runner's open-loop voltages and compare every step; returns the
    run and what the runner measured."""
    cfg, n = prepared.config, len(prepared.samples.time)
    voltages = _voltages(n)
    replay = Replay(voltages)
    run = run_controller(prepared, cfg.controllers[0], controller=replay)
    assert run.status == "completed" and run.n_steps == n
    env = TrackingEnv(prepared)
    obs, info = env.reset(seed=cfg.seed)  # the runner's generator is default_rng(cfg.seed)
    for k in range(n):
        np.testing.assert_array_equal(obs[0:13], replay.seen[k])  # measured (noisy), and q_d
        np.testing.assert_array_equal(obs[QDR], run.qdot_ref[k])
        np.testing.assert_array_equal(obs[QDDR], run.qddot_ref[k])
        np.testing.assert_array_equal(info["q"], run.q[k])  # the true state
        assert info["t"] == prepared.samples.time[k]
        obs, _, terminated, truncated, info = env.step(voltages[k])
        np.testing.assert_array_equal(info["voltage"], run.voltage[k])  # delayed, clipped
        np.testing.assert_array_equal(info["supply"], np.full(4, run.supply_voltage[k]))
        assert not terminated and truncated == (k == n - 1)
    assert run.q[:, 2].min() < math.pi < run.q[:, 2].max()  # the heading crossed π
    np.testing.assert_array_equal(run.voltage[:3], 0.0)  # 3 periods of delay
    assert np.abs(np.array(replay.seen)[:, Q] - run.q).min() > 0.0  # the noise is on
    return env, run


def test_env_trajectory_equals_the_runners_bit_for_bit(disturbed):
    env, run = _env_is_the_runner(disturbed)  # the wrench and the battery by PlantStep
    assert env._compiled == native.AVAILABLE
    assert np.abs(run.voltage[run.t >= 0.3]).max() == 8.0  # the battery dropped


@pytest.mark.skipif(not native.AVAILABLE, reason="no compiled plant step on this platform")
def test_the_compiled_plant_step_is_the_runners_bit_for_bit(disturbed_toml, parse_experiment):
    """Without a wrench or a battery schedule, too: the env steps the plant in the engine's
    compiled period (:func:`omni_mj.experiment.engine_loop.plant_period`); the runner steps
    a plugin in its Python loop. Noise and delay stay on."""
    text = (
        disturbed_toml.split("[[disturbances.forces]]")[0] + disturbed_toml.split("value = 8.0")[1]
    )
    env, run = _env_is_the_runner(prepare(parse_experiment(text)))
    assert env._compiled and not env._disturbed
    assert np.abs(run.voltage).max() == 24.0  # clipped to the battery


def test_reward_is_minus_the_squared_tracking_error_of_the_true_state(disturbed):
    for weight in (1.0, 0.0, 4.0):
        env = TrackingEnv(disturbed, heading_weight=weight)
        env.reset(seed=1)
        for v in _voltages(20):
            obs, reward, _, _, info = env.step(v)
            e = obs[QR] - info["q"]
            assert reward == -(e[0] ** 2 + e[1] ** 2 + weight * e[2] ** 2)
            assert reward != -float(np.sum((obs[QR] - obs[Q]) ** 2))  # not the noisy state's


def _rollout(env: TrackingEnv, seed: int | None, voltages: np.ndarray) -> tuple[np.ndarray, ...]:
    obs, info = env.reset(seed=seed)
    observed, true = [obs], [info["q"]]
    for v in voltages:
        obs, _, _, _, info = env.step(v)
        observed.append(obs)
        true.append(info["q"])
    return np.array(observed), np.array(true)


def test_a_seed_fixes_the_noise_and_another_seed_changes_only_the_measurement(disturbed):
    env = TrackingEnv(disturbed)
    voltages = _voltages(60)
    obs_a, true_a = _rollout(env, 11, voltages)
    obs_b, true_b = _rollout(env, 11, voltages)
    obs_c, true_c = _rollout(env, 12, voltages)
    np.testing.assert_array_equal(obs_a, obs_b)
    np.testing.assert_array_equal(true_a, true_b)
    np.testing.assert_array_equal(true_a, true_c)  # open loop: the plant never sees the noise
    assert np.all(obs_a[:, 0:10] != obs_c[:, 0:10])  # every measured channel is noisy
    np.testing.assert_array_equal(obs_a[:, 10:], obs_c[:, 10:])  # the reference is not


def test_the_first_reset_without_a_seed_uses_the_experiments_seed(disturbed):
    voltages = _voltages(5)
    unseeded, _ = _rollout(TrackingEnv(disturbed), None, voltages)
    seeded, _ = _rollout(TrackingEnv(disturbed), disturbed.config.seed, voltages)
    np.testing.assert_array_equal(unseeded, seeded)


@pytest.mark.parametrize(
    ("period", "duration", "steps"), [("0.002", "0.6", 300), ("0.003", "0.05", 17)]
)
def test_truncated_exactly_at_duration_over_control_period(
    period, duration, steps, disturbed_toml, parse_experiment
):
    text = disturbed_toml.replace("control_period = 0.002", f"control_period = {period}")
    text = text.replace("duration = 0.6", f"duration = {duration}")
    text = text.replace("settle_time = 0.3", "settle_time = 0.0")
    env = TrackingEnv(parse_experiment(text))
    assert env.n_steps == steps == round(float(duration) / float(period))
    for _ in range(2):  # two episodes
        env.reset(seed=0)
        flags = [env.step(np.zeros(4))[2:4] for _ in range(steps)]
        assert flags == [(False, False)] * (steps - 1) + [(False, True)]
    obs, *_ = env.step(np.zeros(4))  # past the end the reference goes on
    assert np.all(np.isfinite(obs))


RUNAWAY = """
[reference]
kind = "line"
start = [49.97, 0.0]
velocity = [0.0, 0.0]
[initial]
q = [49.97, 0.0, 0.0]
[timing]
duration = 1.0
[metrics]
settle_time = 0.0
[[controllers]]
type = "ctc"
"""


def test_terminated_when_the_robot_leaves_the_workspace(parse_experiment):
    """From X = 49.97 m at full voltage along +X: out of the ±50 m workspace within 1 s."""
    env = TrackingEnv(parse_experiment(RUNAWAY))
    env.reset(seed=0)
    push = wheel_speeds((0.0, 0.0, 0.0), (1.0, 0.0, 0.0))
    push = 24.0 * push / np.abs(push).max()
    steps, terminated = 0, False
    while not terminated and steps < env.n_steps:
        _, _, terminated, truncated, info = env.step(push)
        steps += 1
    assert terminated and not truncated and steps < env.n_steps
    assert "left the workspace" in info["reason"] and info["q"][0] > 50.0


@pytest.mark.parametrize("delay", [0, 3])
def test_a_non_finite_action_is_refused_and_changes_nothing(
    delay, disturbed_toml, parse_experiment
):
    """Refused before it reaches the delay line or the plant: the episode goes on as if the
    bad action had never been sent."""
    text = disturbed_toml.replace("delay_steps = 3", f"delay_steps = {delay}")
    envs = [TrackingEnv(parse_experiment(text)) for _ in range(2)]
    for env in envs:
        env.reset(seed=0)
    for bad in ([np.nan, 0.0, 0.0, 0.0], [0.0, np.inf, 0.0, 0.0], [0.0, 0.0, -np.inf, 1.0]):
        with pytest.raises(ValueError, match=r"action must be 4 finite voltages \[V\] of shape"):
            envs[0].step(np.array(bad))
    for k in range(5):
        a = np.full(4, 3.0 * k)
        obs0, r0, *_, info0 = envs[0].step(a)
        obs1, r1, *_, info1 = envs[1].step(a)
        np.testing.assert_array_equal(obs0, obs1)
        np.testing.assert_array_equal(info0["voltage"], info1["voltage"])
        assert r0 == r1


def test_the_env_leaves_a_prepared_experiment_untouched(disturbed):
    before = disturbed.model.opt.disableflags
    env = TrackingEnv(disturbed)
    env.reset(seed=0)
    env.step(np.zeros(4))
    assert disturbed.model.opt.disableflags == before  # the env steps a private copy
    assert env.model is not disturbed.model
