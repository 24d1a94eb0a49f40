"""Runner reliability: determinism, divergence stops, interrupts, run-folder integrity."""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from omni_mj.experiment import config, pipeline, storage
from omni_mj.experiment.runner import prepare, run_experiment
from omni_mj.viz.artifacts import write_recording

SHORT = """
name = "short"
seed = {seed}
[reference]
kind = "circle"
radius = 1.0
rate = 0.5
[initial]
q = [1.0, 0.0, 0.0]
[timing]
physics_step = 0.001
control_period = 0.002
duration = {duration}
[metrics]
settle_time = {settle}
[disturbances.noise]
q = [0.001, 0.001, 0.002]
qdot = [0.01, 0.01, 0.02]
wheel_speed = 0.05
[[controllers]]
type = "{controller}"
{extra}
"""


def short_cfg(tmp_path: Path, *, seed=0, duration=1.0, controller="spac", extra="", name="e.toml"):
    path = tmp_path / name
    text = SHORT.format(
        seed=seed,
        duration=duration,
        controller=controller,
        extra=extra,
        settle=min(0.5, duration / 2),
    )
    path.write_text(text, encoding="utf-8")
    return config.load(path)


def test_same_seed_same_bytes_different_seed_differs(tmp_path):
    files = []
    for i, seed in enumerate((7, 7, 8)):
        cfg = short_cfg(tmp_path, seed=seed)
        saved = pipeline.run_and_save(cfg, tmp_path / f"run{i}")
        folder = saved.folder
        files.append((folder / "metrics.json").read_bytes())
        timing = json.loads((folder / "timing.json").read_text())["spac"]
        assert timing["steps"] == round(cfg.timing.duration / cfg.timing.control_period)
        assert timing["sim_time_s"] == timing["steps"] * cfg.timing.control_period
        assert timing["us_per_step"] == timing["wall_time_s"] / timing["steps"] * 1e6
    assert files[0] == files[1]
    assert files[0] != files[2]


def test_noise_is_paired_across_controllers(tmp_path):
    """Every controller sees the same noise draws: the first measurement noise is identical."""
    cfg = short_cfg(tmp_path, duration=0.1, extra='[[controllers]]\ntype = "ctc"\n')
    result = run_experiment(cfg)
    e0 = [run.diagnostics["e"][0] for run in result.runs]
    np.testing.assert_array_equal(e0[0], e0[1])


def test_divergence_stops_within_one_period_and_saves(tmp_path):
    """A 20 kN shove for 10 ms throws the 23 kg robot off: stopped, marked, data kept."""
    extra = (
        '[[disturbances.forces]]\nkind = "impulse"\nstart = 0.3\nwidth = 0.01\n'
        "value = [20000.0, 0.0, 0.0]\n"
    )
    cfg = short_cfg(tmp_path, duration=3.0, extra=extra)
    saved = pipeline.run_and_save(cfg, tmp_path / "run")
    folder = saved.folder
    metrics = storage.read_json(folder / "metrics.json")["spac"]
    assert storage.jsonable(saved.metrics["spac"].as_dict()) == metrics  # returns what it wrote
    assert metrics["status"] == "diverged"
    assert "at t = " in metrics["reason"]
    run = storage.load_runs(folder)[0]
    assert run.status == "diverged"
    assert 0.3 < run.t[-1] < 3.0 - 0.01
    t_stop = float(metrics["reason"].rsplit("at t = ", 1)[1].split()[0])
    # Detected at the end of the period in which it happened: within one control period.
    assert 0.0 <= t_stop - run.t[-1] <= cfg.timing.control_period + 1e-9
    assert t_stop > 0.3  # after the impulse started
    assert storage.read_json(folder / "status.json")["status"] == "complete"


def test_runaway_reason_is_specific(tmp_path):
    extra = (
        '[[disturbances.forces]]\nkind = "step"\nstart = 0.1\n'
        "value = [0.0, 0.0, 5000.0]\n"  # a 5 kN·m yaw torque spins the wheels far past no-load
    )
    cfg = short_cfg(tmp_path, duration=2.0, extra=extra)
    run = run_experiment(cfg).runs[0]
    assert run.status == "diverged"
    assert run.reason.startswith("wheel speed beyond 3× the no-load speed"), run.reason


@contextlib.contextmanager
def _children_get_a_default_sigint():
    """Start children with SIGINT at its default action, whatever this process inherited.

    A process started with SIGINT *ignored* passes that on to its children (POSIX: a
    non-interactive shell starts background jobs so, e.g. ``make test &``), and Python then
    installs no KeyboardInterrupt handler: the SIGINT below was ignored, the run completed and
    exited 0 (a flake once seen). A Python-level handler here becomes the default action in a
    child at exec, so the child gets Python's KeyboardInterrupt handler, as in a terminal.
    """
    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


