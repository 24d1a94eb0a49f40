"""The baselines pid_ff, lqr and mpc as experiment-file controllers: run from a file by the CLI,
run in a batch (bit for bit the runs alone), in a sweep, and on scenario A at the operating
point (slow: 20 s each).

Scenario A's bounds: RMSE ≤ 10 mm for t ≥ 5 s is the requirement the baselines were added
under (the MuJoCo plant's rollers and contacts, which the nominal model lacks, leave CTC at
1.2 mm, REPORT.md); the applied voltage never exceeds Vs (the allocation clips), and the MPC's
requests never reach it: its constraints at the measured state are |V| ≤ Vs − 0.1 V, a margin
1000× OSQP's tolerance (1e-4), so not one of its wheel-steps is clipped.
"""

from __future__ import annotations

import json
import tomllib

import numpy as np
import pytest
from test_batch_loop import _assert_same

from omni_mj import cli, resources
from omni_mj.experiment import config, pipeline, runner
from omni_mj.experiment.batched import run_batched
from omni_mj.sweep import load_sweep, run_sweep

BASELINES = ("pid_ff", "lqr", "mpc")
BASE = (resources.experiments_dir() / "paper_a_exact.toml").read_text(encoding="utf-8")


def _text(duration: float, settle: float, controllers: str) -> str:
    """paper_a_exact with ``controllers`` (TOML), ``duration`` s, metrics after ``settle`` s."""
    text = BASE[: BASE.index("[[controllers]]")]
    text = text.replace("duration = 20.0", f"duration = {duration}")
    text = text.replace("settle_time = 5.0", f"settle_time = {settle}")
    return text + controllers + "\n[outputs]\nrecord = false\nfigures = false\n"


CONTROLLERS = """
[[controllers]]
type = "pid_ff"

[[controllers]]
type = "lqr"
gains = { Q_e = [1e4, 1e4, 2500.0] }

[[controllers]]
type = "mpc"

[[controllers]]
type = "mpc"
label = "mpc_4ms"
gains = { solve_every = 4, horizon = 10, prediction_step = 0.02 }
"""


def test_an_experiment_file_runs_each_baseline(tmp_path, capsys) -> None:
    path = tmp_path / "baselines.toml"
    path.write_text(_text(0.3, 0.2, CONTROLLERS), encoding="utf-8")
    args = ["run", str(path), "--no-record", "--no-figures", "--json", "-q"]
    assert cli.main([*args, "--out", str(tmp_path / "run")]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["status"] == "completed"
    runs = summary["runs"]
    assert list(runs) == ["pid_ff", "lqr", "mpc", "mpc_4ms"]
    assert [r["type"] for r in runs.values()] == ["pid_ff", "lqr", "mpc", "mpc"]
    assert all(r["status"] == "completed" for r in runs.values())
    assert runs["mpc"]["saturation_fraction_after_settle"] == 0.0


def test_baselines_in_a_batch_are_the_runs_alone() -> None:
    doc = tomllib.loads(_text(0.3, 0.2, CONTROLLERS))
    other = {**doc, "seed": 3, "plant": {**doc["plant"], "base_mass_scale": 1.2}}
    other["disturbances"] = {"noise": {"q": [0.001, 0.001, 0.002], "qdot": [0.01, 0.01, 0.02]}}
    cfgs = [config.parse(doc, "a"), config.parse(other, "b")]
    prepared = [runner.prepare(c) for c in cfgs]
    together = run_batched(prepared, nthread=1)
    for cfg, p, batched in zip(cfgs, prepared, together, strict=True):
        _assert_same(runner.run_experiment(cfg, prepared=p), batched)


def test_a_sweep_runs_the_baselines(tmp_path) -> None:
    (tmp_path / "base.toml").write_text(_text(0.3, 0.2, CONTROLLERS), encoding="utf-8")
    sweep_file = tmp_path / "sweep.toml"
    sweep_file.write_text(
        'name = "baselines"\nbase = "base.toml"\nseeds = 1\n'
        'controllers = ["pid_ff", "lqr", "mpc", "mpc_4ms"]\n'
        '[[axes]]\nfield = "uncertainty"\nvalues = [1.0, 1.5]\n',
        encoding="utf-8",
    )
    result = run_sweep(load_sweep(sweep_file), tmp_path / "out", workers=1)
    assert (result.computed, result.skipped) == (2, 0)
    rows = result.table.read_text(encoding="utf-8").splitlines()[1:]
    assert len(rows) == 2 * 4
    assert all(",completed," in row for row in rows)


@pytest.mark.slow
@pytest.mark.parametrize("name", BASELINES)
def test_scenario_a_at_the_operating_point(name: str) -> None:
    """paper_a_exact (circle R = 1 m at 0.5 rad/s, 1 kHz, 24 V), 20 s, the defaults."""
    doc = tomllib.loads(_text(20.0, 5.0, f'[[controllers]]\ntype = "{name}"\n'))
    cfg = config.parse(doc, "paper_a_exact")
    result = runner.run_experiment(cfg)
    (run,) = result.runs
    assert run.status == "completed", run.reason
    metrics = pipeline.experiment_metrics(cfg, result.runs, result.prepared.gains)[name]
    assert metrics.position_rmse_after_settle <= 0.010
    vs = result.prepared.nominal.params.Vs
    assert vs == 24.0 and np.abs(run.voltage).max() <= vs
    if name == "mpc":
        assert np.abs(run.diagnostics["voltage_request"]).max() <= vs
        assert metrics.saturation_fraction == 0.0
        assert set(np.unique(run.diagnostics["qp_status"])) <= {1, 2}  # solved (inaccurate)
