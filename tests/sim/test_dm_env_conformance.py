"""dm_env's own conformance suite on the Environment, and a spec that never changes.

``dm_env.test_utils.EnvironmentTestMixin`` checks the dm_env contract (FIRST/MID/LAST, specs
of every step, reset behaviour) against :func:`omni_mj.sim.task.make_environment`, once per
disturbance configuration. Noise and delay belong to the runner's sensing and actuation chain,
not to the plant: on the Environment those configurations check that a DisturbanceConfig
holding them is accepted and leaves the contract intact.
"""

from __future__ import annotations

import numpy as np
import pytest
from absl.testing import absltest
from dm_env import test_utils

from omni_mj.experiment.config import CircleReference, DisturbanceConfig, ForceConfig
from omni_mj.sim import plant
from omni_mj.sim.task import TrackingTask, make_environment

CONTROL_PERIOD = 0.004
DURATION = 0.04  # 10 steps per episode: the action sequence below crosses two episode ends
NOMINAL_VS = 24.0

CONFIGS = {
    "none": DisturbanceConfig(),
    "forces": DisturbanceConfig(
        forces=(
            ForceConfig("constant", (5.0, 0.0, 0.0)),
            ForceConfig("step", (0.0, 20.0, 0.0), start=0.01),
            ForceConfig("impulse", (50.0, 0.0, 1.0), start=0.02, width=0.004),
            ForceConfig("sinusoid", (0.0, 0.0, 3.0), start=0.0, frequency=25.0),
        )
    ),
    "noise": DisturbanceConfig(noise_q=(0.001, 0.001, 0.002), noise_wheel_speed=0.05),
    "delay": DisturbanceConfig(delay_steps=2),
    "supply": DisturbanceConfig(supply_voltage_changes=((0.012, 12.0), (0.024, 6.0))),
    "supply_rise": DisturbanceConfig(supply_voltage_changes=((0.02, 30.0),)),
}


def _environment(disturbances: DisturbanceConfig):
    task = TrackingTask(CircleReference().build(), (1.0, 0.0, 0.0), disturbances)
    return make_environment(plant.load_model(), task, CONTROL_PERIOD, duration=DURATION)


class _Conformance(test_utils.EnvironmentTestMixin):
    disturbances = DisturbanceConfig()

    def make_object_under_test(self):
        return _environment(self.disturbances)

    def make_action_sequence(self):
        """Random voltages across the whole spec, long enough for two episode ends."""
        rng = np.random.default_rng(0)
        spec = self.environment.action_spec()
        for _ in range(25):
            yield rng.uniform(spec.minimum, spec.maximum)


for _name, _dist in CONFIGS.items():  # one TestCase class per configuration
    _cls = type(f"TestConformance_{_name}", (_Conformance, absltest.TestCase), {})
    _cls.disturbances = _dist
    globals()[_cls.__name__] = _cls
del _cls


@pytest.mark.parametrize("name", ["supply", "supply_rise"])
def test_action_spec_is_the_nominal_range_during_and_between_episodes(name):
    env = _environment(CONFIGS[name])
    first = env.action_spec()
    specs = []
    for _ in range(2):  # two episodes: the second starts after the supply changed
        ts = env.reset()
        specs.append(env.action_spec())
        while not ts.last():
            ts = env.step(np.full(4, 100.0))
            specs.append(env.action_spec())
    for spec in specs:
        assert spec == first
        np.testing.assert_array_equal(spec.maximum, NOMINAL_VS)
        np.testing.assert_array_equal(spec.minimum, -NOMINAL_VS)
    np.testing.assert_array_equal(env.physics.model.actuator_ctrlrange, [[-24.0, 24.0]] * 4)


@pytest.mark.parametrize(
    ("name", "t", "vs"),
    [
        ("supply", 0.0, 24.0),
        ("supply", 0.012, 12.0),
        ("supply", 0.03, 6.0),
        ("supply_rise", 0.016, 24.0),
        ("supply_rise", 0.02, 30.0),
    ],
)
def test_the_scheduled_supply_clips_inside_the_step(name, t, vs):
    """The voltage applied in a period is the request clipped to that period's battery."""
    env = _environment(CONFIGS[name])
    env.reset()
    task = env.task
    request = np.array([100.0, -100.0, 0.5 * vs, -0.5 * vs])
    while env.physics.data.time < t - 1e-9:
        env.step(np.zeros(4))
    env.step(request)
    np.testing.assert_array_equal(task.applied_supply, np.full(4, vs))
    np.testing.assert_array_equal(env.physics.data.ctrl, np.clip(request, -vs, vs))
    np.testing.assert_allclose(env.physics.voltages(), np.clip(request, -vs, vs))


def test_a_supply_above_the_nominal_range_reaches_the_motors():
    """MuJoCo's own clamp to the nominal ctrlrange must not cut a raised battery: the same
    state driven at 30 V and at 24 V gives different motor torques after one period."""
    torques = []
    for volts in (30.0, 24.0):
        env = _environment(CONFIGS["supply_rise"])
        env.reset()
        while env.physics.data.time < 0.02 - 1e-9:
            env.step(np.zeros(4))
        env.step(np.full(4, volts))
        torques.append(env.physics.motor_torques())
    assert np.all(np.abs(torques[0]) > np.abs(torques[1]))


def test_a_bad_action_is_refused_and_changes_nothing():
    """A NaN or wrongly shaped action is a ValueError with the shape and bounds; the episode
    goes on as if it had not been sent; close() may be called twice."""
    env, twin = _environment(CONFIGS["forces"]), _environment(CONFIGS["forces"])
    env.reset()
    twin.reset()
    refused = (
        r"^action must be 4 finite voltages \[V\] of shape \(4,\) within ±24 V "
        r"\(beyond it the plant clips to the battery\), "
    )
    for bad, got in ((np.zeros(3), r"got shape \(3,\)"), ([0, 0, np.nan, 0], r"got \[ 0\.")):
        with pytest.raises(ValueError, match=refused + got):
            env.step(bad)
    for _ in range(3):
        a, b = env.step(np.full(4, 5.0)), twin.step(np.full(4, 5.0))
        assert a.step_type == b.step_type
        for key, value in a.observation.items():
            np.testing.assert_array_equal(value, b.observation[key], err_msg=key)
    env.close()
    env.close()


if __name__ == "__main__":
    absltest.main()
