"""Run an experiment and write its run folder: the one path every entry point shares.

Order of writes: ``status.json`` (running), config, provenance; each controller's time series as
soon as it finishes; then feasibility, metrics, timing, figures, the recording; ``status.json``
last (``complete``, or ``incomplete`` if a run was interrupted or anything failed on the way).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from omni_mj.controllers import make_gains
from omni_mj.experiment import storage
from omni_mj.experiment.config import ExperimentConfig
from omni_mj.experiment.metrics import RunMetrics, compute_metrics, sliding_bound, timing_metrics
from omni_mj.experiment.results import RunResult
from omni_mj.experiment.runner import ExperimentResult, prepare, run_experiment


def experiment_metrics(cfg: ExperimentConfig, runs: list[RunResult]) -> dict[str, RunMetrics]:
    """Per controller label, the deterministic metrics of its run."""
    by_label = {c.label: c for c in cfg.controllers}
    out = {}
    for run in runs:
        c = by_label[run.controller]
        out[run.controller] = compute_metrics(
            run,
            settle_time=cfg.metrics.settle_time,
            slip_threshold=cfg.metrics.slip_threshold,
            gains=make_gains(c.type, c.gains),
            controller_type=c.type,
        )
    return out


def metrics_document(metrics: dict[str, RunMetrics]) -> dict[str, dict[str, Any]]:
    """``metrics.json`` content (and a sweep cell's ``runs``): per label, its metrics as data."""
    return {label: m.as_dict() for label, m in metrics.items()}


@dataclasses.dataclass(frozen=True)
class SavedRun:
    """What :func:`run_and_save` ran and wrote."""

    result: ExperimentResult | None
    """The experiment result (``None`` if interrupted before any run finished)."""
    metrics: dict[str, RunMetrics]
    """Per controller label, the metrics written to ``metrics.json`` (empty if none was)."""
    folder: Path
    """The run folder."""


def run_and_save(
    cfg: ExperimentConfig,
    out: Path,
    *,
    only: str | None = None,
    record: bool | None = None,
    figures: bool | None = None,
    progress: Callable[[str, float, bool], None] | None = None,
) -> SavedRun:
    """Run ``cfg`` and write everything to the folder ``out``.

    Returns:
        The result, the metrics written to ``metrics.json`` and the folder.
    """
    record = cfg.outputs.record if record is None else record
    figures = cfg.outputs.figures if figures is None else figures
    cfg.select(only)  # every refusal (unknown label, infeasible reference…) before touching `out`
    prepared = prepare(cfg)
    folder = storage.RunFolder(out)
    folder.set_status("running")
    storage.write_json(folder.path / "config.json", cfg.as_dict())
    storage.write_json(
        folder.path / "meta.json",
        {**storage.provenance(), "started": time.strftime("%Y-%m-%dT%H:%M:%S%z")},
    )
    result: ExperimentResult | None = None
    metrics: dict[str, RunMetrics] = {}
    try:
        result = run_experiment(
            cfg, only=only, progress=progress, on_run=folder.add_run, prepared=prepared
        )
        metrics = _write_results(cfg, result, folder.path)
        interrupted = any(r.status == "interrupted" for r in result.runs)
        if figures and not interrupted:  # Ctrl-C means "stop now": only the data is written
            from omni_mj.viz import figures as fig

            bounds = _s_bounds(cfg)
            fig.make_all(
                result.runs, folder.path / "figures", vs=cfg.plant.supply_voltage, s_bounds=bounds
            )
        if record and not interrupted:
            from omni_mj.viz import recording

            recording.write_recording(folder.path / "recording.rrd", result.model, result.runs)
    except BaseException:
        folder.set_status("incomplete", reason="stopped while writing the run folder")
        raise
    folder.set_status(
        "incomplete" if interrupted else "complete",
        **({"reason": "interrupted by the user"} if interrupted else {}),
    )
    return SavedRun(result, metrics, folder.path)


def _write_results(
    cfg: ExperimentConfig, result: ExperimentResult, path: Path
) -> dict[str, RunMetrics]:
    """Write feasibility, metrics, timing and parameters into ``path``; returns the metrics."""
    storage.write_json(path / "feasibility.json", dataclasses.asdict(result.feasibility))
    metrics = experiment_metrics(cfg, result.runs)
    storage.write_json(path / "metrics.json", metrics_document(metrics))
    storage.write_json(path / "timing.json", {r.controller: timing_metrics(r) for r in result.runs})
    storage.write_json(
        path / "params.json",
        {"plant": result.plant_params.to_dict(), "nominal": result.nominal_params.to_dict()},
    )
    return metrics


def _s_bounds(cfg: ExperimentConfig) -> dict[str, float]:
    bounds = {}
    for c in cfg.controllers:
        K = getattr(make_gains(c.type, c.gains), "K", None)
        if K is not None:
            bounds[c.label] = sliding_bound(K)
    return bounds
