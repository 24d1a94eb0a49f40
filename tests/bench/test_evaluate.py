"""``omni-mj evaluate``: bad input, a faulty plugin, a self-comparison, a resumed scorecard.

The closed-loop tests run a one-cell suite (the circle at the operating point, 6 seeds, 1 s)
in this process (``--workers 1``), in place of the fast subset: the truths they check (fault
isolation, a self-comparison's verdicts, the cell cache) do not depend on the suite's size.
"""

from __future__ import annotations

import json

import pytest

import faulty_controllers  # noqa: F401 - tests/ is on the path: the plugins of the fault tests
from omni_mj import cli
from omni_mj.bench import scorecard
from omni_mj.bench.suite import CONDITIONS, Suite
from omni_mj.paper.report.settings import VARIANTS

MICRO = Suite("fast", ("circle",), CONDITIONS[:1], 9, 1.0, 0.5)
"""One cell, 9 seeds (the fewest --seeds allows), 1 s runs settling from 0.5 s."""


def evaluate_cli(argv: list[str], capsys) -> tuple[int, str, str]:
    code = cli.main(["evaluate", *argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (
            ["pid"],
            "CONTROLLER: unknown controller 'pid'; allowed: ctc, lqr, mpc, pid_ff, "
            f"rbf_smc, spac, tsmc, a named variant ({', '.join(VARIANTS)}) or "
            "'package.module:Class'",
        ),
        (["ctc", "--against", "ctc,pd"], "--against: unknown controller 'pd'; allowed: ctc, "),
        (
            ["ctc", "--against", "ctc,,lqr"],
            "--against: must be a comma-separated list of controller names (ctc, ",
        ),
        (
            ["no_such_pkg:Ctl"],
            "CONTROLLER: controller 'no_such_pkg:Ctl': no module named "
            "'no_such_pkg' (is its package installed?)",
        ),
        ([], "CONTROLLER: name a controller to score (ctc, lqr"),
        (["ctc", "--all"], "--all: ranks every bundled controller; give no CONTROLLER"),
        (["--all", "--against", "ctc"], "--against: goes with a CONTROLLER, not with --all"),
        (["ctc", "--check"], "--check: checks the committed leaderboard: use --all --check --fast"),
        (["--all", "--check"], "--check: compares the fast subset: use --all --check --fast"),
    ],
    ids=lambda v: " ".join(v) if isinstance(v, list) else None,
)
def test_bad_input_is_one_line_naming_the_flag(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, err = evaluate_cli(argv, capsys)
    assert code == 2
    assert err.startswith(f"omni-mj: error: {message}"), err
    assert len(err.splitlines()) == 1 and "Traceback" not in err + out
    assert list(tmp_path.iterdir()) == []  # refused before anything is written


@pytest.mark.parametrize("seeds", ["8", "257", "x", "-9"])
def test_bad_seeds_are_refused_by_the_parser(seeds, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["evaluate", "ctc", "--seeds", seeds])
    _, err = capsys.readouterr()
    assert exc.value.code == 2
    assert err == (
        f"omni-mj: error: evaluate: argument --seeds: must be a whole number from 9 to 256, "
        f"got {seeds!r} (see omni-mj evaluate --help)\n"
    )


@pytest.mark.slow
def test_a_faulty_plugin_ends_only_its_own_cells(tmp_path, capsys, monkeypatch):
    """``Raises`` raises from t = 0.1 s: each of its cells is recorded failed with its reason,
    ctc's cells complete as without it, the scorecard is written and the exit status is 1."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(scorecard, "FAST", MICRO)
    argv = ["faulty_controllers:Raises", "--against", "ctc", "--fast", "--workers", "1",
            "--out", "card"]  # fmt: skip
    code, out, err = evaluate_cli(argv, capsys)
    assert code == 1, err
    assert "Traceback" not in out + err
    assert err.count("    failed: Raises / circle / operating point seed") == MICRO.seeds
    assert "raised ZeroDivisionError: the plugin's own bug at t = 0.100 s" in err
    card = json.loads((tmp_path / "card" / "scorecard.json").read_text())
    assert {f["contender"] for f in card["run"]["faults"]} == {"Raises"}
    assert len(card["run"]["faults"]) == MICRO.seeds
    mine = card["summaries"]["Raises"]["circle"]["operating point"]["failures"]
    ctc = card["summaries"]["ctc"]["circle"]["operating point"]["failures"]
    assert (mine["k"], mine["statuses"], ctc["k"]) == (MICRO.seeds, ["failed"], 0)
    failures = next(r for r in card["comparisons"] if r["comparison"] == "failures")
    assert (failures["k"], failures["k_other"]) == (MICRO.seeds, 0)
    text = (tmp_path / "card" / "SCORECARD.md").read_text()
    assert f"## Runs that failed ({MICRO.seeds})" in text


@pytest.mark.slow
def test_a_self_comparison_is_equivalent_and_a_rerun_resumes(tmp_path):
    """ctc against itself: every paired difference is 0, so every metric is equivalent, the
    settling ties in every seed and the failures do not differ; the same scorecard again
    computes no cell (the cache holds them all) and gives the same numbers."""
    cache = tmp_path / "cells"
    card = scorecard.evaluate("ctc", ["ctc", "pid_ff"], suite=MICRO, cells_dir=cache, workers=1)
    own = [r for r in card.comparisons if r["against"] == "ctc"]
    assert {r["comparison"]: r["verdict"] for r in own} == {
        "rmse": "equivalent",
        "max_error": "equivalent",
        "iae": "equivalent",
        "settling": "equivalent",
        "chatter_v": "equivalent",
        "failures": "no difference",
    }
    assert card.run["computed"] == 2 * MICRO.seeds and card.exit_status() == 0
    written = scorecard.write_scorecard(card, tmp_path / "card")
    assert {p.name for p in written} == {"SCORECARD.md", "scorecard.json", "verdicts.png",
                                         "rmse.png"}  # fmt: skip
    again = scorecard.evaluate("ctc", ["ctc", "pid_ff"], suite=MICRO, cells_dir=cache, workers=1)
    assert (again.run["computed"], again.run["resumed"]) == (0, 2 * MICRO.seeds)
    same = ("summaries", "comparisons")  # NaN (a p-value with no test) is None in JSON
    assert {k: again.as_dict()[k] for k in same} == {k: card.as_dict()[k] for k in same}


@pytest.mark.parametrize("flag", ["--out", "--cells"])
def test_a_foreign_folder_is_refused_before_anything_runs(flag, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("not omni_mj's")
    code, _, err = evaluate_cli(["ctc", "--fast", flag, "mine"], capsys)
    assert code == 2
    assert err.startswith(f"omni-mj: error: {flag}: mine is a non-empty folder that is not a ")
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["mine", "notes.txt"]
