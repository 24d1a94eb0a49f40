"""Running one fuzz case through the CLI and checking the invariants every case must keep.

A case runs in a fresh folder ``root`` (``root/in`` holds its input files, ``root/work`` is the
current folder, so that a default ``runs/…`` path lands inside it). :func:`invoke` calls
``omni_mj.cli.main(argv)`` in this process with stdout and stderr captured; :func:`check_outcome`
asserts the invariants of the result, :func:`check_files` those of the files left behind:

* the exit status is 0, 1 (a run that diverged) or 2, and nothing escapes ``main`` but the
  ``SystemExit`` of the argument parser;
* no traceback, no Python warning (a RuntimeWarning of numpy would be printed); an exit status
  of 2 comes with exactly one error line, ``omni-mj: error: …``, the last line of stderr
  (``check`` prints nothing else); status 0 or 1 with none;
* nothing is written outside the output folders the case allows, and nothing outside ``root``
  (the shipped experiments folder is compared too);
* a run folder whose ``status.json`` says ``complete`` is complete: every file it and
  ``metrics.json`` list exists and parses, every time series loads; a sweep folder with a
  ``table.csv`` has every cell its ``sweep.json`` lists.
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import io
import json
import os
import shutil
import tempfile
import traceback
import warnings
from collections.abc import Iterator
from pathlib import Path

import numpy as np
from hypothesis import event, note
from hypothesis.control import currently_in_test_context

from omni_mj import cli
from omni_mj.experiment import storage

SHIPPED = cli.EXPERIMENTS_DIR
RUN_FILES = (
    "config.json",
    "meta.json",
    "feasibility.json",
    "metrics.json",
    "timing.json",
    "params.json",
)


@dataclasses.dataclass
class Outcome:
    """What one CLI call did."""

    argv: list[str]
    code: object
    out: str
    err: str
    crash: str = ""  # the traceback of an exception that escaped main()
    warned: list[str] = dataclasses.field(default_factory=list)  # Python warnings raised

    def describe(self) -> str:
        return (
            f"argv={self.argv!r}\nexit={self.code!r}\n--- stdout\n{self.out[-3000:]}\n"
            f"--- stderr\n{self.err[-3000:]}\n--- escaped\n{self.crash}\n--- warnings\n"
            + "\n".join(self.warned)
        )


@contextlib.contextmanager
def case_root() -> Iterator[Path]:
    """A fresh folder with ``in/`` and ``work/``, removed afterwards."""
    root = Path(tempfile.mkdtemp(prefix="omni-mj-fuzz-"))
    try:
        (root / "in").mkdir()
        (root / "work").mkdir()
        yield root
    finally:
        shutil.rmtree(root, ignore_errors=True)


@contextlib.contextmanager
def _no_display() -> Iterator[None]:
    """No display, so that ``replay`` can never open a viewer."""
    saved = {k: os.environ.pop(k) for k in ("DISPLAY", "WAYLAND_DISPLAY") if k in os.environ}
    try:
        yield
    finally:
        os.environ.update(saved)


def invoke(argv: list[str], cwd: Path) -> Outcome:
    """``omni_mj.cli.main(argv)`` run in ``cwd``, with stdout and stderr captured."""
    out, err = io.StringIO(), io.StringIO()
    code: object = None
    crash = ""
    with contextlib.chdir(cwd), _no_display(), warnings.catch_warnings(record=True) as warned:
        warnings.simplefilter("always")  # what a user's Python shows (its default filters)
        for hidden in (
            DeprecationWarning,
            PendingDeprecationWarning,
            ImportWarning,
            ResourceWarning,
        ):
            warnings.filterwarnings("ignore", category=hidden)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = cli.main(list(argv))
            except SystemExit as exc:  # the argument parser's exit
                code = 0 if exc.code is None else exc.code
            except BaseException:  # any escape is the failure looked for
                crash = traceback.format_exc()
    shown = [f"{w.filename}:{w.lineno}: {w.category.__name__}: {w.message}" for w in warned]
    if currently_in_test_context():  # counted by --hypothesis-show-statistics
        event(f"{argv[0] if argv else '(none)'} exit {code}")
    return Outcome(list(argv), code, out.getvalue(), err.getvalue(), crash, shown)


def note_case(text: str) -> None:
    """``hypothesis.note`` inside a test, nothing outside (a case run by hand)."""
    if currently_in_test_context():
        note(text)


def check_outcome(o: Outcome) -> None:
    """The invariants of one call's exit status and output (see the module docstring)."""
    assert not o.crash, f"an exception escaped main():\n{o.describe()}"
    assert o.code in (0, 1, 2), f"exit status {o.code!r}:\n{o.describe()}"
    assert "Traceback" not in o.out + o.err, o.describe()
    assert not o.warned, f"a Python warning would reach the user's stderr:\n{o.describe()}"
    lines = [line for line in o.err.splitlines() if line.strip()]
    errors = [line for line in lines if "error:" in line or "usage:" in line]
    if o.code == 2:
        assert len(errors) == 1, f"not one error line:\n{o.describe()}"
        assert lines[-1] == errors[0], f"the error is not the last line:\n{o.describe()}"
        assert errors[0].startswith("omni-mj: error: "), o.describe()
        assert len(errors[0]) > len("omni-mj: error: ") + 10, o.describe()
        if o.argv[:1] == ["check"]:
            assert len(lines) == 1, f"check printed more than its error:\n{o.describe()}"
    else:
        assert not errors, f"an error line with exit status {o.code}:\n{o.describe()}"