@pytest.mark.slow  # a subprocess run
def test_sigint_leaves_a_readable_incomplete_run_folder(tmp_path):
    cfg_path = tmp_path / "long.toml"
    cfg_path.write_text(
        SHORT.format(seed=0, duration=60.0, controller="spac", extra="", settle=0.5)
    )
    n_total = 30000  # 60 s / 2 ms
    out = tmp_path / "run"
    with _children_get_a_default_sigint():
        proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "omni_mj.cli",
                "run",
                str(cfg_path),
                "--out",
                str(out),
                "--no-record",
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            env={**os.environ, "PYTHONUNBUFFERED": "1"},
        )
    assert proc.stderr is not None
    seen = []
    for line in proc.stderr:  # the loop announces each quarter: "spac  25%" after step 7500
        seen.append(line)
        if line.split() == [b"spac", b"25%"]:
            break
    else:
        pytest.fail(f"the run never reached 25 %: {b''.join(seen).decode()}")
    # The signal is sent at a known step of the loop, with three quarters of it (22500 control
    # steps) still to run: it cannot land before the loop, nor after it.
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err.decode()  # interrupted, as for Ctrl-C anywhere
    assert b"Traceback" not in err, err.decode()
    status = storage.read_json(out / "status.json")
    assert status["status"] == "incomplete"
    assert status["runs"] == {"spac": "interrupted"}
    run = storage.load_runs(out)[0]
    assert run.status == "interrupted"
    assert n_total // 4 <= run.n_steps < n_total
    metrics = storage.read_json(out / "metrics.json")["spac"]
    assert metrics["status"] == "interrupted"
    leftovers = [p for p in out.rglob("*") if p.name.endswith(".tmp")]
    assert not leftovers


def test_atomic_write_leaves_nothing_on_failure(tmp_path):
    target = tmp_path / "x.json"
    with pytest.raises(RuntimeError), storage.atomic_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("crash")
    assert not target.exists()
    assert list(tmp_path.iterdir()) == []


def test_timeseries_round_trip(tmp_path):
    cfg = short_cfg(tmp_path, duration=0.2)
    run = run_experiment(cfg).runs[0]
    storage.save_timeseries(tmp_path / "r.npz", run)
    back = storage.load_timeseries(tmp_path / "r.npz")
    for name in ("t", "q", "voltage", "slip", "qpos", "qpos_t"):
        np.testing.assert_array_equal(getattr(back, name), getattr(run, name))
    np.testing.assert_array_equal(back.diagnostics["phi_hat"], run.diagnostics["phi_hat"])
    assert back.status == run.status and back.controller == "spac"


def test_rerun_into_a_run_folder_leaves_nothing_stale(tmp_path):
    cfg = short_cfg(tmp_path, duration=0.2)
    out = tmp_path / "run"
    pipeline.run_and_save(cfg, out, artifacts=[write_recording])
    assert (out / "recording.rrd").is_file()
    pipeline.run_and_save(cfg, out)
    assert not (out / "recording.rrd").exists()
    assert storage.read_json(out / "status.json")["status"] == "complete"


def test_mujoco_warning_stops_with_the_right_time_and_no_garbage(tmp_path):
    """A 1e12 N shove makes MuJoCo's accelerations non-finite: it warns and resets mjData.

    The stop time must be that of the period (not MuJoCo's reset clock), and the last row must
    not carry post-reset values as if they were measurements.
    """
    extra = (
        '[[disturbances.forces]]\nkind = "impulse"\nstart = 0.2\nwidth = 0.002\n'
        "value = [1e12, 0.0, 0.0]\n"
    )
    run = run_experiment(short_cfg(tmp_path, duration=1.0, extra=extra)).runs[0]
    assert run.status == "diverged"
    t_stop = float(run.reason.rsplit("at t = ", 1)[1].split()[0])
    assert 0.2 <= t_stop <= 0.2 + 2 * 0.002 + 1e-9
    assert 0.0 <= t_stop - run.t[-1] <= 0.002 + 1e-9
    assert "MuJoCo warning" in run.reason and "BADQACC" in run.reason
    assert np.all(np.isnan(run.torque[-1])) and np.all(np.isnan(run.current[-1]))
    assert np.all(np.isfinite(run.voltage))  # what was applied is known


def test_tangent_heading_is_continuous_over_laps(tmp_path):
    """θ_d = path direction wraps at ±π each lap; the loop must see it continuous."""
    cfg = short_cfg(tmp_path, duration=8.0, controller="ctc")
    ref = dataclasses.replace(cfg.reference, heading_mode="tangent", rate=1.0, radius=0.5)
    cfg = dataclasses.replace(
        cfg, reference=ref, initial=config.InitialConfig((0.5, 0.0, math.pi / 2))
    )
    run = run_experiment(cfg).runs[0]
    assert np.abs(np.diff(run.q_ref[:, 2])).max() < 0.01  # no 2π jumps
    assert run.q_ref[-1, 2] - run.q_ref[0, 2] > 7.0  # more than a lap of heading
    assert np.abs(run.e[run.t > 2.0, 2]).max() < 0.05  # tracked, no needless full turn


