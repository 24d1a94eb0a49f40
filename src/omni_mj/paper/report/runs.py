"""The report's experiments, each run :data:`~omni_mj.paper.noise.RUNS` times for its noise floor.

``omni-mj reproduce`` commits four kinds of numbers: the paper's scenarios on the MuJoCo plant
(``scenario``), the same two in the paper's own world (``paper_world``: the claim map's ladder
rung 0), SPAC's φ̂ over a long noisy run (``drift``) and the nominal models against MuJoCo
(``validation``). A :class:`Job` names one experiment; :func:`measured` runs it unperturbed
(with its figures) and with :data:`~omni_mj.paper.noise.RUNS` − 1 perturbation seeds
(:mod:`omni_mj.experiment.perturb`), on every core, and returns the median numbers and the
noise floors (:func:`omni_mj.paper.noise.summarize`).
"""

from __future__ import annotations

import dataclasses
import shutil
import tempfile
from pathlib import Path
from typing import Any, Literal

import numpy as np

from omni_mj import resources
from omni_mj.experiment import config, perturb, pipeline, storage
from omni_mj.experiment.metrics import RunMetrics, position_rmse
from omni_mj.experiment.reference_config import HEADING_KEYS, REFERENCE_KEYS
from omni_mj.experiment.runner import ExperimentResult, run_experiment
from omni_mj.paper import noise
from omni_mj.paper.map.cells import condition_document
from omni_mj.paper.map.spec import load_map
from omni_mj.paper.report.settings import FAST, KEYS, SCENARIOS, VARIANTS
from omni_mj.paper.report.switching_bound import uncertainty_bound
from omni_mj.paper.validation import models as validation
from omni_mj.robot.dynamics import make_nominal
from omni_mj.robot.params import Params
from omni_mj.viz.artifacts import artifacts
from omni_mj.viz.figures import PHI_UNIT

__all__ = [
    "Job",
    "Measured",
    "drift_config",
    "fast_jobs",
    "measured",
    "paper_world_config",
    "run_job",
    "scenario_config",
]

Kind = Literal["scenario", "paper_world", "drift", "validation"]


@dataclasses.dataclass(frozen=True)
class Job:
    """One experiment of the report.

    Attributes:
        kind: Which experiment.
        key: The scenario (``"A"``, ``"B"``) of a ``scenario`` or ``paper_world`` job.
        labels: Only these controllers of a ``scenario`` (None: all, with the variants).
        figures: Folder that receives the unperturbed run's figures (None: no figures).
    """

    kind: Kind
    key: str = ""
    labels: tuple[str, ...] | None = None
    figures: Path | None = None


@dataclasses.dataclass(frozen=True)
class Measured:
    """Median numbers and noise floors of some jobs, by job name (same shapes)."""

    numbers: dict[str, Any]
    floors: dict[str, Any]


def _with_variants(
    cfg: config.ExperimentConfig, labels: tuple[str, ...] | None
) -> config.ExperimentConfig:
    ctrls = list(cfg.controllers)
    for label, variant in VARIANTS.items():
        ctrls.append(config.ControllerConfig(variant.kind, label, variant.gains))
    if labels is not None:
        ctrls = [c for c in ctrls if c.label in labels]
    outputs = dataclasses.replace(cfg.outputs, record=False)
    return dataclasses.replace(cfg, controllers=tuple(ctrls), outputs=outputs)


def scenario_config(key: str, labels: tuple[str, ...] | None = None) -> config.ExperimentConfig:
    """Scenario ``key`` with the named variants (:data:`VARIANTS`), or only ``labels``."""
    return _with_variants(config.load(resources.experiments_dir() / SCENARIOS[key]), labels)


def paper_world_config(key: str) -> config.ExperimentConfig:
    """Scenario ``key`` in the paper's own world: the claim map's ladder rung 0 (the ``ode``
    plant, no voltage limit, 0.2 ms control, no noise; ``experiments/map/claim_map.toml``)
    with the map's controllers (SPAC and TSMC, as the paper's figures) and the scenario's own
    start pose, duration and settling time (no scatter)."""
    spec = load_map()
    rung0 = next(c for c in spec.conditions if c.group == "ladder")
    duration = config.load(spec.scenarios[key]).timing.duration
    return config.parse(condition_document(spec, rung0, key, duration, None), rung0.id)


