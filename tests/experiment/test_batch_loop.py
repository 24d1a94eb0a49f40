"""A run inside a batch is the run alone: byte-identical metrics.json and bit-identical arrays.

Several experiments that share the plant's structure (but not its masses, damping or friction,
nor gains, noise, seed, battery, disturbances or delay) run together in one
``mujoco.batch.Batch`` (:func:`omni_mj.experiment.batched.run_batched`); each run's metrics
document and recorded arrays must equal those of :func:`omni_mj.experiment.runner.run_controller`
run alone, for SPAC, TSMC and CTC, whatever the batch holds and however many threads step it.
A row that diverges stops with its own reason; the others run to the end.
"""

from __future__ import annotations

import json
import tomllib

import numpy as np
import pytest

from omni_mj import resources
from omni_mj.experiment import config, pipeline, runner
from omni_mj.experiment.batched import batch_key, run_batched

NOISE = {"q": [0.001, 0.001, 0.002], "qdot": [0.01, 0.01, 0.02], "wheel_speed": 0.05}
ARRAYS = (
    "q",
    "qdot",
    "voltage",
    "wheel_speed",
    "wheel_contact",
    "tilt",
    "torque",
    "current",
    "slip",
    "qpos",
)


def _cfg(
    name: str, controllers: list[str], duration: float = 0.6, **dist
) -> config.ExperimentConfig:
    path = resources.experiments_dir() / f"{name}.toml"
    doc = tomllib.loads(path.read_text(encoding="utf-8"))
    doc["timing"]["duration"] = duration
    doc["metrics"] = {**doc.get("metrics", {}), "settle_time": 0.3}
    doc["controllers"] = [c for c in doc["controllers"] if c["type"] in controllers]
    doc["disturbances"] = {**doc.get("disturbances", {}), **dist}
    doc["seed"] = 7
    return config.parse(doc, str(path))


def _metrics(result: runner.ExperimentResult) -> str:
    cfg = result.config
    metrics = pipeline.experiment_metrics(cfg, result.runs, result.prepared.gains)
    return json.dumps(pipeline.metrics_document(metrics), sort_keys=True, allow_nan=True)


def _assert_same(alone: runner.ExperimentResult, batched: runner.ExperimentResult) -> None:
    assert _metrics(alone) == _metrics(batched)
    for a, b in zip(alone.runs, batched.runs, strict=True):
        assert (a.controller, a.status, a.reason) == (b.controller, b.status, b.reason)
        for field in ARRAYS:
            np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)
        assert a.diagnostics.keys() == b.diagnostics.keys()
        for key, value in a.diagnostics.items():
            np.testing.assert_array_equal(value, b.diagnostics[key], err_msg=key)


@pytest.mark.slow
@pytest.mark.parametrize("nthread", [1, 2])
def test_cells_in_a_batch_are_the_cells_alone(nthread: int) -> None:
    controllers = ["spac", "tsmc", "ctc"]
    cfgs = [
        _cfg("paper_a_exact", controllers),
        _cfg("paper_b_uncertain", controllers, noise=NOISE),
        _cfg(
            "paper_b_uncertain",
            controllers,
            noise=NOISE,
            delay_steps=2,
            forces=[{"kind": "step", "value": [5.0, -3.0, 0.5], "start": 0.2}],
            supply_voltage=[{"time": 0.3, "value": 20.0}],
        ),
    ]
    prepared = [runner.prepare(c) for c in cfgs]
    assert len({batch_key(p) for p in prepared}) == 1
    together = run_batched(prepared, nthread=nthread)
    for cfg, p, batched in zip(cfgs, prepared, together, strict=True):
        _assert_same(runner.run_experiment(cfg, prepared=p), batched)


@pytest.mark.slow
def test_a_diverging_row_stops_alone() -> None:
    push = [{"kind": "constant", "value": [0.0, 0.0, 400.0]}]  # spins the robot up: runaway
    cfgs = [_cfg("paper_a_exact", ["spac", "ctc"], forces=push), _cfg("paper_a_exact", ["spac"])]
    prepared = [runner.prepare(c) for c in cfgs]
    wild, calm = run_batched(prepared, nthread=2)
    assert {r.status for r in wild.runs} == {"diverged"}
    assert all(r.n_steps < len(prepared[0].samples.time) for r in wild.runs)
    assert [r.status for r in calm.runs] == ["completed"]
    for cfg, p, batched in zip(cfgs, prepared, (wild, calm), strict=True):
        _assert_same(runner.run_experiment(cfg, prepared=p), batched)


def test_experiments_of_different_structure_do_not_share_a_batch() -> None:
    short, long = _cfg("paper_a_exact", ["ctc"], 0.4), _cfg("paper_a_exact", ["ctc"], 0.5)
    with pytest.raises(ValueError, match="differ in plant structure or timing"):
        run_batched([runner.prepare(short), runner.prepare(long)])