def test_initial_heading_on_the_branch_of_the_reference(tmp_path):
    cfg = short_cfg(tmp_path, duration=0.2, controller="ctc")
    ref = dataclasses.replace(cfg.reference, heading=4.0)
    cfg = dataclasses.replace(cfg, reference=ref, initial=config.InitialConfig((1.0, 0.0, 4.0)))
    run = run_experiment(cfg).runs[0]
    assert abs(run.e[0, 2]) < 1e-6  # yaw reads 4 − 2π; the loop puts it at 4


def test_measurement_noise_has_the_configured_size_on_each_channel(tmp_path):
    """Each sensor channel carries its own configured white noise, independent of the others.

    The run records the true state; the controller's diagnostics are computed from the noisy
    measurement, so the noise is recovered exactly (up to round-off) from what the run keeps:
      e_diag − e_true = (q_d − q_meas) − (q_d − q) = −n_q,   likewise ė gives −n_q̇;
      the allocation (DESIGN §5) V_req = (Ra/(Kt n)) τ + Kb n φ̇_meas gives
      φ̇_meas − φ̇ = n_φ̇ from V_req, τ and the true φ̇ (CTC does not otherwise read φ̇).
    Every std is distinct (between channels and between axes), so a swap or a scaling shows.
    """
    std_q = (0.001, 0.002, 0.004)
    std_qdot = (0.03, 0.05, 0.07)
    std_wheel = 0.11
    cfg = short_cfg(tmp_path, duration=2.0, controller="ctc")
    noise = dataclasses.replace(
        cfg.disturbances, noise_q=std_q, noise_qdot=std_qdot, noise_wheel_speed=std_wheel
    )
    cfg = dataclasses.replace(cfg, disturbances=noise)
    assert not cfg.nominal.back_emf  # the allocation compensates the back-EMF with φ̇_meas
    result = run_experiment(cfg)
    run = result.runs[0]
    assert run.status == "completed", run.reason
    d, p = run.diagnostics, result.nominal_params
    n_q = -(d["e"] - run.e)
    n_qdot = -(d["edot"] - (run.qdot_ref - run.qdot))
    wheel_meas = (d["voltage_request"] - p.Ra / (p.Kt * p.n) * d["tau"]) / (p.Kb * p.n)
    n_wheel = wheel_meas - run.wheel_speed
    samples = np.hstack([n_q, n_qdot, n_wheel])  # (N, 10)
    expected = np.array([*std_q, *std_qdot, *(std_wheel,) * 4])
    n = len(samples)
    assert n == 1000
    # The sample std of N Gaussian draws has a standard error σ/√(2(N−1)): 5 of those bounds it
    # (≈ 11 % here, well below the factor 2 between neighbouring stds and the ×10 between
    # channels, so a swap or mis-scaling cannot pass).
    np.testing.assert_allclose(
        samples.std(axis=0, ddof=1), expected, rtol=5 / math.sqrt(2 * (n - 1))
    )
    # Zero mean: the sample mean's standard error is σ/√N; 5 of those bound it.
    assert np.all(np.abs(samples.mean(axis=0)) < 5 * expected / math.sqrt(n))
    # Independent channels and axes: a sample correlation of independent series has standard
    # error ≈ 1/√N; 5 of those bound each of the 45 pairs (none shares draws with another).
    corr = np.corrcoef(samples, rowvar=False)
    off = corr[~np.eye(10, dtype=bool)]
    assert np.abs(off).max() < 5 / math.sqrt(n)


@pytest.mark.parametrize("params", ["mjcf", "table1", "plant"])
def test_the_controllers_know_the_battery_they_are_built_for(params: str) -> None:
    """The nominal model's Vs is the plant's supply as built whatever the parameter source (the
    controllers of §IV.B do not know F changed, but they know their battery); a battery schedule
    stays a disturbance they do not know of."""
    data = {
        "plant": {"variant": "1.5F", "supply_voltage": 36.0},
        "nominal": {"model": "derived", "params": params},
        "disturbances": {"supply_voltage": [{"time": 0.5, "value": 20.0}]},
        "timing": {"duration": 1.0},
        "metrics": {"settle_time": 0.5},
        "controllers": [{"type": "spac"}],
    }
    prepared = prepare(config.parse(data, "battery"))
    assert prepared.nominal.params.Vs == 36.0
    assert np.all(prepared.nominal.params.Vs == prepared.plant_params.Vs)
    data["plant"] = {"variant": "1.5F"}  # the default battery: the parameters' own 24 V
    assert prepare(config.parse(data, "battery")).nominal.params.Vs == 24.0
