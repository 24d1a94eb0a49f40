"""``omni-mj reproduce``: every claim of the paper checked by one command.

Runs the paper's two scenarios (all controllers, plus named variants), the same two in the
paper's own world (the claim map's ladder rung 0: SPAC and TSMC on the ``ode`` plant), the
nominal-model validation, a long parameter-drift run and the controller cost benchmark;
derives a verdict per claim from the numbers; writes ``docs/reproduction/REPORT.md``, its
figures, and ``claims.json`` (the numbers). ``--check`` recomputes the numbers and compares them
with the committed ``claims.json`` within :data:`TOLERANCES`; ``--fast`` restricts that to
scenario A's SPAC and TSMC (what the test suite runs).
"""

from __future__ import annotations

import dataclasses
import math
import shutil
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from omni_mj import resources
from omni_mj.errors import ConfigError
from omni_mj.experiment import config, pipeline, storage
from omni_mj.experiment.metrics import RunMetrics, position_rmse
from omni_mj.experiment.runner import ExperimentResult, run_experiment
from omni_mj.paper import claims, report, validation
from omni_mj.paper.cost import controller_costs
from omni_mj.paper.ladder_evidence import ladder_evidence
from omni_mj.paper.map_spec import condition_document, load_map
from omni_mj.paper.settings import (
    COST_VARIANTS,
    FAST,
    KEYS,
    SCENARIOS,
    TOLERANCES,
    VARIANTS,
)
from omni_mj.robot.params import Params
from omni_mj.viz.artifacts import artifacts

__all__ = [
    "COST_VARIANTS",
    "FAST",
    "KEYS",
    "SCENARIOS",
    "TOLERANCES",
    "VARIANTS",
    "check",
    "compare",
    "paper_world_config",
    "report_dir",
    "reproduce",
    "run_cost",
    "run_drift",
    "run_paper_world",
    "run_scenarios",
    "run_validation",
]

EXPERIMENTS_DIR = resources.experiments_dir()


def report_dir() -> Path:
    """Where the report goes by default: ``docs/reproduction`` of the checkout this package
    runs from, else ``reproduction/`` under the current directory (an installed wheel)."""
    root = resources.checkout_root()
    return (root / "docs" if root is not None else Path.cwd()) / "reproduction"


def _with_variants(
    cfg: config.ExperimentConfig, labels: tuple[str, ...] | None
) -> config.ExperimentConfig:
    ctrls = list(cfg.controllers)
    for label, (kind, gains) in VARIANTS.items():
        ctrls.append(config.ControllerConfig(kind, label, gains))
    if labels is not None:
        ctrls = [c for c in ctrls if c.label in labels]
    outputs = dataclasses.replace(cfg.outputs, record=False)
    return dataclasses.replace(cfg, controllers=tuple(ctrls), outputs=outputs)


def run_scenarios(out: Path, fast: bool = False) -> dict[str, Any]:
    """Run scenarios A and B (or the fast subset); figures go to ``out/figures_<scenario>``."""
    numbers: dict[str, Any] = {}
    for key, file in SCENARIOS.items():
        if fast and key not in FAST:
            continue
        cfg = _with_variants(config.load(EXPERIMENTS_DIR / file), FAST[key] if fast else None)
        numbers[key] = _run_scenario(cfg, None if fast else out / f"figures_{key}")
    return numbers


def _run_scenario(cfg: config.ExperimentConfig, figures: Path | None) -> dict[str, Any]:
    """Run one scenario's experiment, its figures (if any) copied to ``figures``; its numbers."""
    with tempfile.TemporaryDirectory() as tmp:
        made = artifacts(cfg, record=False, figures=figures is not None)
        saved = pipeline.run_and_save(cfg, Path(tmp), artifacts=made)
        if figures is not None:
            shutil.rmtree(figures, ignore_errors=True)
            shutil.copytree(saved.folder / "figures", figures)
    assert saved.result is not None  # reproduce is not interrupted but by an exception
    return _scenario_numbers(cfg, saved.result, saved.metrics)


