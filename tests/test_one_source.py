"""One source for every document: README's headline, REPORT.md, MAP.md and the findings page's
map summary are what the committed claims.json and map.json render to, so that no number or
verdict in them can disagree with another (a number edited by hand, or a document left stale
after the numbers changed, fails here)."""

from __future__ import annotations

from omni_mj import resources
from omni_mj.experiment import storage
from omni_mj.paper.blocks import block_of
from omni_mj.paper.map import summary as map_summary
from omni_mj.paper.map.figures import figure_names
from omni_mj.paper.map.render import render_map
from omni_mj.paper.report import claims
from omni_mj.paper.report import render as report
from omni_mj.paper.report.headline import BEGIN, END, headline
from omni_mj.paper.report.ladder_evidence import ladder_evidence
from omni_mj.paper.report.reproduce import report_dir

OUT = report_dir()
ROOT = resources.checkout_root()
NUMBERS = storage.read_json(OUT / "claims.json")
MAP = storage.read_json(OUT / "map.json")


def _text(path: str) -> str:
    assert ROOT is not None
    return (ROOT / path).read_text(encoding="utf-8")


def test_the_report_is_its_numbers_judged_with_the_committed_map():
    numbers = dict(NUMBERS)
    numbers["map_ladder"] = ladder_evidence(MAP["full"])
    assert numbers["map_ladder"] == NUMBERS["map_ladder"], "REPORT quotes another map"
    numbers["claims"] = claims.verdicts(numbers)
    assert numbers["claims"] == NUMBERS["claims"]
    assert report.render(numbers) == (OUT / "REPORT.md").read_text(encoding="utf-8")


def test_the_map_page_is_the_committed_map():
    full, fast = MAP["full"], MAP["fast"]
    assert full is not None, "no full map committed"
    text = render_map(full, figure_names(full), True, fast)
    assert text == (OUT / "MAP.md").read_text(encoding="utf-8")
    for name in figure_names(full).values():
        assert (OUT / name).is_file()


def test_the_readme_headline_and_the_findings_summary_are_generated():
    assert block_of(_text("README.md"), BEGIN, END) == headline(NUMBERS)
    summary = block_of(_text("docs/findings.md"), map_summary.BEGIN, map_summary.END)
    assert summary == map_summary.map_summary(MAP["full"])
