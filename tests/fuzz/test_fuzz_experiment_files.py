"""Fuzzing experiment files: mutated shipped files through ``omni-mj check`` and a short ``run``.

The bases are the shipped experiment files (and the first on the ``ode`` plant) with
``timing.duration`` = 0.05 s and ``metrics.settle_time`` = 0.01 s (a case that edits them may
make them long: such a run is checked only, see :data:`budget.RUN_STEPS`). Each case is written
to a file, as TOML (mutated documents) or as mutated bytes of the file text, then run through
``check`` and ``run --no-record --no-figures`` in this process; :mod:`harness` checks the
invariants, and that ``check`` and ``run`` agree on whether the file is valid.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any

import budget
import harness
import mutations
import toml_writer
from hypothesis import given, note

SHIPPED_FILES = sorted(harness.SHIPPED.glob("*.toml"))
SHORT = {"duration = 20.0": "duration = 0.05", "settle_time = 5.0": "settle_time = 0.01"}


def _short_text(path: Path) -> bytes:
    text = path.read_text(encoding="utf-8")
    for old, new in SHORT.items():
        assert old in text, (path, old)
        text = text.replace(old, new)
    return text.encode()


def _ode(text: bytes) -> bytes:
    """The same experiment on the ode plant (the paper's own world)."""
    return text.replace(b"[plant]\n", b'[plant]\nbackend = "ode"\n', 1)


TEXTS = [_short_text(p) for p in SHIPPED_FILES]
TEXTS.append(_ode(TEXTS[0]))
BASES = [tomllib.loads(t.decode()) for t in TEXTS]
SHIPPED_LISTING = harness.listing(harness.SHIPPED)


def _steps(doc: Any) -> float:
    """Physics steps a valid document's run simulates (inf if it cannot tell)."""
    try:
        timing = doc.get("timing", {})
        duration = timing.get("duration", 20.0)
        step = timing.get("physics_step", 0.001)
        n = len(doc["controllers"])
        return duration / step * n if math.isfinite(duration / step) else math.inf
    except (AttributeError, KeyError, TypeError, ZeroDivisionError):
        return math.inf


def run_experiment_case(data: bytes) -> tuple[object, object]:
    """``check`` and a short ``run`` of the file ``data``, with every invariant checked;
    returns both exit statuses (``None`` for a run not executed)."""
    with harness.case_root() as root:
        path, work = root / "in" / "experiment.toml", root / "work"
        path.write_bytes(data)
        before = harness.listing(root)
        checked = harness.invoke(["check", str(path)], work)
        harness.check_outcome(checked)
        try:
            doc = tomllib.loads(data.decode("utf-8"))
        except (UnicodeDecodeError, tomllib.TOMLDecodeError, RecursionError):
            doc = None
        ran_code = None
        if checked.code == 0 and _steps(doc) > budget.RUN_STEPS:
            harness.note_case("valid but long: checked only")
        else:
            out = work / "out"
            argv = ["run", str(path), "--no-record", "--no-figures", "--out", str(out)]
            ran = harness.invoke(argv, work)
            harness.check_outcome(ran)
            ran_code = ran.code
            agree = (checked.code == 2) == (ran.code == 2)
            assert agree, f"check and run disagree:\n{checked.describe()}\n{ran.describe()}"
        harness.check_files(root, before, [work / "out"], SHIPPED_LISTING)
    return checked.code, ran_code


@budget.fuzz_settings("experiment")
@given(case=mutations.documents(BASES, mutations.FIELDS))
def test_mutated_experiment_documents(case: tuple[dict[str, Any], list[str]]) -> None:
    doc, edits = case
    note(f"edits: {edits}")
    run_experiment_case(toml_writer.dumps(doc).encode("utf-8"))


@budget.fuzz_settings("raw")
@given(data=mutations.raw_bytes(TEXTS))
def test_mutated_experiment_bytes(data: bytes) -> None:
    note(f"bytes: {data!r:.2000}")
    run_experiment_case(data)


def test_the_bases_are_valid_and_run() -> None:
    """The fuzzer starts from files that pass (otherwise every case would be a refusal)."""
    for text in TEXTS:
        assert run_experiment_case(text) == (0, 0)
    for base in BASES:
        assert tomllib.loads(toml_writer.dumps(base)) == base


def test_the_fuzzer_knows_every_field() -> None:
    """A field added to a config dataclass is fuzzed too (add it to mutations.FIELDS)."""
    known = set(mutations.FIELDS)
    for table, cls in mutations.TABLE_TYPES.items():
        for field in mutations.fields_of(cls):
            assert (table, field) in known, f"mutations.FIELDS lacks {table}.{field}"