def paper_world_config(key: str) -> config.ExperimentConfig:
    """Scenario ``key`` in the paper's own world: the claim map's ladder rung 0 (the ``ode``
    plant, no voltage limit, 0.2 ms control, no noise; ``experiments/map/claim_map.toml``)
    with the map's controllers (SPAC and TSMC, as the paper's figures) and the scenario's own
    start pose, duration and settling time (no scatter)."""
    spec = load_map()
    rung0 = next(c for c in spec.conditions if c.group == "ladder")
    duration = config.load(spec.scenarios[key]).timing.duration
    return config.parse(condition_document(spec, rung0, key, duration, None), rung0.id)


def run_paper_world(out: Path, figures: bool = True) -> dict[str, Any]:
    """Scenarios A and B on rung 0 (:func:`paper_world_config`); figures go to
    ``out/figures_<scenario>_rung0``, beside the MuJoCo plant's ``figures_<scenario>``."""
    return {
        key: _run_scenario(
            paper_world_config(key), out / f"figures_{key}_rung0" if figures else None
        )
        for key in SCENARIOS
    }


def _setup(cfg: config.ExperimentConfig) -> dict[str, Any]:
    """What of the experiment config is kept with each scenario's numbers (``_setup``), so the
    report's prose can quote it: plant, reference, timing, start pose ``q0``, ``settle_time``."""
    d = cfg.as_dict()
    return {
        "plant": d["plant"],
        "reference": d["reference"],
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
    comparison, the reference's demands against the limits and the setup.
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
    numbers["_feasibility"] = dataclasses.asdict(result.feasibility)
    numbers["_setup"] = _setup(cfg)
    return storage.jsonable(numbers)  # as read back from claims.json: NaN → None, lists


def run_cost() -> dict[str, dict[str, float]]:
    """Compute cost of SPAC and RBF-SMC per step, timed apart from the simulation [µs]."""
    return controller_costs(COST_VARIANTS, steps=5000, repeats=5)


def run_drift(out: Path, duration: float = 120.0) -> dict[str, Any]:
    """SPAC's φ̂ over a long noisy run, with and without leakage (eq. 21 has none)."""
    cfg = config.load(EXPERIMENTS_DIR / "paper_a_exact.toml")
    dist = dataclasses.replace(
        cfg.disturbances, noise_q=(0.002, 0.002, 0.005), noise_qdot=(0.02, 0.02, 0.05)
    )
    ctrls = (
        config.ControllerConfig("spac", "spac", {}),
        config.ControllerConfig("spac", "spac_leak", {"leakage": 0.01}),
    )
    cfg = dataclasses.replace(
        cfg,
        name="drift",
        controllers=ctrls,
        disturbances=dist,
        timing=dataclasses.replace(cfg.timing, duration=duration, control_period=0.002),
        outputs=dataclasses.replace(cfg.outputs, record=False, figures=False),
    )
    result = run_experiment(cfg)
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 3.5), dpi=110)
    ax = fig.add_subplot()
    drift = {}
    for run in result.runs:
        phi = run.diagnostics["phi_hat"]
        ax.plot(run.t, phi, label=run.controller)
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
    ax.set(xlabel="time [s]", ylabel="φ̂", title="Parameter drift: φ̂ with measurement noise")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    out.mkdir(parents=True, exist_ok=True)
    with storage.atomic_path(out / "drift.png") as tmp:
        fig.savefig(tmp, format="png")
    return drift


def run_validation(out: Path) -> dict[str, Any]:
    """Nominal models against MuJoCo (see :mod:`omni_mj.paper.validation`)."""
    with tempfile.TemporaryDirectory() as tmp:
        report = validation.run_validation(out=Path(tmp))
        if (Path(tmp) / "validation.png").is_file():
            shutil.copy(Path(tmp) / "validation.png", out / "validation.png")
    return report


