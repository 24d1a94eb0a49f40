"""Fuzzing what a plugin controller returns, raises and writes, in the batched and the single loop.

Each case gives two scripted plugin rows (:mod:`scripted`, :func:`outputs.faults`) and computed
torque one batch of 30 control steps (:func:`omni_mj.experiment.batched.run_batched`), then runs
the first plugin row alone (the single loop). Invariants:

* nothing escapes, and no Python warning is raised (metrics included);
* computed torque's run is bit for bit the run it makes without the plugins;
* a plugin row whose script is legal completes; one that breaks the contract at step k is
  ``failed`` with k steps recorded (the legal voltages before the fault, clipped), its reason
  one line naming the controller, the time and the cause (the exception's type, or the rule);
* the single loop gives the plugin row the status, reason and record of its batched row.
"""

from __future__ import annotations

import tomllib
import warnings

import budget
import numpy as np
import outputs
import scripted
from hypothesis import event, given, note
from hypothesis import strategies as st

from omni_mj import resources
from omni_mj.experiment import config, pipeline, runner
from omni_mj.experiment.batched import run_batched

STEPS = 30
PLUGIN = "scripted:Scripted"
LABELS = ("a", "b")


def _experiment() -> runner.Prepared:
    path = resources.experiments_dir() / "paper_a_exact.toml"
    doc = tomllib.loads(path.read_text(encoding="utf-8"))
    doc["timing"]["duration"] = STEPS * doc["timing"].get("control_period", 0.001)
    doc["metrics"] = {"settle_time": 0.01}
    doc["controllers"] = [
        {"type": PLUGIN, "label": label, "gains": {"script": i}} for i, label in enumerate(LABELS)
    ] + [{"type": "ctc"}]
    scripted.SCRIPTS.update({i: _legal() for i in range(len(LABELS))})
    return runner.prepare(config.parse(doc, str(path)))


def _legal() -> dict:
    return {"kind": "volts", "step": 0, "before": np.zeros(4), "legal": True,
            "what": "zeros", "payload": np.zeros(4)}  # fmt: skip


PREPARED = _experiment()
DT = PREPARED.config.timing.control_period
CTC_ALONE = runner.run_experiment(PREPARED.config, only="ctc", prepared=PREPARED).runs[0]


def _check_row(run, case: dict, label: str) -> None:  # type: ignore[no-untyped-def]
    if case["legal"]:
        assert (run.status, run.reason, run.n_steps) == ("completed", "", STEPS)
        return
    k = case["step"]
    assert run.status == "failed"
    assert run.n_steps == k
    np.testing.assert_array_equal(run.voltage, np.clip(np.tile(case["before"], (k, 1)), -24, 24))
    assert "\n" not in run.reason and len(run.reason) < 500
    assert run.reason.startswith(f"controller {label!r} ({PLUGIN}) ")
    assert run.reason.endswith(f" at t = {k * DT:.3f} s")
    if case["kind"] in ("raise", "init", "reset"):
        assert f"{case['what']}" in run.reason and run.traceback.startswith("Traceback")
    if case["kind"] == "mutate":
        assert "wrote into its inputs" in run.reason


def _same(a, b) -> None:  # type: ignore[no-untyped-def]
    assert (a.status, a.reason, a.n_steps) == (b.status, b.reason, b.n_steps)
    for field in ("q", "qdot", "voltage", "wheel_speed", "torque", "qpos"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)


@budget.fuzz_settings("controller")
@given(cases=st.tuples(outputs.faults(STEPS), outputs.faults(STEPS)))
def test_fuzzed_controller_outputs(cases: tuple[dict, dict]) -> None:
    for i, case in enumerate(cases):
        note(f"{LABELS[i]}: {case['kind']} at step {case['step']}: {case['what']}")
        event(f"{case['kind']}: {'legal' if case['legal'] else 'a fault'}")
        scripted.SCRIPTS[i] = case
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        (together,) = run_batched([PREPARED])
        (alone,) = runner.run_experiment(PREPARED.config, only="a", prepared=PREPARED).runs
        metrics = pipeline.experiment_metrics(PREPARED.config, together.runs, PREPARED.gains)
    *plugins, ctc = together.runs
    _same(ctc, CTC_ALONE)
    _same(plugins[0], alone)
    for run, case, label in zip(plugins, cases, LABELS, strict=True):
        _check_row(run, case, label)
        assert metrics[label].status == run.status
