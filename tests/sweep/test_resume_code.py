"""Resuming a sweep: a finished cell computed by other code (another ``code_version``, or none)
is recomputed and said once; a cell computed by this code is kept."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from omni_mj.sweep import backends as sweep_backends
from omni_mj.sweep import version
from omni_mj.sweep.run import other_code_notice, parse_sweep, run_sweep

ROOT = Path(__file__).resolve().parents[2]
SHORT = {  # 2 cells × 2 controllers × 0.1 s: the resume logic, not the physics
    "name": "resume",
    "base": str(ROOT / "experiments" / "paper_b_uncertain.toml"),
    "duration": 0.1,
    "controllers": ["spac", "ctc"],
    "override": {"metrics": {"settle_time": 0.05}},
    "axes": [{"field": "uncertainty", "values": [1.0, 1.5]}],
}


@pytest.fixture(scope="module")
def first(tmp_path_factory: pytest.TempPathFactory):
    sweep = parse_sweep(SHORT, "resume.toml", ROOT)
    out = tmp_path_factory.mktemp("resume") / "first"
    return sweep, run_sweep(sweep, out, workers=1)


def _resume(first, tmp_path: Path, monkeypatch, edit=None):  # type: ignore[no-untyped-def]
    """Copy the first run, ``edit`` the second cell's record, resume; (cells run, notices)."""
    sweep, result = first
    out = tmp_path / "resumed"
    shutil.copytree(result.out, out)
    if edit is not None:
        path = out / "cells" / f"{sweep.cells[1].cell_id}.json"
        record = json.loads(path.read_text())
        edit(record)
        path.write_text(json.dumps(record))
    calls: list[str] = []
    real = sweep_backends.run_cells

    def counted(tasks, nthread=1, on_record=None):  # type: ignore[no-untyped-def]
        calls.extend(task["cell_id"] for task in tasks)
        return real(tasks, nthread, on_record)

    monkeypatch.setattr(sweep_backends, "run_cells", counted)
    notices: list[str] = []
    resumed = run_sweep(sweep, out, workers=1, notice=notices.append)
    assert resumed.table.read_text() == result.table.read_text()  # same code, same numbers
    return calls, notices, resumed


def test_cell_records_carry_the_code_that_computed_them(first) -> None:
    sweep, result = first
    assert len(result.records) == len(sweep.cells) == 2
    assert all(r[version.CODE_KEY] == version.code_version() for r in result.records)
    assert version.code_version().startswith("omni_mj ")


def test_cell_of_this_code_is_resumed(first, tmp_path: Path, monkeypatch) -> None:
    calls, notices, resumed = _resume(first, tmp_path, monkeypatch)
    assert (calls, notices) == ([], [])
    assert (resumed.computed, resumed.skipped, resumed.other_code) == (0, 2, 0)


@pytest.mark.parametrize(
    "edit",
    [
        lambda r: r.update({version.CODE_KEY: "omni_mj 0.0.9 (source 0, models 0)"}),
        lambda r: r.pop(version.CODE_KEY),  # written before cells carried a code version
    ],
    ids=["other-version", "no-version"],
)
def test_cell_of_other_code_is_recomputed_and_said_once(
    first, tmp_path: Path, monkeypatch, edit
) -> None:
    sweep, _ = first
    calls, notices, resumed = _resume(first, tmp_path, monkeypatch, edit)
    assert calls == [sweep.cells[1].cell_id]
    assert notices == ["1 cell was computed by another version of omni_mj: recomputing it"]
    assert (resumed.computed, resumed.skipped, resumed.other_code) == (1, 1, 1)
    record = json.loads((resumed.out / "cells" / f"{sweep.cells[1].cell_id}.json").read_text())
    assert record[version.CODE_KEY] == version.code_version()


def test_notice_counts_cells() -> None:
    assert other_code_notice(3) == (
        "3 cells were computed by another version of omni_mj: recomputing them"
    )


def test_source_hash_changes_with_a_file_and_its_name(tmp_path: Path) -> None:
    (tmp_path / "pkg").mkdir()
    (tmp_path / "pkg" / "a.py").write_text("x = 1\n")
    (tmp_path / "b.py").write_text("y = 2\n")
    (tmp_path / "notes.txt").write_text("not code")
    before = version._hash_files(tmp_path, "*.py")
    (tmp_path / "notes.txt").write_text("still not code")
    assert version._hash_files(tmp_path, "*.py") == before
    (tmp_path / "pkg" / "a.py").write_text("x = 2\n")
    edited = version._hash_files(tmp_path, "*.py")
    assert edited != before
    (tmp_path / "b.py").rename(tmp_path / "c.py")
    assert version._hash_files(tmp_path, "*.py") not in (before, edited)


def test_the_source_hash_covers_what_computes_a_cell_and_not_what_judges_it(tmp_path: Path):
    """Editing a controller changes the hash; editing paper/, viz/, gym/ or cli/ (above the sweep
    by the layer contract) does not, so a re-judged map keeps its cells."""
    for sub in ("controllers", *version.NOT_IN_A_CELL):
        (tmp_path / sub).mkdir()
        (tmp_path / sub / "m.py").write_text("x = 1\n")
    before = version._hash_files(tmp_path, "*.py")
    for sub in version.NOT_IN_A_CELL:
        (tmp_path / sub / "m.py").write_text("x = 2\n")
    assert version._hash_files(tmp_path, "*.py") == before
    (tmp_path / "controllers" / "m.py").write_text("x = 2\n")
    assert version._hash_files(tmp_path, "*.py") != before
