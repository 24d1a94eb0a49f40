"""A faulty controller ends only its own run, alone and in a batch, like a failing pytest item.

Every plugin of ``tests/faulty_controllers.py`` is computed torque until its fault, so its
record must be CTC's record cut at the fault (bit for bit); its run is ``failed`` with one line
naming the controller, the time and the cause; every other run of the experiment (and of the
batch) is exactly what it is without the faulty one.
"""

from __future__ import annotations

import dataclasses
import json
import tomllib

import numpy as np
import pytest

import faulty_controllers
from omni_mj import resources
from omni_mj.experiment import config, pipeline, runner
from omni_mj.experiment.batched import run_batched

FAULT_STEP = 100  # faulty_controllers.FAULT_TIME at a 1 ms period
KP = {"Kp": faulty_controllers.HEALTHY_KP}
SIGNALS = ("t", "q", "qdot", "voltage", "wheel_speed", "torque", "slip", "qpos", "qpos_t")

MID_RUN = {  # plugin → what its reason must say (each faults at t = 0.100 s)
    "Raises": "raised ZeroDivisionError: the plugin's own bug",
    "Exits": "raised SystemExit: 3",
    "ThreeVolts": "returned a bad voltage: ControlOutput.voltage must be 4 finite voltages [V] "
    "of shape (4,), got shape (3,)",
    "NaNVolts": "returned a bad voltage: ControlOutput.voltage must be 4 finite voltages [V] "
    "of shape (4,), got [nan nan nan nan]",
    "Mutates": "wrote into its inputs (the arrays of Measurement and Reference are read-only; "
    "copy one to change it): ValueError: assignment destination is read-only",
    "DropsDiagnostic": "must return the same diagnostics at every step: 's' is missing",
    "LawWritesItsInputs": "wrote into its inputs (the arrays of Measurement and Reference are "
    "read-only; copy one to change it): ValueError: assignment destination is read-only",
}
AT_START = {  # plugin → what its reason must say (each faults at t = 0.000 s)
    "NoGainsArgument": "broke the constructor contract cls(nominal, dt, gains): TypeError:",
    "ResetRaises": "raised RuntimeError: cannot reset in reset()",
    "NotAnOutput": "must return a ControlOutput from compute, got ndarray",
    "LawFailsToBuild": "broke the constructor contract cls(nominal, dt, gains): "
    "ArithmeticError: no law today",
    "ComplexVolts": "returned a bad voltage: ControlOutput.voltage must be 4 finite voltages "
    "[V] of shape (4,), got ndarray of dtype complex128",
}


def _cfg(types: list, duration: float = 0.3, **extra) -> config.ExperimentConfig:
    """paper_a_exact for ``duration`` s with the controllers ``types`` (names, or tables)."""
    path = resources.experiments_dir() / "paper_a_exact.toml"
    doc = tomllib.loads(path.read_text(encoding="utf-8"))
    doc["timing"]["duration"] = duration
    doc["metrics"] = {**doc.get("metrics", {}), "settle_time": 0.05}
    doc["controllers"] = [t if isinstance(t, dict) else {"type": t} for t in types]
    doc |= extra
    return config.parse(doc, str(path))


def _plugin(name: str) -> str:
    return f"faulty_controllers:{name}"


def _metrics(result: runner.ExperimentResult) -> str:
    metrics = pipeline.experiment_metrics(result.config, result.runs, result.prepared.gains)
    return json.dumps(pipeline.metrics_document(metrics), sort_keys=True, allow_nan=True)


def _same_run(a, b) -> None:  # type: ignore[no-untyped-def]
    assert (a.status, a.reason, a.n_steps) == (b.status, b.reason, b.n_steps)
    for field in SIGNALS:
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)
    assert a.diagnostics.keys() == b.diagnostics.keys()
    for key, value in a.diagnostics.items():
        np.testing.assert_array_equal(value, b.diagnostics[key], err_msg=key)


@pytest.fixture(scope="module")
def ctc_alone() -> runner.ExperimentResult:
    return runner.run_experiment(_cfg(["ctc"]))


