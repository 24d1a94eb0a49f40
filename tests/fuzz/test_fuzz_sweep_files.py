"""Fuzzing sweep files: mutated shipped sweeps through the parser and ``omni-mj sweep``.

The bases are the shipped sweeps with ``duration`` = 0.05 s, ``settle_time`` = 0.01 s, one seed
and at most two axis values; their ``base`` files are copies of the shipped experiments beside
them. Each case is parsed (:func:`omni_mj.sweep.spec.load_sweep`: a ConfigError must be one
line), then run through ``omni-mj sweep --workers 1`` in this process when it is refused (the
CLI's message is checked) or small enough (:data:`budget.RUN_STEPS`); :mod:`harness` checks the
invariants.
"""

from __future__ import annotations

import shutil
import tomllib
from typing import Any

import budget
import harness
import mutations
import toml_writer
from hypothesis import given, note

from omni_mj.errors import ConfigError
from omni_mj.sweep.spec import load_sweep


def _short(doc: dict[str, Any]) -> dict[str, Any]:
    doc = {**doc, "duration": 0.05, "seeds": 1}
    doc.setdefault("override", {}).setdefault("metrics", {})["settle_time"] = 0.01
    for axis in doc["axes"]:
        axis["values"] = axis["values"][:1] + axis["values"][-1:]
    return doc


BASES = [
    _short(tomllib.loads(p.read_text(encoding="utf-8")))
    for p in sorted((harness.SHIPPED / "sweeps").glob("*.toml"))
]
SHIPPED_LISTING = harness.listing(harness.SHIPPED)


def _steps(sweep: Any) -> float:
    total = 0.0
    for cell in sweep.cells:
        timing = cell.document.get("timing", {})
        step = timing.get("physics_step", 0.001)
        total += timing.get("duration", 20.0) / step * len(cell.document["controllers"])
    return total


def run_sweep_case(data: bytes) -> object:
    """Parse and (when cheap or refused) run the sweep file ``data``; returns the CLI's exit
    status (``None`` when only parsed)."""
    with harness.case_root() as root:
        (root / "in" / "sweeps").mkdir()
        for p in harness.SHIPPED.glob("*.toml"):
            shutil.copy(p, root / "in" / p.name)
        path, work = root / "in" / "sweeps" / "sweep.toml", root / "work"
        path.write_bytes(data)
        before = harness.listing(root)
        try:
            sweep, refused = load_sweep(path), False
        except ConfigError as exc:
            assert "\n" not in str(exc), f"a message of several lines: {exc}"
            sweep, refused = None, True
        code = None
        if refused or _steps(sweep) <= budget.RUN_STEPS:
            argv = ["sweep", str(path), "--workers", "1", "--out", str(work / "out")]
            outcome = harness.invoke(argv, work)
            harness.check_outcome(outcome)
            assert (outcome.code == 2) == refused, outcome.describe()
            code = outcome.code
        else:
            harness.note_case("valid but long: parsed only")
        harness.check_files(root, before, [work / "out"], SHIPPED_LISTING)
    return code


@budget.fuzz_settings("sweep")
@given(case=mutations.documents(BASES, mutations.SWEEP_FIELDS))
def test_mutated_sweep_documents(case: tuple[dict[str, Any], list[str]]) -> None:
    doc, edits = case
    note(f"edits: {edits}")
    run_sweep_case(toml_writer.dumps(doc).encode("utf-8"))


def test_the_sweep_bases_run() -> None:
    for base in BASES:
        assert run_sweep_case(toml_writer.dumps(base).encode("utf-8")) == 0
