"""Run an experiment and write its run folder: the one path every entry point shares.

Order of writes: ``status.json`` (running), config, provenance; each controller's time series as
soon as it finishes (and the traceback of a controller that failed); then feasibility, metrics,
timing, figures, the recording; ``status.json`` last (``complete``, or ``incomplete`` if a run
was interrupted or anything failed on the way). A controller that fails (status ``failed``)
costs only its own run: the folder is complete, with its run as far as it got.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from omni_mj.controllers import make_gains
from omni_mj.controllers import source as controller_source
from omni_mj.errors import WriteError
from omni_mj.experiment import storage
from omni_mj.experiment.config import ExperimentConfig
from omni_mj.experiment.metrics import RunMetrics, compute_metrics, timing_metrics
from omni_mj.experiment.provenance import provenance
from omni_mj.experiment.results import RunResult
from omni_mj.experiment.runner import ExperimentResult, Prepared, prepare, run_experiment
from omni_mj.experiment.trace import OnChunk


def experiment_metrics(
    cfg: ExperimentConfig, runs: list[RunResult], gains: Mapping[str, object] | None = None
) -> dict[str, RunMetrics]:
    """Per controller label, the deterministic metrics of its run.

    ``gains`` maps labels to gains (``Prepared.gains``); built from ``cfg`` if not given.
    """
    by_label = {c.label: c for c in cfg.controllers}
    out = {}
    for run in runs:
        c = by_label[run.controller]
        out[run.controller] = compute_metrics(
            run,
            settle_time=cfg.metrics.settle_time,
            slip_threshold=cfg.metrics.slip_threshold,
            gains=gains[c.label] if gains is not None else make_gains(c.type, c.gains),
            controller_type=c.type,
        )
    return out


def metrics_document(metrics: dict[str, RunMetrics]) -> dict[str, dict[str, Any]]:
    """``metrics.json`` content (and a sweep cell's ``runs``): per label, its metrics as data."""
    return {label: m.as_dict() for label, m in metrics.items()}


def run_timing(run: RunResult) -> dict[str, float]:
    """``timing.json`` content of one run: :func:`timing_metrics` plus the control steps taken
    and the wall time per step [µs] (loop and derived signals)."""
    steps = run.n_steps
    us = run.wall_time / steps * 1e6 if steps else float("nan")
    return {**timing_metrics(run), "steps": steps, "us_per_step": us}


Artifact = Callable[[ExperimentResult, storage.RunFolder], None]
"""Writes something drawn from a finished experiment into its run folder (figures, recording)."""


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
    artifacts: Sequence[Artifact] = (),
    progress: Callable[[str, float, bool], None] | None = None,
    on_chunk: OnChunk | None = None,
) -> SavedRun:
    """Run ``cfg`` and write everything to the folder ``out``.

    Args:
        cfg: The experiment.
        out: The run folder (created; an earlier run folder there is replaced).
        only: A controller label or type to run alone.
        artifacts: Writers of what is drawn from the data (figures, the Rerun recording:
            :func:`omni_mj.viz.artifacts`), called in order after the data is written, unless a
            run was interrupted (Ctrl-C means "stop now").
        progress: Called with (label, fraction simulated, final).
        on_chunk: Handed each run in progress (the live Rerun stream:
            :func:`omni_mj.viz.artifacts.live_stream`); see :func:`runner.run_controller`.

    Returns:
        The result, the metrics written to ``metrics.json`` and the folder.

    Raises:
        ConfigError: The experiment is refused (before ``out`` is touched), or ``out`` is
            being written by another run.
        WriteError: A write failed; the folder is marked incomplete with the reason.
    """
    cfg.select(only)  # every refusal (unknown label, infeasible reference…) before touching `out`
    prepared = prepare(cfg)
    folder = storage.RunFolder(out)  # locked: a second writer is refused (ConfigError)
    try:
        return _write_run(cfg, folder, only, artifacts, progress, prepared, on_chunk)
    except KeyboardInterrupt:  # a Ctrl-C outside the loop (the loop's own is a run status)
        folder.mark_incomplete("interrupted by the user while writing the run folder")
        raise
    except WriteError as exc:  # a full disk, a read-only folder: one line, exit 2
        folder.mark_incomplete(str(exc))
        raise WriteError(f"{exc}; the run folder {folder.path} is marked incomplete") from None
    except BaseException as exc:  # a bug of omni_mj's own: the traceback follows on stderr
        folder.mark_incomplete(f"stopped by an error: {type(exc).__name__}: {exc}")
        raise
    finally:
        folder.release()


def _write_run(
    cfg: ExperimentConfig,
    folder: storage.RunFolder,
    only: str | None,
    artifacts: Sequence[Artifact],
    progress: Callable[[str, float, bool], None] | None,
    prepared: Prepared,
    on_chunk: OnChunk | None = None,
) -> SavedRun:
    """Everything :func:`run_and_save` writes into the locked ``folder``, in order."""
    folder.set_status("running")
    storage.write_json(folder.file("config.json"), cfg.as_dict())
    storage.write_json(
        folder.file("meta.json"),
        {
            **provenance(),
            "controllers": {c.label: controller_source(c.type) for c in cfg.select(only)},
            "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        },
    )
    result = run_experiment(
        cfg,
        only=only,
        progress=progress,
        on_run=folder.add_run,
        prepared=prepared,
        on_chunk=on_chunk,
    )
    metrics = _write_results(cfg, result, folder)
    interrupted = any(r.status == "interrupted" for r in result.runs)
    if not interrupted:  # Ctrl-C means "stop now": only the data is written
        for write in artifacts:
            write(result, folder)
    folder.set_status(
        "incomplete" if interrupted else "complete",
        **({"reason": "interrupted by the user"} if interrupted else {}),
    )
    return SavedRun(result, metrics, folder.path)


def _write_results(
    cfg: ExperimentConfig, result: ExperimentResult, folder: storage.RunFolder
) -> dict[str, RunMetrics]:
    """Write feasibility, metrics, timing and parameters into ``folder``; returns the metrics."""
    storage.write_json(folder.file("feasibility.json"), dataclasses.asdict(result.feasibility))
    metrics = experiment_metrics(cfg, result.runs, result.prepared.gains)
    storage.write_json(folder.file("metrics.json"), metrics_document(metrics))
    storage.write_json(
        folder.file("timing.json"), {r.controller: run_timing(r) for r in result.runs}
    )
    storage.write_json(
        folder.file("params.json"),
        {"plant": result.plant_params.to_dict(), "nominal": result.nominal_params.to_dict()},
    )
    return metrics
