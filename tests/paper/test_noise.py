"""Noise floors: medians and spreads of perturbed runs, and the check that judges by them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from omni_mj import resources
from omni_mj.errors import ConfigError
from omni_mj.experiment import config, perturb, runner
from omni_mj.fingerprint import differences, fingerprint
from omni_mj.paper import noise


def test_median_is_one_runs_value_and_never_counts_as_infinite():
    assert noise.median_run([3.0, 1.0, 2.0]) == 2
    assert noise.median_run([5.0, None, None]) == 1  # two "never" of three: the median is never
    assert noise.median_run([1.0, 2.0, 3.0, 4.0]) == 1  # lower middle: a value some run gave


def test_summarize_gives_medians_and_half_ranges_of_the_same_shape():
    runs = [
        {"a": 1.0, "T": [1.0, 10.0], "status": "completed", "t": 2.0},
        {"a": 3.0, "T": [2.0, 10.0], "status": "completed", "t": None},
        {"a": 2.0, "T": [4.0, 10.0], "status": "diverged", "t": 4.0},
    ]
    median, floor = noise.summarize(runs)
    assert median == {"a": 2.0, "T": [2.0, 10.0], "status": "completed", "t": 4.0}
    assert floor["a"] == 1.0 and floor["T"] == [1.5, 0.0]
    assert floor["status"] == ["completed", "diverged"]  # the values the runs gave
    assert floor["t"] is None  # defined in some runs only
    assert noise.summarize([{"t": None}, {"t": None}])[1] == {"t": 0.0}


def test_compare_allows_k_noise_floors_and_no_more():
    old, floor = {"rmse": 0.033}, {"rmse": 0.002}
    inside = 0.033 + noise.K * 0.002 * 0.99
    outside = 0.033 + noise.K * 0.002 * 1.01
    assert noise.compare(old, {"rmse": inside}, floor) == []
    diffs = noise.compare(old, {"rmse": outside}, floor)
    assert len(diffs) == 1
    assert "/rmse: committed 0.033 ± 0.002 (noise floor; allowed ±0.004), now" in diffs[0]
    # without a floor the fixed tolerance (2 %) decides
    assert noise.compare(old, {"rmse": 0.0336}) == []
    assert noise.compare(old, {"rmse": 0.0340}) != []
    # k is the caller's
    assert noise.compare(old, {"rmse": outside}, floor, k=2 * noise.K) == []


def test_wall_clock_numbers_may_move_by_the_machine_factor_whatever_their_floor():
    """A cost measures the machine: the CI machine's 2.2× (57.7 → 129.7 µs) passes, a
    tenfold slowdown (a lost compilation) does not, both ways."""
    old, floor = {"_cost_us": {"spac": 57.677}}, {"_cost_us": {"spac": 10.8}}
    f = noise.TOLERANCES["timing_factor"]
    assert noise.compare(old, {"_cost_us": {"spac": 129.659}}, floor) == []
    assert noise.compare(old, {"_cost_us": {"spac": 57.677 / f * 1.01}}, floor) == []
    slow = noise.compare(old, {"_cost_us": {"spac": 576.77}}, floor)
    assert slow == ["/_cost_us/spac: committed 57.677, now 576.77 (wall-clock; allowed ×/÷ 4)"]
    assert noise.compare(old, {"_cost_us": {"spac": 57.677 / f * 0.99}}, floor) != []
    assert noise.compare({"cost": {"x": 5.0}}, {"cost": {"x": 0.0}}) != []


def test_compare_accepts_what_the_committed_runs_gave():
    floor = {"t": None, "status": ["completed", "diverged"], "never": 0.0}
    old = {"t": 17.1, "status": "completed", "never": None}
    assert noise.compare(old, {"t": None, "status": "diverged", "never": None}, floor) == []
    assert noise.compare({"t": None}, {"t": 3.0}, {"t": None}) == []
    assert noise.compare(old, {**old, "status": "interrupted"}, floor) != []
    assert noise.compare(old, {**old, "never": 3.0}, floor) != []  # never in every run: stays
    assert noise.compare(old, {"t": 17.1, "status": "completed"}, floor) == [
        "/never: missing in the new numbers"
    ]


def test_a_perturbation_moves_the_start_pose_by_its_scale():
    cfg = config.load(resources.experiments_dir() / "paper_a_exact.toml")
    moved = np.subtract(perturb.perturbed(cfg, 3).initial.q, cfg.initial.q)
    assert 0 < np.abs(moved).max() <= perturb.SCALE
    assert np.array_equal(perturb.offset(3), perturb.offset(3))  # seeded, not global
    assert not np.array_equal(perturb.offset(3), perturb.offset(4))


def test_the_environment_perturbs_every_prepared_experiment(monkeypatch):
    cfg = config.load(resources.experiments_dir() / "paper_a_exact.toml")
    monkeypatch.setenv(perturb.ENV, "7")
    assert runner.prepare(cfg).config.initial == perturb.perturbed(cfg, 7).initial
    monkeypatch.setenv(perturb.ENV, "seven")
    with pytest.raises(ConfigError, match="OMNI_MJ_PERTURB='seven': must be a non-negative"):
        runner.prepare(cfg)
    monkeypatch.delenv(perturb.ENV)
    assert runner.prepare(cfg).config.initial == cfg.initial


def test_fingerprint_names_python_packages_os_cpu_and_simd():
    env = fingerprint()
    assert env["python"].split()[1] == ".".join(map(str, __import__("sys").version_info[:3]))
    assert env["packages"]["mujoco"] == __import__("mujoco").__version__
    assert env["packages"]["numpy"] == np.__version__
    assert env["cpu"] and env["os"] and env["cores"] >= 1
    assert set(env["numpy_simd"]["dispatched"]) <= set(env["numpy_simd"]["dispatch"])
    other = {**env, "cpu": "another CPU", "packages": {**env["packages"], "mujoco": "4.0.1"}}
    assert differences(env, env) == []
    assert differences(other, env) == [
        f"cpu: committed 'another CPU', here {env['cpu']!r}",
        f"package mujoco: committed 4.0.1, here {env['packages']['mujoco']}",
    ]
    assert differences(None, env) == ["the committed results carry no fingerprint"]


def test_fmt_pm_shows_the_floor_only_beyond_the_printed_precision():
    from omni_mj.paper.prose import fmt_pm, pct_pm

    assert fmt_pm(0.0328, 0.0021, "m") == "0.033 ± 0.002 m"
    assert fmt_pm(0.0328, 1e-9) == "0.0328"
    assert fmt_pm(17.1, None, "s") == "17.1 s (never in some runs)"
    assert fmt_pm(math.nan, 0.0, "s") == "never"
    assert pct_pm(0.84, 0.031) == "84 ± 3 %"
    assert pct_pm(0.84, 0.001) == "84 %"