def drift_config(duration: float = 120.0) -> config.ExperimentConfig:
    """SPAC's φ̂ over a long run with measurement noise (10× the map's sensor), with and
    without leakage (eq. 21 has none), at a 2 ms control period."""
    cfg = config.load(resources.experiments_dir() / "paper_a_exact.toml")
    dist = dataclasses.replace(
        cfg.disturbances, noise_q=(0.002, 0.002, 0.005), noise_qdot=(0.02, 0.02, 0.05)
    )
    ctrls = (
        config.ControllerConfig("spac", "spac", {}),
        config.ControllerConfig("spac", "spac_leak", {"leakage": 0.01}),
    )
    return dataclasses.replace(
        cfg,
        name="drift",
        controllers=ctrls,
        disturbances=dist,
        timing=dataclasses.replace(cfg.timing, duration=duration, control_period=0.002),
        outputs=dataclasses.replace(cfg.outputs, record=False, figures=False),
    )


def _setup(cfg: config.ExperimentConfig) -> dict[str, Any]:
    """What of the experiment config is kept with each scenario's numbers (``_setup``), so the
    report's prose can quote it: plant, reference (the keys its kind and heading mode use),
    timing, start pose ``q0``, ``settle_time``."""
    d = cfg.as_dict()
    ref = cfg.reference
    unused = {k for k, kinds in REFERENCE_KEYS.items() if ref.kind not in kinds} | {
        k for k, modes in HEADING_KEYS.items() if ref.heading_mode not in modes
    }
    return {
        "plant": d["plant"],
        "reference": {k: v for k, v in d["reference"].items() if k not in unused},
        "timing": d["timing"],
        "q0": d["initial"]["q"],
        "settle_time": d["metrics"]["settle_time"],
    }


def _scenario_numbers(
    cfg: config.ExperimentConfig, result: ExperimentResult, metrics: dict[str, RunMetrics]
) -> dict[str, Any]:
    """One scenario's entry of ``claims.json``: per label the kept metrics, then the context.

    Besides the metrics, the report's prose quotes: the steady-state RMSE of §IV.A's claim, the
    in-loop compute cost, the plant's and the nominal model's parameters with Table I for
    comparison, the uncertainty bound the nominal model leaves along the reference
    (``_uncertainty``: :func:`~omni_mj.paper.report.switching_bound.uncertainty_bound` with the
    derived
    model of the plant's parameters, what ``tsmc_ksw``'s gain is sized to), the reference's
    demands against the limits and the setup (the unperturbed start pose: a perturbation is no
    part of the setup).
    """
    numbers: dict[str, Any] = {
        label: {k: getattr(m, k) for k in KEYS} for label, m in metrics.items()
    }
    for r in result.runs:
        numbers[r.controller]["position_rmse_last_half"] = position_rmse(
            r.t, r.e, cfg.timing.duration / 2
        )
    numbers["_cost_us"] = {r.controller: float(np.median(r.compute_us)) for r in result.runs}
    numbers["_params"] = {
        "plant": result.plant_params.to_dict(),
        "nominal": result.nominal_params.to_dict(),
        "table1": Params.table1().to_dict(),
    }
    numbers["_uncertainty"] = _uncertainty(result)
    numbers["_feasibility"] = dataclasses.asdict(result.feasibility)
    numbers["_setup"] = _setup(cfg)
    return storage.jsonable(numbers)  # as read back from claims.json: NaN → None, lists


def _uncertainty(result: ExperimentResult) -> list[float]:
    """Δ̄ per axis [N, N, N m] between the derived model with the plant's parameters and the
    controllers' nominal model, along the sampled reference (0 where the nominal model is the
    plant's)."""
    samples, nominal = result.prepared.samples, result.prepared.nominal
    plant = make_nominal("derived", result.plant_params, back_emf=nominal.back_emf)
    return list(uncertainty_bound(plant, nominal, samples.q, samples.qdot, samples.qddot))


def _run_scenario(
    cfg: config.ExperimentConfig, seed: int | None, figures: Path | None
) -> dict[str, Any]:
    """One scenario's numbers (perturbed by ``seed``), its figures copied to ``figures``."""
    run_cfg = cfg if seed is None else perturb.perturbed(cfg, seed)
    with tempfile.TemporaryDirectory() as tmp:
        made = artifacts(run_cfg, record=False, figures=figures is not None)
        saved = pipeline.run_and_save(run_cfg, Path(tmp), artifacts=made)
        if figures is not None:
            shutil.rmtree(figures, ignore_errors=True)
            shutil.copytree(saved.folder / "figures", figures)
    assert saved.result is not None  # reproduce is not interrupted but by an exception
    return _scenario_numbers(cfg, saved.result, saved.metrics)


