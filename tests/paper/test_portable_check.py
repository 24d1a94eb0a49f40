"""The committed numbers' check judges science, not bits: it passes on another machine's last
bits (a perturbation stands in for another CPU) and fails on a real change of the plant or of a
gain, naming the numbers that moved.

Each slow test recomputes scenario A's SPAC and TSMC :data:`~omni_mj.paper.noise.RUNS` times
(the fast check, about a minute on 2 cores) or the map's fast subset once.
"""

from __future__ import annotations

import copy
import re
import shutil

import pytest

from omni_mj import cli, resources
from omni_mj.experiment import perturb, storage
from omni_mj.paper import noise
from omni_mj.paper.report import reproduce
from omni_mj.paper.report.runs import Measured

MOTORCONST = 'motorconst="0.0259 0.0259"'
"""Table I's Kt = Kb in the robot's MJCF (models/omni4/omni4.xml)."""


def _names(diffs: list[str]) -> set[str]:
    return {line.split(":")[0] for line in diffs}


def test_committed_numbers_carry_floors_and_the_fingerprint():
    committed = storage.read_json(reproduce.report_dir() / "claims.json")
    floors = committed["noise_floor"]
    assert floors["runs"] == noise.RUNS and floors["k"] == noise.K
    spac = floors["scenarios"]["A"]["spac"]
    assert set(committed["scenarios"]["A"]["spac"]) <= set(spac)
    assert committed["fingerprint"]["packages"]["mujoco"]


@pytest.mark.slow
def test_fast_check_passes_on_other_last_bits():
    """Nine other draws of the chaos (perturbation seeds 1000–1008, none of the committed runs'
    1–8): what another CPU's SIMD or libm gives. Every verdict and number still agrees."""
    diffs = reproduce.check(fast=True, perturbation=1000)
    assert list(diffs) == []


@pytest.mark.slow
def test_fast_check_fails_when_the_motor_constant_is_10_percent_higher(tmp_path, monkeypatch):
    models = tmp_path / "models"
    shutil.copytree(resources.models_dir(), models)
    robot = models / "omni4" / "omni4.xml"
    text = robot.read_text(encoding="utf-8")
    assert MOTORCONST in text
    robot.write_text(
        text.replace(MOTORCONST, 'motorconst="0.02849 0.02849"'), encoding="utf-8"
    )  # Kt = Kb = 1.1 × 0.0259
    monkeypatch.setenv("OMNI_MJ_MODELS", str(models))
    diffs = reproduce.check(fast=True)
    names = _names(diffs)
    assert any(n.startswith("/scenarios/A/tsmc/") for n in names), diffs
    assert "/scenarios/A/_params/plant/Kt" in names  # the plant's own parameters say it too


@pytest.mark.slow
def test_fast_check_fails_when_spacs_gain_k_is_20_percent_higher(tmp_path, monkeypatch):
    experiments = tmp_path / "experiments"
    shutil.copytree(resources.experiments_dir(), experiments)
    scenario = experiments / "paper_a_exact.toml"
    text = scenario.read_text(encoding="utf-8")
    spac = 'type = "spac"         # eq. (20)-(21), the paper\'s gains (defaults)\n'
    assert spac in text
    scenario.write_text(
        text.replace(spac, spac + "[controllers.gains]\nK = 120.0\n"), encoding="utf-8"
    )
    monkeypatch.setenv("OMNI_MJ_EXPERIMENTS", str(experiments))
    diffs = reproduce.check(fast=True)
    assert any(n.startswith("/scenarios/A/spac/") for n in _names(diffs)), diffs


def test_cli_check_prints_the_fingerprints_when_numbers_differ(tmp_path, capsys, monkeypatch):
    """A recomputation (stubbed: the committed numbers with SPAC's control effort ×3, which no
    noise floor allows) against numbers made on a CPU of another make."""
    out = tmp_path / "reproduction"
    out.mkdir()
    committed = storage.read_json(reproduce.report_dir() / "claims.json")
    committed["fingerprint"] = {**committed["fingerprint"], "cpu": "a CPU of another make"}
    storage.write_json(out / "claims.json", committed)
    recomputed = {"A": copy.deepcopy(committed["scenarios"]["A"])}
    recomputed["A"]["spac"]["control_effort_v2s"] *= 3
    stub = Measured({f"scenarios/{k}": v for k, v in recomputed.items()}, {})
    monkeypatch.setattr(reproduce, "measured", lambda *args, **kwargs: stub)
    assert cli.main(["reproduce", "--check", "--fast", "--out", str(out)]) == 1
    printed = capsys.readouterr().out
    assert re.search(r"differs: /scenarios/A/spac/control_effort_v2s: committed", printed)
    assert "the committed numbers were made in another environment:" in printed
    assert "  committed: CPython" in printed and "  here:      CPython" in printed
    assert "cpu: committed 'a CPU of another make'" in printed


@pytest.mark.slow
def test_fast_map_check_passes_on_other_last_bits(monkeypatch, capsys):
    """The map's fast subset with every start pose perturbed (seed 1000): verdicts among the
    committed runs', numbers within their floors, intervals overlapping."""
    monkeypatch.setenv(perturb.ENV, "1000")
    assert cli.main(["reproduce", "--map", "--check", "--fast"]) == 0
    assert "map numbers reproduced" in capsys.readouterr().out


def test_map_intervals_must_overlap():
    from omni_mj.paper.map.run import inconsistent_intervals

    row = {"claim": "c", "short": "s", "window": "w"}
    old = [{**row, "cells": {"op": {"interval": [0.1, 0.3]}, "x": {"interval": [0.0, 0.0]}}}]
    same = [{**row, "cells": {"op": {"interval": [0.25, 0.5]}, "x": {"interval": [-1.0, 0.0]}}}]
    moved = [{**row, "cells": {"op": {"interval": [0.31, 0.5]}, "x": {"interval": [0.0, 0.0]}}}]
    assert inconsistent_intervals(old, same) == []
    assert inconsistent_intervals(old, moved) == [
        "c (s) at op: committed interval [0.1, 0.3], now [0.31, 0.5] (disjoint)"
    ]
