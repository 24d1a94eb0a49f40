"""The committed leaderboard: what it holds, that its page is its JSON, and that the fast
subset reproduces (``omni-mj evaluate --all --check --fast``)."""

from __future__ import annotations

from pathlib import Path

import pytest

from omni_mj import cli
from omni_mj.bench import leaderboard
from omni_mj.bench.board_report import render_leaderboard
from omni_mj.bench.contenders import AS_PRINTED
from omni_mj.experiment import storage
from omni_mj.paper.report.settings import VARIANTS

BOARD = leaderboard.board_dir()


def committed() -> dict:
    return storage.read_json(BOARD / leaderboard.BOARD_FILE)


@pytest.mark.parametrize("part", ["full", "fast"])
def test_every_bundled_controller_and_variant_is_ranked_with_an_interval(part):
    """Both the full leaderboard and the fast subset rank every contender in every family,
    by score, each with an interval that holds it and one score per paired seed."""
    data = committed()
    assert data["fast"]["noise_runs"] >= 2 and data["fast"]["noise_floor"]
    board = data[part]
    assert board is not None, f"no {part} leaderboard committed"
    assert board["suite"]["seeds"] >= (16 if part == "full" else 9)
    assert len(board["families"]) >= 2
    for family in board["families"]:
        rows = family["rows"]
        assert sorted(r["label"] for r in rows) == sorted([*AS_PRINTED, *VARIANTS])
        assert [r["rank"] for r in rows] == list(range(1, len(rows) + 1))
        scores = [r["score"] for r in rows]
        assert scores == sorted(scores)
        for r in rows:
            lo, hi = r["interval"]
            assert lo <= r["score"] <= hi
            assert len(r["per_seed"]) == board["suite"]["seeds"]


def test_the_page_is_rendered_from_the_json():
    """LEADERBOARD.md is the committed leaderboard.json as :func:`render_leaderboard` writes it
    (the full leaderboard if there is one, else the fast subset)."""
    data = committed()
    shown = data["full"] or data["fast"]
    figures = sorted(Path("figures") / p.name for p in (BOARD / "figures").glob("*.png"))
    order = [Path("figures") / f"{f['family'].replace(' ', '_')}.png" for f in shown["families"]]
    assert sorted(order) == figures
    text = render_leaderboard(shown, order, data["full"] is not None)
    assert (BOARD / "LEADERBOARD.md").read_text(encoding="utf-8") == text


@pytest.mark.slow
def test_the_fast_leaderboard_reproduces(capsys):
    code = cli.main(["evaluate", "--all", "--check", "--fast"])
    out, err = capsys.readouterr()
    assert code == 0, out + err
    assert "leaderboard numbers" in out and "reproduced" in out