def _drift(seed: int | None, figure: Path | None) -> dict[str, Any]:
    """The drift run's numbers per controller; its φ̂ plot to ``figure`` (if given)."""
    cfg = drift_config()
    result = run_experiment(cfg if seed is None else perturb.perturbed(cfg, seed))
    drift = {}
    for run in result.runs:
        phi = run.diagnostics["phi_hat"]
        half = len(phi) // 2
        drift[run.controller] = {
            "t_half": float(run.t[half]),
            "t_end": float(run.t[-1] + run.control_period),
            "phi_hat_at_60s": float(phi[half]),
            "phi_hat_final": float(phi[-1]),
            "growth_last_half": float(phi[-1] - phi[half]),
            "position_rmse_after_settle": pipeline.experiment_metrics(
                cfg, [run], result.prepared.gains
            )[run.controller].position_rmse_after_settle,
        }
    if figure is not None:
        _drift_figure(result, figure)
    return drift


def _drift_figure(result: ExperimentResult, path: Path) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 3.5), dpi=110)
    ax = fig.add_subplot()
    for run in result.runs:
        phi = np.asarray(run.diagnostics["phi_hat"], dtype=float)
        ax.plot(run.t, np.where(phi > 0, phi, np.nan), label=run.controller)  # log scale
    ax.set_yscale("log")
    ax.set(xlabel="time [s]", ylabel=f"φ̂ [{PHI_UNIT}]",
           title="Parameter drift: φ̂ with measurement noise (log scale)")  # fmt: skip
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    with storage.atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")


def _validation(seed: int | None, figures: Path | None) -> dict[str, Any]:
    """The model validation (its start headings perturbed by ``seed``); ``validation.png``
    copied into ``figures`` (if given)."""
    with tempfile.TemporaryDirectory() as tmp:
        report = validation.run_validation(out=Path(tmp), perturbation=seed)
        if figures is not None and (Path(tmp) / "validation.png").is_file():
            figures.mkdir(parents=True, exist_ok=True)
            shutil.copy(Path(tmp) / "validation.png", figures / "validation.png")
    return report


def run_job(job: Job, seed: int | None) -> dict[str, Any]:
    """The numbers of one run of ``job`` (perturbation ``seed``; None: unperturbed, with the
    figures the job asks for)."""
    figures = job.figures if seed is None else None
    if job.kind == "scenario":
        folder = None if figures is None else figures / f"figures_{job.key}"
        return _run_scenario(scenario_config(job.key, job.labels), seed, folder)
    if job.kind == "paper_world":
        folder = None if figures is None else figures / f"figures_{job.key}_rung0"
        return _run_scenario(paper_world_config(job.key), seed, folder)
    if job.kind == "drift":
        return _drift(seed, None if figures is None else figures / "drift.png")
    return _validation(seed, figures)


def _run_one(item: tuple[Job, int | None]) -> dict[str, Any]:
    return run_job(*item)


def measured(
    jobs: dict[str, Job],
    runs: int = noise.RUNS,
    workers: int | None = None,
    first_seed: int | None = None,
) -> Measured:
    """Run every job ``runs`` times on ``workers`` processes (default: one per core) and
    summarize each job's runs: unperturbed, then perturbation seeds 1 … ``runs`` − 1 (the
    committed numbers), or seeds ``first_seed`` … ``first_seed + runs − 1`` (another set of
    draws: what another machine's last bits give)."""
    seeds = (None, *range(1, runs)) if first_seed is None else range(first_seed, first_seed + runs)
    items = [(job, seed) for job in jobs.values() for seed in seeds]
    results = noise.run_all(_run_one, items, workers)
    numbers, floors = {}, {}
    for i, name in enumerate(jobs):
        numbers[name], floors[name] = noise.summarize(results[i * runs : (i + 1) * runs])
    return Measured(numbers, floors)


def fast_jobs() -> dict[str, Job]:
    """What ``--check --fast`` recomputes: :data:`FAST`'s scenarios and controllers."""
    return {f"scenarios/{key}": Job("scenario", key, labels) for key, labels in FAST.items()}
