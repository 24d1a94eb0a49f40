"""Experiments: the file, the closed loop, the results and what is kept of them.

An experiment file (TOML) is parsed into an :class:`ExperimentConfig` nested like its tables
(:mod:`~omni_mj.experiment.config`); :func:`~omni_mj.experiment.runner.prepare` builds the plant,
the nominal model, the reference and the gains once and checks feasibility and the storage a
run needs; the runner owns the loop (the engine, :mod:`~omni_mj.experiment.engine`) and returns
data (:class:`RunResult`); :func:`~omni_mj.experiment.metrics.compute_metrics` reduces a run to a
typed :class:`RunMetrics`; :func:`~omni_mj.experiment.pipeline.run_and_save` writes the run
folder (:mod:`~omni_mj.experiment.storage`: locked, atomic).
"""

from omni_mj.experiment import config, metrics, pipeline, runner, storage
from omni_mj.experiment.config import ExperimentConfig, load, parse
from omni_mj.experiment.metrics import RunMetrics, compute_metrics
from omni_mj.experiment.results import RunResult
from omni_mj.experiment.runner import ExperimentResult, prepare, run_experiment

__all__ = [
    "ExperimentConfig",
    "ExperimentResult",
    "RunMetrics",
    "RunResult",
    "compute_metrics",
    "config",
    "load",
    "metrics",
    "parse",
    "pipeline",
    "prepare",
    "run_experiment",
    "runner",
    "storage",
]
