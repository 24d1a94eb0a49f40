"""Fuzzing the command line: mutated argv for check, run, sweep, replay, validate-model and
``reproduce --check``, run in this process with the invariants of :mod:`harness`.

Each command gets its own flags and bad values, unknown flags, stray words, abbreviations and
repeats, and paths of every kind (a valid short experiment, a sweep, folders, ``/dev/null``, a
missing file, names with spaces and unicode). What would cost more than a moment is never
generated: ``validate-model`` always ends with a ``--duration`` it refuses, ``reproduce`` has
``--check`` with an ``--out`` without committed numbers (or ``--fast`` alone, refused), the
sweep runs one worker, and no folder ever holds a recording (``replay`` has nothing to open).
"""

from __future__ import annotations

from pathlib import Path

import budget
import harness
from hypothesis import given, note
from hypothesis import strategies as st

SHORT = {
    "duration = 20.0": "duration = 0.05",
    "settle_time = 5.0": "settle_time = 0.01",
    "record = true": "record = false",
    "figures = true": "figures = false",
}
SHIPPED_LISTING = harness.listing(harness.SHIPPED)
PATHS = [
    "{exp}",
    "{exp}",
    "{sweep}",
    "{root}",
    "{work}",
    "{missing}",
    "{file}",
    "/dev/null",
    "{spaced}",
    "{unicode}",
    "",
    "-",
    ".",
    "{out}",
]
JUNK = [
    "--bogus",
    "-x",
    "--",
    "--out",
    "--out=",
    "-h",
    "--help",
    "--version",
    "--quiet",
    "--json",
    "--ünï",
    "spac",
    "SPAC",
    "pid",
    "",
    " ",
    "🤖",
    "a" * 5000,
    "--out={out}",
    "--controller",
    "--controller=",
    "--no-rec",
    "--no-figures",
    "--no-record",
]
NUMBERS = [
    "0",
    "-1",
    "1.5",
    "x",
    "",
    "nan",
    "inf",
    "-inf",
    "1e-300",
    "1e308",
    "0x10",
    "٣",
    "99999999999999999999",
    " 1",
    "1_0",
]
FLAGS = {
    "check": {},
    "run": {
        "--out": PATHS,
        "--controller": ["spac", "ctc", "SPAC", "pid", "", "../x"],
        "--no-record": None,
        "--no-figures": None,
    },
    "sweep": {
        "--out": PATHS,
        "--workers": ["1", *NUMBERS],
        "--backend": ["process", "dask", "", "RAY", "process "],
        "--address": ["x:1", "", "localhost:6379"],
    },
    "replay": {"--web": None},
    "validate-model": {
        "--out": PATHS,
        "--seed": NUMBERS,
        "--physics-step": NUMBERS,
        "--duration": NUMBERS,
    },
}
BAD_DURATIONS = ["0.5", "0", "-1", "x", "nan", "inf", "1e-300", ""]  # validate-model refuses each


@st.composite
def command_lines(draw: st.DrawFn) -> list[str]:
    """A command and its mutated arguments (with ``{placeholders}`` for the case's paths)."""
    command = draw(st.sampled_from([*FLAGS, "reproduce", "frobnicate", ""]))
    argv = [command] if command else []
    if command in ("check", "run", "sweep", "replay") and draw(st.integers(0, 9)):
        argv.append(draw(st.sampled_from(PATHS)))
    flags = FLAGS.get(command, {})
    for _ in range(draw(st.integers(0, 4))):
        if flags and draw(st.booleans()):
            flag = draw(st.sampled_from(sorted(flags)))
            argv.append(flag)
            if flags[flag] is not None and draw(st.integers(0, 5)):
                argv.append(draw(st.sampled_from(flags[flag])))
        else:
            argv.insert(draw(st.integers(1 if argv else 0, len(argv))), draw(st.sampled_from(JUNK)))
    if command == "sweep":
        argv += ["--workers", "1"]  # never a pool of processes (a bad --workers is tried above)
    if command == "validate-model":
        argv += ["--duration", draw(st.sampled_from(BAD_DURATIONS))]
    if command == "reproduce":
        tail = [["--check", "--out", "{out}"], ["--check", "--out", "{file}"], ["--fast"]]
        argv += draw(st.sampled_from(tail))
        argv += [
            a for a in draw(st.lists(st.sampled_from(["--bogus", "-x", "", "🤖"]), max_size=2))
        ]
    return argv


def _paths(root: Path) -> dict[str, str]:
    work = root / "work"
    exp = root / "in" / "exp.toml"
    text = (harness.SHIPPED / "paper_a_exact.toml").read_text(encoding="utf-8")
    for old, new in SHORT.items():
        text = text.replace(old, new)
    exp.write_text(text, encoding="utf-8")
    (root / "in" / "with space.toml").write_text(text, encoding="utf-8")
    (root / "in" / "ünïcödé.toml").write_text(text, encoding="utf-8")
    (root / "in" / "plain.txt").write_text("not toml [[", encoding="utf-8")
    sweep = root / "in" / "sweep.toml"
    sweep.write_text(
        'base = "exp.toml"\nduration = 0.05\n[[axes]]\nfield = "uncertainty"\nvalues = [1.0]\n',
        encoding="utf-8",
    )
    return {
        "exp": str(exp),
        "sweep": str(sweep),
        "root": str(root),
        "work": str(work),
        "missing": str(root / "in" / "missing.toml"),
        "file": str(root / "in" / "plain.txt"),
        "spaced": str(root / "in" / "with space.toml"),
        "out": str(work / "out"),
        "unicode": str(root / "in" / "ünïcödé.toml"),
    }


@budget.fuzz_settings("argv")
@given(template=command_lines())
def test_mutated_command_lines(template: list[str]) -> None:
    note(f"argv: {template}")
    with harness.case_root() as root:
        names = _paths(root)
        argv = [a.format(**names) if "{" in a else a for a in template]
        assert "ray" not in argv
        before = harness.listing(root)
        outcome = harness.invoke(argv, root / "work")
        harness.check_outcome(outcome)
        harness.check_files(root, before, [_out(argv, root / "work")], SHIPPED_LISTING)


def _out(argv: list[str], work: Path) -> Path:
    """The folder a command line may write: its last ``--out`` (relative to the current
    folder), else the default ``runs/`` under the current folder."""
    out = work / "runs"
    for i, a in enumerate(argv):
        if a == "--out" and i + 1 < len(argv):
            out = work / argv[i + 1]
        elif a.startswith("--out="):
            out = work / a.removeprefix("--out=")
    return out
