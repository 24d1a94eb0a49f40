"""The headings (the dm_control Environment's, the compiled unwrapper's) and the time limit.

The observed θ and θ_d are continuous across ±π (as the runner reports θ), each equal to the
wrapped angle up to whole turns; an experiment's Environment
(:func:`omni_mj.experiment.environment.tracking_environment`) ends after exactly the runner's
number of control periods, while :func:`make_environment` without a duration has no limit.
"""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest

from omni_mj.experiment import config
from omni_mj.experiment.config import CircleReference
from omni_mj.experiment.environment import tracking_environment
from omni_mj.experiment.runner import prepare
from omni_mj.sim import plant
from omni_mj.sim.heading import ContinuousHeading
from omni_mj.sim.task import TrackingTask, make_environment


def _whole_turns(angles: np.ndarray, wrapped: np.ndarray) -> np.ndarray:
    """Distance of ``angles − wrapped`` from the nearest multiple of 2π [rad]."""
    return np.abs(
        [math.remainder(a - w, 2 * math.pi) for a, w in zip(angles, wrapped, strict=True)]
    )


def test_heading_and_reference_heading_are_continuous_across_pi():
    """A robot spun at full voltage from θ = 3 rad turns ~12 rad in 3 s; a tangent reference on
    a circle at 2 rad/s turns 6 rad. Both cross ±π, neither jumps."""
    ref = CircleReference(rate=2.0, heading_mode="tangent").build()
    env = make_environment(plant.load_model(), TrackingTask(ref, (1.0, 0.0, 3.0)), 0.004)
    ts = env.reset()
    theta, theta_ref, yaw, yaw_ref = [], [], [], []
    for _ in range(750):
        theta.append(ts.observation["q"][2])
        theta_ref.append(ts.observation["q_ref"][2])
        yaw.append(env.physics.yaw())
        yaw_ref.append(ref(env.physics.data.time)[0][2])
        ts = env.step(np.full(4, 24.0))
    theta, theta_ref = np.array(theta), np.array(theta_ref)
    assert theta[0] == 3.0 and theta[-1] - theta[0] > 2 * math.pi  # more than a turn
    assert theta_ref[-1] - theta_ref[0] > math.pi
    # Per 4 ms the robot turns < 0.02 rad and the reference 0.008 rad: no 2π jumps.
    assert np.abs(np.diff(theta)).max() < 0.05
    assert np.abs(np.diff(theta_ref)).max() < 0.05
    assert _whole_turns(theta, np.array(yaw)).max() < 1e-9
    assert _whole_turns(theta_ref, np.array(yaw_ref)).max() < 1e-9


def test_the_first_heading_is_on_the_branch_nearest_the_reference():
    """Start at θ0 = −3 rad with the reference at +3 rad: θ is reported as 2π − 3 ≈ 3.28."""
    ref = CircleReference(heading=3.0).build()
    env = make_environment(plant.load_model(), TrackingTask(ref, (0.5, 0.5, -3.0)), 0.004)
    q = env.reset().observation["q"]
    assert q[2] == pytest.approx(2 * math.pi - 3.0, abs=1e-12)


EXPERIMENT = """
name = "limit"
[reference]
kind = "circle"
[timing]
physics_step = 0.001
control_period = {period}
duration = {duration}
[metrics]
settle_time = 0.0
[[controllers]]
type = "ctc"
"""


@pytest.mark.parametrize(
    ("period", "duration", "steps"),
    [(0.001, 0.7, 700), (0.003, 0.1, 33), (0.002, 0.05, 25)],  # 0.7 / 0.001 = 699.99…
)
def test_an_experiments_environment_ends_after_the_runners_steps(period, duration, steps):
    cfg = config.parse(tomllib.loads(EXPERIMENT.format(period=period, duration=duration)))
    prepared = prepare(cfg)
    assert len(prepared.samples.time) == steps  # the runner's count
    env = tracking_environment(prepared)
    for _ in range(2):  # two episodes
        ts, n = env.reset(), 0
        while not ts.last():
            ts = env.step(np.zeros(4))
            n += 1
        assert n == steps
    np.testing.assert_array_equal(prepared.model.opt.disableflags, 0)  # the shared plant untouched


def test_make_environment_without_a_duration_has_no_time_limit():
    ref = CircleReference().build()
    env = make_environment(plant.load_model(), TrackingTask(ref, (0.5, 0.5, 0.5)), 0.004)
    ts = env.reset()
    for _ in range(3000):  # 12 s: far beyond any default
        ts = env.step(np.zeros(4))
        assert ts.mid()


def test_the_unwrapper_follows_the_true_heading_and_the_ieee_remainder() -> None:
    """The compiled unwrapper is the turn-counting the module doc states: for a yaw that turns
    less than half a turn per step the unwrapped heading is the true one (up to the whole
    turns the start chose), and every step adds the IEEE remainder of the wrapped change
    (``math.remainder``), also when a step turns more than half a turn."""
    rng = np.random.default_rng(7)
    n, steps = 5, 400
    rates = np.array([0.0, 0.3, -0.3, 2.9, -3.3])  # rad per step: row 4 jumps > π
    yaw_true = rng.uniform(-3, 3, n) + np.cumsum(rates + 0.01 * rng.normal(size=(steps, n)), 0)
    wrapped = np.arctan2(np.sin(yaw_true), np.cos(yaw_true))
    near = rng.uniform(-10, 10, n)
    for i in range(n):
        h = ContinuousHeading()
        got = [h.start(float(wrapped[0, i]), float(near[i]))]
        assert abs(got[0] - near[i]) <= math.pi  # the branch nearest the target
        want = got[0]
        for k in range(1, steps):
            got.append(h.update(float(wrapped[k, i])))
            want += math.remainder(wrapped[k, i] - wrapped[k - 1, i], 2 * math.pi)
            assert got[-1] == pytest.approx(want, abs=1e-12 * (1 + abs(want)))
        if abs(rates[i]) + 0.05 < math.pi:  # then unwrapping recovers the true heading
            offset = got[0] - yaw_true[0, i]
            np.testing.assert_allclose(np.array(got) - offset, yaw_true[:, i], atol=1e-9)
