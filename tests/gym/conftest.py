"""Experiments the Gymnasium tests share: a short, fully disturbed one (forces, a battery drop,
measurement noise, a delay) whose heading starts near π, prepared once per session, a parser
for variants of it, and the bundled paper_a_exact prepared once."""

from __future__ import annotations

import tomllib
from collections.abc import Callable

import pytest

from omni_mj.experiment import config
from omni_mj.experiment.runner import Prepared, prepare
from omni_mj.gym import load_experiment

DISTURBED = """
name = "gym_disturbed"
seed = 7
[reference]
kind = "circle"
heading_mode = "fixed"
heading = 3.1
[initial]
q = [0.9, 0.1, 3.05]
[timing]
physics_step = 0.001
control_period = 0.002
duration = 0.6
[metrics]
settle_time = 0.3
[disturbances]
delay_steps = 3
[disturbances.noise]
q = [0.001, 0.002, 0.003]
qdot = [0.01, 0.02, 0.03]
wheel_speed = 0.05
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


@pytest.fixture(scope="session")
def disturbed_toml() -> str:
    """The disturbed experiment's TOML text (to derive variants with ``str.replace``)."""
    return DISTURBED


@pytest.fixture(scope="session")
def parse_experiment() -> Callable[[str], config.ExperimentConfig]:
    """Parse experiment TOML text."""
    return lambda text: config.parse(tomllib.loads(text), "test")


@pytest.fixture(scope="session")
def disturbed() -> Prepared:
    return prepare(config.parse(tomllib.loads(DISTURBED), "test"))


@pytest.fixture(scope="session")
def paper_a() -> Prepared:
    """The bundled paper_a_exact, prepared once (preparing takes ~1 s: the feasibility check)."""
    return prepare(load_experiment("paper_a_exact"))