@pytest.mark.parametrize("name", sorted(MID_RUN))
def test_a_mid_run_fault_fails_its_run_and_keeps_the_steps_before(name: str, ctc_alone):
    result = runner.run_experiment(_cfg([_plugin(name), "ctc"]))
    bad, ctc = result.runs
    assert bad.status == "failed"
    assert bad.reason == f"controller {name!r} ({_plugin(name)}) {MID_RUN[name]} at t = 0.100 s"
    assert bad.n_steps == FAULT_STEP  # the record ends with the last step the controller made
    cut = ctc_alone.runs[0].truncated(FAULT_STEP)
    _same_run(bad, dataclasses.replace(cut, status="failed", reason=bad.reason))
    _same_run(ctc, ctc_alone.runs[0])  # the other controller runs as if alone
    if name in ("Raises", "Exits", "Mutates", "LawWritesItsInputs"):
        assert bad.traceback.startswith("Traceback (most recent call last):")
        assert "faulty_controllers.py" in bad.traceback
    else:  # a rule the engine found: nothing was raised, the reason says it all
        assert bad.traceback == ""


@pytest.mark.parametrize("name", sorted(AT_START))
def test_a_fault_at_the_first_step_leaves_an_empty_failed_run(name: str, ctc_alone):
    result = runner.run_experiment(_cfg([_plugin(name), "ctc"]))
    bad, ctc = result.runs
    assert (bad.status, bad.n_steps) == ("failed", 0)
    assert bad.reason.startswith(f"controller {name!r} ({_plugin(name)}) {AT_START[name]}")
    assert bad.reason.endswith(" at t = 0.000 s")
    _same_run(ctc, ctc_alone.runs[0])
    metrics = json.loads(_metrics(result))  # an empty run has metrics too (NaN where undefined)
    assert metrics[name]["status"] == "failed" and metrics["ctc"]["status"] == "completed"


def test_legal_extremes_are_no_faults() -> None:
    """1e6 V is clipped to the battery (saturated, not failed); no diagnostics is allowed."""
    result = runner.run_experiment(_cfg([_plugin("HugeVolts"), _plugin("Silent")]))
    huge, silent = result.runs
    assert (huge.status, silent.status) == ("completed", "completed")
    assert np.all(np.abs(huge.voltage) == 24.0)
    assert silent.diagnostics == {} and np.all(silent.voltage == 0.0)


@pytest.mark.slow
def test_in_a_batch_a_faulty_row_ends_alone_and_the_others_keep_their_bits() -> None:
    """Rows of one law (two rows of Raises, one faulty), of other laws and of other cells."""
    cfgs = [
        _cfg([_plugin("Raises"), "ctc", "spac"]),
        _cfg([_plugin("HugeVolts"), _plugin("NoGainsArgument"), "ctc"], seed=3),
        _cfg([_plugin("NaNVolts"), _plugin("Mutates")], seed=5),
        _cfg(["tsmc", _plugin("ThreeVolts"), {"type": _plugin("Raises"), "gains": KP}], seed=9),
    ]
    prepared = [runner.prepare(c) for c in cfgs]
    delivered: list[int] = []
    together = run_batched(prepared, nthread=2, on_result=lambda e, r: delivered.append(e))
    for cfg, p, batched in zip(cfgs, prepared, together, strict=True):
        alone = runner.run_experiment(cfg, prepared=p)
        assert _metrics(alone) == _metrics(batched)
        for a, b in zip(alone.runs, batched.runs, strict=True):
            _same_run(a, b)
            assert a.traceback.splitlines()[-1:] == b.traceback.splitlines()[-1:]
    statuses = [[r.status for r in e.runs] for e in together]
    assert statuses == [
        ["failed", "completed", "completed"],
        ["completed", "failed", "completed"],
        ["failed", "failed"],
        ["completed", "failed", "completed"],  # Raises with this Kp does not raise
    ]
    # every run of cell 2 failed at t = 0.1 s, and so did cell 0's last (its compiled laws'
    # rows ran first, in their own engine): both were handed on while the others still ran
    assert delivered[:2] == [0, 2] and sorted(delivered) == [0, 1, 2, 3]
