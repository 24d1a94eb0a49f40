"""Ode cells in a batch are the cells alone: byte-identical metrics.json, bit-identical arrays.

``[plant] backend = "ode"`` cells (the claim map's ladder) run together in one
:class:`~omni_mj.sim.ode_batch.OdeBatch` through :func:`omni_mj.experiment.batched.run_batched`;
each run must equal :func:`omni_mj.experiment.runner.run_controller` alone, for SPAC and TSMC,
with and without the battery limit, with measurement noise, a battery change, a disturbance
and a delay, whatever else the batch holds. Ode and MuJoCo cells, and ode cells of different
physics steps, never share a batch.
"""

from __future__ import annotations

import json
import tomllib

import numpy as np
import pytest

from omni_mj import resources
from omni_mj.experiment import config, pipeline, runner
from omni_mj.experiment.batched import batch_key, batchable, run_batched

NOISE = {"q": [0.001, 0.001, 0.002], "qdot": [0.01, 0.01, 0.02], "wheel_speed": 0.05}
ARRAYS = ("q", "qdot", "voltage", "wheel_speed", "wheel_contact", "tilt", "torque", "current")
ARRAYS += ("slip", "qpos", "supply_voltage")


def _cfg(name: str, plant: dict, period: float = 0.001, **dist) -> config.ExperimentConfig:
    path = resources.experiments_dir() / f"{name}.toml"
    doc = tomllib.loads(path.read_text(encoding="utf-8"))
    doc["plant"] = {**doc.get("plant", {}), **plant}
    doc["timing"].update(duration=0.3, control_period=period, physics_step=min(period, 0.001))
    doc["metrics"] = {**doc.get("metrics", {}), "settle_time": 0.15}
    doc["controllers"] = [c for c in doc["controllers"] if c["type"] in ("spac", "tsmc")]
    doc["disturbances"] = {**doc.get("disturbances", {}), **dist}
    doc["seed"] = 11
    return config.parse(doc, str(path))


def _metrics(result: runner.ExperimentResult) -> str:
    metrics = pipeline.experiment_metrics(result.config, result.runs, result.prepared.gains)
    return json.dumps(pipeline.metrics_document(metrics), sort_keys=True, allow_nan=True)


def _assert_same(alone: runner.ExperimentResult, batched: runner.ExperimentResult) -> None:
    assert _metrics(alone) == _metrics(batched)
    for a, b in zip(alone.runs, batched.runs, strict=True):
        assert (a.controller, a.status, a.reason) == (b.controller, b.status, b.reason)
        for field in ARRAYS:
            np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)
        for key, value in a.diagnostics.items():
            np.testing.assert_array_equal(value, b.diagnostics[key], err_msg=key)


ODE = {"backend": "ode"}
ODE_B = {"backend": "ode", "variant": "1.5F"}
UNLIMITED = {"backend": "ode", "supply_voltage": "unlimited"}


@pytest.mark.slow
def test_ode_cells_in_a_batch_are_the_cells_alone() -> None:
    push = [{"kind": "step", "value": [5.0, -3.0, 0.5], "start": 0.1}]
    cfgs = [
        _cfg("paper_a_exact", UNLIMITED),
        _cfg("paper_a_exact", ODE),
        _cfg("paper_b_uncertain", ODE_B, noise=NOISE),
        _cfg(
            "paper_b_uncertain",
            ODE_B,
            noise=NOISE,
            delay_steps=2,
            forces=push,
            supply_voltage=[{"time": 0.15, "value": 20.0}],
        ),
    ]
    prepared = [runner.prepare(c) for c in cfgs]
    assert all(batchable(p) for p in prepared) and len({batch_key(p) for p in prepared}) == 1
    for cfg, p, batched in zip(cfgs, prepared, run_batched(prepared), strict=True):
        _assert_same(runner.run_experiment(cfg, prepared=p), batched)


@pytest.mark.slow
def test_a_diverging_ode_row_stops_alone_and_the_others_run_on() -> None:
    spin = [{"kind": "step", "value": [0.0, 0.0, 2000.0], "start": 0.1}]  # beyond 24 V's hold
    cfgs = [_cfg("paper_a_exact", ODE, forces=spin), _cfg("paper_a_exact", ODE)]
    prepared = [runner.prepare(c) for c in cfgs]
    wild, calm = run_batched(prepared)
    assert {r.status for r in wild.runs} == {"diverged"}
    assert all("wheel speed beyond" in r.reason for r in wild.runs)
    assert all(100 < r.n_steps < 300 for r in wild.runs)  # the others ran on without them
    assert [r.status for r in calm.runs] == ["completed", "completed"]
    for cfg, p, batched in zip(cfgs, prepared, (wild, calm), strict=True):
        _assert_same(runner.run_experiment(cfg, prepared=p), batched)


def test_ode_and_mujoco_cells_and_ode_cells_of_other_steps_do_not_share_a_batch() -> None:
    keys = [
        batch_key(runner.prepare(c))
        for c in (
            _cfg("paper_a_exact", ODE),
            _cfg("paper_a_exact", {}),
            _cfg("paper_a_exact", ODE, period=0.0005),
            _cfg("paper_a_exact", {"backend": "ode", "ode_model": "paper"}),
        )
    ]
    assert len(set(keys)) == len(keys)
    with pytest.raises(ValueError, match="differ in plant structure or timing"):
        run_batched([runner.prepare(_cfg("paper_a_exact", c)) for c in (ODE, {})])
