"""The dm_control Environment of an experiment: its plant, reference, start pose, timing and
plant disturbances, with the experiment's duration as its time limit.

:func:`omni_mj.sim.task.make_environment` builds an Environment from parts and has no time limit
unless given one; :func:`tracking_environment` builds it from an experiment file's config the
way the runner would run it. Measurement noise and actuation delay are the runner's sensing and
actuation chain, which dm_control's Environment does not model: the Gymnasium env
(:mod:`omni_mj.gym`) applies them as the runner does.
"""

from __future__ import annotations

import copy

from dm_control.rl import control

from omni_mj.experiment.config import ExperimentConfig
from omni_mj.experiment.runner import Prepared, prepare
from omni_mj.sim.task import TrackingTask, make_environment

__all__ = ["episode_time_limit", "tracking_environment"]


def episode_time_limit(cfg: ExperimentConfig) -> float:
    """The time limit [s] that ends an episode after exactly the runner's number of steps.

    dm_control ends an episode once ``steps ≥ time_limit / control_period``; with the runner's
    ``n = round(duration / control_period)`` steps, half a period short of ``n`` periods keeps
    float rounding from adding or removing a step.
    """
    n = round(cfg.timing.duration / cfg.timing.control_period)
    return (n - 0.5) * cfg.timing.control_period


def tracking_environment(
    experiment: ExperimentConfig | Prepared, *, time_limit: float | None = None
) -> control.Environment:
    """A dm_env Environment over a private copy of the experiment's plant.

    Args:
        experiment: The experiment, or what :func:`~omni_mj.experiment.runner.prepare` made of
            it (the plant is compiled once).
        time_limit: Episode length [s]; default the experiment's ``timing.duration`` (exactly
            its number of control periods, see :func:`episode_time_limit`); ``float("inf")``
            for none.

    Raises:
        ConfigError: From :func:`~omni_mj.experiment.runner.prepare` (an infeasible reference
            the file does not ``run_anyway``, …).
    """
    prepared = experiment if isinstance(experiment, Prepared) else prepare(experiment)
    cfg = prepared.config
    task = TrackingTask(prepared.reference, cfg.initial.q, cfg.disturbances)
    limit = episode_time_limit(cfg) if time_limit is None else time_limit
    model = copy.deepcopy(prepared.model)  # PlantStep sets a flag on it: the shared one stays
    return make_environment(model, task, cfg.timing.control_period, duration=limit)
