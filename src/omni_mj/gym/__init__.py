"""Gymnasium front door (the optional ``gym`` extra: ``pip install 'omni_mj[gym]'``).

Importing this package registers :data:`ENV_ID`, so from a fresh interpreter::

    import gymnasium
    env = gymnasium.make("omni_mj.gym:omni_mj/Tracking-v0", experiment="paper_a_exact")

(gymnasium imports ``omni_mj.gym`` before it looks the id up). The env,
:class:`~omni_mj.gym.env.TrackingEnv`, is documented there: spaces, reward, seeding,
termination and truncation. It needs gymnasium, imported at the top of its modules; nothing
else in omni_mj imports this package (an import-linter contract in pyproject.toml).

Rendering (``render_mode="rgb_array"``) is offscreen through EGL: ``MUJOCO_GL`` defaults to
``egl`` here, which takes effect if mujoco was not imported before this package (otherwise set
``MUJOCO_GL=egl`` in the environment).
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco's first import: headless rendering

import gymnasium

from omni_mj.gym.env import OBSERVATION_FIELDS, TrackingEnv, load_experiment

__all__ = ["ENV_ID", "OBSERVATION_FIELDS", "TrackingEnv", "load_experiment"]

ENV_ID = "omni_mj/Tracking-v0"
"""The registered id: namespace ``omni_mj``, name ``Tracking``, version 0."""

if ENV_ID not in gymnasium.registry:  # importing twice (or reloading) registers once
    gymnasium.register(id=ENV_ID, entry_point="omni_mj.gym.env:TrackingEnv")
