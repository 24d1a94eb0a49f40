"""Run an experiment and write its run folder: the one path every entry point shares.

Order of writes: ``status.json`` (running), config, provenance; each controller's time series as
soon as it finishes; then feasibility, metrics, timing, figures, the recording; ``status.json``
last (``complete``, or ``incomplete`` if a run was interrupted or anything failed on the way).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from omni_mj.controllers import make_gains
from omni_mj.errors import ConfigError
from omni_mj.experiment import storage
from omni_mj.experiment.config import ExperimentConfig
from omni_mj.experiment.metrics import compute_metrics, sliding_bound, timing_metrics
from omni_mj.experiment.results import RunResult
from omni_mj.experiment.runner import ExperimentResult, prepare, run_experiment


def experiment_metrics(
    cfg: ExperimentConfig, runs: list[RunResult], gains: Mapping[str, Any] | None = None
) -> dict[str, Any]:
    """``metrics.json`` content: per controller label, deterministic metrics.

    ``gains`` maps labels to gains (``Prepared.gains``); built from ``cfg`` if not given.
    """
    out = {}
    by_label = {c.label: c for c in cfg.controllers}
    for run in runs:
        c = by_label[run.controller]
        out[run.controller] = {
            "type": c.type,
            **compute_metrics(
                run,
                settle_time=cfg.settle_time,
                slip_threshold=cfg.slip_threshold,
                gains=gains[c.label] if gains is not None else make_gains(c.type, c.gains),
            ),
        }
    return out


def run_timing(run: RunResult) -> dict[str, float]:
    """``timing.json`` content of one run: :func:`timing_metrics` plus the control steps taken
    and the wall time per step [µs] (loop and derived signals)."""
    steps = run.n_steps
    us = run.wall_time / steps * 1e6 if steps else float("nan")
    return {**timing_metrics(run), "steps": steps, "us_per_step": us}


def run_and_save(
    cfg: ExperimentConfig,
    out: Path,
    *,
    only: str | None = None,
    record: bool | None = None,
    figures: bool | None = None,
    progress: Callable[[str, float, bool], None] | None = None,
) -> tuple[ExperimentResult | None, Path]:
    """Run ``cfg`` and write everything to the folder ``out``.

    Returns:
        The experiment result (``None`` if interrupted before any run finished) and the folder.
    """
    record = cfg.record if record is None else record
    figures = cfg.figures if figures is None else figures
    prepared = prepare(cfg)  # every refusal (infeasible reference, ...) before touching `out`
    if only is not None and not any(only in (c.label, c.type) for c in cfg.controllers):
        labels = [c.label for c in cfg.controllers]
        raise ConfigError(f"--controller must be one of {labels}, got {only!r}")
    folder = storage.RunFolder(out)
    folder.set_status("running")
    storage.write_json(folder.path / "config.json", cfg.as_dict())
    storage.write_json(
        folder.path / "meta.json",
        {**storage.provenance(), "started": time.strftime("%Y-%m-%dT%H:%M:%S%z")},
    )
    result: ExperimentResult | None = None
    try:
        result = run_experiment(
            cfg, only=only, progress=progress, on_run=folder.add_run, prepared=prepared
        )
        _write_results(folder.path, result)
        interrupted = any(r.status == "interrupted" for r in result.runs)
        if figures and not interrupted:  # Ctrl-C means "stop now": only the data is written
            from omni_mj.viz import figures as fig

            bounds = _s_bounds(prepared.gains)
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
    return result, folder.path


def _write_results(path: Path, result: ExperimentResult) -> None:
    """feasibility.json, metrics.json, timing.json and params.json of a finished experiment."""
    cfg, runs = result.config, result.runs
    storage.write_json(path / "feasibility.json", dataclasses.asdict(result.feasibility))
    metrics = experiment_metrics(cfg, runs, result.prepared.gains)
    storage.write_json(path / "metrics.json", metrics)
    storage.write_json(path / "timing.json", {r.controller: run_timing(r) for r in runs})
    params = {"plant": result.plant_params.to_dict(), "nominal": result.nominal_params.to_dict()}
    storage.write_json(path / "params.json", params)


def _s_bounds(gains: Mapping[str, Any]) -> dict[str, float]:
    bounds = {}
    for label, g in gains.items():
        K = getattr(g, "K", None)
        if K is not None:
            bounds[label] = sliding_bound(K)
    return bounds