def listing(folder: Path) -> dict[str, tuple[int, int]]:
    """Every path under ``folder`` (symlinks not followed) → (size, mtime_ns)."""
    out = {}
    for dirpath, dirnames, filenames in os.walk(folder):
        for name in dirnames + filenames:
            p = Path(dirpath, name)
            st = p.lstat()
            out[str(p.relative_to(folder))] = (
                st.st_size if name in filenames else 0,
                st.st_mtime_ns,
            )
    return out


def check_files(
    root: Path,
    before: dict[str, tuple[int, int]],
    allowed: list[Path],
    shipped: dict[str, tuple[int, int]],
) -> None:
    """Nothing new or changed under ``root`` outside ``allowed`` (folders, absolute or relative
    to ``root``); the shipped experiments untouched; every complete-looking folder complete."""
    after = listing(root)
    base = os.path.realpath(root)
    rel = [os.path.relpath(os.path.normpath(os.path.join(base, a)), base) for a in allowed]
    rel = [r for r in rel if not r.startswith("..")]  # outside root: not listed anyway

    def inside(p: str) -> bool:
        return any(p == a or p.startswith(a.rstrip("/") + "/") for a in rel)

    changed = sorted(p for p, v in after.items() if before.get(p) != v and not inside(p))
    changed = [p for p in changed if not any(a.startswith(p + "/") for a in rel)]  # parents
    assert not changed, f"written outside the output folders {rel}: {changed[:10]}"
    assert listing(SHIPPED) == shipped, "the shipped experiments folder changed"
    for status in root.rglob("status.json"):
        check_run_folder(status.parent)
    for table in root.rglob("table.csv"):
        check_sweep_folder(table.parent)


def check_run_folder(folder: Path) -> None:
    """A run folder that says ``complete`` has every file it lists, parseable."""
    status = json.loads((folder / "status.json").read_text(encoding="utf-8"))
    assert status["status"] in ("running", "complete", "incomplete"), status
    if status["status"] != "complete":
        return
    docs = {name: json.loads((folder / name).read_text(encoding="utf-8")) for name in RUN_FILES}
    assert set(docs["metrics.json"]) == set(status["runs"]), (docs["metrics.json"], status)
    for label in status["runs"]:
        run = storage.load_timeseries(folder / "timeseries" / f"{label}.npz")
        assert run.controller == label and run.status == status["runs"][label]
        assert np.asarray(run.t).ndim == 1


def check_sweep_folder(folder: Path) -> None:
    """A sweep folder with its table has every cell of ``sweep.json``, and one row each."""
    grid = json.loads((folder / "sweep.json").read_text(encoding="utf-8"))
    for cell in grid["cells"]:
        json.loads((folder / "cells" / f"{cell['cell_id']}.json").read_text(encoding="utf-8"))
    with open(folder / "table.csv", newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == len(grid["cells"]) * len(grid["controllers"]), folder
