"""Shared fixtures: compiled models are cached per session (compiling takes ~0.1 s)."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco's first import: offscreen rendering

import mujoco
import numpy as np
import pytest

from omni_mj.sim import plant
from omni_mj.sim.physics import OmniPhysics


@pytest.fixture(scope="session")
def nominal_model() -> mujoco.MjModel:
    return plant.load_model("nominal")


@pytest.fixture()
def physics(nominal_model: mujoco.MjModel) -> OmniPhysics:
    """A fresh physics at the ``home`` keyframe."""
    physics = OmniPhysics.from_mj_model(nominal_model)
    with physics.reset_context():
        mujoco.mj_resetDataKeyframe(physics.model.ptr, physics.data.ptr, 0)
    return physics


@pytest.fixture()
def rng() -> np.random.Generator:
    return np.random.default_rng(20240607)
