"""Cost bounds of a run before it starts: its storage, and a feasibility check whose cost does
not grow with the duration."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from omni_mj import cli, resources
from omni_mj.errors import ConfigError
from omni_mj.experiment import budget, config, runner
from omni_mj.experiment.feasibility import check_reference
from omni_mj.robot.params import Params
from omni_mj.sim import plant
from omni_mj.sim.model_params import params_from_model
from omni_mj.sim.references import Trajectory, circle, figure8, line

EXPERIMENT = """
name = "size"
[reference]
kind = "circle"
radius = 1.0
rate = 0.5
[initial]
q = [1.0, 0.0, 0.0]
[timing]
physics_step = 0.001
control_period = {control_period}
duration = {duration}
[outputs]
frame_rate = {frame_rate}
[metrics]
settle_time = 0.01
[[controllers]]
type = "spac"
"""


def _cfg(tmp_path, duration=0.2, control_period=0.002, frame_rate=30.0):
    path = tmp_path / "e.toml"
    text = EXPERIMENT.format(
        duration=duration, control_period=control_period, frame_rate=frame_rate
    )
    path.write_text(text, encoding="utf-8")
    return path


# --- storage bound ---------------------------------------------------------------------------


def test_the_estimate_is_the_recorders_storage_plus_the_diagnostic_allowance(tmp_path):
    """Every signal but the diagnostics is estimated exactly; the diagnostics by a bound."""
    cfg = config.load(_cfg(tmp_path, duration=0.2))
    run = runner.run_experiment(cfg).runs[0]  # complete: the arrays are the storage itself
    n, nq = run.n_steps, plant.load_model(cfg.plant).nq
    diag = sum(a.nbytes for a in run.diagnostics.values())
    signals = sum(a.nbytes for a in vars(run).values() if isinstance(a, np.ndarray))
    allowance = n * 8 * budget.DIAGNOSTIC_SIGNALS
    assert budget.run_storage_bytes(cfg, nq) - signals == allowance
    assert 0 < diag <= allowance


@pytest.mark.parametrize(
    ("duration", "control_period", "frame_rate"),
    [
        (1e7, 0.002, 30.0),  # 5e9 steps
        (1e300, 0.002, 30.0),  # the step count overflows an int
        (3600.0, 1e-5, 30.0),  # the smallest period allowed (= the smallest physics step)
        (7200.0, 0.001, 1e6),  # a frame every step of two hours
    ],
)
def test_a_run_too_large_for_storage_is_refused_by_check_and_run(
    tmp_path, capsys, duration, control_period, frame_rate
):
    path = _cfg(tmp_path, duration, control_period, frame_rate)
    if control_period < 0.001:  # the physics step must not exceed the period
        path.write_text(path.read_text().replace("physics_step = 0.001", "physics_step = 1e-5"))
    out = tmp_path / "run"
    for argv in (["check", str(path)], ["run", str(path), "--out", str(out)]):
        assert cli.main(argv) == 2
        err = capsys.readouterr().err
        assert "Traceback" not in err
        line = err.strip().splitlines()[-1]
        assert line.startswith("omni-mj: error: timing.duration = ")
        for name in ("timing.control_period", "outputs.frame_rate", "GB", "limit"):
            assert name in line
    assert not out.exists()  # refused before anything is written


def test_the_limit_is_where_the_estimate_says(tmp_path, monkeypatch):
    cfg = config.load(_cfg(tmp_path, duration=0.2))
    need = budget.run_storage_bytes(cfg, plant.load_model(cfg.plant).nq)
    monkeypatch.setattr(budget, "MAX_RUN_BYTES", need)
    runner.prepare(cfg)  # exactly at the limit: accepted
    monkeypatch.setattr(budget, "MAX_RUN_BYTES", need - 1)
    with pytest.raises(ConfigError, match=r"more than the limit"):
        runner.prepare(cfg)


def test_a_vanishing_frame_rate_records_one_frame_without_overflow(tmp_path):
    cfg = config.load(_cfg(tmp_path, duration=0.2, frame_rate=1e-300))
    run = runner.run_experiment(cfg).runs[0]
    assert len(run.qpos_t) == 1 and run.qpos_t[0] == 0.0


# --- feasibility cost ------------------------------------------------------------------------

W, S = 0.5, 0.8  # path rate and spin rate [rad/s]


def _traj(path, mode="fixed", spin=0.0):
    return Trajectory("custom", path, mode, 0.3, spin)


def _hidden(traj: Trajectory) -> Trajectory:
    """The same reference behind a plain function: no period known, so sampled in full."""
    return dataclasses.replace(traj, path=lambda t: traj.path(t))


PERIODS = [
    ("circle fixed", _traj(circle(1.0, W)), 2 * math.pi / W),
    ("circle tangent", _traj(circle(1.0, W), "tangent"), 2 * math.pi / W),
    ("circle spin", _traj(circle(1.0, W), "spin", S), 2 * math.pi / abs(W - S)),
    ("circle co-spin", _traj(circle(1.0, W), "spin", W), 0.0),
    ("figure8 fixed", _traj(figure8(1.0, W)), 2 * math.pi / W),
    ("figure8 tangent", _traj(figure8(1.0, W), "tangent"), 2 * math.pi / W),
    ("figure8 spin", _traj(figure8(1.0, W), "spin", S), None),
    ("line fixed", _traj(line((0.0, 0.0), (0.3, 0.1))), 0.0),
    ("line spin", _traj(line((0.0, 0.0), (0.3, 0.1)), "spin", S), 2 * math.pi / S),
    ("hand-made", _hidden(_traj(circle(1.0, W))), None),
]


@pytest.mark.parametrize(("name", "traj", "period"), PERIODS, ids=[p[0] for p in PERIODS])
def test_demand_periods(name, traj, period):
    assert traj.demand_period == (None if period is None else pytest.approx(period, rel=1e-12))


@pytest.mark.parametrize(
    ("name", "traj", "period"),
    [p for p in PERIODS if p[2]],
    ids=[p[0] for p in PERIODS if p[2]],
)
def test_the_demands_of_three_periods_are_those_of_one(name, traj, period):
    """Translation and rotation invariance of the robot on a uniform floor, checked: sampling
    three whole periods finds the peaks one period found (to the 5 ms sampling's resolution)."""
    params = Params.table1()
    one = check_reference(traj, params, duration=3 * period, friction=1.0)
    three = check_reference(_hidden(traj), params, duration=3 * period, friction=1.0)
    for field in ("peak_voltage", "peak_wheel_speed", "peak_traction"):
        assert getattr(one, field) == pytest.approx(getattr(three, field), rel=1e-4), field
    assert one.feasible == three.feasible


def test_an_hour_and_twenty_seconds_of_a_circle_give_the_same_numbers():
    params, calls = Params.table1(), []
    path = circle(1.0, 0.5)
    counted = dataclasses.replace(path, fn=lambda t: calls.append(t) or path.fn(t))
    traj = _traj(counted)
    short = check_reference(traj, params, duration=20.0, friction=1.0)
    n_short = len(calls)
    hour = check_reference(traj, params, duration=3600.0, friction=1.0)
    assert hour == short
    assert len(calls) == 2 * n_short  # the same samples again: the cost is one period's
    assert n_short <= round(2 * math.pi / 0.5 / 0.005) + 2


@pytest.mark.parametrize("name", ["paper_a_exact", "paper_b_uncertain"])
def test_the_shipped_experiments_get_the_whole_durations_verdict(name):
    cfg = config.load(resources.experiments_dir() / f"{name}.toml")
    model = plant.load_model(cfg.plant)
    params, mu, ref = params_from_model(model), cfg.plant.floor_friction, cfg.reference.build()
    fast = check_reference(ref, params, cfg.timing.duration, mu)
    whole = check_reference(_hidden(ref), params, cfg.timing.duration, mu)
    assert fast.feasible == whole.feasible
    for field in ("peak_voltage", "peak_wheel_speed", "peak_traction"):
        assert getattr(fast, field) == pytest.approx(getattr(whole, field), rel=1e-6), field
