"""Last-bit perturbations of an experiment's start pose: how the noise floor is measured.

SPAC's bang-bang loop is chaotic: a difference in the last bits of any intermediate result
(numpy's SIMD dispatch, libm, a MuJoCo release, another CPU) grows into another trajectory
within seconds, so a number such as SPAC's RMSE is one draw from a distribution, not a
constant of the code. That distribution is measured here by running the same experiment with
the start pose ``initial.q`` moved by :data:`SCALE` (m, m, rad) in a direction drawn from a
perturbation seed: 1e-12 is ~10⁴ ulps of the 0.5 m start pose, far below anything physical
(MuJoCo's contact solver tolerance is 1e-8) and far above the rounding it stands in for, so the
trajectories part as they part between machines.

:func:`perturbed` is what ``omni-mj reproduce`` uses to measure each committed number's noise
floor. :data:`ENV` switches a perturbation on for every experiment a process prepares
(:func:`omni_mj.experiment.runner.prepare` applies :func:`from_environment`), sweep workers
included: the test suite uses it to stand in for another CPU. It is not a user setting.
"""

from __future__ import annotations

import dataclasses
import os

import numpy as np

from omni_mj.errors import ConfigError
from omni_mj.experiment.config import ExperimentConfig

__all__ = ["ENV", "SCALE", "from_environment", "offset", "perturbed"]

SCALE = 1e-12
"""Size of a perturbation of the start pose [m, m, rad per component]."""
ENV = "OMNI_MJ_PERTURB"
"""Environment variable: a non-negative integer perturbation seed applied to every prepared
experiment (unset or empty: none)."""


def offset(seed: int) -> np.ndarray:
    """The perturbation ``seed`` adds to ``initial.q``: :data:`SCALE` times three uniforms in
    [−1, 1] from its own Generator, shape (3,)."""
    return SCALE * np.random.default_rng([0x5EED, seed]).uniform(-1.0, 1.0, 3)


def perturbed(cfg: ExperimentConfig, seed: int) -> ExperimentConfig:
    """``cfg`` with its start pose moved by :func:`offset` ``(seed)``."""
    x, y, theta = (float(v) for v in np.asarray(cfg.initial.q, dtype=float) + offset(seed))
    q = (x, y, theta)
    return dataclasses.replace(cfg, initial=dataclasses.replace(cfg.initial, q=q))


def from_environment(cfg: ExperimentConfig) -> ExperimentConfig:
    """``cfg`` perturbed by the seed in :data:`ENV`, or ``cfg`` itself when it is unset.

    Raises:
        ConfigError: :data:`ENV` is set to something other than a non-negative integer.
    """
    text = os.environ.get(ENV, "").strip()
    if not text:
        return cfg
    if not text.isdigit():
        raise ConfigError(f"{ENV}={text!r}: must be a non-negative integer perturbation seed")
    return perturbed(cfg, int(text))
