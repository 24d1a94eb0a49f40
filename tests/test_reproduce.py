"""The committed reproduction report is checkable: a fast recomputation agrees with it."""

from __future__ import annotations

import math

from omni_mj import cli, reproduce, storage
from omni_mj.report import verdicts


def test_committed_report_exists_and_names_every_claim():
    claims = storage.read_json(reproduce.REPORT_DIR / "claims.json")["claims"]
    text = (reproduce.REPORT_DIR / "REPORT.md").read_text(encoding="utf-8")
    assert len(claims) >= 6
    for row in claims:
        assert row["verdict"] in ("confirmed", "refuted", "partly")
        assert row["claim"] in text
    for key in ("A", "B"):
        assert (reproduce.REPORT_DIR / f"figures_{key}" / "paths.png").is_file()


def test_fast_check_reproduces_the_committed_numbers():
    """Scenario A's SPAC and TSMC recomputed now agree with claims.json within the tolerances."""
    assert reproduce.check(fast=True) == []


def test_check_detects_a_disagreement():
    old = {"A": {"spac": {"position_rmse_after_settle": 0.034, "status": "completed"}}}
    same = {"A": {"spac": {"position_rmse_after_settle": 0.0345, "status": "completed"}}}
    off = {"A": {"spac": {"position_rmse_after_settle": 0.040, "status": "diverged"}}}
    assert reproduce.compare(old, same) == []
    diffs = reproduce.compare(old, off)
    assert len(diffs) == 2
    assert "committed 0.034, now 0.04" in diffs[0]


def test_verdict_rules_follow_the_numbers():
    def m(**kw):
        base = dict.fromkeys(reproduce.KEYS, 0.0)
        base.update(status="completed", convergence_time=math.nan)
        base.update(kw)
        return base

    good = {
        "A": {
            "spac": m(convergence_time=1.0, position_rmse_after_settle=0.01, chattering_v_per_s=1.0,
                      s_bound_fraction_after_settle=1.0),
            "tsmc": m(convergence_time=2.0, position_rmse_after_settle=0.02,
                      chattering_v_per_s=5.0),
            "_cost_us": {"spac": 10.0, "rbf_smc": 50.0},
        },
        "B": {
            "spac": m(position_max_error_after_settle=0.02, s_bound_fraction_after_settle=1.0),
            "tsmc": m(position_max_error_after_settle=2.0),
            "tsmc_aw": m(position_max_error_after_settle=1.0),
        },
    }  # fmt: skip
    rows = verdicts({"scenarios": good})
    assert [r["verdict"] for r in rows] == ["confirmed"] * 5


def test_fast_needs_check(capsys):
    assert cli.main(["reproduce", "--fast"]) == 2
    assert "--fast goes with --check" in capsys.readouterr().err