def _is_num(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def compare(old: Any, new: Any, path: str = "", timing: bool = False) -> list[str]:
    """Differences between two number trees beyond :data:`TOLERANCES`.

    ``old`` is the committed tree, ``new`` the recomputed one. A key in only one of them is a
    difference (a number added since the commit means: regenerate with ``omni-mj reproduce``).
    Lists of equal length are compared element by element.
    """
    timing = timing or path.endswith("_cost_us") or "cost" in path
    if isinstance(old, dict) and isinstance(new, dict):
        diffs = []
        for k in old:
            if k not in new:
                diffs.append(f"{path}/{k}: missing in the new numbers")
            else:
                diffs += compare(old[k], new[k], f"{path}/{k}", timing)
        return diffs + [f"{path}/{k}: not in the committed numbers" for k in new if k not in old]
    if isinstance(old, list) and isinstance(new, list) and len(old) == len(new):
        return [
            d
            for i, (a, b) in enumerate(zip(old, new, strict=True))
            for d in compare(a, b, f"{path}/{i}", timing)
        ]
    if _is_num(old) and _is_num(new):
        rel = TOLERANCES["timing_rel"] if timing else TOLERANCES["rel"]
        if abs(new - old) > max(TOLERANCES["abs"], rel * abs(old)):
            return [f"{path}: committed {old:.6g}, now {new:.6g}"]
        return []
    if old != new and not (old is None and new is None):
        return [f"{path}: committed {old!r}, now {new!r}"]
    return []


def reproduce(out: Path | None = None) -> dict[str, Any]:
    """Run everything and write the report, its figures and ``claims.json`` into ``out``
    (default: :func:`report_dir`)."""
    out = report_dir() if out is None else out
    out.mkdir(parents=True, exist_ok=True)
    numbers = {
        "scenarios": run_scenarios(out),
        "paper_world": run_paper_world(out),
        "drift": run_drift(out),
        "validation": run_validation(out),
        "cost": run_cost(),
        "map_ladder": ladder_evidence(_committed_map(out)),
    }
    numbers["claims"] = claims.verdicts(numbers)
    storage.write_json(out / "claims.json", numbers)
    with storage.atomic_path(out / "REPORT.md") as tmp:
        tmp.write_text(report.render(numbers), encoding="utf-8")
    return numbers


def _committed_map(out: Path) -> dict[str, Any] | None:
    """The full claim map committed beside the report (``map.json``'s ``full``), if any: its
    ladder is evidence for the §IV.B cause sentence (:mod:`omni_mj.paper.ladder_evidence`)."""
    path = out / "map.json"
    return storage.read_json(path).get("full") if path.is_file() else None


def check(out: Path | None = None, fast: bool = False) -> list[str]:
    """Recompute and compare with the committed ``claims.json`` in ``out`` (default:
    :func:`report_dir`); returns the differences."""
    out = report_dir() if out is None else out
    committed_path = out / "claims.json"
    if not committed_path.is_file():
        raise ConfigError(
            f"no committed report numbers at {committed_path}; run 'omni-mj reproduce'"
        )
    committed = storage.read_json(committed_path)
    with tempfile.TemporaryDirectory() as tmp:
        new: dict[str, Any] = {"scenarios": run_scenarios(Path(tmp), fast=fast)}
        if not fast:
            new["paper_world"] = run_paper_world(Path(tmp), figures=False)
            new["drift"] = run_drift(Path(tmp))
            new["validation"] = run_validation(Path(tmp))
            new["cost"] = run_cost()
    if fast:  # only what was recomputed: scenario A's SPAC and TSMC
        committed = {
            "scenarios": {k: {c: committed["scenarios"][k][c] for c in v} for k, v in FAST.items()}
        }
        new["scenarios"] = {k: {c: new["scenarios"][k][c] for c in v} for k, v in FAST.items()}
    old = {k: v for k, v in committed.items() if k in new}  # "claims" is derived, not recomputed
    return compare(storage.jsonable(old), storage.jsonable(new))
