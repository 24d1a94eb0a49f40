"""The engine's compiled loop (:mod:`omni_mj.experiment.engine_loop`) is the Python loop.

Both run the same kernels in the same order, so every recorded array of a run — states,
voltages, forces, frames, every diagnostic — must be equal bit for bit, for each bundled law and
its variants, with noise and delay, in a batch of rows on two threads; only the compute time per
step (a wall clock) differs. A row the compiled loop stops — a runaway, non-finite voltages —
stops at the same step with the same reason as in the Python loop.
"""

from __future__ import annotations

import tomllib

import numpy as np
import pytest
from test_batch_loop import ARRAYS, NOISE, _cfg

from omni_mj import resources
from omni_mj.controllers.kernels import laws
from omni_mj.controllers.spac import SPACGains, SPACLaw
from omni_mj.experiment import config, engine, runner
from omni_mj.experiment.batched import run_batched
from omni_mj.sim import native

pytestmark = pytest.mark.skipif(not native.AVAILABLE, reason="no compiled loop on this platform")


def _supplied(name: str, controllers: list[str], volts: float) -> config.ExperimentConfig:
    path = resources.experiments_dir() / f"{name}.toml"
    doc = tomllib.loads(path.read_text(encoding="utf-8"))
    doc["timing"]["duration"] = 2.0
    doc["metrics"] = {**doc.get("metrics", {}), "settle_time": 0.3}
    doc["plant"] = {**doc.get("plant", {}), "supply_voltage": volts}
    doc["controllers"] = [c for c in doc["controllers"] if c["type"] in controllers]
    return config.parse(doc, str(path))


def _python_loop(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(engine.engine_loop, "eligible", lambda rows, laws: False)


def _assert_same_runs(a: runner.RunResult, b: runner.RunResult) -> None:
    assert (a.controller, a.status, a.reason, a.n_steps) == (
        b.controller,
        b.status,
        b.reason,
        b.n_steps,
    )
    for field in ARRAYS:
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)
    assert a.diagnostics.keys() == b.diagnostics.keys()
    for key, value in a.diagnostics.items():
        np.testing.assert_array_equal(value, b.diagnostics[key], err_msg=key)


def test_the_bundled_laws_run_in_the_compiled_loop(monkeypatch: pytest.MonkeyPatch) -> None:
    def python_loop(self: engine.Engine) -> None:
        raise AssertionError("stepped from Python")

    monkeypatch.setattr(engine.Engine, "_steps", python_loop)
    cfg = _cfg("paper_a_exact", ["spac", "tsmc", "ctc", "rbf_smc"], duration=0.4)
    result = runner.run_experiment(cfg)
    assert [r.status for r in result.runs] == ["completed"] * 4


def test_a_python_law_in_a_batch_leaves_the_compiled_laws_in_the_compiled_loop(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A batch that holds a law with no compiled loop (PID+FF) runs that law's rows from
    Python and every other row in the compiled loop, each row as it runs alone."""
    in_python: list[list[str]] = []
    python_loop = engine.Engine._steps

    def watched(self: engine.Engine) -> None:
        in_python.append([r.name for r in self.rows])
        python_loop(self)

    path = resources.experiments_dir() / "paper_b_uncertain.toml"
    doc = tomllib.loads(path.read_text(encoding="utf-8"))
    doc["timing"]["duration"] = 0.4
    doc["metrics"] = {**doc.get("metrics", {}), "settle_time": 0.3}
    doc["controllers"] = [{"type": "spac"}, {"type": "pid_ff"}, {"type": "tsmc"}]
    doc["disturbances"] = {**doc.get("disturbances", {}), "noise": NOISE, "delay_steps": 1}
    cfgs = [config.parse({**doc, "seed": seed}, str(path)) for seed in (3, 4)]
    prepared = [runner.prepare(c) for c in cfgs]
    alone = [runner.run_experiment(c, prepared=p) for c, p in zip(cfgs, prepared, strict=True)]
    monkeypatch.setattr(engine.Engine, "_steps", watched)
    batch = run_batched(prepared, nthread=2)
    assert in_python == [["'pid_ff'", "'pid_ff'"]]  # the two experiments' PID+FF rows
    for one, both in zip(alone, batch, strict=True):
        for a, b in zip(one.runs, both.runs, strict=True):
            assert b.status == "completed"
            _assert_same_runs(a, b)


@pytest.mark.slow
def test_the_compiled_loop_is_the_python_loop_bit_for_bit(monkeypatch: pytest.MonkeyPatch) -> None:
    controllers = ["spac", "tsmc", "ctc", "rbf_smc"]
    cfgs = [
        _cfg("paper_a_exact", controllers),
        _cfg("paper_b_uncertain", controllers, noise=NOISE, delay_steps=2),
    ]
    prepared = [runner.prepare(c) for c in cfgs]
    compiled = run_batched(prepared, nthread=2)
    alone = [runner.run_experiment(c, prepared=p) for c, p in zip(cfgs, prepared, strict=True)]
    _python_loop(monkeypatch)
    python = run_batched(prepared, nthread=2)
    for c, p, a in zip(compiled, python, alone, strict=True):
        for x, y, z in zip(c.runs, p.runs, a.runs, strict=True):
            assert x.status == "completed"
            _assert_same_runs(x, y)
            _assert_same_runs(x, z)
            assert np.all(x.compute_us > 0) and np.all(np.isfinite(x.compute_us))


@pytest.mark.slow
def test_a_runaway_stops_the_compiled_loop_where_it_stops_the_python_loop(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    cfg = _supplied("paper_a_exact", ["spac", "ctc"], 600.0)  # a wheel past 3× no-load
    prepared = runner.prepare(cfg)
    compiled = runner.run_experiment(cfg, prepared=prepared)
    _python_loop(monkeypatch)
    python = runner.run_experiment(cfg, prepared=prepared)
    assert compiled.runs[0].status == "diverged", compiled.runs[0].reason
    for x, y in zip(compiled.runs, python.runs, strict=True):
        _assert_same_runs(x, y)


def test_non_finite_voltages_fail_the_row_in_the_compiled_loop_as_in_the_python_loop(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    cfg = _cfg("paper_a_exact", ["spac"], duration=0.4)
    prepared = runner.prepare(cfg)
    ctrl = cfg.controllers[0]

    def broken() -> SPACLaw:
        law = SPACLaw([prepared.nominal], cfg.timing.control_period, [SPACGains()])
        law.kernel_args()[0][:, laws.SPAC_K] = np.nan  # T = NaN from the first step
        return law

    compiled = runner.run_controller(prepared, ctrl, controller=broken())
    _python_loop(monkeypatch)
    python = runner.run_controller(prepared, ctrl, controller=broken())
    assert compiled.status == "failed"
    assert "returned non-finite voltages" in compiled.reason
    _assert_same_runs(compiled, python)
