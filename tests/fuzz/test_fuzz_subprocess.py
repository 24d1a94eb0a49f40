"""A few fuzz cases through a real ``omni-mj`` process: the exit status the shell sees, and
stderr without a traceback (what the in-process cases cannot see: the interpreter's own exit
path and anything printed outside ``sys.stderr``), equal to the in-process answer."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import harness
import mutations
import pytest
import toml_writer
from hypothesis import given, note, settings
from test_fuzz_experiment_files import BASES

SRC = Path(__file__).resolve().parents[2] / "src"


def _omni_mj(argv: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": f"{SRC}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    env.pop("DISPLAY", None)
    return subprocess.run(
        [sys.executable, "-m", "omni_mj.cli", *argv],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )


def _same_as_in_process(argv: list[str], root: Path) -> None:
    proc = _omni_mj(argv, root / "work")
    inproc = harness.invoke(argv, root / "work")
    harness.check_outcome(inproc)
    seen = harness.Outcome(argv, proc.returncode, proc.stdout, proc.stderr)
    assert "Traceback" not in proc.stderr, seen.describe()
    assert proc.returncode == inproc.code, f"{seen.describe()}\nin process:\n{inproc.describe()}"
    if proc.returncode == 2:
        assert proc.stderr.splitlines()[-1].startswith("omni-mj: error: "), seen.describe()


@pytest.mark.slow
@settings(max_examples=3, derandomize=True, deadline=None, database=None)
@given(case=mutations.documents(BASES, mutations.FIELDS))
def test_check_in_a_real_process(case) -> None:
    doc, edits = case
    note(f"edits: {edits}")
    with harness.case_root() as root:
        path = root / "in" / "experiment.toml"
        path.write_text(toml_writer.dumps(doc), encoding="utf-8")
        _same_as_in_process(["check", str(path)], root)


@pytest.mark.slow
@pytest.mark.parametrize(
    "argv",
    [["run", "--bogus"], ["sweep", "{missing}", "--workers", "0"]],
    ids=["unknown-flag", "missing-sweep"],
)
def test_refusals_in_a_real_process(argv: list[str]) -> None:
    with harness.case_root() as root:
        argv = [a.format(missing=root / "in" / "missing.toml") for a in argv]
        _same_as_in_process(argv, root)
